/* The fast path of the two hot wire messages: Target in, Solution out (proto/pdqik.proto, protocol 2).
 *
 * Python protobuf costs 20-35 us per answered target on this machine (parse, validate, fill a
 * message, cables, serialize); these two functions do the same work in about a microsecond.
 *
 * pdqw_decode_target only ACCEPTS: it reads a Target and returns 0 when every field it met is a
 * Target field of the expected wire type, the protocol version is current, the robot id is the
 * server's, every client_id is 1..64 of [A-Za-z0-9_-] (the last one counts, as in protobuf), the
 * pose is finite, the quaternion norm is within tolerance (the quaternion is then
 * normalised exactly as proto/codec.py does it) and max_age_ms is within 0..MAX_AGE_MS. Anything else returns non-zero and the caller hands
 * the bytes to the Python decoder, which is the authority: it accepts what protobuf accepts and names
 * what is wrong. So this file never has to reproduce an error message.
 *
 * pdqw_encode_solution writes a Solution from an output row (its layout comes from
 * pdqik.server.core.layout through the generated pdq_layout.h), with the cable displacements of the
 * solver's tendon model (pdq_tendons.h) and the margins of the configuration sent (the least
 * distance of a section's theta from its bending limit, the robot's length minus the tip's distance
 * from the base). Every scalar field is written, zeros included (valid
 * proto3: a parser reads an explicit default like an absent one); superseded_sequences and message
 * are written when non-empty.
 *
 * No state: the caller owns every buffer (see server/runtime/compiled_wire.py for the Python side;
 * pdq_answer.c is the stream's answer step around these two).
 */
#include "pdq_wire.h"

enum { O_EXTRA_Q = PDQ_OUT_TIP_DQ, O_EXTRA_TIP = PDQ_OUT_TIP_POSITION_MM, O_EXTRA_POS_ERR = PDQ_OUT_POSITION_ERROR_MM,
       O_EXTRA_ORI_ERR = PDQ_OUT_ORIENTATION_ERROR_RAD, O_EXTRA_ITER = PDQ_OUT_ITERATIONS };

/* ---- reading ---------------------------------------------------------------------------------- */

static int read_varint(const uint8_t** p, const uint8_t* end, uint64_t* v) {
  uint64_t r = 0;
  for (int shift = 0; shift < 70; shift += 7) {
    if (*p >= end) return -1;
    uint8_t b = *(*p)++;
    r |= (uint64_t)(b & 0x7f) << shift;
    if (!(b & 0x80)) {
      *v = r;
      return 0;
    }
  }
  return -1; /* longer than 10 bytes */
}

static int skip_field(const uint8_t** p, const uint8_t* end, int wire_type) {
  uint64_t v;
  switch (wire_type) {
    case 0: return read_varint(p, end, &v);
    case 1: if (end - *p < 8) return -1; *p += 8; return 0;
    case 2:
      if (read_varint(p, end, &v) || v > (uint64_t)(end - *p)) return -1;
      *p += v;
      return 0;
    case 5: if (end - *p < 4) return -1; *p += 4; return 0;
    default: return -1; /* groups and invalid types: left to the Python decoder */
  }
}

/* 1..64 characters of [A-Za-z0-9_-]: a valid client id (proto/limits.py). */
static int client_id_ok(const uint8_t* p, uint64_t n) {
  if (n == 0 || n > MAX_CLIENT_ID) return 0;
  for (uint64_t i = 0; i < n; i++) {
    uint8_t c = p[i];
    int ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
    if (!ok) return 0;
  }
  return 1;
}

static double read_double(const uint8_t* p) {
  double d;
  memcpy(&d, p, 8); /* little-endian hosts only, as the solver's buffers */
  return d;
}

int pdqw_decode_target(const pdqw_robot* robot, const uint8_t* data, int n, pdqw_target* t) {
  const uint8_t* p = data;
  const uint8_t* end = data + n;
  uint32_t version = 0;
  int robot_ok = (robot->robot_id_len == 0);
  uint64_t seq = 0, stamp = 0;
  int64_t id_offset = 0, id_len = 0;
  double v[7] = {0, 0, 0, 0, 0, 0, 0}, max_age = 0.0;
  while (p < end) {
    uint64_t key;
    const uint8_t* tag = p;
    if (read_varint(&p, end, &key) || p - tag > 5) return 1; /* protobuf tags take <= 5 bytes */
    uint64_t field = key >> 3;
    int wt = (int)(key & 7);
    if (field == 0 || field > 536870911u) return 1; /* outside protobuf's field numbers */
    if (field == 1 && wt == 0) {
      uint64_t x;
      if (read_varint(&p, end, &x)) return 1;
      version = (uint32_t)x; /* uint32: protobuf keeps the low 32 bits */
    } else if (field == 2 && wt == 2) {
      uint64_t len;
      if (read_varint(&p, end, &len) || len > (uint64_t)(end - p)) return 1;
      /* Any occurrence that is not the server's id goes to the Python decoder: protobuf checks
       * the UTF-8 of every occurrence, even of one that a later one replaces. */
      if ((int64_t)len != robot->robot_id_len || memcmp(p, robot->robot_id, len) != 0) return 2;
      robot_ok = 1;
      p += len;
    } else if (field == 3 && wt == 0) {
      if (read_varint(&p, end, &seq)) return 1;
    } else if (field == 4 && wt == 0) {
      if (read_varint(&p, end, &stamp)) return 1;
    } else if (field >= 5 && field <= 11 && wt == 1) {
      if (end - p < 8) return 1;
      v[field - 5] = read_double(p);
      p += 8;
    } else if (field == 12 && wt == 2) {
      uint64_t len;
      if (read_varint(&p, end, &len) || len > (uint64_t)(end - p)) return 1;
      if (!client_id_ok(p, len)) return 5; /* missing, too long or other characters */
      id_offset = (int64_t)(p - data);
      id_len = (int64_t)len;
      p += len;
    } else if (field == 13 && wt == 1) {
      if (end - p < 8) return 1;
      max_age = read_double(p);
      p += 8;
    } else if (field <= 13) {
      return 1; /* a Target field with another wire type: the Python decoder decides */
    } else if (skip_field(&p, end, wt)) {
      return 1;
    }
  }
  if (version != robot->protocol_version || !robot_ok) return 2;
  if (id_len == 0) return 5; /* protocol 2 requires a client id */
  for (int i = 0; i < 7; i++)
    if (!isfinite(v[i])) return 3;
  if (!(max_age >= 0.0 && max_age <= MAX_AGE_MS)) return 6;
  /* The same operations, in the same order, as proto/codec.py: the same bits come out. */
  double w = v[3], x = v[4], y = v[5], z = v[6];
  double norm = sqrt(w * w + x * x + y * y + z * z);
  if (!(fabs(norm - 1.0) <= robot->quat_tol)) return 4;
  if (norm != 1.0) {
    v[3] = w / norm;
    v[4] = x / norm;
    v[5] = y / norm;
    v[6] = z / norm;
  }
  t->sequence = seq;
  t->client_send_time_ns = (int64_t)stamp;
  memcpy(t->pose, v, sizeof v);
  t->client_id_offset = id_offset;
  t->client_id_len = id_len;
  memcpy(t->client_id, data + id_offset, (size_t)id_len);
  t->max_age_ms = max_age;
  return 0;
}

/* ---- writing ---------------------------------------------------------------------------------- */

static uint8_t* put_varint(uint8_t* p, uint64_t v) {
  while (v >= 0x80) {
    *p++ = (uint8_t)(v | 0x80);
    v >>= 7;
  }
  *p++ = (uint8_t)v;
  return p;
}

static int varint_size(uint64_t v) {
  int n = 1;
  while (v >= 0x80) {
    v >>= 7;
    n++;
  }
  return n;
}

static uint8_t* put_key(uint8_t* p, int field, int wire_type) {
  return put_varint(p, ((uint64_t)field << 3) | (uint64_t)wire_type);
}

static uint8_t* put_double(uint8_t* p, int field, double d) {
  p = put_key(p, field, 1);
  memcpy(p, &d, 8);
  return p + 8;
}

static uint8_t* put_uint(uint8_t* p, int field, uint64_t v) {
  return put_varint(put_key(p, field, 0), v);
}

static uint8_t* put_bytes(uint8_t* p, int field, const char* s, int64_t n) {
  p = put_varint(put_key(p, field, 2), (uint64_t)n);
  memcpy(p, s, (size_t)n);
  return p + n;
}

/* Upper bound of the encoded size, bytes. */
static int64_t total_cables(const pdq_tendons* t) {
  int64_t cables = 0;
  for (int64_t i = 0; i < t->n_sections; i++) cables += t->count[i];
  return cables;
}

/* Upper bound of the encoded size, bytes. */
int64_t pdqw_solution_capacity(const pdqw_robot* robot, int64_t n_superseded, int64_t message_len) {
  return 288 + robot->robot_id_len + MAX_CLIENT_ID + 40 * robot->tendons.n_sections +
         8 * total_cables(&robot->tendons) + 11 * n_superseded + message_len;
}

/* Sections this codec writes at most (the solver's own cap is 32, core/robot.py MAX_SECTIONS). */
enum { MAX_WIRE_SECTIONS = 64, MAX_WIRE_CABLES = MAX_WIRE_SECTIONS * 16 };

static uint8_t* put_sections(const pdqw_robot* robot, const double* x, uint8_t* p) {
  const pdq_tendons* t = &robot->tendons;
  double bx[MAX_WIRE_SECTIONS], by[MAX_WIRE_SECTIONS], cables[MAX_WIRE_CABLES];
  for (int64_t i = 0; i < t->n_sections; i++) {
    bx[i] = x[2 * i] * cos(x[2 * i + 1]);
    by[i] = x[2 * i] * sin(x[2 * i + 1]);
  }
  pdq_cables_of_bending(t, bx, by, cables);
  const double* c = cables;
  for (int64_t i = 0; i < t->n_sections; i++) {
    int64_t k = t->count[i];
    uint64_t cable_bytes = 8 * (uint64_t)k;
    uint64_t size = 18 + (k ? 1 + varint_size(cable_bytes) + cable_bytes : 0);
    p = put_varint(put_key(p, 9, 2), size);
    p = put_double(p, 1, x[2 * i]);
    p = put_double(p, 2, x[2 * i + 1]);
    if (k) {
      p = put_varint(put_key(p, 3, 2), cable_bytes);
      memcpy(p, c, (size_t)cable_bytes);
      p += cable_bytes;
    }
    c += k;
  }
  return p;
}

/* Writes the Solution into buf (capacity cap bytes); returns its length, or -1 when cap is below
 * pdqw_solution_capacity or the client id is over MAX_CLIENT_ID bytes. out is the solver's output
 * buffer, nx = 2 n_sections. */
int64_t pdqw_encode_solution(const pdqw_robot* robot, const pdqw_header* h, const double* out,
                             const uint64_t* superseded, int64_t n_superseded, const char* message,
                             int64_t message_len, const char* client_id, int64_t client_id_len,
                             uint8_t* buf, int64_t cap) {
  int64_t nsec = robot->tendons.n_sections;
  if (cap < pdqw_solution_capacity(robot, n_superseded, message_len)) return -1;
  if (client_id_len < 0 || client_id_len > MAX_CLIENT_ID) return -1;
  if (nsec > MAX_WIRE_SECTIONS || total_cables(&robot->tendons) > MAX_WIRE_CABLES) return -1;
  const double* e = out + 2 * nsec; /* what follows the configuration */
  uint8_t* p = buf;
  p = put_uint(p, 1, robot->protocol_version);
  p = put_bytes(p, 2, robot->robot_id, robot->robot_id_len);
  p = put_uint(p, 3, h->sequence);
  p = put_uint(p, 4, (uint64_t)h->client_send_time_ns);
  p = put_uint(p, 5, (uint64_t)h->server_receive_time_ns);
  p = put_uint(p, 6, (uint64_t)h->server_send_time_ns);
  p = put_uint(p, 7, (uint64_t)h->status);
  p = put_uint(p, 8, (uint64_t)h->solve_status);
  p = put_sections(robot, out, p);
  for (int k = 0; k < 3; k++) p = put_double(p, 10 + k, e[O_EXTRA_TIP + k]);
  for (int k = 0; k < 4; k++) p = put_double(p, 13 + k, e[O_EXTRA_Q + k]);
  p = put_double(p, 17, e[O_EXTRA_POS_ERR]);
  p = put_double(p, 18, e[O_EXTRA_ORI_ERR]);
  double iters = e[O_EXTRA_ITER];
  p = put_uint(p, 19, (iters > 0.0 && iters < 4294967295.0) ? (uint64_t)iters : 0);
  p = put_double(p, 20, h->solve_time_us);
  p = put_double(p, 21, h->deadline_us);
  if (n_superseded > 0) {
    uint64_t size = 0;
    for (int64_t i = 0; i < n_superseded; i++) size += varint_size(superseded[i]);
    p = put_varint(put_key(p, 22, 2), size);
    for (int64_t i = 0; i < n_superseded; i++) p = put_varint(p, superseded[i]);
  }
  if (message_len > 0) p = put_bytes(p, 23, message, message_len);
  if (client_id_len > 0) p = put_bytes(p, 24, client_id, client_id_len);
  p = put_double(p, 25, h->target_age_us);
  p = put_double(p, 26, h->max_age_ms);
  double margin = INFINITY;
  for (int64_t i = 0; i < nsec; i++) {
    double m = robot->max_bending_rad[i] - fabs(out[2 * i]);
    if (m < margin) margin = m;
  }
  p = put_double(p, 27, nsec ? fmax(0.0, margin) : 0.0);
  const double* tip = e + O_EXTRA_TIP;
  p = put_double(p, 28, robot->total_length_mm - sqrt(tip[0] * tip[0] + tip[1] * tip[1] + tip[2] * tip[2]));
  return p - buf;
}
