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
 * the step is solved again on the others. A backtracking search on an L1 merit keeps far targets
 * (and unreachable ones) from diverging. When the warm start is too far for that (a jump, not a
 * path), the target is approached along a straight path of sub-targets (continuation).
 *
 * The file is assembled from pdq_common.c, pdq_step.c, pdq_sqp.c and pdq_api.c, in that order.
 */
#include <math.h>
#include <string.h>

#define NX (2 * NSEC)
#define NC 6
#define NK ((NX >= NC) ? NC : NX)

enum { P_TOL_CON, P_TOL_STEP, P_TOL_OPT, P_MAX_ITER, P_W_THETA, P_W_PHI, P_MAX_STEP,
       P_QUAT_TOL, P_MODE, P_MU_MIN, P_MAX_BACKTRACKS, P_CONTINUATION, P_MAX_EVALS, P_COUNT };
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

static double l1(const double* v, int n) {
  double s = 0.0;
  for (int i = 0; i < n; i++) s += fabs(v[i]);
  return s;
}

