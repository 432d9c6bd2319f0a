/* The frame ring's memory ordering (server/viewer/frame_ring.py), correct on any CPU.
 *
 * The producer (the server loop) and the consumer (the logger process) share one segment. A
 * record must be complete before the consumer can see it, and a slot must be read before the
 * producer may overwrite it. x86-64 keeps stores in order and loads in order, so plain stores
 * would do there; aarch64 (e.g. a Jetson next to the robot) does not. These functions give the
 * accesses that order the two sides release and acquire semantics (C11 atomics: on x86-64 plain
 * moves that the compiler may not reorder; on aarch64 stlr and ldar):
 *
 *   producer: copy the record into its slot, then store-release its stamp, then store-release
 *             head; before writing, load-acquire the consumer's tail;
 *   consumer: load-acquire head, copy the records, then store-release tail.
 *
 * The segment is laid out by frame_ring.py: head at byte 64, tail at byte 128, the records from
 * byte 192, each starting with its 8-byte stamp.
 */
#include <stdint.h>
#include <string.h>

enum { OFF_HEAD = 64, OFF_TAIL = 128, HEADER_BYTES = 192 };

static int64_t* at(void* base, int64_t offset) { return (int64_t*)((char*)base + offset); }

/* The producer's view of one ring (frame_ring.py fills it; head is the next sequence). */
typedef struct {
  void* base;
  int64_t capacity;
  int64_t record_bytes;
  int64_t head;
} ring_state;

/* Writes one record (record_bytes bytes from rec, its first 8 the stamp's place) into the slot
 * of sequence r->head, publishes it and advances r->head; returns the new head, or -1 (nothing
 * written) when the ring is full. Two arguments: a ctypes call costs about 0.2 us per argument. */
int64_t pdq_ring_write(ring_state* r, const void* rec) {
  int64_t head = r->head;
  int64_t tail = __atomic_load_n(at(r->base, OFF_TAIL), __ATOMIC_ACQUIRE);
  if (head - tail >= r->capacity) return -1;
  char* slot = (char*)r->base + HEADER_BYTES + (head % r->capacity) * r->record_bytes;
  memcpy(slot + 8, (const char*)rec + 8, (size_t)(r->record_bytes - 8));
  __atomic_store_n((int64_t*)slot, head + 1, __ATOMIC_RELEASE);
  __atomic_store_n(at(r->base, OFF_HEAD), head + 1, __ATOMIC_RELEASE);
  r->head = head + 1;
  return head + 1;
}

/* The producer's head, for the consumer: every record below it is complete. */
int64_t pdq_ring_head(void* base) { return __atomic_load_n(at(base, OFF_HEAD), __ATOMIC_ACQUIRE); }

/* The consumer's tail, after it has copied every record below it. */
void pdq_ring_set_tail(void* base, int64_t tail) { __atomic_store_n(at(base, OFF_TAIL), tail, __ATOMIC_RELEASE); }
