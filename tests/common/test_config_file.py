"""A program's flags from a TOML file: every long flag a key, the command line winning."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from pdqik.common.config_file import add_config_argument, parse_with_config, settings_from_file
from pdqik.common.errors import ConfigFileError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="prog")
    add_config_argument(p, "example.toml")
    p.add_argument("--robot", action="append", type=Path, default=None)
    p.add_argument("--rate", type=float, default=1000.0)
    p.add_argument("--max-clients", type=int, default=8)
    p.add_argument("--mode", choices=("peer", "client"), default=None)
    p.add_argument("--multicast-scouting", action="store_true")
    p.add_argument("--rerun", nargs="+", default=["off"])
    return p


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "settings.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_every_kind_of_flag_is_a_key_parsed_as_the_flag_parses_it(tmp_path):
    path = _file(
        tmp_path,
        'robot = ["a.toml", "b.toml"]\nrate = 500\nmax_clients = 3\nmode = "client"\n'
        'multicast_scouting = true\nrerun = ["save", "out.rrd"]\n',
    )
    got = vars(settings_from_file(_parser(), path))
    assert got == {
        "robot": [Path("a.toml"), Path("b.toml")],
        "rate": 500.0,
        "max_clients": 3,
        "mode": "client",
        "multicast_scouting": True,
        "rerun": ["save", "out.rrd"],
    }


def test_the_command_line_wins_and_a_repeated_flag_replaces_the_files_whole_list(tmp_path):
    path = _file(tmp_path, 'robot = ["a.toml", "b.toml"]\nrate = 500\nmax_clients = 3\n')
    args = parse_with_config(_parser(), ["--config", str(path), "--robot", "c.toml", "--rate", "1000"])
    assert args.robot == [Path("c.toml")]
    assert args.rate == 1000.0  # given on the command line, even though it equals the default
    assert args.max_clients == 3  # from the file
    assert args.mode is None  # neither: the default


def test_without_a_config_file_the_command_line_alone_counts():
    args = parse_with_config(_parser(), ["--rate", "250"])
    assert (args.rate, args.max_clients, args.config) == (250.0, 8, None)


@pytest.mark.parametrize(
    "text, match",
    [
        ("rat = 500\n", r"unknown key 'rat'.*did you mean 'rate'\?"),
        ("max-clients = 3\n", r"unknown key 'max-clients'.*write it as 'max_clients'"),
        ("config = 'x.toml'\n", r"unknown key 'config'"),
        ('rate = "fast"\n', r"rate = 'fast': invalid float value: 'fast'"),
        ('mode = "router"\n', r"mode = 'router': invalid choice: 'router'"),
        ("multicast_scouting = 1\n", r"multicast_scouting = 1; allowed true or false"),
        ("rate = [1, 2]\n", r"rate = \[1, 2\]; allowed one value"),
        ("rate = true\n", r"rate = True; allowed a number or a text"),
        ("[rate]\nx = 1\n", r"allowed a number or a text"),
        ("rate = \n", r"is not valid TOML"),
    ],
    ids=["typo", "dashes", "config", "type", "choice", "switch", "list", "bool", "table", "toml"],
)
def test_a_bad_key_or_value_is_a_named_error(tmp_path, text, match):
    path = _file(tmp_path, text)
    with pytest.raises(ConfigFileError, match=match) as info:
        settings_from_file(_parser(), path)
    assert str(path) in str(info.value)


def test_a_missing_file_is_a_named_error(tmp_path):
    with pytest.raises(ConfigFileError, match=r"cannot read config file .*nope\.toml"):
        settings_from_file(_parser(), tmp_path / "nope.toml")


def test_a_bad_file_exits_with_the_usage_and_status_2(tmp_path, capsys):
    path = _file(tmp_path, "rat = 500\n")
    with pytest.raises(SystemExit) as info:
        parse_with_config(_parser(), ["--config", str(path)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: prog") and "unknown key 'rat'" in err


def test_a_value_that_starts_with_a_dash_is_a_value_not_a_flag(tmp_path):
    path = _file(tmp_path, "rate = -5\nrobot = ['-odd.toml']\n")
    got = settings_from_file(_parser(), path)
    assert (got.rate, got.robot) == (-5.0, [Path("-odd.toml")])
