"""A link's shape, its endpoints and its command-line flags: values out of range refused by name,
only loopback TCP or TLS targets, no delay meaning no link."""

from __future__ import annotations

import argparse

import pytest

from pdqik.common.link_shape import (
    LinkError,
    LinkShape,
    add_link_arguments,
    link_shape_from_args,
    loopback_address,
)


def test_a_loopback_endpoint_gives_its_protocol_host_and_port():
    assert loopback_address("tcp/127.0.0.1:7447") == ("tcp", "127.0.0.1", 7447)
    assert loopback_address("tls/localhost:7448") == ("tls", "localhost", 7448)


@pytest.mark.parametrize(
    "endpoint", ["tcp/10.0.0.5:7447", "udp/127.0.0.1:7447", "tcp/127.0.0.1", "tcp/[::1]:1"]
)
def test_only_loopback_tcp_or_tls_targets_are_forwarded(endpoint):
    with pytest.raises(LinkError, match=r"forwards only to a loopback TCP or TLS endpoint"):
        loopback_address(endpoint)


@pytest.mark.parametrize(
    ("shape", "match"),
    [
        ({"delay_ms": 5.0, "jitter_ms": 6.0}, r"need finite values with 0 <= jitter <= delay"),
        ({"delay_ms": -1.0}, r"delay -1.0 ms"),
        ({"delay_ms": float("nan")}, r"need finite values"),
        ({"cut_every_s": 0.0}, r"cut_every_s = 0.0: allowed > 0 s"),
        ({"receive_buffer_bytes": 0}, r"receive_buffer_bytes = 0"),
        ({"segment_bytes": 10}, r"segment_bytes = 10: allowed 88..65495"),
        ({"max_pending_bytes": 0}, r"max_pending_bytes = 0"),
    ],
)
def test_a_shape_out_of_range_is_refused_by_name(shape, match):
    with pytest.raises(LinkError, match=match):
        LinkShape(**shape)


def _flags(argv: list[str], prefix: str = "link-") -> LinkShape | None:
    parser = argparse.ArgumentParser()
    add_link_arguments(parser, prefix=prefix)
    return link_shape_from_args(parser.parse_args(argv), prefix=prefix)


def test_the_link_flags_give_the_shape_and_no_delay_means_no_link():
    assert _flags([]) is None
    shape = _flags(["--link-delay-ms", "10", "--link-jitter-ms", "2", "--link-seed", "3"])
    assert shape == LinkShape(delay_ms=10.0, jitter_ms=2.0, seed=3)
    assert _flags(["--delay-ms", "25", "--cut-every-s", "1.5"], prefix="") == LinkShape(25.0, cut_every_s=1.5)
    with pytest.raises(LinkError, match=r"--link-jitter-ms, --link-seed and --link-cut-every-s need"):
        _flags(["--link-jitter-ms", "2"])
