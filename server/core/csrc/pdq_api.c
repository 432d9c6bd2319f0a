/* The library's exported functions: target parsing, the continuation fallback, outputs
 * (see pdq_solver.h). */
#include "pdq_solver.h"

/* A target farther than this many robot lengths from the base is solved as the point this far
 * along its direction: every such target is certainly out of reach, and the squares of a finite
 * but huge coordinate (1e300 mm) would overflow the residuals. */
#define FAR_PROXY_LENGTHS 10.0

/* |v| of a 3-vector without overflow or underflow of the squares. */
static double norm3(const double* v) {
  double m = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
  if (!(m > 0.0) || !isfinite(m)) return m;
  double a = v[0] / m, b = v[1] / m, c = v[2] / m;
  return m * sqrt(a * a + b * b + c * c);
}

/* The target to solve for: target itself, or (for a finite target beyond FAR_PROXY_LENGTHS) its
 * proxy at that distance in the same direction, written to proxy. */
static const double* solvable_target(const double* target, double* proxy) {
  double m = fmax(fabs(target[0]), fmax(fabs(target[1]), fabs(target[2])));
  double far = FAR_PROXY_LENGTHS * TOTAL_LENGTH_MM;
  if (!isfinite(m) || m <= far / 2.0) return target; /* |p| <= sqrt(3) m: within the proxy's reach */
  double u[3] = {target[0] / m, target[1] / m, target[2] / m}; /* no overflow: |u| in [1, sqrt 3] */
  double scale = far / sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
  if (m * (1.0 / scale) <= 1.0) return target; /* |p| <= far */
  for (int i = 0; i < 7; i++) proxy[i] = i < 3 ? u[i] * scale : target[i];
  return proxy;
}

/* Target (x_mm, y_mm, z_mm, w, qx, qy, qz) -> unit dual quaternion; status on malformed input. */
static int target_dq(const double* target, double quat_tol, double* qdes) {
  for (int i = 0; i < 7; i++) if (!isfinite(target[i])) return ST_BAD_NUMBER;
  double n = sqrt(target[3] * target[3] + target[4] * target[4] + target[5] * target[5] +
                  target[6] * target[6]);
  if (!(fabs(n - 1.0) <= quat_tol)) return ST_BAD_QUATERNION;
  double t[4] = {0.0, target[0], target[1], target[2]}, d[4];
  for (int i = 0; i < 4; i++) qdes[i] = target[3 + i] / n;
  quat_mul(t, qdes, d);
  for (int i = 0; i < 4; i++) qdes[4 + i] = 0.5 * d[i];
  return ST_CONVERGED;
}

/* The output row of configuration x (tip q) for the target whose position is target_mm and whose
 * (solved) dual quaternion is qdes: the position error is measured to target_mm itself. */
static void write_outputs(const double* x, const double* q, const double* qdes, const double* target_mm,
                          double residual, double* state, double* out) {
  double rc[4] = {q[0], -q[1], -q[2], -q[3]}, d2[4], t[4];
  for (int i = 0; i < 4; i++) d2[i] = 2.0 * q[4 + i];
  quat_mul(d2, rc, t);
  double dp[3], rel[4], qdc[4] = {qdes[0], -qdes[1], -qdes[2], -qdes[3]};
  for (int i = 0; i < 3; i++) dp[i] = t[1 + i] - target_mm[i];
  quat_mul(qdc, q, rel); /* the rotation from target to achieved; atan2 stays exact near 0 */
  double relv = sqrt(rel[1] * rel[1] + rel[2] * rel[2] + rel[3] * rel[3]);
  unsigned mask = 0;
  for (int s = 0; s < NSEC; s++) if (fabs(x[2 * s]) >= theta_max[s] * (1.0 - 1e-12)) mask |= 1u << s;
  for (int j = 0; j < NX; j++) {
    double v = (j & 1) ? wrap_pi(x[j]) : x[j];
    out[O_X + j] = v;
    state[S_X + j] = v;
  }
  for (int i = 0; i < 8; i++) { out[O_Q + i] = q[i]; state[S_Q + i] = q[i]; }
  for (int i = 0; i < 3; i++) out[O_TIP + i] = t[1 + i];
  out[O_RESIDUAL] = residual;
  out[O_POS_ERR] = norm3(dp);
  out[O_ORI_ERR] = 2.0 * atan2(relv, fabs(rel[0]));
  out[O_BOUND_MASK] = (double)mask;
}

/* The largest scaled residual of the subtraction constraint (Eq. 12, all 8 rows, the real part's
 * rows scaled by the robot's length as the solver scales them) between q and +-qdes, whichever sign
 * is nearer: the tolerance check of a final configuration, independent of the rows the iteration
 * used. */
static double pose_residual(const double* q, const double* qdes) {
  double dot = 0.0, m = 0.0;
  for (int i = 0; i < 4; i++) dot += q[i] * qdes[i];
  double s = dot < 0.0 ? -1.0 : 1.0;
  for (int i = 0; i < 8; i++) {
    double d = fabs(q[i] - s * qdes[i]) * (i < 4 ? TOTAL_LENGTH_MM : 1.0);
    if (!(d <= m)) m = d;
  }
  return m;
}

/* 1 when no configuration can reach the target, by a certificate: its position is farther from the
 * base than the robot is long, or its tip axis is turned from the base Z axis by more than the sum
 * of the bending limits (each section turns the backbone's tangent by |theta_i|). */
static int certainly_unreachable(const double* target, const double* qdes) {
  double reach = norm3(target);
  double zz = 1.0 - 2.0 * (qdes[1] * qdes[1] + qdes[2] * qdes[2]); /* z of the tip axis */
  double turn = acos(fmax(-1.0, fmin(1.0, zz))), limit = 0.0;
  for (int s = 0; s < NSEC; s++) limit += theta_max[s];
  return reach > TOTAL_LENGTH_MM * (1.0 + 1e-12) || turn > limit + 1e-12;
}

/* qdes or -qdes, whichever lies on the side of q (the subtraction chart's cover). */
static void align(const double* q, double* qdes) {
  double dot = 0.0;
  for (int i = 0; i < 4; i++) dot += qdes[i] * q[i];
  if (dot < 0.0) for (int i = 0; i < 8; i++) qdes[i] = -qdes[i];
}

/* What one solve found: the best point so far and its status (PDQ_BEST_NONE: nothing yet). */
typedef struct {
  double x[NX], q[8], residual;
  int status, iterations, evaluations, source;
} attempt;

static void keep_if_better(attempt* best, const double* x, const double* q, const double* qdes, int st,
                           int source) {
  double r = pose_residual(q, qdes);
  if (best->status >= 0 && !(r < best->residual)) return;
  memcpy(best->x, x, sizeof best->x);
  memcpy(best->q, q, sizeof best->q);
  best->residual = r;
  best->status = st;
  best->source = source;
}

/* Restoration from start, then the cost's polish from the feasible point it reached; updates best. */
static void restore_and_polish(const double* params, const double* qdes_in, const double* start,
                               const double* ref, int budget, attempt* best) {
  double x[NX], qdes[8], pol[P_COUNT];
  lm_result lr;
  memcpy(x, start, sizeof x);
  memcpy(qdes, qdes_in, sizeof qdes);
  int st = lm_iterate(params, qdes, x, RESTORE_MAX_ITER, budget - best->evaluations, &lr);
  best->iterations += lr.iterations;
  best->evaluations += lr.evaluations;
  if (st == ST_BAD_NUMBER) return;
  keep_if_better(best, x, lr.q, qdes, st, SRC_RESTORE);
  if (st != ST_CONVERGED || (int)params[P_MODE] == MODE_SQP_HTM) return;
  /* feasible: move along the solutions towards ref (Eq. 11), a few iterations at most */
  memcpy(pol, params, sizeof pol);
  pol[P_MAX_ITER] = fmin(params[P_MAX_ITER], POLISH_MAX_ITER);
  align(lr.q, qdes);
  sqp_result pr;
  int sp = sqp_iterate(pol, (int)params[P_MODE], qdes, ref, x, budget - best->evaluations, &pr);
  best->iterations += pr.iterations;
  best->evaluations += pr.evaluations;
  if (sp != ST_BAD_NUMBER && pose_residual(pr.q, qdes) <= params[P_TOL_CON]) {
    best->status = -1; /* the polished point replaces the restored one */
    keep_if_better(best, x, pr.q, qdes, ST_CONVERGED, SRC_RESTORE);
  }
}

/* The final status: OK exactly when the point meets the tolerance; otherwise a certificate makes it
 * UNREACHABLE, a bending limit at the best effort AT_BOUND, else NOT_CONVERGED. */
static int final_status(const attempt* best, const double* target, const double* qdes, double tol) {
  if (best->residual <= tol) return ST_CONVERGED;
  if (certainly_unreachable(target, qdes)) return ST_UNREACHABLE;
  return best->status == ST_AT_BOUND ? ST_AT_BOUND : ST_MAX_ITER;
}

int pdq_solve_from(const double* params, const double* target, const double* start, const double* ref,
                   double* state, double* out, int flags) {
  int mode = (int)params[P_MODE];
  double qdes[8], proxy[7];
  int st = target_dq(solvable_target(target, proxy), params[P_QUAT_TOL], qdes);
  out[O_ITER] = 0.0;
  out[O_EVALS] = 0.0;
  out[O_STATUS] = (double)st;
  if (st != ST_CONVERGED) return st;
  int budget = params[P_MAX_EVALS] > 0.0 ? (int)params[P_MAX_EVALS] : 0x7fffffff;
  attempt best = {.status = -1, .residual = INFINITY, .source = SRC_DIRECT};
  /* the HTM algorithms have no restoration of their own: a further start (the search's) is tried
   * with their own iteration, as the direct attempt */
  if (mode >= MODE_SQP_HTM && (flags & (PDQ_DIRECT | PDQ_RESTORE)))
    flags = (flags & PDQ_CONTINUATION) | PDQ_DIRECT;
  int restore = (flags & PDQ_RESTORE) != 0;
  /* a jump rather than a path step: restoring first finds a nearby solution in a fraction of the
   * SQP's iterations (the SQP's cost-only Hessian converges linearly over long distances) */
  int restored = restore && (flags & PDQ_DIRECT) &&
                 pose_residual(state + S_Q, qdes) > FAR_START_FRACTION * TOTAL_LENGTH_MM;
  if (restored) restore_and_polish(params, qdes, start, ref, budget, &best);
  if ((flags & PDQ_DIRECT) && !restored && best.residual > params[P_TOL_CON] && best.evaluations < budget) {
    double x[NX];
    sqp_result res;
    memcpy(x, start, sizeof x);
    align(state + S_Q, qdes); /* the warm start's cover: start is the warm start here */
    int sd = iterate(params, mode, qdes, ref, x, budget, &res);
    best.iterations += res.iterations;
    best.evaluations += res.evaluations;
    if (sd == ST_BAD_NUMBER) { out[O_STATUS] = sd; return sd; } /* broken warm start: caller resets */
    keep_if_better(&best, x, res.q, qdes, sd, SRC_DIRECT);
  }
  if (best.residual > params[P_TOL_CON] && restore && !restored && best.evaluations < budget)
    restore_and_polish(params, qdes, start, ref, budget, &best);
  int steps = (int)params[P_CONTINUATION];
  if (best.residual > params[P_TOL_CON] && (flags & PDQ_CONTINUATION) && steps > 1 &&
      best.evaluations < budget) {
    double xc[NX];
    sqp_result rc;
    align(state + S_Q, qdes);
    int stc = continuation(params, mode, state, qdes, steps, budget, xc, &rc, &best.iterations,
                           &best.evaluations);
    /* a failed sub-target's residual is measured against that sub-target: only a finished
     * continuation is comparable with the other attempts */
    if (stc == ST_CONVERGED) keep_if_better(&best, xc, rc.q, qdes, stc, SRC_CONTINUATION);
  }
  if (best.status < 0) { out[O_STATUS] = ST_BAD_NUMBER; return ST_BAD_NUMBER; }
  st = final_status(&best, target, qdes, params[P_TOL_CON]);
  align(best.q, qdes);
  write_outputs(best.x, best.q, qdes, target, best.residual, state, out);
  out[O_ITER] = (double)best.iterations;
  out[O_EVALS] = (double)best.evaluations;
  out[O_STATUS] = (double)st;
  out[O_SOURCE] = (double)best.source;
  return st;
}

/* One inverse-kinematics solve, warm-started from state (the start and the cost's reference);
 * returns the status (also in out). */
int pdq_solve(const double* params, const double* target, double* state, double* out) {
  double x[NX];
  memcpy(x, state + S_X, sizeof x);
  int flags = PDQ_DIRECT | PDQ_CONTINUATION | (params[P_RESTORE] != 0.0 ? PDQ_RESTORE : 0);
  return pdq_solve_from(params, target, x, x, state, out, flags);
}

/* The output row of configuration x against target, as a solve that ended at x would write it:
 * tip pose, residual and errors, bound mask; iterations and evaluations 0; status OK when x meets
 * the tolerance, else NOT_CONVERGED. How the motion limiter's configurations are reported. */
int pdq_evaluate(const double* params, const double* target, const double* x, double* out) {
  double qdes[8], q[8], scratch[S_COUNT], proxy[7];
  int st = target_dq(solvable_target(target, proxy), params[P_QUAT_TOL], qdes);
  out[O_ITER] = 0.0;
  out[O_EVALS] = 0.0;
  out[O_STATUS] = (double)st;
  if (st != ST_CONVERGED) return st;
  pdq_forward(x, q);
  align(q, qdes);
  double r = pose_residual(q, qdes);
  write_outputs(x, q, qdes, target, r, scratch, out);
  st = r <= params[P_TOL_CON] ? ST_CONVERGED : ST_MAX_ITER;
  out[O_STATUS] = (double)st;
  out[O_SOURCE] = (double)SRC_DIRECT;
  return st;
}

/* Forward kinematics of a configuration through the generated model: q[8]. */
void pdq_forward(const double* x, double* q) {
  evaluator ev;
  ev.fn = pdq_eval_sub;
  ev.subtraction = 1;
  double qdes[8] = {1.0, 0, 0, 0, 0, 0, 0, 0}, c[NC], J[NC * NX];
  choose_chart(&ev, qdes);
  evaluate(&ev, x, qdes, q, c, J);
}

/* The buffer layout, so that the Python side can check it matches its own constants. */
void pdq_layout(long* o) {
  o[0] = NSEC; o[1] = NX; o[2] = P_COUNT; o[3] = S_COUNT; o[4] = O_COUNT;
  o[5] = O_X; o[6] = O_Q; o[7] = O_TIP; o[8] = O_RESIDUAL; o[9] = O_STATUS;
}
