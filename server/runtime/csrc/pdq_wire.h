/* What the compiled wire library shares between its files (server/runtime/compiled_wire.py is its
 * Python side): one robot's constants, a decoded Target, the Solution's header, the codec's
 * functions (pdq_wire.c) and the stream's answer step (pdq_answer.c).
 *
 * The buffer layouts come from pdqik.server.core.layout (pdq_layout.h, generated), the cables
 * from the solver's own tendon model (pdq_tendons.h, shared with the solver library). */
#ifndef PDQ_WIRE_H
#define PDQ_WIRE_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "pdq_layout.h"
#include "pdq_tendons.h"

enum { MAX_CLIENT_ID = 64 };
#define MAX_AGE_MS 10000.0 /* proto/limits.py MAX_TARGET_AGE_MS */

/* One robot's constants, filled once by the caller. */
typedef struct {
  const char* robot_id; /* UTF-8, not terminated */
  int64_t robot_id_len;
  pdq_tendons tendons; /* its sections' cables */
  double quat_tol;     /* allowed |norm - 1| of a target quaternion */
  uint32_t protocol_version;
  const double* max_bending_rad; /* per section */
  double total_length_mm;
} pdqw_robot;

/* A decoded Target and what its intake established: what the answer needs of it. */
typedef struct {
  uint64_t sequence;
  int64_t client_send_time_ns;
  double pose[7];           /* x_mm, y_mm, z_mm, qw, qx, qy, qz (unit norm) */
  int64_t client_id_offset; /* where the client_id's bytes start in the payload */
  int64_t client_id_len;    /* 1..64 */
  double max_age_ms;        /* 0..MAX_AGE_MS (0: not set) */
  char client_id[MAX_CLIENT_ID]; /* its bytes, copied: the answer outlives the payload */
  int64_t receive_ns;       /* the intake's (intake.py): when it was taken in, server clock */
  int64_t origin_ns;        /* its client send + floor: its age starts here */
  int64_t max_age_ns;       /* its maximum age (0: none) */
} pdqw_target;

/* The Solution fields that do not come from the answer's row. */
typedef struct {
  uint64_t sequence;
  int64_t client_send_time_ns;
  int64_t server_receive_time_ns;
  int64_t server_send_time_ns;
  int64_t status;
  int64_t solve_status;
  double solve_time_us;
  double deadline_us;
  double target_age_us;
  double max_age_ms;
} pdqw_header;

/* pdq_wire.c: 0 when data (n bytes, at most a Target's cap) is a canonical valid Target (then in
 * t), non-zero otherwise. n is an int: Python calls this without argument types (cheaper). */
int pdqw_decode_target(const pdqw_robot* robot, const uint8_t* data, int n, pdqw_target* t);
/* An upper bound of a Solution's size, bytes. */
int64_t pdqw_solution_capacity(const pdqw_robot* robot, int64_t n_superseded, int64_t message_len);
/* Writes a Solution from row (an output row: configuration, tip, errors) into buf; its length, or -1. */
int64_t pdqw_encode_solution(const pdqw_robot* robot, const pdqw_header* h, const double* row,
                             const uint64_t* superseded, int64_t n_superseded, const char* message,
                             int64_t message_len, const char* client_id, int64_t client_id_len,
                             uint8_t* buf, int64_t cap);

#endif /* PDQ_WIRE_H */
