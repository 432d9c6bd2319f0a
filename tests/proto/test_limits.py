"""The caps of protocol 2: payload size, string lengths, client ids, clipped echoes."""

from __future__ import annotations

import pytest

from pdqik.proto.errors import InvalidClientIdError, TooLargeError
from pdqik.proto.limits import (
    MAX_STRING_CHARS,
    MAX_TARGET_PAYLOAD_BYTES,
    check_payload_size,
    clip,
    validate_client_id,
)


def test_a_short_string_is_echoed_whole_and_a_long_one_cut_with_its_length():
    assert clip("arm1") == "'arm1'"
    cut = clip("x" * 1_048_576)
    assert cut == f"'{'x' * MAX_STRING_CHARS}'… (1048576 chars)"


def test_a_payload_at_the_cap_passes_and_one_byte_more_is_too_large():
    check_payload_size(MAX_TARGET_PAYLOAD_BYTES)
    with pytest.raises(TooLargeError, match=r"1025-byte Target payload is over the 1024-byte cap"):
        check_payload_size(MAX_TARGET_PAYLOAD_BYTES + 1)


@pytest.mark.parametrize("good", ["a", "0123456789abcdef", "Z_-" * 21 + "z"])
def test_valid_client_ids_pass(good):
    assert validate_client_id(good) == good


def test_an_over_long_client_id_is_too_large_and_clipped():
    with pytest.raises(TooLargeError, match=r"client_id 'c{64}'… \(65 chars\) is over the 64-character cap"):
        validate_client_id("c" * 65)


@pytest.mark.parametrize("bad", ["", "a b", "a/b", "é", "*"])
def test_empty_or_foreign_characters_are_an_invalid_client_id(bad):
    with pytest.raises(InvalidClientIdError, match=r"protocol 2 requires 1 to 64 of"):
        validate_client_id(bad, sequence=3)
