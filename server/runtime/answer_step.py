"""The stream's answer step in compiled code (csrc/pdq_answer.c): a client's pending target to its
Solution's bytes in one call, with the Tracker's compiled answer inside (core/csrc/pdq_track.c).

One AnswerStep per robot. ``answer`` is the hot path: when it returns a length, the Solution is
in the step's buffer (``payload``); a negative result is a slow path the responder finishes in
Python (RESUME: the search; EXPIRE: the held configuration; MESSAGE: a status that needs words;
LATE: a miss and its cause; REJECT: a pose the solver refused) and then calls ``again``.
``record`` is what the step established (the wire statuses, the row's status and motion, the
times), read by the slow paths and the responder's hook.

Not thread-safe: the loop's thread only.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence

from pdqik.server.core.tracker import Tracker
from pdqik.server.runtime.compiled_wire import WireCodec
from pdqik.server.runtime.errors import WireCodecError
from pdqik.server.runtime.telemetry import LatencyWindow

_I64, _P, _U64 = ctypes.c_int64, ctypes.c_void_p, ctypes.c_uint64
#: Modes of ``again`` (PDQW_RESUMED ... of pdq_answer.c).
RESUMED, WITH_MESSAGE, MISSED, EXPIRED = 1, 2, 3, 4
#: What a negative result asks for (PDQW_RESUME ... of pdq_answer.c).
RESUME, EXPIRE, REJECT, MESSAGE, LATE, TOO_LONG = -1, -2, -3, -4, -5, -6
#: Messages written at most, bytes (the responder's are a few hundred).
MESSAGE_ROOM = 4096


class AnswerRecord(ctypes.Structure):
    """pdqw_record: what the last answer established.

    Attributes:
        receive_ns: When its target was taken in, server clock, ns.
        origin_ns: Its client send + floor (its age starts here), ns.
        max_age_ns: Its maximum age, ns (0: none).
        start_ns: When its answer began, ns.
        solve_ns: The Tracker's wall time, ns.
        cpu_ns: The Tracker's CPU time, ns.
        send_ns: The Solution's send stamp, ns.
        late_ns: > 0: the send stamp was past the deadline by that much, ns.
        status: The wire status sent (WireStatus value).
        solve_status: The solver's own outcome for the goal, as a wire status.
        code: The status code of the configuration sent (SolveStatus value).
        motion: What it is doing (tracker.Motion value).
    """

    _fields_ = [
        (name, _I64)
        for name in (
            "receive_ns",
            "origin_ns",
            "max_age_ns",
            "start_ns",
            "solve_ns",
            "cpu_ns",
            "send_ns",
            "late_ns",
            "status",
            "solve_status",
            "code",
            "motion",
        )
    ]


class _Stream(ctypes.Structure):
    """pdqw_stream: one robot's stream, filled once."""

    _fields_ = [
        ("robot", _P),
        ("track", _P),
        ("track_args", _P * 8),
        ("dt_s", _P),
        ("deadline_ns", _I64),
        ("deadline_us", ctypes.c_double),
        ("last_publish_ns", _P),
        ("solve_time", _P),
        ("receive_to_publish", _P),
        ("age", _P),
        ("pending", _I64),
        ("pending_receive_ns", _I64),
        ("pending_origin_ns", _I64),
        ("superseded", _P),
        ("buf", _P),
        ("cap", _I64),
        ("last", AnswerRecord),
    ]


class AnswerStep:
    """One robot's compiled answer step.

    Args:
        codec: The robot's wire codec (its library holds the step).
        tracker: The robot's Tracker (its compiled answer is called inside the step).
        deadline_ns: The server's budget from a target's receipt to its send stamp, ns.

    Attributes:
        record: What the last answer established (AnswerRecord, updated in place).
        stream: The step's state (the first argument of ``answer`` and ``again``).
        answer: The hot path, ``answer(stream, slot, n_superseded)`` (slot: the client's
            compiled_wire.new_slot, its intake fields written): the Solution's length, or a
            slow path. Called without ctypes argument types (pointers and small ints only).
        again: The slow paths' second call, ``again(stream, slot, n_superseded, mode, message,
            message_len)``.
        published: ``published[0]`` is when the last publish returned (time.monotonic_ns(),
            0: none yet): the caller writes it after every publish.
        view: The Solution buffer as a memoryview: ``view[:size].tobytes()`` is the Solution a
            call wrote (``payload``; replaced when the buffer grows).
    """

    def __init__(self, codec: WireCodec, tracker: Tracker, deadline_ns: int) -> None:
        lib = codec.library
        fn, args, dt_address = tracker.compiled_answer()
        self._codec = codec
        self.published = (_I64 * 1)()
        self.stream = (_Stream * 1)()  # an array of one: ctypes passes it by address
        self._s = s = self.stream[0]
        s.robot, s.track, s.dt_s = codec.robot_address, fn, dt_address
        s.track_args[:] = args
        s.deadline_ns, s.deadline_us = deadline_ns, deadline_ns / 1000.0
        s.last_publish_ns = ctypes.addressof(self.published)
        self.record = s.last
        self.answer, self.again, self._settle = lib.pdqw_answer, lib.pdqw_answer_again, lib.pdqw_settle
        self._capacity = lib.pdqw_solution_capacity
        self._capacity.argtypes, self._capacity.restype = [_P, _I64, _I64], _I64
        self._superseded = (_U64 * 64)()
        self._s.superseded = ctypes.addressof(self._superseded)
        self._grow(self._capacity(codec.robot_address, 0, MESSAGE_ROOM))
        self.superseded_room = len(self._superseded)

    def bind_stats(
        self, solve_time: LatencyWindow, receive_to_publish: LatencyWindow, age: LatencyWindow
    ) -> None:
        """Where the step records the solve time, the receive-to-publish time and the age."""
        self._windows = (solve_time, receive_to_publish, age)  # kept: the step points into them
        self._s.solve_time = ctypes.addressof(solve_time.compiled)
        self._s.receive_to_publish = ctypes.addressof(receive_to_publish.compiled)
        self._s.age = ctypes.addressof(age.compiled)
        self._s.pending = 0

    def settle(self) -> None:
        """Records the last answer's receive-to-publish time and age, its publish having returned
        at ``published[0]`` (the next ``answer`` does it too)."""
        self._settle(self.stream)

    def payload(self, size: int) -> bytes:
        """The Solution the last call wrote (``size`` bytes)."""
        return self.view[:size].tobytes()

    def load_superseded(self, sequences: Sequence[int]) -> int:
        """Copies a client's superseded sequences for its Solution; returns how many."""
        n = len(sequences)
        if n > self.superseded_room:
            self._superseded = (_U64 * (2 * n))()
            self._s.superseded = ctypes.addressof(self._superseded)
            self.superseded_room = 2 * n
            self._grow(self._capacity(self._codec.robot_address, 2 * n, MESSAGE_ROOM))
        self._superseded[:n] = sequences  # type: ignore[call-overload]  # ctypes takes any sequence
        return n

    def check(self, size: int) -> int:
        """``size`` unless the step found its buffer too short (it never is for messages up to
        MESSAGE_ROOM bytes and the superseded lists of load_superseded)."""
        if size == TOO_LONG:
            raise WireCodecError(
                "the Solution does not fit its buffer: a message over "
                f"{MESSAGE_ROOM} bytes or a client id over 64 characters (the decoders accept none)"
            )
        return size

    def _grow(self, size: int) -> None:
        self._buffer = ctypes.create_string_buffer(size)
        self.view = memoryview(self._buffer).cast("B")
        self._s.buf, self._s.cap = ctypes.addressof(self._buffer), size
