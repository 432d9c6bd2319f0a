"""The compiled wire library's Python side: the codec of the two hot messages, Target in and
Solution out (csrc/pdq_wire.c), and the structures of the stream's answer step (csrc/pdq_answer.c,
driven by responder.py).

Python protobuf cost 20-35 us per answered target on this machine (parse and validate the
Target, gather the result, fill and serialize the Solution); the compiled codec does the
same in a few microseconds, ctypes calls included. The Python decoder in proto/codec.py
stays the authority: the compiled one only accepts (the canonical, valid Targets every
client sends); whatever it does not accept is handed to the Python decoder, which accepts
what protobuf accepts and names what is wrong. tests/server/runtime/test_compiled_wire.py
checks both against each other and against the generated protobuf classes.

Not thread-safe: one codec per robot, used from the loop's thread.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import platform
import struct
from collections.abc import Sequence
from importlib import resources
from typing import TYPE_CHECKING

from pdqik.proto.codec import DecodedTarget
from pdqik.proto.pose import QUATERNION_NORM_TOLERANCE, Pose
from pdqik.proto.version import PROTOCOL_VERSION
from pdqik.server.core.codegen import CFLAGS, BuildInfo, c_compiler, compile_cached
from pdqik.server.core.layout import c_defines
from pdqik.server.core.robot import RobotModel
from pdqik.server.runtime.errors import WireCodecError

if TYPE_CHECKING:
    from _ctypes import CFuncPtr

#: No fused multiply-add: the decoder must normalise a quaternion to the same bits as Python.
WIRE_CFLAGS = (*CFLAGS, "-ffp-contract=off")
#: The library's own files (csrc/), and the solver's tendon model it shares (core/csrc/).
_SOURCES = ("pdq_wire.h", "pdq_wire.c", "pdq_answer.c")
_SHARED = "pdq_tendons.h"
_HEADER = struct.Struct("<Qqqqqqdddd")  # pdqw_header
#: (receive_ns, send_ns, status, solve_status, solve_time_us, deadline_us, target_age_us,
#: max_age_ms) of one Solution.
SolutionHeader = tuple[int, int, int, int, float, float, float, float]
_I64, _F64, _U64 = ctypes.c_int64, ctypes.c_double, ctypes.c_uint64
_P = ctypes.c_void_p
MAX_CLIENT_ID_BYTES = 64
#: The longest payload given to the compiled decoder (its length is a C int); a Target's cap is
#: far below (proto/limits.py MAX_TARGET_PAYLOAD_BYTES).
MAX_DECODED_BYTES = 1 << 20


class Tendons(ctypes.Structure):
    """pdq_tendons (core/csrc/pdq_tendons.h): a robot's cables."""

    _fields_ = [
        ("n_sections", _I64),
        ("count", ctypes.POINTER(_I64)),
        ("radius_mm", ctypes.POINTER(_F64)),
        ("cable_cos", ctypes.POINTER(_F64)),
        ("cable_sin", ctypes.POINTER(_F64)),
    ]


class _Robot(ctypes.Structure):
    _fields_ = [
        ("robot_id", ctypes.c_char_p),
        ("robot_id_len", _I64),
        ("tendons", Tendons),
        ("quat_tol", _F64),
        ("protocol_version", ctypes.c_uint32),
        ("max_bending_rad", ctypes.POINTER(_F64)),
        ("total_length_mm", _F64),
    ]


class TargetSlot(ctypes.Structure):
    """pdqw_target: a decoded Target and what its intake established (csrc/pdq_wire.h)."""

    _fields_ = [
        ("sequence", _U64),
        ("client_send_time_ns", _I64),
        ("pose", _F64 * 7),
        ("client_id_offset", _I64),
        ("client_id_len", _I64),
        ("max_age_ms", _F64),
        ("client_id", ctypes.c_char * MAX_CLIENT_ID_BYTES),
        ("receive_ns", _I64),
        ("origin_ns", _I64),
        ("max_age_ns", _I64),
    ]


#: A TargetSlot that ctypes passes by address without argument types: an array of one.
SlotArray = TargetSlot * 1


def new_slot() -> ctypes.Array[TargetSlot]:
    """A free slot (a SlotArray; its fields are ``slot[0]``)."""
    return SlotArray()


#: sequence, client send, x, y, z, w, qx, qy, qz, client id offset and length, max age: the
#: first fields of a TargetSlot, read in one call.
_SLOT_HEAD = struct.Struct("<Qq7dqqd")
#: receive_ns, origin_ns, max_age_ns of a TargetSlot, written in one call at SLOT_INTAKE_OFFSET.
SLOT_INTAKE = struct.Struct("<qqq")
SLOT_INTAKE_OFFSET = TargetSlot.receive_ns.offset


def wire_sources() -> dict[str, str]:
    """The library's files by name: the solver's output layout (pdq_layout.h, written from
    pdqik.server.core.layout), its tendon model (pdq_tendons.h) and csrc/ of this package."""
    own = resources.files("pdqik.server.runtime").joinpath("csrc")
    shared = resources.files("pdqik.server.core").joinpath("csrc", _SHARED)
    return {
        "pdq_layout.h": c_defines(),
        _SHARED: shared.read_text(encoding="utf-8"),
        **{name: own.joinpath(name).read_text(encoding="utf-8") for name in _SOURCES},
    }


def build_wire_library(force: bool = False) -> BuildInfo:
    """The compiled codec (one library for every robot), compiled once and cached on disk."""
    cc = c_compiler()
    parts = [*wire_sources().values(), cc, " ".join(WIRE_CFLAGS), platform.machine()]
    key = hashlib.sha256("\n".join(parts).encode()).hexdigest()[:20]
    return compile_cached(f"pdq_wire_{key}.so", key, wire_sources, cc=cc, flags=WIRE_CFLAGS, force=force)


def _bind(lib: ctypes.CDLL, name: str, argtypes: list, restype) -> CFuncPtr:
    fn = getattr(lib, name)
    fn.argtypes, fn.restype = argtypes, restype
    return fn


class WireCodec:
    """Decodes Targets and encodes Solutions for one robot in compiled code.

    Args:
        robot: The robot served (its id and tendon layout).
        quaternion_tolerance: Allowed | |q| - 1 | of a target quaternion (the Python
            decoder's QUATERNION_NORM_TOLERANCE unless told otherwise).
    """

    def __init__(self, robot: RobotModel, quaternion_tolerance: float = QUATERNION_NORM_TOLERANCE) -> None:
        self.build_info = build_wire_library()
        lib = ctypes.CDLL(str(self.build_info.library_path))
        self._robot_id = robot.robot_id
        self._id_bytes = robot.robot_id.encode("utf-8")
        angles = [a for s in robot.sections for a in s.tendons.cable_angles_rad()]
        # Kept as attributes: the C struct only points at them.
        self._counts = (_I64 * robot.n_sections)(*(s.tendons.count for s in robot.sections))
        self._radii = (_F64 * robot.n_sections)(*(s.tendons.radius_mm for s in robot.sections))
        self._cos = (_F64 * max(1, len(angles)))(*(math.cos(a) for a in angles))
        self._sin = (_F64 * max(1, len(angles)))(*(math.sin(a) for a in angles))
        self._limits = (_F64 * robot.n_sections)(*robot.max_bending_rad())
        self._robot = _Robot(
            self._id_bytes,
            len(self._id_bytes),
            Tendons(robot.n_sections, self._counts, self._radii, self._cos, self._sin),
            quaternion_tolerance,
            PROTOCOL_VERSION,
            self._limits,
            robot.total_length_mm,
        )
        self.library = lib
        #: decoder(robot_address, data, len(data), slot_address): decode_into without a Python frame.
        self.decoder = self._decode = _bind(
            lib, "pdqw_decode_target", [_P, ctypes.c_char_p, _I64, _P], ctypes.c_int
        )
        self._encode = _bind(
            lib,
            "pdqw_encode_solution",
            [_P, _P, _P, _P, _I64, ctypes.c_char_p, _I64, ctypes.c_char_p, _I64, _P, _I64],
            _I64,
        )
        self._capacity = _bind(lib, "pdqw_solution_capacity", [_P, _I64, _I64], _I64)
        self.robot = (_Robot * 1)(self._robot)  # what the decoder takes; the struct's own copy
        self.robot_address = self._robot_ptr = ctypes.addressof(self.robot)
        self._target = new_slot()
        self._header = ctypes.create_string_buffer(_HEADER.size)
        self._header_ptr = ctypes.addressof(self._header)
        self._superseded = (_U64 * 64)()
        self._buf_size = 0
        self._grow(self._capacity(self._robot_ptr, 0, 0))

    def _grow(self, size: int) -> None:
        self._buf_size = max(size, 2 * self._buf_size)
        self._buf = ctypes.create_string_buffer(self._buf_size)
        self._buf_ptr = ctypes.addressof(self._buf)

    def decode_target(self, data: bytes) -> DecodedTarget | None:
        """The validated Target when the compiled decoder accepts ``data``, else None (then
        proto.codec.decode_target decides: it accepts it or names what is wrong)."""
        if len(data) > MAX_DECODED_BYTES or self._decode(self.robot, data, len(data), self._target):
            return None
        return self.target_of(self._target)

    def target_of(self, slot: ctypes.Array[TargetSlot]) -> DecodedTarget:
        """The DecodedTarget a slot (new_slot) holds."""
        seq, stamp, x, y, z, w, qx, qy, qz, _, id_len, max_age = _SLOT_HEAD.unpack_from(slot)
        client_id = slot[0].client_id[:id_len].decode("ascii")
        return DecodedTarget(
            self._robot_id, seq, stamp, Pose((x, y, z), (w, qx, qy, qz)), PROTOCOL_VERSION, client_id, max_age
        )

    def encode_solution(
        self,
        output: ctypes.Array,
        target: DecodedTarget,
        header: SolutionHeader,
        superseded: Sequence[int] = (),
        message: str = "",
        client_id: bytes | None = None,
    ) -> bytes:
        """The serialized Solution answering ``target`` from a solver's output buffer.

        Args:
            output: IkSolver.raw_output() after its solve (configuration, tip, errors).
            target: The target answered (sequence, client time and client id are echoed).
            header: (receive_ns, send_ns, status, solve_status, solve_time_us, deadline_us,
                target_age_us, max_age_ms): when the target was taken in and the send stamp
                (server monotonic ns), the wire status for the client and the solver's own,
                solver wall time (us), the server's budget (us), the target's estimated age
                when taken up (us) and the maximum age applied (ms). A plain tuple: the hot
                path builds one per answer.
            superseded: Sequences of the older targets of the same client skipped for this one.
            message: Detail when status is not OK.
            client_id: target.client_id as ASCII bytes, when the caller has them at hand
                (None: encoded here).
        """
        receive_ns, send_ns, status, solve_status, solve_time_us, deadline_us, age_us, max_age = header
        _HEADER.pack_into(
            self._header,
            0,
            target.sequence,
            target.client_send_time_ns,
            receive_ns,
            send_ns,
            status,
            solve_status,
            solve_time_us,
            deadline_us,
            age_us,
            max_age,
        )
        ident = target.client_id.encode("ascii") if client_id is None else client_id
        n_sup = len(superseded)
        if n_sup:
            if n_sup > len(self._superseded):
                self._superseded = (_U64 * (2 * n_sup))()
            # mypy's ctypes plugin types a slice assignment as taking a list; ctypes takes any sequence
            self._superseded[:n_sup] = superseded  # type: ignore[call-overload]  # plugin too strict
        text = message.encode("utf-8") if message else b""
        size = self._write(output, n_sup, text, ident)
        if size < 0:  # a long superseded list or message: grow once and write again
            self._grow(self._capacity(self._robot_ptr, n_sup, len(text)))
            size = self._write(output, n_sup, text, ident)
        if size < 0:
            raise WireCodecError(
                f"client id {target.client_id[:80]!r} is not 1..64 ASCII characters; it cannot be "
                f"echoed (the decoders accept no such Target)"
            )
        return ctypes.string_at(self._buf_ptr, size)

    def _write(self, output: ctypes.Array, n_sup: int, text: bytes, ident: bytes) -> int:
        return self._encode(
            self._robot_ptr,
            self._header_ptr,
            output,
            self._superseded,
            n_sup,
            text,
            len(text),
            ident,
            len(ident),
            self._buf_ptr,
            self._buf_size,
        )
