/* Restoration: Levenberg-Marquardt on the pose residual within the bending limits (see
 * pdq_solver.h).
 *
 * It minimises 1/2 |c(x)|^2 over the pose-error rows (the generated pdq_eval_pose: L times the vector
 * part of the relative rotation r rdes^-1, and half the position error, mm), so that
 * |c|^2 = E^2 / 4 with E^2 = |dp|^2 + (2 L sin(angle / 2))^2 exactly, whatever the rotation and
 * wherever the base. Those rows vanish at q = qdes and at q = -qdes alike, so unlike the
 * subtraction chart they have no spurious solution and need no sign alignment: the right rows for
 * a start far from the target. Each step is the W-weighted least-norm step of the damped
 * linearisation (solve_free with g = 0, the LM damping as its regularisation), with the bending
 * limits as an active set (compute_step). The damping falls 10x after an accepted step and rises 10x
 * after a rejected one.
 *
 * It ends feasible (|c| <= tol_constraint), at a residual minimum within the limits (the damping
 * climbs past LM_MU_MAX, or |c|^2 stops falling by a relative LM_STALL), or at the iteration cap or
 * evaluation budget. At a minimum with |c| > tol the target is out of reach from this basin: the
 * point is the basin's best effort, the configuration within the limits with the smallest E near
 * where the restoration started. */
#include "pdq_solver.h"

#define LM_MU_START 1e-4
#define LM_MU_MIN 1e-12
#define LM_MU_MAX 1e8
#define LM_STALL 1e-10
#define LM_STALL_STEPS 4

static double sum_sq(const double* v, int n) {
  double s = 0.0;
  for (int i = 0; i < n; i++) s += v[i] * v[i];
  return s;
}

int lm_iterate(const double* params, const double* qdes, double* x, int max_iter, int eval_budget,
               lm_result* res) {
  evaluator ev;
  ev.fn = pdq_eval_pose;
  ev.subtraction = 0;
  double w[NX], q[8], c[NC], J[NC * NX], qt[8], ct[NC], Jt[NC * NX], p[NX], xt[NX], zero[NX] = {0};
  for (int j = 0; j < NX; j++) w[j] = (j & 1) ? params[P_W_PHI] : params[P_W_THETA];
  int evals = 1, iter = 0, stalls = 0, free[NX], ok, st = ST_MAX_ITER;
  unsigned mask = 0;
  evaluate(&ev, x, qdes, q, c, J);
  double f = sum_sq(c, NC), mu = LM_MU_START, tol = params[P_TOL_CON];
  if (!isfinite(f)) st = ST_BAD_NUMBER;
  while (st == ST_MAX_ITER && iter < max_iter && evals < eval_budget) {
    if (maxabs(c, NC) <= tol) { st = ST_CONVERGED; break; }
    mask = compute_step(x, c, J, zero, w, mu, params[P_MAX_STEP], p, &(double){0.0}, free, &ok);
    double a = fmin(1.0, params[P_MAX_STEP] / (maxabs(p, NX) + 1e-300));
    for (int j = 0; j < NX; j++) xt[j] = x[j] + a * p[j];
    for (int s = 0; s < NSEC; s++) xt[2 * s] = fmax(-theta_max[s], fmin(theta_max[s], xt[2 * s]));
    evaluate(&ev, xt, qdes, qt, ct, Jt);
    evals++;
    double ft = sum_sq(ct, NC);
    if (ok && isfinite(ft) && ft < f) {
      stalls = (f - ft) <= LM_STALL * f ? stalls + 1 : 0;
      memcpy(x, xt, sizeof xt);
      memcpy(q, qt, sizeof q);
      memcpy(c, ct, sizeof c);
      memcpy(J, Jt, sizeof J);
      f = ft;
      mu = fmax(LM_MU_MIN, 0.1 * mu);
      iter++;
      if (stalls >= LM_STALL_STEPS) st = mask ? ST_AT_BOUND : ST_UNREACHABLE;
    } else if ((mu *= 10.0) > LM_MU_MAX) {
      st = mask ? ST_AT_BOUND : ST_UNREACHABLE; /* no descent left: a residual minimum */
    }
  }
  if (st == ST_MAX_ITER && maxabs(c, NC) <= tol) st = ST_CONVERGED;
  res->iterations = iter;
  res->evaluations = evals;
  res->residual = maxabs(c, NC);
  res->sum_sq = f;
  memcpy(res->q, q, sizeof res->q);
  return st;
}
