/* Continuation: a far target approached through sub-targets on the straight path from the warm
 * start's tip pose, each solved from the previous one as along a path (see pdq_solver.h). */
#include "pdq_solver.h"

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
int continuation(const double* params, int mode, const double* state, const double* qdes, int steps,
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
    st = iterate(params, mode, qs, xref, x, budget - *evals, res);
    *iters += res->iterations;
    *evals += res->evaluations;
    if (st != ST_CONVERGED) break;
    if (*evals >= budget && s < steps) { st = ST_MAX_ITER; break; } /* budget spent on the way */
  }
  return st;
}
