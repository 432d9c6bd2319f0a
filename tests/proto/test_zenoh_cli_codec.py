"""The zenoh-cli codec: pdqik messages as one line of JSON by key, Targets from JSON with defaults."""

from __future__ import annotations

import json
import math
import re

import pytest

from pdqik.common.cli import EXIT_USAGE
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_target
from pdqik.proto.errors import DecodeError, InvalidTargetError
from pdqik.proto.zenoh_cli_codec import CLI_CLIENT_ID, KEY_MESSAGES, cli_encode, decode, encode


def test_every_key_leaf_of_the_contract_has_its_message():
    assert set(KEY_MESSAGES) == {"target", "solution", "error", "status", "info", "solve"}


def test_a_solution_reads_as_one_line_of_json_with_the_protos_names_and_its_zero_fields():
    sol = pb.Solution(protocol_version=2, robot_id="paper3", sequence=7, status=pb.STATUS_OK, client_id="c1")
    sol.sections.add(theta_rad=0.3, cable_displacement_mm=[1.5, -0.75, -0.75])
    text = decode("pdq/paper3/solution", sol.SerializeToString())
    assert "\n" not in text
    fields = json.loads(text)
    assert fields["status"] == "STATUS_OK" and fields["sequence"] == 7  # an int, not "7"
    assert fields["sections"][0]["cable_displacement_mm"] == [1.5, -0.75, -0.75]
    assert fields["position_error_mm"] == 0.0 and fields["message"] == ""


@pytest.mark.parametrize("leaf, message", sorted(KEY_MESSAGES.items()))
def test_each_leaf_decodes_its_own_message(leaf, message):
    fields = json.loads(decode(f"lab/pdq/r1/{leaf}", message(protocol_version=2).SerializeToString()))
    assert fields["protocol_version"] == 2


def test_a_key_without_a_pdqik_message_or_bytes_that_are_none_are_named_errors():
    with pytest.raises(DecodeError, match="ends in 'alive', which carries no pdqik message"):
        decode("pdq/paper3/alive", b"")
    with pytest.raises(DecodeError, match=r"are not a pdqik.v2.Solution.*--decoder base64"):
        decode("pdq/paper3/solution", b"\xff\xff\xff")


def test_a_target_from_json_gets_the_keys_robot_the_version_a_client_id_a_sequence_and_identity():
    first = decode_target(
        encode("pdq/paper3/target", '{"x_mm": 19.8, "z_mm": 148.5}'), expected_robot_id="paper3"
    )
    second = decode_target(
        encode("pdq/paper3/solve", '{"x_mm": 19.8, "z_mm": 148.5}'), expected_robot_id="paper3"
    )
    assert first.client_id == CLI_CLIENT_ID and first.pose.orientation_wxyz == (1.0, 0.0, 0.0, 0.0)
    assert first.pose.position_mm == (19.8, 0.0, 148.5)
    assert second.sequence > first.sequence > 0  # rises from one call to the next
    assert first.client_send_time_ns == 0  # not set: the server ages it from its receipt


def test_fields_given_win_over_the_defaults_and_a_quaternion_is_taken_whole():
    half = math.sqrt(0.5)
    target = decode_target(
        encode("pdq/paper3/target", json.dumps({"qw": half, "qz": half, "client_id": "me", "sequence": 9})),
        expected_robot_id="paper3",
    )
    assert (target.client_id, target.sequence) == ("me", 9)
    assert target.pose.orientation_wxyz == pytest.approx((half, 0.0, 0.0, half))


@pytest.mark.parametrize(
    "key, text, error, match",
    [
        ("pdq/paper3/status", "{}", DecodeError, "writes Targets: put on <prefix>/<robot>/target"),
        ("pdq/paper3/target", "[1, 2]", DecodeError, "is not a Target as JSON"),
        ("pdq/paper3/target", '{"x_mm": "oops"}', DecodeError, "Couldn't parse float"),
        ("pdq/paper3/target", '{"speed": 3}', DecodeError, 'no field named "speed"'),
        ("pdq/paper3/target", '{"x_mm": "NaN"}', InvalidTargetError, "x_mm is nan"),
    ],
    ids=["key", "not-an-object", "type", "field", "nan"],
)
def test_what_is_not_a_valid_target_is_a_named_error(key, text, error, match):
    with pytest.raises(error, match=match):
        encode(key, text)


@pytest.mark.parametrize("text", ["{bad", '{"x_mm": "oops"}', '{"x_mm": "NaN"}'])
def test_zenoh_clis_encoder_ends_with_one_named_line_and_the_usage_status_not_a_traceback(text, capsys):
    with pytest.raises(SystemExit) as ended:
        cli_encode("pdq/paper3/target", text)
    assert ended.value.code == EXIT_USAGE
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("zenoh --encoder pdqik: ")
    assert re.search(r"(DecodeError|InvalidTargetError): ", lines[0]), lines[0]
    valid = decode_target(cli_encode("pdq/paper3/target", '{"x_mm": 19.8, "z_mm": 148.5}'))
    assert valid.pose.position_mm == (19.8, 0.0, 148.5)  # a valid one is encoded as by encode()
