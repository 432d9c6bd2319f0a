/* The SQP iteration for one target: charts, merit, line search (see pdq_solver.h). */
#include "pdq_solver.h"

/* The subtraction constraint (Eq. 12) comes as all 8 rows; 6 of them are independent. The chart
 * keeps every row but the scalar (index k) of the real part and of the dual part, with k the largest
 * component of the target's real part: the dropped rows then follow from unit norm and r.d = 0 with
 * |qdes_k| >= 1/2, so the chart holds for every tip rotation (the fixed choice k = 0 breaks down
 * near 180 deg). Its one spurious solution, q_k = -qdes_k, is detected at convergence. */
void choose_chart(evaluator* e, const double* qdes) {
  int k = 0;
  for (int i = 1; i < 4; i++) if (fabs(qdes[i]) > fabs(qdes[k])) k = i;
  int n = 0;
  for (int i = 0; i < 4; i++) if (i != k) e->rows[n++] = i;
  for (int i = 4; i < 8; i++) if (i != 4 + k) e->rows[n++] = i;
}

int evaluate(evaluator* e, const double* x, const double* qdes, double* q, double* c, double* J) {
  if (e->fn == pdq_eval_htm) return evaluate_htm(e, x, q, c, J);
  const double* arg[2] = {x, qdes};
  if (!e->subtraction) {
    double* res[3] = {q, c, J};
    return e->fn(arg, res, 0, e->w, 0);
  }
  double c8[8], J8[8 * NX];
  double* res[3] = {q, c8, J8};
  int r = e->fn(arg, res, 0, e->w, 0);
  for (int i = 0; i < NC; i++) {
    c[i] = c8[e->rows[i]];
    for (int j = 0; j < NX; j++) J[j * NC + i] = J8[j * 8 + e->rows[i]];
  }
  return r;
}

/* Which rows to use at the point whose tip is q. The subtraction chart has one spurious solution,
 * the mirror q_k = -qdes_k, which Newton steps from far away can head for; wherever q_k has the
 * wrong sign (or has not yet come back well onto the right side: hysteresis), the division rows
 * (Eq. 16, no such cover) lead instead. Along a path the iterate never leaves the right side, so
 * the subtraction rows are the ones used. Returns 1 when the rows changed. */
static int update_chart(evaluator* e, int mode, const double* q, const double* qdes) {
  if (mode != MODE_SUB) return 0;
  int k = e->rows[0] == 0 ? (e->rows[1] == 1 ? (e->rows[2] == 2 ? 3 : 2) : 1) : 0;
  double side = q[k] * qdes[k];
  int want_sub = e->subtraction ? side > 0.0 : side >= 0.5 * qdes[k] * qdes[k];
  if (want_sub == e->subtraction) return 0;
  e->subtraction = want_sub;
  e->fn = want_sub ? pdq_eval_sub : pdq_eval_div;
  return 1;
}

/* Cost gradient g = W (x - x_prev), phi differences wrapped (Eq. 10); returns the cost F (Eq. 11). */
static double gradient(const double* x, const double* xref, const double* w, int mode, double* g) {
  double f = 0.0;
  for (int j = 0; j < NX; j++) {
    double d = x[j] - xref[j];
    if (j & 1) d = wrap_pi(d);
    g[j] = (mode == MODE_SQP_HTM) ? 0.0 : w[j] * d;
    f += 0.5 * g[j] * d;
  }
  return f;
}

/* The L1 merit F + rho |c|_1 decreases along the SQP step whenever rho > |lambda|_inf, so a
 * backtracking search on it makes progress from any start; near the solution a step that keeps
 * |c| within 10x the tolerance is taken as it is (no Maratos effect). */
#define MERIT_ETA 1e-4
#define RHO_MIN 1.0

typedef struct { double q[8], c[NC], J[NC * NX]; } model_values;

/* An iterate and what is known at it. */
typedef struct {
  double x[NX], g[NX], f, cn;
  model_values mv;
} point;

/* What one solve holds fixed. */
typedef struct {
  const double* params;
  const double* qdes;
  const double* xref;
  double w[NX];
  int mode, evals;
  evaluator ev;
} problem;

/* Evaluates the model at xt into pt; 0 when anything came out non-finite. */
static int evaluate_point(problem* pb, const double* xt, point* pt) {
  memcpy(pt->x, xt, sizeof pt->x);
  evaluate(&pb->ev, pt->x, pb->qdes, pt->mv.q, pt->mv.c, pt->mv.J);
  pb->evals++;
  pt->cn = maxabs(pt->mv.c, NC);
  pt->f = gradient(pt->x, pb->xref, pb->w, pb->mode, pt->g);
  return isfinite(pt->cn) && isfinite(maxabs(pt->mv.J, NC * NX));
}

/* Directional derivative of the merit f + rho |c|_1 along p at pt. */
static double merit_slope(const point* pt, const double* p, double rho) {
  double gp = 0.0, lin[NC];
  for (int j = 0; j < NX; j++) gp += pt->g[j] * p[j];
  for (int i = 0; i < NC; i++) {
    lin[i] = pt->mv.c[i];
    for (int j = 0; j < NX; j++) lin[i] += pt->mv.J[j * NC + i] * p[j];
  }
  return gp + rho * (l1(lin, NC) - l1(pt->mv.c, NC));
}

/* Armijo on the merit; a restoration step (slope < -INFINITY marks one) needs only |c|_1 to fall. */
static int acceptable(const problem* pb, const point* cur, const point* t, double rho, double alpha,
                      double slope) {
  if (slope == -INFINITY) return l1(t->mv.c, NC) < (1.0 - MERIT_ETA) * l1(cur->mv.c, NC);
  double merit = cur->f + rho * l1(cur->mv.c, NC), mt = t->f + rho * l1(t->mv.c, NC);
  return mt <= merit + MERIT_ETA * alpha * fmin(slope, 0.0) ||
         (t->cn <= 10.0 * pb->params[P_TOL_CON] && t->f <= cur->f);
}

/* Tries x + alpha p, then (full steps only) its second-order correction; 1 when one is accepted
 * into *t. */
static int try_step(problem* pb, const point* cur, const double* p, const int* free, double rho,
                    double alpha, double slope, point* t) {
  double xt[NX];
  for (int j = 0; j < NX; j++) xt[j] = cur->x[j] + alpha * p[j];
  int finite = evaluate_point(pb, xt, t);
  if (finite && acceptable(pb, cur, t, rho, alpha, slope)) return 1;
  double pc[NX];
  if (!finite || alpha < 1.0 || !correction_step(t->mv.c, cur->mv.J, pb->w, free, pb->params[P_MU_MIN], pc))
    return 0;
  for (int j = 0; j < NX; j++) xt[j] += pc[j];
  for (int s = 0; s < NSEC; s++) xt[2 * s] = fmax(-theta_max[s], fmin(theta_max[s], xt[2 * s]));
  return evaluate_point(pb, xt, t) && acceptable(pb, cur, t, rho, alpha, slope);
}

/* Robots with no redundancy (3 sections or fewer): far from feasibility a rejected step is retried
 * with Levenberg-Marquardt damping growing 100x, since from a near-singular start (the straight
 * robot) the undamped step is wild and there is no null space to absorb it. Otherwise, and near
 * feasibility, the step is halved (measured: damped restoration lands redundant robots far from the
 * cost's minimum, which the cost phase then approaches only slowly). */
#define LM_MU0 1e-6
#define LM_GROWTH 100.0
#define LM_ABOVE_TOL 100.0

/* What sqp_step returns when it moved: apart from every status (ST_AT_BOUND is 1). */
#define SQP_MOVED (-1)

/* One SQP iteration from cur: SQP_MOVED (cur updated), else the final status. */
static int sqp_step(problem* pb, point* pts, int* cur, double* rho, int first_check) {
  const double* prm = pb->params;
  point* c = &pts[*cur];
  int lm = NX <= NC && c->cn > LM_ABOVE_TOL * prm[P_TOL_CON];
  double mu = prm[P_MU_MIN], alpha = 1.0, p[NX], lam_inf = 0.0, zero[NX] = {0};
  int free[NX], ok;
  unsigned mask = 0;
  for (int b = 0; b <= (int)prm[P_MAX_BACKTRACKS]; b++) {
    if (b == 0 || lm) {
      /* damped retries restore feasibility only: with the cost in, a heavily damped step would just
       * pull back towards the previous solution */
      const double* g = b == 0 ? c->g : zero;
      mask = compute_step(c->x, c->mv.c, c->mv.J, g, pb->w, mu, prm[P_MAX_STEP], p, &lam_inf, free, &ok);
      double stepn = maxabs(p, NX), opt = 0.0;
      for (int j = 0; j < NX; j++) opt = fmax(opt, fabs(pb->w[j] * p[j]));
      if (b == 0 && ok && c->cn <= prm[P_TOL_CON] && (stepn <= prm[P_TOL_STEP] || opt <= prm[P_TOL_OPT]))
        return ST_CONVERGED;
      if (b == 0 && !first_check) return ST_MAX_ITER;
      if (!ok || !(stepn > 1e-15)) break;
      /* per iteration, not monotone: the huge multipliers of a near-singular start must not freeze
       * the cost phase later on */
      if (b == 0) *rho = 1.5 * lam_inf + RHO_MIN;
      alpha = fmin(1.0, prm[P_MAX_STEP] / stepn);
      mu = b == 0 ? LM_MU0 : mu * LM_GROWTH;
    }
    double slope = (lm && b > 0) ? -INFINITY : merit_slope(c, p, *rho);
    if (try_step(pb, c, p, free, *rho, alpha, slope, &pts[1 - *cur])) {
      *cur = 1 - *cur;
      return SQP_MOVED;
    }
    if (!lm) alpha *= 0.5;
  }
  return mask ? ST_AT_BOUND : ST_UNREACHABLE;
}

/* The SQP iteration for one target dual quaternion qdes (sign already aligned), from x (updated in
 * place to the final point) with the cost measured from xref, within eval_budget model evaluations.
 * Returns the status. */
int sqp_iterate(const double* params, int mode, const double* qdes, const double* xref, double* x,
                       int eval_budget, sqp_result* res) {
  problem pb = {.params = params, .qdes = qdes, .xref = xref, .mode = mode, .evals = 0};
  pb.ev.fn = mode == MODE_DIV ? pdq_eval_div : (mode == MODE_SQP_HTM ? pdq_eval_htm : pdq_eval_sub);
  pb.ev.subtraction = mode == MODE_SUB;
  choose_chart(&pb.ev, qdes);
  if (mode == MODE_SQP_HTM) htm_target(qdes, pb.ev.target);
  for (int j = 0; j < NX; j++)
    pb.w[j] = (mode == MODE_SQP_HTM) ? 1.0 : ((j & 1) ? params[P_W_PHI] : params[P_W_THETA]);
  point pts[2];
  int cur = 0, iter = 0, st = ST_BAD_NUMBER, max_iter = (int)params[P_MAX_ITER];
  double rho = RHO_MIN;
  if (evaluate_point(&pb, x, &pts[0])) {
    for (;;) {
      if (update_chart(&pb.ev, mode, pts[cur].mv.q, qdes)) evaluate_point(&pb, pts[cur].x, &pts[cur]);
      /* the evaluation budget bounds the time of one solve (a line search may overrun it by its
       * backtracks); when spent, the iteration stops as at the iteration cap */
      st = sqp_step(&pb, pts, &cur, &rho, iter < max_iter && pb.evals < eval_budget);
      if (st != SQP_MOVED) break;
      iter++;
    }
  }
  memcpy(x, pts[cur].x, sizeof pts[cur].x);
  res->iterations = iter;
  res->evaluations = pb.evals;
  res->residual = pts[cur].cn;
  memcpy(res->q, pts[cur].mv.q, sizeof res->q);
  return st;
}
