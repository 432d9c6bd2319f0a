"""The contract file says what it means: every field explained, units named, language options set."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pdqik.proto import pdqik_pb2 as pb

PROTO = Path(pb.__file__).resolve().parent / "pdqik.proto"
TEXT = PROTO.read_text(encoding="utf-8")
LINES = TEXT.splitlines()
#: Field name endings that carry a unit; the rest of the doubles are quaternion components.
UNIT_SUFFIXES = ("_mm", "_rad", "_us", "_ns", "_s", "_ms", "_hz", "_mm_s", "_rad_s")
QUATERNION = {"qw", "qx", "qy", "qz"}
_FIELD = re.compile(r"^\s+(?:optional |repeated )?\w+ (\w+) = \d+;")


def _field_lines() -> list[tuple[int, str]]:
    return [(i, m[1]) for i, line in enumerate(LINES) if (m := _FIELD.match(line))]


def test_every_field_and_every_enum_value_is_explained_on_its_line_or_above_it():
    unexplained = []
    for i, name in _field_lines():
        quaternion_run = name in QUATERNION  # qx..qz share the comment of qw above them
        if "//" not in LINES[i] and not LINES[i - 1].strip().startswith("//") and not quaternion_run:
            unexplained.append(name)
    for i, line in enumerate(LINES):
        if re.match(r"^\s+STATUS_\w+ = \d+;", line) and "//" not in line:
            assert LINES[i - 1].strip().startswith("//"), line
    assert unexplained == []


def test_every_number_but_a_quaternion_component_or_a_count_names_its_unit():
    for message in pb.DESCRIPTOR.message_types_by_name.values():
        for field in message.fields:
            if field.type == field.TYPE_DOUBLE and field.name not in QUATERNION:
                assert field.name.endswith(UNIT_SUFFIXES), f"{message.name}.{field.name}"


@pytest.mark.parametrize(
    "option",
    ["go_package", "java_package", "java_multiple_files", "csharp_namespace", "objc_class_prefix"],
)
def test_the_language_options_are_set(option):
    assert pb.DESCRIPTOR.GetOptions().HasField(option)


@pytest.mark.parametrize(
    "phrase",
    [
        "POSITIVE MEANS PULLED",
        "r_i * sum_{k = 1..i} theta_k cos(phi_k - sigma_ij)",
        "sigma_ij = cable_offset_rad + 2 pi j /",
        "CLOCK_MONOTONIC",
        "A target the robot cannot reach is NOT an error",
        "RobotInfo.client_idle_s (default 10 s)",
        '"application/protobuf;pdqik.v2.Solution"',
        "proto/zenoh-client.json5",
    ],
)
def test_the_header_states_the_rules_an_outside_client_needs(phrase):
    assert phrase in " ".join(line.strip().lstrip("/").strip() for line in LINES)


def test_where_each_status_occurs_lists_every_status():
    block = TEXT[TEXT.index("// Where each value occurs") : TEXT.index("enum Status {")]
    listed = set(re.findall(r"\b[A-Z][A-Z_]*[A-Z]\b", block))
    names = {name.removeprefix("STATUS_") for name in pb.Status.DESCRIPTOR.values_by_name}
    assert names <= listed | {"UNSPECIFIED"}, names - listed
