"""Writes the byte-by-byte walk of docs/protocol.md: one Target and the Solution that answers it.

    .venv/bin/python docs/protocol_bytes.py        # prints the two Markdown tables

The bytes come from the project's own encoders: the Target from pdqik.proto.codec.encode_target
(what pdqik's RobotClient puts), the Solution from the server's compiled encoder (pdq_wire.c,
what pdq-server puts), for the paper's robot in a configuration fixed here (so that the bytes do
not depend on the solver's last bits) with stamps and timings fixed for the example.
tests/docs/test_protocol_bytes.py checks that docs/protocol.md holds exactly this output, and
tests/system/test_protocol_exchange.py that a live server answers this Target with a Solution of
the same fields in the same order.
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

from google.protobuf.descriptor import Descriptor, FieldDescriptor

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import DecodedTarget, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.version import PROTOCOL_VERSION
from pdqik.server.core import kinematics
from pdqik.server.core.layout import OUTPUT_EXTRA, OUTPUT_OFFSET
from pdqik.server.core.robot import RobotModel, load_robot
from pdqik.server.runtime.compiled_wire import WireCodec

REPO = Path(__file__).resolve().parents[1]
ROBOT_FILE = REPO / "robots" / "paper3.toml"
#: The configuration of the example, (theta_1, phi_1, theta_2, phi_2, theta_3, phi_3), rad.
CONFIG = (0.3, 0.0, -0.25, 0.4, 0.2, -1.2)
CLIENT_ID = "c0ffee0123456789"
SEQUENCE = 1
CLIENT_SEND_NS = 1_000_000_000_000  # the client's monotonic clock, any epoch
RECEIVE_NS = 2_000_000_000_000  # the server's monotonic clock
#: (receive_ns, send_ns, status, solve_status, solve_time_us, deadline_us, target_age_us, max_age_ms)
HEADER = (RECEIVE_NS, RECEIVE_NS + 48_000, WireStatus.OK, WireStatus.OK, 31.5, 1000.0, 12.0, 100.0)
ITERATIONS = 3
_WIRE_TYPES = {0: "varint", 1: "64-bit", 2: "length-delimited", 5: "32-bit"}


def example_pose(robot: RobotModel) -> Pose:
    """The tip pose of CONFIG: the Target of the example."""
    position, quaternion = kinematics.tip_pose(robot, CONFIG)
    return Pose(tuple(float(v) for v in position), tuple(float(v) for v in quaternion))


def example_target(robot: RobotModel) -> bytes:
    """The Target's bytes, as pdqik's RobotClient puts them."""
    return encode_target(robot.robot_id, SEQUENCE, example_pose(robot), CLIENT_SEND_NS, CLIENT_ID)


def example_solution(robot: RobotModel) -> bytes:
    """The Solution's bytes, as pdq-server writes them for CONFIG."""
    import ctypes

    row = (ctypes.c_double * (len(CONFIG) + OUTPUT_EXTRA))()
    row[: len(CONFIG)] = CONFIG
    dq = kinematics.forward_dq(robot, CONFIG)
    pose = example_pose(robot)
    at = len(CONFIG)
    for k in range(8):
        row[at + OUTPUT_OFFSET["tip_dq"] + k] = float(dq[k])
    for k in range(3):
        row[at + OUTPUT_OFFSET["tip_position_mm"] + k] = pose.position_mm[k]
    row[at + OUTPUT_OFFSET["iterations"]] = ITERATIONS  # the errors stay 0.0: the tip is the target
    target = DecodedTarget(robot.robot_id, SEQUENCE, CLIENT_SEND_NS, pose, PROTOCOL_VERSION, CLIENT_ID)
    return WireCodec(robot).encode_solution(row, target, HEADER)


def _varint(data: bytes, at: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[at]
        value |= (byte & 0x7F) << shift
        at += 1
        if byte < 0x80:
            return value, at
        shift += 7


def _scalar(field: FieldDescriptor, raw: bytes, wire: int, value: int) -> str:
    if wire == 1:
        return repr(struct.unpack("<d", raw)[0]) if field.type == field.TYPE_DOUBLE else str(value)
    if field.type == field.TYPE_ENUM:
        return f"{field.enum_type.values_by_number[value].name} ({value})"
    if field.type == field.TYPE_INT64 and value >= 1 << 63:
        return str(value - (1 << 64))
    return str(value)


def walk(
    data: bytes, message: Descriptor, prefix: str = "", base: int = 0
) -> list[tuple[int, bytes, str, str]]:
    """(offset, bytes, field, value) of every field of ``data``, nested messages flattened."""
    rows: list[tuple[int, bytes, str, str]] = []
    at, index = 0, {}
    while at < len(data):
        start = at
        key, at = _varint(data, at)
        number, wire = key >> 3, key & 7
        field = message.fields_by_number[number]
        name = f"{prefix}{field.name}"
        label = f"{name} (field {number}, {_WIRE_TYPES[wire]})"
        if wire == 0:
            value, at = _varint(data, at)
            rows.append((base + start, data[start:at], label, _scalar(field, b"", 0, value)))
        elif wire == 1:
            raw = data[at : at + 8]
            at += 8
            rows.append(
                (base + start, data[start:at], label, _scalar(field, raw, 1, int.from_bytes(raw, "little")))
            )
        else:
            length, body = _varint(data, at)
            at = body + length
            payload = data[body:at]
            if field.type == field.TYPE_MESSAGE:
                i = index[number] = index.get(number, -1) + 1
                rows.append(
                    (base + start, data[start:body], f"{name}[{i}] (field {number}, {length} bytes)", "")
                )
                rows += walk(payload, field.message_type, f"{name}[{i}].", base + body)
            elif field.type == field.TYPE_STRING:
                rows.append((base + start, data[start:at], label, repr(payload.decode("utf-8"))))
            else:  # packed repeated numbers
                rows.append((base + start, data[start:body], f"{label}: {length} bytes, packed", ""))
                step = 8 if field.type == field.TYPE_DOUBLE else 0
                for k in range(0, length, step or 1):
                    if step:
                        value = repr(struct.unpack("<d", payload[k : k + 8])[0])
                        rows.append((base + body + k, payload[k : k + 8], f"{name}[{k // 8}]", value))
    return rows


def table(data: bytes, message: Descriptor) -> str:
    """The Markdown table of ``data``, one row per field (nested fields indented by name)."""
    lines = ["| offset | bytes | field | value |", "|---:|---|---|---|"]
    for offset, raw, field, value in walk(data, message):
        lines.append(f"| {offset} | `{raw.hex(' ')}` | {field} | {value} |")
    lines.append(f"| {len(data)} | | end: {len(data)} bytes | |")
    return "\n".join(lines)


def blocks() -> dict[str, str]:
    """The generated blocks of docs/protocol.md by name."""
    robot = load_robot(ROBOT_FILE)
    return {
        "target": table(example_target(robot), pb.Target.DESCRIPTOR),
        "solution": table(example_solution(robot), pb.Solution.DESCRIPTOR),
    }


def main() -> int:
    """Prints every block, each after its marker line."""
    for name, text in blocks().items():
        print(f"<!-- generated by docs/protocol_bytes.py: {name} -->\n{text}\n<!-- end {name} -->\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
