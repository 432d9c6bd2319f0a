/* The Tracker's answer in one call (server/core/tracker.py has the stages and their reasons).
 *
 * A streamed target is solved from the warm start (the previous goal). When the answer needs no
 * search, which is every path step, the configuration sent moves towards the solution within the
 * motion limits (pdq_motion.c) and the answer's row is written: here, without going back to
 * Python. The search (core/search.py) is Python's: PDQ_TRACK_SEARCH hands the answer to the
 * Python Tracker, with the solve's result in out, when
 *
 *   - a search is under way (it is continued for the newest target);
 *   - the solve is OK after an answer that was not (the episode ends: the nearest branch is
 *     chosen), or came from the restoration rather than a path step (a jump);
 *   - the solve is not OK and no search gave up on a target near this one.
 *
 * The answer's row is what the wire codec encodes: the configuration sent, its own tip and errors
 * (evaluated against the target when it is not the goal), its status, the goal's status and the
 * motion. */
#include "pdq_solver.h"

enum { T_DT = PDQ_TRACK_DT_S, T_LIMITED = PDQ_TRACK_LIMITED, T_EPISODE = PDQ_TRACK_EPISODE,
       T_SEARCHING = PDQ_TRACK_SEARCHING, T_GAVE_UP = PDQ_TRACK_GAVE_UP,
       T_RESEARCH = PDQ_TRACK_RESEARCH_DISTANCE_MM, T_GAVE_UP_TARGET = PDQ_TRACK_GAVE_UP_TARGET };

/* 1 when target lies farther than distance_mm (position, or the robot's length times the rotation
 * angle) from the target the last search gave up on. */
static int moved_far(const double* target, const double* from, double distance_mm) {
  double d[3] = {target[0] - from[0], target[1] - from[1], target[2] - from[2]}, dot = 0.0;
  for (int i = 3; i < 7; i++) dot += target[i] * from[i];
  double angle = 2.0 * acos(fmin(1.0, fabs(dot)));
  return fmax(sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), TOTAL_LENGTH_MM * angle) > distance_mm;
}

/* The row of an answer whose configuration sent is the goal (src, a solve's row). */
static int goal_row(const double* src, double* row, int code) {
  memcpy(row, src, O_COUNT * sizeof(double));
  row[O_STATUS] = row[O_SOLVE_STATUS] = (double)code;
  row[O_MOTION] = MOTION_ARRIVED;
  return code;
}

/* The row of an answer whose configuration sent is not the goal: its own, against the target. */
static int own_row(const double* params, const double* target, const double* out, const double* sent,
                   double* row, int solve_code, int motion) {
  int code = pdq_evaluate(params, target, sent, row);
  row[O_ITER] = out[O_ITER]; /* the work done for this answer */
  row[O_SOLVE_STATUS] = (double)solve_code;
  row[O_MOTION] = (double)motion;
  return code;
}

int pdq_track_send(const double* params, const double* target, const double* out, double* track, double* sent,
                   double* row, double* info, int code) {
  track[T_EPISODE] = code != ST_CONVERGED;
  if (track[T_LIMITED] == 0.0) {
    memcpy(sent, out, NX * sizeof(double));
    return goal_row(out, row, code);
  }
  if (pdq_track_step(track, sent, out, info) >= 1.0) return goal_row(out, row, code);
  return own_row(params, target, out, sent, row, code, MOTION_LIMITED);
}

int pdq_track_hold_row(const double* params, const double* target, const double* out, double* track,
                       const double* sent, double* row) {
  pdq_track_hold(track);
  return own_row(params, target, out, sent, row, ST_MAX_ITER, MOTION_SEARCHING);
}

int pdq_track_answer(const double* params, const double* target, double* state, double* out, double* track,
                     double* sent, double* row, double* info) {
  int code = pdq_solve(params, target, state, out);
  if (code >= ST_BAD_NUMBER) return goal_row(out, row, code); /* nothing moves */
  if (track[T_SEARCHING] != 0.0) return PDQ_TRACK_SEARCH;
  if (code == ST_CONVERGED) {
    track[T_GAVE_UP] = 0.0;
    if (track[T_EPISODE] != 0.0 || out[O_SOURCE] != SRC_DIRECT) return PDQ_TRACK_SEARCH;
  } else if (track[T_GAVE_UP] == 0.0 || moved_far(target, track + T_GAVE_UP_TARGET, track[T_RESEARCH])) {
    return PDQ_TRACK_SEARCH;
  }
  return pdq_track_send(params, target, out, track, sent, row, info, code);
}
