/* Motion limits: the configuration to publish, moved from the previous one towards the solver's goal
 * no faster than the robot's actuators can follow (see pdq_solver.h).
 *
 * Each section's bending vector b_i = theta_i (cos phi_i, sin phi_i) is what its cables see: cable j
 * of section i, at radius r_i and angle sigma_ij, is displaced r_i sum_{k<=i} b_k . (cos sigma_ij,
 * sin sigma_ij) (pdq_tendons.h, server/core/tendons.py). The step from the previous configuration to the goal is
 * taken along the straight line in bending-vector space, scaled by the largest share s in [0, 1]
 * that keeps every |delta b_i| within max_bending_speed * dt and every cable's change within
 * max_cable_speed * dt. Cables are linear in the bending vectors, so along that line every cable
 * moves monotonically and no limit is exceeded in between; the line stays within the bending
 * limits, which bound |b_i| by a convex disc. b_i is continuous where phi is not (theta = 0), so a
 * section turning through straight costs nothing it does not move. */
#include "pdq_solver.h"
#include "pdq_tendons.h"

static const int64_t cable_count[NSEC] = TENDON_COUNT_INIT;
static const double cable_radius[NSEC] = TENDON_RADIUS_INIT;
static const double cable_cos[CABLES > 0 ? CABLES : 1] = CABLE_COS_INIT;
static const double cable_sin[CABLES > 0 ? CABLES : 1] = CABLE_SIN_INIT;
static const pdq_tendons tendons = {NSEC, cable_count, cable_radius, cable_cos, cable_sin};

/* Largest |cable change| (mm) for bending-vector changes (dbx, dby) per section. */
static double largest_cable_change(const double* dbx, const double* dby) {
  double change[CABLES > 0 ? CABLES : 1], m = 0.0;
  pdq_cables_of_bending(&tendons, dbx, dby, change);
  for (int c = 0; c < CABLES; c++) m = fmax(m, fabs(change[c]));
  return m;
}

/* theta, phi of bending vector (bx, by), with theta's sign following `sign` (phi turned by pi for a
 * negative one) so that a section keeps the representation it had; phi falls back to fallback_phi
 * where the section is straight. */
static void from_bending(double bx, double by, double sign, double fallback_phi, double* theta, double* phi) {
  double t = hypot(bx, by);
  if (t < 1e-15) {
    *theta = 0.0;
    *phi = fallback_phi;
    return;
  }
  double p = atan2(by, bx);
  *theta = sign < 0.0 ? -t : t;
  *phi = wrap_pi(sign < 0.0 ? p + M_PI : p);
}

double pdq_limit(const double* limits, const double* prev, const double* goal, double* out, double* info) {
  double dbx[NSEC], dby[NSEC], bpx[NSEC], bpy[NSEC], bend = 0.0;
  for (int i = 0; i < NSEC; i++) {
    double tp = prev[2 * i], pp = prev[2 * i + 1], tg = goal[2 * i], pg = goal[2 * i + 1];
    bpx[i] = tp * cos(pp);
    bpy[i] = tp * sin(pp);
    dbx[i] = tg * cos(pg) - bpx[i];
    dby[i] = tg * sin(pg) - bpy[i];
    bend = fmax(bend, hypot(dbx[i], dby[i]));
  }
  double cable = largest_cable_change(dbx, dby), dt = limits[PDQ_LIMIT_DT_S];
  double s = 1.0, max_bend = limits[PDQ_LIMIT_BENDING_RAD_S] * dt, max_cable = limits[PDQ_LIMIT_CABLE_MM_S] * dt;
  if (bend > max_bend) s = fmin(s, max_bend / bend);
  if (cable > max_cable) s = fmin(s, max_cable / cable);
  if (!(s >= 0.0)) s = 0.0; /* a NaN goal moves nothing */
  if (s >= 1.0) {
    memcpy(out, goal, NX * sizeof(double));
  } else if (s <= 0.0) {
    if (out != prev) memcpy(out, prev, NX * sizeof(double)); /* no time: not even a rounding of prev */
  } else {
    for (int i = 0; i < NSEC; i++)
      from_bending(bpx[i] + s * dbx[i], bpy[i] + s * dby[i], prev[2 * i] != 0.0 ? prev[2 * i] : goal[2 * i],
                   goal[2 * i + 1], &out[2 * i], &out[2 * i + 1]);
  }
  info[0] = s;
  info[1] = fmin(s, 1.0) * cable;
  info[2] = fmin(s, 1.0) * bend;
  return s;
}

double pdq_track_grant(double* st) {
  double cap = fmax(st[PDQ_TRACK_MAX_DT_S], st[PDQ_TRACK_LAST_GAP_S]), dt = st[PDQ_TRACK_DT_S];
  if (!(dt >= 0.0)) return cap; /* unknown (first answer): one cap's worth */
  st[PDQ_TRACK_LAST_GAP_S] = fmin(dt, st[PDQ_TRACK_MAX_PERIOD_S]);
  return fmin(cap, st[PDQ_TRACK_RESERVE_S] + dt);
}

void pdq_track_hold(double* st) { st[PDQ_TRACK_RESERVE_S] = pdq_track_grant(st); }

double pdq_track_step(double* st, double* sent, const double* goal, double* info) {
  double limits[3], next[NX];
  limits[PDQ_LIMIT_CABLE_MM_S] = st[PDQ_TRACK_CABLE_MM_S];
  limits[PDQ_LIMIT_BENDING_RAD_S] = st[PDQ_TRACK_BENDING_RAD_S];
  double granted = limits[PDQ_LIMIT_DT_S] = pdq_track_grant(st);
  double s = pdq_limit(limits, sent, goal, next, info);
  memcpy(sent, next, NX * sizeof(double));
  /* the time the step takes at the limits; what is left of the grant is kept */
  double used = fmax(info[1] / st[PDQ_TRACK_CABLE_MM_S], info[2] / st[PDQ_TRACK_BENDING_RAD_S]);
  st[PDQ_TRACK_RESERVE_S] = fmax(0.0, granted - used);
  return s;
}
