/* The stream's answer step in one call: a client's pending target to the Solution's bytes
 * (server/runtime/responder.py is its Python side and says why each stage is there).
 *
 * pdqw_answer takes the target the intake kept (decoded by pdq_wire.c) and, in order:
 *
 *   1. records the previous answer's receive-to-publish time and age, now that its publish has
 *      returned (the caller writes when into *last_publish_ns);
 *   2. expires the target when it is older than its maximum age (PDQW_EXPIRE: the caller
 *      answers with the held configuration);
 *   3. runs the Tracker's compiled answer (pdq_track_answer of the solver library, through the
 *      pointer the Tracker gave), its time since the previous publish as dt; PDQW_RESUME when
 *      the answer needs the search (the caller runs it and calls pdqw_answer_again, PDQW_RESUMED);
 *   4. turns the row's status, goal status and motion into the wire's: OK, LIMITED,
 *      SEARCHING, or the solver's other outcomes (PDQW_MESSAGE: the caller writes the message
 *      and calls again with PDQW_WITH_MESSAGE); PDQW_REJECT for a pose the solver refused;
 *   5. stamps the send and checks the deadline from the receipt (PDQW_LATE: the caller names
 *      the cause and calls again with PDQW_MISSED);
 *   6. records the solve time and writes the Solution (its length is returned).
 *
 * Everything the step established stays in the stream's record (pdqw_record), which the
 * caller reads for the slow paths and the hooks. Clocks: CLOCK_MONOTONIC (Python's
 * time.monotonic_ns) and the thread's CPU time (time.thread_time_ns).
 *
 * Arguments are pointers and small ints: Python calls these without ctypes argument types, which
 * costs a few thousand instructions less per call than converting 64-bit integers. */
#include <time.h>

#include "pdq_wire.h"

/* The wire statuses used here (proto/pdqik.proto, Status). */
enum { W_UNSPECIFIED = 0, W_DEADLINE_MISSED = 1, W_NOT_CONVERGED = 2, W_UNREACHABLE = 3, W_AT_BOUND = 4,
       W_INTERNAL_ERROR = 11, W_OK = 12, W_LIMITED = 13, W_SEARCHING = 14, W_EXPIRED = 17 };
/* The solver's status codes and motions (csrc/pdq_solver.h of the solver library). */
enum { C_OK = 0, C_AT_BOUND = 1, C_UNREACHABLE = 2, C_NOT_CONVERGED = 3, C_INVALID = 4 };
enum { M_ARRIVED = 0, M_LIMITED = 1, M_SEARCHING = 2 };
/* What pdqw_answer does (mode) and what it asks of the caller (a negative result). */
enum { PDQW_STREAM = 0, PDQW_RESUMED = 1, PDQW_WITH_MESSAGE = 2, PDQW_MISSED = 3, PDQW_EXPIRED = 4 };
enum { PDQW_RESUME = -1, PDQW_EXPIRE = -2, PDQW_REJECT = -3, PDQW_MESSAGE = -4, PDQW_LATE = -5,
       PDQW_TOO_LONG = -6 };

/* One latency metric's buckets (telemetry.LatencyWindow: the current sub-window, the window,
 * the sub-window's largest sample; proto/common/statistics.py bucket_index). */
typedef struct {
  int64_t* slot;
  int64_t* window; /* NULL: a histogram of the whole run only */
  int64_t* slot_max;
} pdqw_latency;

/* What the last answer established: the record the hooks and the slow paths read. */
typedef struct {
  int64_t receive_ns, origin_ns, max_age_ns; /* its target's (pdqw_target) */
  int64_t start_ns;                          /* when its answer began */
  int64_t solve_ns, cpu_ns;                  /* the Tracker's wall and CPU time */
  int64_t send_ns;                           /* the Solution's send stamp */
  int64_t late_ns;                           /* > 0: past the deadline by that much */
  int64_t status, solve_status;              /* the wire's */
  int64_t code, motion;                      /* the row's: the configuration sent, its motion */
} pdqw_record;

typedef int (*pdqw_track_fn)(const double*, const double*, double*, double*, double*, double*, double*,
                             double*);

/* One robot's stream, filled once by the caller (Responder). */
typedef struct {
  const pdqw_robot* robot;
  pdqw_track_fn track;  /* pdq_track_answer of the robot's solver library */
  double* track_args[8]; /* params, target, state, out, track state, sent, row, info */
  double* dt_s;          /* this answer's time since the previous publish, in the track state, s */
  int64_t deadline_ns;
  double deadline_us;
  const int64_t* last_publish_ns; /* when the last publish returned (the caller's, 0: none yet) */
  const pdqw_latency *solve_time, *receive_to_publish, *age; /* telemetry.LatencyWindow.compiled */
  int64_t pending, pending_receive_ns, pending_origin_ns; /* the last answer, until its publish returned */
  uint64_t* superseded; /* the client's superseded sequences (n_superseded of them) */
  uint8_t* buf;         /* the Solution */
  int64_t cap;
  pdqw_record last;
} pdqw_stream;

static int64_t clock_ns(clockid_t which) {
  struct timespec ts;
  clock_gettime(which, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* statistics.bucket_index: exact below 128 ns, 64 sub-buckets per octave, the last from 2^36 ns. */
static int64_t bucket_index(int64_t v) {
  if (v < 128) return v > 0 ? v : 0;
  if (v >= ((int64_t)1 << 36)) return ((36 - 7) << 6) + 128 - 1;
  int shift = 64 - __builtin_clzll((uint64_t)v) - 7;
  return ((int64_t)shift << 6) + (v >> shift);
}

static void record(const pdqw_latency* m, int64_t v) {
  int64_t b = bucket_index(v);
  m->slot[b] += 1;
  if (m->window) m->window[b] += 1;
  if (v > *m->slot_max) *m->slot_max = v;
}

int64_t pdqw_bucket_index(int64_t v) { return bucket_index(v); }

/* Records the pending answer's receive-to-publish and age once its publish has returned. */
void pdqw_settle(pdqw_stream* s) {
  int64_t last_publish_ns = *s->last_publish_ns;
  if (!s->pending) return;
  s->pending = 0;
  if (last_publish_ns < s->pending_receive_ns) return; /* its publish failed: nothing to record */
  record(s->receive_to_publish, last_publish_ns - s->pending_receive_ns);
  record(s->age, last_publish_ns - s->pending_origin_ns);
}

static int64_t wire_status_of(int64_t code) {
  switch (code) {
    case C_OK: return W_OK;
    case C_AT_BOUND: return W_AT_BOUND;
    case C_UNREACHABLE: return W_UNREACHABLE;
    case C_NOT_CONVERGED: return W_NOT_CONVERGED;
    default: return W_INTERNAL_ERROR;
  }
}

/* The Solution of the record (status as set), its row, message and superseded list. */
static int emit(pdqw_stream* s, const pdqw_target* t, const double* row, int n_superseded, const char* message,
                int message_len) {
  pdqw_record* a = &s->last;
  pdqw_header h = {t->sequence, t->client_send_time_ns, a->receive_ns, a->send_ns, a->status, a->solve_status,
                   a->solve_ns / 1000.0, s->deadline_us, (a->start_ns - a->origin_ns) / 1000.0,
                   a->max_age_ns / 1e6};
  int64_t size = pdqw_encode_solution(s->robot, &h, row, s->superseded, n_superseded, message, message_len,
                                      t->client_id, t->client_id_len, s->buf, s->cap);
  if (size < 0 || size > INT32_MAX) return PDQW_TOO_LONG; /* the caller's buffer is too short */
  if (a->status != W_EXPIRED) record(s->solve_time, a->solve_ns);
  s->pending = 1;
  s->pending_receive_ns = a->receive_ns;
  s->pending_origin_ns = a->origin_ns;
  return (int)size;
}

/* Stages 4 to 6 (see the top of the file) once the row is the answer's. */
static int judge(pdqw_stream* s, const pdqw_target* t, int n_superseded, int mode, const char* message,
                 int message_len) {
  pdqw_record* a = &s->last;
  const double* row = s->track_args[6];
  int64_t nx = 2 * s->robot->tendons.n_sections;
  if (mode != PDQW_MISSED) {
    a->code = (int64_t)row[nx + PDQ_OUT_STATUS];
    a->motion = (int64_t)row[nx + PDQ_OUT_MOTION];
    if (a->code >= C_INVALID) return PDQW_REJECT;
    a->solve_status = wire_status_of((int64_t)row[nx + PDQ_OUT_SOLVE_STATUS]);
    a->status = a->motion == M_LIMITED ? W_LIMITED
              : a->motion == M_SEARCHING ? W_SEARCHING : wire_status_of(a->code);
    if (a->status != W_OK && mode != PDQW_WITH_MESSAGE) return PDQW_MESSAGE;
    a->send_ns = clock_ns(CLOCK_MONOTONIC);
    a->late_ns = a->send_ns - a->receive_ns - s->deadline_ns;
    if (a->late_ns > 0) return PDQW_LATE;
  } else {
    a->status = W_DEADLINE_MISSED; /* the stamp stays the one that was late */
  }
  return emit(s, t, row, n_superseded, message, message_len);
}

/* A slow path's second call: the held row of an expired target, a resumed answer, the message of
 * a status other than OK, or a late answer's (see the top of the file). */
int pdqw_answer_again(pdqw_stream* s, const pdqw_target* t, int n_superseded, int mode, const char* message,
                      int message_len) {
  pdqw_record* a = &s->last;
  if (mode == PDQW_EXPIRED) { /* the held row is in the row buffer; the target was not solved */
    a->status = W_EXPIRED;
    a->solve_status = W_UNSPECIFIED;
    a->code = C_OK;
    a->motion = M_ARRIVED;
    a->solve_ns = a->cpu_ns = a->late_ns = 0;
    a->send_ns = clock_ns(CLOCK_MONOTONIC);
    return emit(s, t, s->track_args[6], n_superseded, message, message_len);
  }
  if (mode == PDQW_RESUMED) {
    a->solve_ns = clock_ns(CLOCK_MONOTONIC) - a->start_ns;
    a->cpu_ns = clock_ns(CLOCK_THREAD_CPUTIME_ID) - a->cpu_ns;
  }
  return judge(s, t, n_superseded, mode, message, message_len);
}

/* The stream's answer to the target t (see the top of the file). */
int pdqw_answer(pdqw_stream* s, const pdqw_target* t, int n_superseded) {
  pdqw_record* a = &s->last;
  int64_t last_publish_ns = *s->last_publish_ns;
  pdqw_settle(s);
  a->receive_ns = t->receive_ns;
  a->origin_ns = t->origin_ns;
  a->max_age_ns = t->max_age_ns;
  a->start_ns = clock_ns(CLOCK_MONOTONIC);
  if (t->max_age_ns && a->start_ns - t->origin_ns > t->max_age_ns) return PDQW_EXPIRE;
  memcpy(s->track_args[1], t->pose, sizeof t->pose);
  *s->dt_s = last_publish_ns ? (a->start_ns - last_publish_ns) / 1e9 : -1.0;
  int64_t c0 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
  double** v = s->track_args;
  int code = s->track(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]);
  if (code == -1) { /* PDQ_TRACK_SEARCH: the caller resumes; the CPU time so far is kept */
    a->cpu_ns = c0;
    return PDQW_RESUME;
  }
  a->cpu_ns = clock_ns(CLOCK_THREAD_CPUTIME_ID) - c0;
  a->solve_ns = clock_ns(CLOCK_MONOTONIC) - a->start_ns;
  return judge(s, t, n_superseded, PDQW_STREAM, NULL, 0);
}
