/* The tendon model in C, the one copy shared by the solver library (pdq_motion.c: the motion
 * limits) and the wire codec (server/runtime/csrc/pdq_wire.c: a Solution's cables).
 *
 * server/core/tendons.py is the reference (its tests check this against it): cable j of section
 * i, at radius r_i and angle sigma_ij about the backbone, runs from the base through sections
 * 1..i, so it is displaced r_i sum_{k<=i} theta_k cos(phi_k - sigma_ij) mm (positive = pulled).
 * Expanded, that is r_i (cos sigma_ij A_i + sin sigma_ij B_i) with A_i, B_i the running sums of
 * the bending vectors b_k = theta_k (cos phi_k, sin phi_k) over k <= i: linear in the bending
 * vectors, so the same function gives the cable changes of bending-vector changes. */
#ifndef PDQ_TENDONS_H
#define PDQ_TENDONS_H

#include <stdint.h>

/* A robot's cables: per section its cable count and radius (mm), per cable, section by section,
 * cos and sin of its angle sigma. */
typedef struct {
  int64_t n_sections;
  const int64_t* count;
  const double* radius_mm;
  const double* cable_cos;
  const double* cable_sin;
} pdq_tendons;

/* Every cable's displacement (mm, section by section, out[total cables]) for the bending vectors
 * (bx[i], by[i]) of the sections. */
static inline void pdq_cables_of_bending(const pdq_tendons* t, const double* bx, const double* by,
                                         double* out) {
  double a = 0.0, b = 0.0;
  int64_t c = 0;
  for (int64_t i = 0; i < t->n_sections; i++) {
    a += bx[i];
    b += by[i];
    for (int64_t j = 0; j < t->count[i]; j++, c++)
      out[c] = t->radius_mm[i] * (t->cable_cos[c] * a + t->cable_sin[c] * b);
  }
}

#endif /* PDQ_TENDONS_H */
