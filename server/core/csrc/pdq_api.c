/* The library's exported functions: target parsing, the continuation fallback, outputs
 * (see pdq_solver.h). */
#include "pdq_solver.h"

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

static void write_outputs(const double* x, const double* q, const double* qdes, double residual,
                          double* state, double* out) {
  double rc[4] = {q[0], -q[1], -q[2], -q[3]}, d2[4], t[4];
  for (int i = 0; i < 4; i++) d2[i] = 2.0 * q[4 + i];
  quat_mul(d2, rc, t);
  double rd[4] = {qdes[0], -qdes[1], -qdes[2], -qdes[3]}, dd[4], td[4];
  for (int i = 0; i < 4; i++) dd[i] = 2.0 * qdes[4 + i];
  quat_mul(dd, rd, td);
  double e2 = 0.0, rel[4], qdc[4] = {qdes[0], -qdes[1], -qdes[2], -qdes[3]};
  for (int i = 1; i < 4; i++) e2 += (t[i] - td[i]) * (t[i] - td[i]);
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
  out[O_POS_ERR] = sqrt(e2);
  out[O_ORI_ERR] = 2.0 * atan2(relv, fabs(rel[0]));
  out[O_BOUND_MASK] = (double)mask;
}

/* Pose (position mm, unit quaternion) of a unit dual quaternion. */
static void dq_pose(const double* q, double* t, double* r) {
  double rc[4] = {q[0], -q[1], -q[2], -q[3]}, d2[4], tt[4];
  for (int i = 0; i < 4; i++) { d2[i] = 2.0 * q[4 + i]; r[i] = q[i]; }
  quat_mul(d2, rc, tt);
  for (int i = 0; i < 3; i++) t[i] = tt[1 + i];
}

/* The sub-target a fraction u of the way from pose a to pose b: position lerp, rotation slerp. */
static void interpolate(const double* ta, const double* ra, const double* tb, const double* rb, double u,
                        double* q) {
  double dot = 0.0, r[4], t[4] = {0.0, 0.0, 0.0, 0.0}, d[4];
  for (int i = 0; i < 4; i++) dot += ra[i] * rb[i];
  double ang = acos(fmin(1.0, fabs(dot))), sa = sin(ang);
  double wa = sa < 1e-9 ? 1.0 - u : sin((1.0 - u) * ang) / sa, wb = sa < 1e-9 ? u : sin(u * ang) / sa;
  if (dot < 0.0) wb = -wb;
  double n = 0.0;
  for (int i = 0; i < 4; i++) { r[i] = wa * ra[i] + wb * rb[i]; n += r[i] * r[i]; }
  n = sqrt(n);
  for (int i = 0; i < 4; i++) q[i] = r[i] / n;
  for (int i = 0; i < 3; i++) t[1 + i] = (1.0 - u) * ta[i] + u * tb[i];
  quat_mul(t, q, d);
  for (int i = 0; i < 4; i++) q[4 + i] = 0.5 * d[i];
}

/* Continuation: from the warm start's own tip pose to qdes in `steps` equal sub-targets, each solved
 * from the previous one (as along a path), the last being qdes itself. */
static int continuation(const double* params, int mode, const double* state, const double* qdes, int steps,
                        int budget, double* x, sqp_result* res, int* iters, int* evals) {
  double ta[3], ra[4], tb[3], rb[4], qs[8], xref[NX];
  dq_pose(state + S_Q, ta, ra);
  dq_pose(qdes, tb, rb);
  memcpy(x, state + S_X, NX * sizeof(double));
  int st = ST_MAX_ITER;
  for (int s = 1; s <= steps; s++) {
    if (s < steps) interpolate(ta, ra, tb, rb, (double)s / steps, qs);
    else memcpy(qs, qdes, sizeof qs);
    double dot = 0.0;
    for (int i = 0; i < 4; i++) dot += qs[i] * qdes[i];
    if (dot < 0.0) for (int i = 0; i < 8; i++) qs[i] = -qs[i];
    memcpy(xref, x, sizeof xref);
    st = sqp_iterate(params, mode, qs, xref, x, budget - *evals, res);
    *iters += res->iterations;
    *evals += res->evaluations;
    if (st != ST_CONVERGED) break;
    if (*evals >= budget && s < steps) { st = ST_MAX_ITER; break; } /* budget spent on the way */
  }
  return st;
}

/* One inverse-kinematics solve, warm-started from state; returns the status (also in out). */
int pdq_solve(const double* params, const double* target, double* state, double* out) {
  int mode = (int)params[P_MODE];
  double qdes[8];
  int st = target_dq(target, params[P_QUAT_TOL], qdes);
  out[O_ITER] = 0.0;
  out[O_EVALS] = 0.0;
  out[O_STATUS] = (double)st;
  if (st != ST_CONVERGED) return st;
  double dot = 0.0;
  for (int i = 0; i < 4; i++) dot += qdes[i] * state[S_Q + i];
  if (dot < 0.0) for (int i = 0; i < 8; i++) qdes[i] = -qdes[i];
  double x[NX];
  sqp_result res;
  memcpy(x, state + S_X, sizeof x);
  int budget = params[P_MAX_EVALS] > 0.0 ? (int)params[P_MAX_EVALS] : 0x7fffffff;
  st = sqp_iterate(params, mode, qdes, state + S_X, x, budget, &res);
  int iters = res.iterations, evals = res.evaluations, steps = (int)params[P_CONTINUATION];
  if (st == ST_BAD_NUMBER) { out[O_STATUS] = st; return st; } /* broken warm start: caller resets */
  if (st != ST_CONVERGED && steps > 1 && evals < budget) {
    double xc[NX];
    sqp_result rc;
    int stc = continuation(params, mode, state, qdes, steps, budget, xc, &rc, &iters, &evals);
    /* a failed sub-target's residual is measured against that sub-target: only a finished
     * continuation is comparable with the direct attempt */
    if (stc == ST_CONVERGED) {
      st = stc;
      res = rc;
      memcpy(x, xc, sizeof x);
    }
  }
  write_outputs(x, res.q, qdes, res.residual, state, out);
  out[O_ITER] = (double)iters;
  out[O_EVALS] = (double)evals;
  out[O_STATUS] = (double)st;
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
