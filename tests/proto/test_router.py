"""pdq-router's command line: router mode only, the shared Zenoh flags."""

from __future__ import annotations

import pytest

from pdqik.proto.router import build_parser, main, router_options
from pdqik.proto.transport import DEFAULT_ENDPOINT, RECONNECT_INIT_MS, RECONNECT_MAX_MS, zenoh_config


def test_the_router_runs_in_router_mode_on_the_loopback_default():
    options = router_options(build_parser().parse_args([]))
    assert (options.mode, options.role) == ("router", "server")
    config = zenoh_config(options)
    assert config.get_json("mode") == '"router"'
    assert config.get_json("listen/endpoints") == f'["{DEFAULT_ENDPOINT}"]'


def test_another_mode_is_refused_as_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--mode", "peer"])
    assert info.value.code == 2
    assert "runs in router mode only" in capsys.readouterr().err


def test_its_help_states_the_reconnect_back_off_in_milliseconds_not_in_internal_names():
    text = " ".join(build_parser().format_help().split())
    assert "RECONNECT" not in text and "transport." not in text
    assert f"retries {RECONNECT_INIT_MS} ms after the loss, then at most every {RECONNECT_MAX_MS} ms" in text
