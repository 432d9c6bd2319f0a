/* Callgrind's requests, callable through ctypes: pdq-bench callgrind marks the stretch it
 * measures from inside the process that valgrind runs (bench/callgrind_marks.py).
 *
 * Counts are cleared and written through callgrind's monitor commands ("zero", "dump <name>"),
 * which act on every thread; the CALLGRIND_ZERO_STATS / DUMP_STATS requests act on the calling
 * thread only, and would leave out Zenoh's receive and transmit threads. Each request is a
 * no-op outside valgrind. The headers come with valgrind (Debian's package valgrind installs
 * /usr/include/valgrind). */
#include <valgrind/callgrind.h>
#include <valgrind/valgrind.h>

int pdqcg_running(void) { return (int)RUNNING_ON_VALGRIND; }

void pdqcg_start_instrumentation(void) { CALLGRIND_START_INSTRUMENTATION; }

/* Runs one callgrind monitor command; 0 when it was understood. */
int pdqcg_monitor(const char* command) { return (int)VALGRIND_MONITOR_COMMAND(command); }
