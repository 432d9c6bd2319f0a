"""The viewer's settings and its command-line flags."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.options import (
    DEFAULT_CONNECT_URL,
    ViewerOptions,
    add_rerun_arguments,
    viewer_options_from_args,
)


def _parse(*argv: str) -> ViewerOptions:
    parser = argparse.ArgumentParser(exit_on_error=False)
    parser.add_argument("--robot")
    add_rerun_arguments(parser)
    return viewer_options_from_args(parser.parse_args(list(argv)))


def test_default_is_off_on_loopback():
    o = _parse()
    assert o.mode == "off" and not o.enabled and o.bind == "127.0.0.1" and o.every == 1
    assert o.logger_priority == "idle"
    assert _parse("--rerun-logger-priority", "normal").logger_priority == "normal"


def test_modes_and_their_argument():
    assert _parse("--rerun", "save", "out/a.rrd").path == Path("out/a.rrd")
    assert _parse("--rerun", "connect").url == DEFAULT_CONNECT_URL
    url = "rerun+http://127.0.0.1:9999/proxy"
    assert _parse("--rerun", "connect", url, "--robot", "r.toml").url == url
    o = _parse(
        "--rerun",
        "serve",
        "--rerun-memory-limit",
        "2GiB",
        "--rerun-every",
        "5",
        "--rerun-grpc-port",
        "7000",
        "--rerun-web-port",
        "7001",
    )
    assert (o.mode, o.memory_limit, o.every, o.grpc_port, o.web_port) == ("serve", "2GiB", 5, 7000, 7001)
    assert o.web_url == "http://127.0.0.1:7001/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A7000%2Fproxy"


def test_exposing_beyond_loopback_is_explicit():
    o = _parse("--rerun", "serve", "--rerun-bind", "0.0.0.0")
    assert o.bind == "0.0.0.0" and o.grpc_url.startswith("rerun+http://127.0.0.1:")


@pytest.mark.parametrize(
    "argv",
    [["--rerun", "bogus"], ["--rerun", "save"], ["--rerun", "serve", "extra"], ["--rerun", "off", "x"]],
)
def test_malformed_mode_is_a_usage_error(argv):
    with pytest.raises(argparse.ArgumentError, match="--rerun"):
        _parse(*argv)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--rerun", "save", "a.txt"], "ending in .rrd"),
        (["--rerun", "connect", "http://x"], "rerun\\+http://HOST:PORT/proxy"),
        (["--rerun", "serve", "--rerun-memory-limit", "lots"], "512MB, 2GiB or 50%"),
        (["--rerun", "serve", "--rerun-every", "0"], "every = 0, allowed an integer in \\[1, 1000000\\]"),
        (["--rerun", "serve", "--rerun-bind", "localhost"], "not an IP address"),
        (["--rerun", "serve", "--rerun-web-port", "70000"], "web_port = 70000"),
    ],
)
def test_out_of_range_values_name_the_value_and_the_range(argv, match):
    with pytest.raises(ViewerError, match=match):
        _parse(*argv)


def test_an_unknown_logger_priority_names_the_choices():
    with pytest.raises(ViewerError, match="'high' is not one of idle, low, normal"):
        ViewerOptions(logger_priority="high")
    with pytest.raises(argparse.ArgumentError, match="invalid choice"):
        _parse("--rerun-logger-priority", "high")


def test_options_are_frozen():
    with pytest.raises(AttributeError):
        ViewerOptions().mode = "serve"  # type: ignore[misc]


def test_a_file_is_written_in_large_batches_and_a_live_viewer_gets_fresh_ones():
    from pdqik.server.viewer.options import LIVE_BATCH_HZ, SAVE_BATCH_HZ

    assert ViewerOptions(mode="save", path=Path("a.rrd")).batch_rate_hz == SAVE_BATCH_HZ == 2.0
    assert ViewerOptions(mode="serve").batch_rate_hz == LIVE_BATCH_HZ == 10.0
    assert ViewerOptions(mode="save", path=Path("a.rrd"), batch_hz=7.0).batch_rate_hz == 7.0
    with pytest.raises(ViewerError, match="batch_hz"):
        ViewerOptions(mode="serve", batch_hz=0.1)
