"""The crafted payload of the payload attack."""

from __future__ import annotations

import pytest

from pdqik.bench.attacks import ATTACKS, crafted_payload
from pdqik.proto.codec import decode_target
from pdqik.proto.errors import DecodeError


def test_the_crafted_payload_is_one_valid_field_repeated_and_cut_by_one_byte():
    data = crafted_payload(9 * 100)
    assert len(data) == 899 and data[:9] == data[9:18] and data[0] == 0x29
    with pytest.raises(DecodeError, match=r"899-byte payload is not a valid pdqik\.v2\.Target"):
        decode_target(data)


def test_every_attack_of_the_issue_is_offered_with_the_stuck_peers_controls():
    attacks = {"stop", "payload", "strings", "queries", "two-clients", "stuck-peer"}
    controls = {"none", "reading-peer"}  # the baselines a stuck peer's figures are judged against
    assert set(ATTACKS) == attacks | controls
