"""Callgrind's client requests from Python: where a measured stretch starts and ends.

``valgrind --tool=callgrind --instr-atstart=no`` runs a process fast until it asks for
instrumentation; ``zero`` then clears every thread's counts and ``dump(name)`` writes them
(one file per thread with ``--separate-threads=yes``), so that what is counted is exactly the
stretch between the two, whatever the machine's load. Both are callgrind's monitor commands,
run from inside the process (VALGRIND_MONITOR_COMMAND): they act on every thread, where the
ZERO_STATS / DUMP_STATS requests would act on the calling thread only. The requests are compiled once into a
tiny library (csrc/pdq_callgrind.c, cached like the solver) and are no-ops outside valgrind.
"""

from __future__ import annotations

import ctypes
import hashlib
import platform
from importlib import resources

from pdqik.bench.errors import BenchError
from pdqik.server.core.codegen import CFLAGS, c_compiler, compile_cached
from pdqik.server.core.errors import SolverBuildError

_SOURCE = "pdq_callgrind.c"


def _sources() -> dict[str, str]:
    text = resources.files("pdqik.bench").joinpath("csrc", _SOURCE).read_text(encoding="utf-8")
    return {_SOURCE: text}


class CallgrindMarks:
    """The client requests of csrc/pdq_callgrind.c, loaded (and compiled on first use).

    Raises:
        BenchError: the library cannot be built (no valgrind headers: install valgrind).
    """

    def __init__(self) -> None:
        cc = c_compiler()
        key = hashlib.sha256("\n".join([*_sources().values(), cc, platform.machine()]).encode()).hexdigest()
        try:
            build = compile_cached(f"pdq_callgrind_{key[:20]}.so", key[:20], _sources, cc=cc, flags=CFLAGS)
        except SolverBuildError as exc:
            raise BenchError(
                f"cannot build the callgrind marks ({exc}); install valgrind with its headers "
                f"(Debian: apt-get install valgrind)"
            ) from exc
        lib = ctypes.CDLL(str(build.library_path))
        self._running = lib.pdqcg_running
        self._running.restype = ctypes.c_int
        self._start = lib.pdqcg_start_instrumentation
        self._monitor = lib.pdqcg_monitor
        self._monitor.argtypes = [ctypes.c_char_p]
        self._monitor.restype = ctypes.c_int

    @property
    def under_valgrind(self) -> bool:
        """True when this process runs under valgrind."""
        return bool(self._running())

    def start_instrumentation(self) -> None:
        """Starts counting (for a process started with --instr-atstart=no)."""
        self._start()

    def zero(self) -> None:
        """Clears the counts of every thread."""
        self._command("zero")

    def dump(self, name: str) -> None:
        """Writes every thread's counts since the last zero or dump, labelled ``name`` (one word),
        and clears them."""
        self._command(f"dump {name}")

    def _command(self, text: str) -> None:
        if self.under_valgrind and self._monitor(text.encode("ascii")) != 0:
            raise BenchError(f"callgrind did not understand the monitor command {text!r}")
