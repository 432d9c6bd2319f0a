/* The PDQ / IJ inverse-kinematics iteration, compiled together with the CasADi-generated model.
 *
 * The Python side (server/solver.py) prepends the defines below and the generated functions
 * pdq_eval_sub, pdq_eval_div and pdq_eval_ij, each (x[NX], qdes[8]) -> (q[8], c[NC], J[NC x NX]),
 * J dense column-major. Everything is in caller-owned buffers: the library holds no state, so
 * several solvers (and threads) may share it.
 *
 *   NSEC            number of sections; NX = 2 NSEC unknowns (theta_i, phi_i), rad
 *   THETA_MAX_INIT  {theta_max_1, ...}, rad
 *   EVAL_SZ_W       doubles of work space the largest generated function needs
 *
 * One step solves the equality-constrained QP of the SQP method with the cost Hessian W only:
 *   min_p g'p + 1/2 p'Wp   s.t.  c + Jp = 0,  g = W (x - x_prev) (phi differences wrapped),
 * in closed form (J W^-1 J' + mu I) lam = c - J W^-1 g, p = -W^-1 (g + J' lam) when NX >= NC, or
 * as damped Gauss-Newton (mu W + J'J) p = -(mu g + J'c) when the robot has fewer unknowns than
 * constraint rows. mu is a tiny regularisation, raised only when the Cholesky factorisation fails.
 * Bending limits are an active set: a theta whose step leaves [-max, max] is fixed at the bound and
 * the step is solved again on the others. A backtracking search on the constraint violation keeps
 * far targets (and unreachable ones) from diverging.
 */
#include <math.h>
#include <string.h>

#define NX (2 * NSEC)
#define NC 6
#define NK ((NX >= NC) ? NC : NX)

enum { P_TOL_CON, P_TOL_STEP, P_TOL_OPT, P_MAX_ITER, P_W_THETA, P_W_PHI, P_MAX_STEP,
       P_QUAT_TOL, P_MODE, P_MU_MIN, P_MAX_BACKTRACKS, P_COUNT };
enum { S_X = 0, S_Q = NX, S_COUNT = NX + 8 };
enum { O_X = 0, O_Q = NX, O_TIP = NX + 8, O_RESIDUAL = NX + 11, O_POS_ERR, O_ORI_ERR, O_ITER,
       O_EVALS, O_BOUND_MASK, O_STATUS, O_COUNT };
enum { ST_CONVERGED = 0, ST_AT_BOUND = 1, ST_UNREACHABLE = 2, ST_MAX_ITER = 3,
       ST_BAD_NUMBER = 4, ST_BAD_QUATERNION = 5 };
enum { MODE_SUB = 0, MODE_DIV = 1, MODE_IJ = 2 };

static const double theta_max[NSEC] = THETA_MAX_INIT;

typedef int (*eval_fn)(const double** arg, double** res, long long int* iw, double* w, int mem);

static double maxabs(const double* v, int n) {
  double m = 0.0;
  for (int i = 0; i < n; i++) {
    double a = fabs(v[i]);
    if (!(a <= m)) m = a; /* NaN propagates: a NaN makes m NaN */
  }
  return m;
}

static double wrap_pi(double a) {
  if (a > M_PI || a <= -M_PI) a -= 2.0 * M_PI * floor((a + M_PI) / (2.0 * M_PI));
  return a;
}

static void quat_mul(const double* a, const double* b, double* o) {
  o[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  o[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  o[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
  o[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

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
static int solve_free(const double* J, const double* r, const double* g, const double* w,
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
static unsigned compute_step(const double* x, const double* c, const double* J, const double* g,
                             const double* w, double mu_min, double max_step, double* p, double* lam_inf,
                             int* ok) {
  int free[NX];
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
    double mu = mu_min * scale;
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

typedef struct {
  eval_fn fn;
  double w[EVAL_SZ_W + 1];
} evaluator;

static int evaluate(evaluator* e, const double* x, const double* qdes, double* q, double* c, double* J) {
  const double* arg[2] = {x, qdes};
  double* res[3] = {q, c, J};
  return e->fn(arg, res, 0, e->w, 0);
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

/* Cost gradient g = W (x - x_prev), phi differences wrapped (Eq. 10); returns the cost F (Eq. 11). */
static double gradient(const double* x, const double* xref, const double* w, int mode, double* g) {
  double f = 0.0;
  for (int j = 0; j < NX; j++) {
    double d = x[j] - xref[j];
    if (j & 1) d = wrap_pi(d);
    g[j] = (mode == MODE_IJ) ? 0.0 : w[j] * d;
    f += 0.5 * g[j] * d;
  }
  return f;
}

static double l1(const double* v, int n) {
  double s = 0.0;
  for (int i = 0; i < n; i++) s += fabs(v[i]);
  return s;
}

/* The L1 merit F + rho |c|_1 decreases along the SQP step whenever rho > |lambda|_inf, so a
 * backtracking search on it makes progress from any start; near the solution a step that keeps
 * |c| within 10x the tolerance is taken as it is (no Maratos effect). */
#define MERIT_ETA 1e-4
#define RHO_MIN 1.0

typedef struct { double q[8], c[NC], J[NC * NX]; } model_values;

/* One inverse-kinematics solve, warm-started from state; returns the status (also in out). */
int pdq_solve(const double* params, const double* target, double* state, double* out) {
  int mode = (int)params[P_MODE];
  evaluator ev;
  ev.fn = mode == MODE_DIV ? pdq_eval_div : (mode == MODE_IJ ? pdq_eval_ij : pdq_eval_sub);
  double qdes[8];
  int st = target_dq(target, params[P_QUAT_TOL], qdes);
  out[O_ITER] = 0.0;
  out[O_EVALS] = 0.0;
  out[O_STATUS] = (double)st;
  if (st != ST_CONVERGED) return st;
  double dot = 0.0;
  for (int i = 0; i < 4; i++) dot += qdes[i] * state[S_Q + i];
  if (dot < 0.0) for (int i = 0; i < 8; i++) qdes[i] = -qdes[i];

  double w[NX], xref[NX], x[NX], xt[NX], p[NX], g[NX], gt[NX], lin[NC];
  model_values mv[2];
  int cur = 0;
  double tol_con = params[P_TOL_CON], tol_step = params[P_TOL_STEP], tol_opt = params[P_TOL_OPT];
  int max_iter = (int)params[P_MAX_ITER], max_bt = (int)params[P_MAX_BACKTRACKS];
  for (int j = 0; j < NX; j++) {
    w[j] = (mode == MODE_IJ) ? 1.0 : ((j & 1) ? params[P_W_PHI] : params[P_W_THETA]);
    xref[j] = x[j] = state[S_X + j];
  }
  evaluate(&ev, x, qdes, mv[cur].q, mv[cur].c, mv[cur].J);
  int evals = 1, iter = 0;
  double cn = maxabs(mv[cur].c, NC), rho = RHO_MIN;
  if (!isfinite(cn) || !isfinite(maxabs(mv[cur].J, NC * NX))) {
    out[O_STATUS] = ST_BAD_NUMBER; /* the warm start itself is broken: caller must reset */
    return ST_BAD_NUMBER;
  }
  double f = gradient(x, xref, w, mode, g);
  st = ST_MAX_ITER;
  for (;;) {
    int ok;
    double lam_inf = 0.0;
    unsigned mask = compute_step(x, mv[cur].c, mv[cur].J, g, w, params[P_MU_MIN], params[P_MAX_STEP], p,
                                 &lam_inf, &ok);
    double stepn = maxabs(p, NX), opt = 0.0;
    for (int j = 0; j < NX; j++) opt = fmax(opt, fabs(w[j] * p[j]));
    if (ok && cn <= tol_con && (stepn <= tol_step || opt <= tol_opt)) { st = ST_CONVERGED; break; }
    if (iter >= max_iter) { st = ST_MAX_ITER; break; }
    if (!ok || !(stepn > 1e-15)) { st = mask ? ST_AT_BOUND : ST_UNREACHABLE; break; }
    rho = fmax(rho, 1.5 * lam_inf + RHO_MIN);
    double gp = 0.0;
    for (int j = 0; j < NX; j++) gp += g[j] * p[j];
    for (int i = 0; i < NC; i++) {
      lin[i] = mv[cur].c[i];
      for (int j = 0; j < NX; j++) lin[i] += mv[cur].J[j * NC + i] * p[j];
    }
    double c1 = l1(mv[cur].c, NC), merit = f + rho * c1;
    double slope = gp + rho * (l1(lin, NC) - c1); /* directional derivative of the merit */
    double alpha = fmin(1.0, params[P_MAX_STEP] / stepn);
    int accepted = 0, nxt = 1 - cur;
    for (int b = 0; b <= max_bt; b++, alpha *= 0.5) {
      for (int j = 0; j < NX; j++) xt[j] = x[j] + alpha * p[j];
      evaluate(&ev, xt, qdes, mv[nxt].q, mv[nxt].c, mv[nxt].J);
      evals++;
      double cnt = maxabs(mv[nxt].c, NC);
      if (!isfinite(cnt) || !isfinite(maxabs(mv[nxt].J, NC * NX))) continue;
      double ft = gradient(xt, xref, w, mode, gt);
      double mt = ft + rho * l1(mv[nxt].c, NC);
      if (mt <= merit + MERIT_ETA * alpha * fmin(slope, 0.0) || (cnt <= 10.0 * tol_con && ft <= f)) {
        memcpy(x, xt, sizeof x);
        memcpy(g, gt, sizeof g);
        cn = cnt;
        f = ft;
        cur = nxt;
        accepted = 1;
        break;
      }
    }
    iter++;
    if (!accepted) { st = mask ? ST_AT_BOUND : ST_UNREACHABLE; break; }
  }
  write_outputs(x, mv[cur].q, qdes, cn, state, out);
  out[O_ITER] = (double)iter;
  out[O_EVALS] = (double)evals;
  out[O_STATUS] = (double)st;
  return st;
}

/* Forward kinematics of a configuration through the generated model: q[8]. */
void pdq_forward(const double* x, double* q) {
  evaluator ev;
  ev.fn = pdq_eval_sub;
  double qdes[8] = {0}, c[NC], J[NC * NX];
  evaluate(&ev, x, qdes, q, c, J);
}

/* The buffer layout, so that the Python side can check it matches its own constants. */
void pdq_layout(long* o) {
  o[0] = NSEC; o[1] = NX; o[2] = P_COUNT; o[3] = S_COUNT; o[4] = O_COUNT;
  o[5] = O_X; o[6] = O_Q; o[7] = O_TIP; o[8] = O_RESIDUAL; o[9] = O_STATUS;
}
