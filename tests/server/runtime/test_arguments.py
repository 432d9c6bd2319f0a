"""pdq-server's command line: help for users, every flag settable from the example config file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pdqik.common.cli import EPILOG
from pdqik.common.config_file import parse_with_config, settable, settings_from_file
from pdqik.server.runtime.arguments import build_parser, server_options
from pdqik.server.runtime.errors import ServerOptionsError

REPO = Path(__file__).resolve().parents[3]
EXAMPLE = REPO / "docs" / "server.example.toml"


def test_the_example_config_file_names_every_flag_of_the_server():
    text = EXAMPLE.read_text(encoding="utf-8")
    named = set(re.findall(r"^#? ?([a-z0-9_]+) = ", text, flags=re.MULTILINE))
    assert set(settable(build_parser())) <= named


def test_the_example_config_file_holds_the_defaults_but_for_the_robot():
    parser = build_parser()
    defaults = vars(parser.parse_args([]))
    from_file = vars(settings_from_file(parser, EXAMPLE))
    assert from_file.pop("robot") == [Path("robots/paper3.toml")]
    assert from_file and all(defaults[k] == v for k, v in from_file.items()), from_file


def test_the_example_config_file_gives_the_servers_default_options():
    args = parse_with_config(build_parser(), ["--config", str(EXAMPLE)])
    assert server_options(args) == server_options(build_parser().parse_args([]))


def test_the_help_is_for_users_every_flag_explained_and_the_exit_codes_at_the_end():
    parser = build_parser()
    text = parser.format_help()
    for developer_note in ("spawn method", "__main__", "imports this module", "Start-up order"):
        assert developer_note not in text
    assert all(a.help for a in parser._actions), [a.dest for a in parser._actions if not a.help]
    assert text.rstrip().endswith(EPILOG.rstrip())


def test_each_loop_flag_reaches_its_setting():
    args = build_parser().parse_args(["--rate", "500", "--max-clients", "3", "--query-budget-us", "50"])
    options = server_options(args)
    assert (options.rate_hz, options.max_clients, options.query_budget_us) == (500.0, 3, 50.0)


def test_a_setting_out_of_range_is_a_named_error():
    with pytest.raises(ServerOptionsError, match=r"rate_hz = 0.0; allowed a number in \(0, 20000\]"):
        server_options(build_parser().parse_args(["--rate", "0"]))
