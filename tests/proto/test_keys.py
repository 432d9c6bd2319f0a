"""Key layout and robot-id validation."""

from __future__ import annotations

import dataclasses

import pytest

from pdqik.proto.errors import InvalidKeyPrefixError, InvalidRobotIdError, ProtocolError
from pdqik.proto.keys import (
    MAX_ROBOT_ID_LENGTH,
    RobotKeys,
    alive_wildcard,
    robot_id_from_key,
    target_wildcard,
    validate_robot_id,
)


def test_keys_of_a_robot_live_under_prefix_and_robot_id():
    keys = RobotKeys.for_robot("arm1")
    assert (keys.robot_id, keys.prefix) == ("arm1", "pdq")
    assert keys.target == "pdq/arm1/target"
    assert keys.solution == "pdq/arm1/solution"
    assert keys.error == "pdq/arm1/error"
    assert keys.status == "pdq/arm1/status"
    assert keys.info == "pdq/arm1/info"
    assert keys.solve == "pdq/arm1/solve"
    assert keys.alive == "pdq/arm1/alive"


def test_a_multi_chunk_prefix_is_kept_in_front():
    keys = RobotKeys.for_robot("snake_2-b", prefix="lab2/pdq")
    assert keys.target == "lab2/pdq/snake_2-b/target"


def test_robot_keys_are_frozen():
    keys = RobotKeys.for_robot("arm1")
    with pytest.raises(dataclasses.FrozenInstanceError):
        keys.target = "elsewhere"  # type: ignore[misc]


@pytest.mark.parametrize("bad", ["a/b", "a*", "**", "a$b", "a?", "a#", "a b", "a.b", "ä", "a\n"])
def test_robot_ids_with_key_expression_characters_are_rejected(bad):
    with pytest.raises(InvalidRobotIdError, match=r"allowed are only letters"):
        RobotKeys.for_robot(bad)


def test_empty_robot_id_is_rejected_with_the_allowed_length():
    expected = rf"'' has 0 characters; allowed are 1 to {MAX_ROBOT_ID_LENGTH}"
    with pytest.raises(InvalidRobotIdError, match=expected):
        validate_robot_id("")


def test_overlong_robot_id_is_rejected():
    with pytest.raises(InvalidRobotIdError, match=r"has 65 characters"):
        validate_robot_id("a" * (MAX_ROBOT_ID_LENGTH + 1))


def test_non_string_robot_id_is_rejected():
    with pytest.raises(InvalidRobotIdError, match=r"must be a str, got int"):
        validate_robot_id(7)  # type: ignore[arg-type]


def test_invalid_robot_id_error_suggests_a_valid_name_and_is_a_value_error():
    with pytest.raises(ValueError, match=r"e\.g\. 'arm_1'") as info:
        validate_robot_id("arm/1")
    assert isinstance(info.value, ProtocolError)


def test_longest_allowed_robot_id_is_accepted():
    robot_id = "A-z_9" * (MAX_ROBOT_ID_LENGTH // 5) + "x" * (MAX_ROBOT_ID_LENGTH % 5)
    assert validate_robot_id(robot_id) == robot_id


@pytest.mark.parametrize("bad", ["", "/pdq", "pdq/", "a//b", "pdq/*", "pd$q", "lab 2"])
def test_invalid_prefixes_are_rejected(bad):
    with pytest.raises(InvalidKeyPrefixError, match=r"key prefix .* is not valid"):
        RobotKeys.for_robot("arm1", prefix=bad)


def test_alive_wildcard_matches_one_robot_chunk():
    assert alive_wildcard() == "pdq/*/alive"
    assert alive_wildcard("lab2/pdq") == "lab2/pdq/*/alive"


def test_target_wildcard_matches_one_robot_chunk():
    assert target_wildcard() == "pdq/*/target"
    assert target_wildcard("lab2/pdq") == "lab2/pdq/*/target"


def test_robot_id_is_recovered_from_a_liveliness_key():
    assert robot_id_from_key("pdq/arm1/alive") == "arm1"
    assert robot_id_from_key(RobotKeys.for_robot("b", "x/y").target, prefix="x/y") == "b"


@pytest.mark.parametrize("key", ["other/arm1/alive", "pdq/arm1", "pdq/arm1/a/b", "pdq//alive"])
def test_keys_not_of_the_robot_layout_are_rejected(key):
    with pytest.raises(InvalidRobotIdError):
        robot_id_from_key(key)
