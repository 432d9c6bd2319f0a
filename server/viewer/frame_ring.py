"""A single-producer single-consumer ring of fixed-size frame records in shared memory.

The server loop writes one record per answered target (a *frame*); the viewer's logger
process reads every record written since its last read as one numpy batch. The loop never
waits: when the reader has fallen a whole ring behind, ``FrameWriter.write`` drops the
frame, counts it in the shared header and returns False.

Layout of the segment: a 192-byte header, then ``capacity`` records of
``frame_dtype(max_sections, max_cables)``. The producer alone writes ``head`` and
``dropped``, the consumer alone ``tail`` and ``done``, each in its own 64-byte line so
that the two processes do not share a cache line they both write. A record is published
by copying it into its slot, then storing its ``stamp`` (its sequence number + 1) and then
``head`` with release semantics; the reader loads ``head`` with acquire semantics before it
copies, and stores ``tail`` with release semantics after, so on any CPU (aarch64 reorders
plain stores; x86-64 does not) a record is never read half-written nor overwritten while it
is read. Those accesses are compiled C11 atomics (csrc/pdq_ring.c). The reader still checks
every stamp and stops at the first one not yet written.

The producer's writer, ``FrameWriter``, is in frame_writer (``FrameRing.writer`` makes one).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import hashlib
import os
import platform
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from multiprocessing import shared_memory
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from pdqik.server.core.codegen import CFLAGS, c_compiler, compile_cached
from pdqik.server.core.robot import MAX_CABLES_PER_SECTION, MAX_SECTIONS
from pdqik.server.viewer.errors import ViewerError

if TYPE_CHECKING:
    from pdqik.server.viewer.frame_writer import FrameWriter

MAGIC = 0x676E6972_6B716470  # b"pdqkring" little-endian
VERSION = 2  # 2: the answer sequence
HEADER_BYTES = 192
MAX_CAPACITY = 1 << 22  # frames; 4 M frames of a 32-section robot is ~3 GiB, far past any use
MAX_CABLES = MAX_SECTIONS * MAX_CABLES_PER_SECTION
POSE_VALUES = 7  # x, y, z (mm), qw, qx, qy, qz

_I64 = struct.Struct("<q")
_HEADER = struct.Struct("<6q")  # magic, version, capacity, max_sections, max_cables, record bytes
_OFF_HEAD, _OFF_DROPPED = 64, 72  # producer's line
_OFF_TAIL, _OFF_DONE = 128, 136  # consumer's line
_INT_FIELDS = ("answer", "tick", "clock_ns", "robot", "status", "deadline_missed")
_FLOAT_FIELDS = ("solve_us", "receive_to_publish_us", "tip_error_mm", "orientation_error_rad")


class Frame(NamedTuple):
    """One answer as the viewer shows it (a NamedTuple: the loop builds one per answer).

    Attributes:
        answer: The server's answer sequence: 1 for its first streamed answer after the
            viewer started, one more for each next answer to any robot (each frame its own).
        tick: Server tick sequence (several answers can share one tick).
        clock_ns: Server clock (monotonic) at the frame, ns.
        status: WireStatus code of the answer.
        deadline_missed: True when the answer missed its deadline.
        solve_us: Solve time, us.
        receive_to_publish_us: Receipt of the target to return of the publish, us.
        tip_error_mm: Achieved-to-target tip distance, mm.
        orientation_error_rad: Achieved-to-target rotation angle, rad.
        config: Flat (theta_1, phi_1, ..., theta_n, phi_n), rad, exactly 2n values.
        target_pose: (x, y, z mm, qw, qx, qy, qz).
        achieved_pose: (x, y, z mm, qw, qx, qy, qz).
        cables_mm: Every cable's displacement, mm, section by section; None lets the logger
            compute them from ``config`` with the robot's tendon model.
    """

    answer: int
    tick: int
    clock_ns: int
    status: int
    deadline_missed: bool
    solve_us: float
    receive_to_publish_us: float
    tip_error_mm: float
    orientation_error_rad: float
    config: Sequence[float]
    target_pose: Sequence[float]
    achieved_pose: Sequence[float]
    cables_mm: Sequence[float] | None = None


def frame_dtype(max_sections: int, max_cables: int) -> np.dtype:
    """The record of one frame (packed, little-endian, no padding).

    Fields: ``stamp`` (publication mark), ``answer`` (server answer sequence), ``tick`` (server
    tick sequence), ``clock_ns``
    (server monotonic clock, ns), ``robot`` (index in the viewer's robot list), ``status``
    (WireStatus code), ``deadline_missed`` (0/1), ``solve_us``, ``receive_to_publish_us``,
    ``tip_error_mm``, ``orientation_error_rad``, ``config`` (max_sections x (theta, phi),
    rad), ``target_pose`` and ``achieved_pose`` (x, y, z mm, qw, qx, qy, qz) and
    ``cables_mm`` (max_cables, mm; NaN when the loop did not pass them).
    """
    fields: list[tuple[str, str] | tuple[str, str, tuple[int, ...]]] = [("stamp", "<i8")]
    fields += [(f, "<i8") for f in _INT_FIELDS]
    fields += [(f, "<f8") for f in _FLOAT_FIELDS]
    fields += [
        ("config", "<f8", (max_sections, 2)),
        ("target_pose", "<f8", (POSE_VALUES,)),
        ("achieved_pose", "<f8", (POSE_VALUES,)),
        ("cables_mm", "<f8", (max_cables,)),
    ]
    return np.dtype(fields)


@dataclass(frozen=True, slots=True)
class FrameLayout:
    """The shape of a ring: how many frames it holds and how large one frame is.

    Attributes:
        capacity: Frames the ring holds, 2..MAX_CAPACITY.
        max_sections: Sections of the largest robot recorded, 1..MAX_SECTIONS.
        max_cables: Cables of the robot with the most cables, 0..MAX_CABLES.
    """

    capacity: int
    max_sections: int
    max_cables: int

    def __post_init__(self) -> None:
        for name, value, low, high in (
            ("capacity", self.capacity, 2, MAX_CAPACITY),
            ("max_sections", self.max_sections, 1, MAX_SECTIONS),
            ("max_cables", self.max_cables, 0, MAX_CABLES),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise ViewerError(
                    f"frame ring {name} = {value!r}, allowed an integer in "
                    f"[{low}, {high}]; pass a value in that range"
                )

    @property
    def dtype(self) -> np.dtype:
        """The record dtype (see frame_dtype)."""
        return frame_dtype(self.max_sections, self.max_cables)

    @property
    def segment_bytes(self) -> int:
        """Size of the shared-memory segment, bytes."""
        return HEADER_BYTES + self.capacity * self.dtype.itemsize


def _check_shm_room(layout: FrameLayout, folder: str = "/dev/shm") -> None:
    """Refuses a ring larger than the free space of ``folder``: shared memory is allocated
    when touched, and touching a page tmpfs has no room for kills the process (SIGBUS).

    Raises:
        ViewerError: the ring would not fit.
    """
    try:
        st = os.statvfs(folder)
    except OSError:
        return  # no /dev/shm to ask (another platform): let SharedMemory decide
    free = st.f_bavail * st.f_frsize
    if layout.segment_bytes > free:
        raise ViewerError(
            f"a frame ring of {layout.capacity} frames needs "
            f"{layout.segment_bytes / 1e6:.1f} MB of shared memory but {folder} "
            f"has {free / 1e6:.1f} MB free; lower --rerun-ring-frames or enlarge "
            f"{folder} (docker: --shm-size)"
        )


_RING_SOURCE = "pdq_ring.c"


def ring_source() -> str:
    """The C source of the ring's ordered accesses."""
    return resources.files("pdqik.server.viewer").joinpath("csrc", _RING_SOURCE).read_text(encoding="utf-8")


@functools.cache
def ring_library() -> ctypes.CDLL:
    """The compiled ring accesses (compiled once per machine, cached on disk like the solver)."""
    cc = c_compiler()
    key = hashlib.sha256(
        "\n".join([ring_source(), cc, " ".join(CFLAGS), platform.machine()]).encode()
    ).hexdigest()[:20]
    info = compile_cached(f"pdq_ring_{key}.so", key, lambda: {_RING_SOURCE: ring_source()}, cc=cc)
    lib = ctypes.CDLL(str(info.library_path))
    lib.pdq_ring_write.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.pdq_ring_write.restype = ctypes.c_int64
    lib.pdq_ring_head.argtypes = [ctypes.c_void_p]
    lib.pdq_ring_head.restype = ctypes.c_int64
    lib.pdq_ring_set_tail.argtypes = [ctypes.c_void_p, ctypes.c_int64]
    lib.pdq_ring_set_tail.restype = None
    return lib


class _RingState(ctypes.Structure):
    """The producer's view of a ring, shared with pdq_ring_write (csrc/pdq_ring.c)."""

    _fields_ = [
        ("base", ctypes.c_void_p),
        ("capacity", ctypes.c_int64),
        ("record_bytes", ctypes.c_int64),
        ("head", ctypes.c_int64),
    ]


def _open_buffer(shm: shared_memory.SharedMemory) -> memoryview:
    """The segment's buffer.

    Raises:
        ViewerError: the segment was closed (its buffer is then None).
    """
    buf = shm.buf
    if buf is None:
        raise ViewerError(f"shared-memory segment {shm.name!r} is closed; pass an open segment")
    return buf


class FrameRing:
    """One shared-memory frame ring; create it in one process and attach to it in another.

    Use ``create`` (the owner, which unlinks the segment in ``close``) or ``attach``.
    The producer side is ``writer``; the consumer side is ``read`` and ``mark_done``.
    """

    def __init__(self, shm: shared_memory.SharedMemory, layout: FrameLayout, owner: bool) -> None:
        buf = _open_buffer(shm)
        self._shm: shared_memory.SharedMemory | None = shm
        self.layout = layout
        self._owner = owner
        # close deletes both: the segment cannot close while the record array exports its buffer
        self._buf: memoryview = buf
        self._records: np.ndarray = np.ndarray(
            (layout.capacity,), layout.dtype, buffer=buf, offset=HEADER_BYTES
        )
        head = _I64.unpack_from(self._buf, _OFF_HEAD)[0]
        self._dropped = _I64.unpack_from(self._buf, _OFF_DROPPED)[0]
        self._tail = _I64.unpack_from(self._buf, _OFF_TAIL)[0]
        self._lib = ring_library()
        # an export of the buffer (close drops it first): the segment's address for the C side
        self._anchor = ctypes.c_char.from_buffer(buf)
        self._base = ctypes.addressof(self._anchor)
        self._state = _RingState(self._base, layout.capacity, layout.dtype.itemsize, head)
        self._state_ptr = ctypes.addressof(self._state)

    @classmethod
    def create(cls, layout: FrameLayout) -> FrameRing:
        """A new zeroed segment for ``layout``; this object owns (and later unlinks) it."""
        _check_shm_room(layout)
        try:
            shm = shared_memory.SharedMemory(create=True, size=layout.segment_bytes)
        except OSError as exc:
            raise ViewerError(
                f"cannot create a {layout.segment_bytes}-byte shared-memory frame "
                f"ring: {exc}; lower the ring capacity ({layout.capacity} frames) "
                "or free /dev/shm"
            ) from exc
        # Touch every page now: the loop's first pass over the ring must not take page faults.
        buf = _open_buffer(shm)
        zeros = np.ndarray((layout.segment_bytes,), np.uint8, buffer=buf)
        zeros.fill(0)
        del zeros
        _HEADER.pack_into(
            buf,
            0,
            MAGIC,
            VERSION,
            layout.capacity,
            layout.max_sections,
            layout.max_cables,
            layout.dtype.itemsize,
        )
        return cls(shm, layout, owner=True)

    @classmethod
    def attach(cls, name: str) -> FrameRing:
        """Attaches to the segment ``name`` created by ``FrameRing.create`` in another process."""
        try:
            shm = shared_memory.SharedMemory(name=name)
        except OSError as exc:
            raise ViewerError(
                f"cannot attach to frame ring {name!r}: {exc}; pass the name of a "
                "ring created by FrameRing.create that is still open"
            ) from exc
        magic, version, capacity, sections, cables, record = _HEADER.unpack_from(_open_buffer(shm), 0)
        if magic != MAGIC or version != VERSION:
            shm.close()
            raise ViewerError(
                f"shared-memory segment {name!r} is not a version-{VERSION} frame "
                f"ring (magic {magic:#x}, version {version}); pass a ring's name"
            )
        layout = FrameLayout(capacity, sections, cables)
        if record != layout.dtype.itemsize:
            shm.close()
            raise ViewerError(
                f"frame ring {name!r} has {record}-byte records, this code expects "
                f"{layout.dtype.itemsize}; run both processes from one install"
            )
        return cls(shm, layout, owner=False)

    @property
    def name(self) -> str:
        """The segment's name, for ``attach`` in the other process.

        Raises:
            ViewerError: the ring is closed.
        """
        if self._shm is None:
            raise ViewerError("the frame ring is closed; its segment has no name any more")
        return self._shm.name

    # -- counters, readable from both sides ------------------------------------------------
    @property
    def frames_written(self) -> int:
        """Frames published by the producer so far."""
        return _I64.unpack_from(self._buf, _OFF_HEAD)[0]

    @property
    def frames_dropped(self) -> int:
        """Frames the producer dropped because the ring was full."""
        return _I64.unpack_from(self._buf, _OFF_DROPPED)[0]

    @property
    def frames_read(self) -> int:
        """Frames the consumer has taken out of the ring."""
        return _I64.unpack_from(self._buf, _OFF_TAIL)[0]

    @property
    def frames_done(self) -> int:
        """Frames the consumer has finished with (for the viewer: sent to Rerun)."""
        return _I64.unpack_from(self._buf, _OFF_DONE)[0]

    # -- producer ----------------------------------------------------------------------------
    def writer(self, robot_index: int, n_sections: int, n_cables: int) -> FrameWriter:
        """The producer's writer for one robot (all writers of a ring: one thread only).

        Args:
            robot_index: Stored in every frame's ``robot`` field, 0..2**31-1.
            n_sections: The robot's sections, 1..layout.max_sections.
            n_cables: The robot's cables (all sections), 0..layout.max_cables.
        """
        # imported here: frame_writer imports this module
        from pdqik.server.viewer.frame_writer import FrameWriter

        return FrameWriter(self, robot_index, n_sections, n_cables)

    # -- consumer ----------------------------------------------------------------------------
    def read(self, max_frames: int | None = None) -> np.ndarray:
        """Takes every frame published since the last read (at most ``max_frames``), oldest first.

        Returns a copy (the producer may reuse the slots at once); empty when nothing is new.
        """
        tail = self._tail
        n = self._lib.pdq_ring_head(self._base) - tail
        if max_frames is not None:
            n = min(n, max_frames)
        if n <= 0:
            return self._records[:0].copy()
        cap = self.layout.capacity
        start = tail % cap
        if start + n <= cap:
            out = self._records[start : start + n].copy()
        else:
            out = np.concatenate((self._records[start:], self._records[: start + n - cap]))
        unpublished = np.flatnonzero(out["stamp"] != np.arange(tail + 1, tail + n + 1))
        if unpublished.size:
            out = out[: unpublished[0]]
        self._tail = tail + len(out)
        self._lib.pdq_ring_set_tail(self._base, self._tail)
        return out

    def mark_done(self, frames: int) -> None:
        """Adds ``frames`` to the consumer's done counter (after it has handled them)."""
        _I64.pack_into(self._buf, _OFF_DONE, self.frames_done + frames)

    def close(self) -> None:
        """Detaches from the segment; the owner also unlinks it. Idempotent."""
        if self._shm is None:
            return
        del self._records, self._anchor, self._buf
        shm, self._shm = self._shm, None
        shm.close()
        if self._owner:
            with contextlib.suppress(FileNotFoundError):
                shm.unlink()

    def __enter__(self) -> FrameRing:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
