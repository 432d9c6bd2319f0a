/* One SQP step: the KKT system in closed form, the bending limits as an active set, and the
 * second-order correction (see pdq_solver.h). */
#include "pdq_solver.h"

/* In-place Cholesky of the n x n matrix a (row-major), then solves a y = b into b. 0 on failure. */
static int cholesky_solve(double* a, int n, double* b) {
  for (int j = 0; j < n; j++) {
    double d = a[j * n + j];
    for (int k = 0; k < j; k++) d -= a[j * n + k] * a[j * n + k];
    if (!(d > 1e-300)) return 0;
    d = sqrt(d);
    a[j * n + j] = d;
    for (int i = j + 1; i < n; i++) {
      double s = a[i * n + j];
      for (int k = 0; k < j; k++) s -= a[i * n + k] * a[j * n + k];
      a[i * n + j] = s / d;
    }
  }
  for (int i = 0; i < n; i++) {
    double s = b[i];
    for (int k = 0; k < i; k++) s -= a[i * n + k] * b[k];
    b[i] = s / a[i * n + i];
  }
  for (int i = n - 1; i >= 0; i--) {
    double s = b[i];
    for (int k = i + 1; k < n; k++) s -= a[k * n + i] * b[k];
    b[i] = s / a[i * n + i];
  }
  return 1;
}

/* The step on the free unknowns (free[j] != 0) for residual r; fixed unknowns keep their p. */
int solve_free(const double* J, const double* r, const double* g, const double* w,
                      const int* free, double mu, double* p, double* lam_inf) {
  double a[NK * NK], b[NK];
  if (NX >= NC) {
    for (int i = 0; i < NC; i++) {
      double s = r[i];
      for (int j = 0; j < NX; j++) if (free[j]) s -= J[j * NC + i] * g[j] / w[j];
      b[i] = s;
      for (int k = 0; k <= i; k++) {
        double t = 0.0;
        for (int j = 0; j < NX; j++) if (free[j]) t += J[j * NC + i] * J[j * NC + k] / w[j];
        a[i * NK + k] = t;
        a[k * NK + i] = t;
      }
      a[i * NK + i] += mu;
    }
    if (!cholesky_solve(a, NK, b)) return 0;
    *lam_inf = maxabs(b, NC);
    for (int j = 0; j < NX; j++) {
      if (!free[j]) continue;
      double s = g[j];
      for (int i = 0; i < NC; i++) s += J[j * NC + i] * b[i];
      p[j] = -s / w[j];
    }
    return 1;
  }
  for (int j = 0; j < NX; j++) {
    double s = mu * g[j];
    for (int i = 0; i < NC; i++) s += J[j * NC + i] * r[i];
    b[j] = free[j] ? -s : 0.0;
    for (int k = 0; k <= j; k++) {
      double t = 0.0;
      if (free[j] && free[k]) for (int i = 0; i < NC; i++) t += J[j * NC + i] * J[k * NC + i];
      a[j * NK + k] = t;
      a[k * NK + j] = t;
    }
    a[j * NK + j] += free[j] ? mu * w[j] : 1.0;
  }
  if (!cholesky_solve(a, NK, b)) return 0;
  for (int j = 0; j < NX; j++) if (free[j]) p[j] = b[j];
  *lam_inf = 0.0; /* over-determined: no multipliers; the merit's default weight applies */
  return 1;
}

/* Full step with the bending limits as an active set; returns the mask of sections held at a bound. */
unsigned compute_step(const double* x, const double* c, const double* J, const double* g,
                             const double* w, double mu_min, double max_step, double* p, double* lam_inf,
                             int* free, int* ok) {
  return damped_step(x, c, J, g, w, mu_min, 0.0, max_step, p, lam_inf, free, ok);
}

/* compute_step with an absolute damping mu_abs on top of the relative regularisation. */
unsigned damped_step(const double* x, const double* c, const double* J, const double* g, const double* w,
                     double mu_min, double mu_abs, double max_step, double* p, double* lam_inf, int* free,
                     int* ok) {
  double r[NC];
  double scale = 0.0;
  for (int j = 0; j < NX; j++) {
    free[j] = 1;
    p[j] = 0.0;
    for (int i = 0; i < NC; i++) scale += J[j * NC + i] * J[j * NC + i] / w[j];
  }
  scale = scale / NC + 1e-300;
  unsigned mask = 0;
  *ok = 0;
  for (int round = 0; round <= NSEC; round++) {
    memcpy(r, c, sizeof r);
    for (int j = 0; j < NX; j++)
      if (!free[j]) for (int i = 0; i < NC; i++) r[i] += J[j * NC + i] * p[j];
    double mu = mu_min * scale + mu_abs;
    int solved = 0;
    for (int attempt = 0; attempt < 8 && !solved; attempt++, mu = 100.0 * mu + 1e-14 * scale)
      solved = solve_free(J, r, g, w, free, mu, p, lam_inf);
    if (!solved) return mask;
    int changed = 0;
    /* limits are checked on the step as it will be taken (at most max_step long): a far Newton
     * step must not pin a section to its limit that a shorter step never reaches */
    double a = fmin(1.0, max_step / (maxabs(p, NX) + 1e-300));
    for (int s = 0; s < NSEC; s++) {
      int j = 2 * s;
      if (!free[j]) continue;
      double t = x[j] + a * p[j];
      if (t > theta_max[s] || t < -theta_max[s]) {
        double bound = t > 0 ? theta_max[s] : -theta_max[s];
        p[j] = bound - x[j];
        free[j] = 0;
        mask |= 1u << s;
        changed = 1;
      }
    }
    if (!changed) break;
  }
  *ok = 1;
  return mask;
}

/* Second-order correction: the least-norm step on the same free unknowns, with the Jacobian of the
 * current point, that removes the constraint residual c_trial of a trial point. It keeps the full
 * SQP step when the constraints' curvature alone made the trial look worse (the Maratos effect). */
int correction_step(const double* c_trial, const double* J, const double* w, const int* free,
                           double mu_min, double* pc) {
  double zero[NX] = {0}, lam, scale = 0.0;
  for (int j = 0; j < NX; j++) {
    pc[j] = 0.0;
    if (free[j]) for (int i = 0; i < NC; i++) scale += J[j * NC + i] * J[j * NC + i] / w[j];
  }
  double mu = mu_min * (scale / NC + 1e-300);
  return solve_free(J, c_trial, zero, w, free, mu, pc, &lam);
}

