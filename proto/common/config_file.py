"""A program's flags from a TOML file (``--config FILE``), the command line winning.

Every long flag of the program is a key, spelt as the flag without ``--`` and with ``_`` for
``-`` (``--deadline-us 1000`` is ``deadline_us = 1000``). A flag given several times takes a list
(``robot = ["robots/paper3.toml", "robots/uniform4.toml"]``), a switch ``true`` or ``false``, a
flag of several words a list of them (``rerun = ["save", "out/run.rrd"]``). Each value goes
through the flag's own parsing, so that the file accepts exactly what the command line accepts;
paths are taken from the working directory, as on the command line. A flag given on the command
line replaces the file's value (a repeated flag's whole list). An unknown key, or a value the flag
does not accept, is a ConfigFileError that names the file, the key, what is allowed and what to do.
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import tomllib
from collections.abc import Iterator, Sequence
from pathlib import Path

from pdqik.common.errors import ConfigFileError

#: The flag that names the file; it cannot be set from inside one.
CONFIG_DEST = "config"
_NOT_SETTINGS = ("help", "version", CONFIG_DEST)


def add_config_argument(parser: argparse.ArgumentParser, example: str) -> None:
    """Adds ``--config FILE``.

    Args:
        parser: The program's parser.
        example: Where an example file lives, for the help text.
    """
    parser.add_argument(
        "--" + CONFIG_DEST,
        type=Path,
        default=None,
        metavar="FILE",
        help=f"TOML file of settings: every flag below as a key, e.g. deadline_us = 1000 for "
        f"--deadline-us 1000; flags on the command line win (example: {example})",
    )


def settable(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """The keys a file may set: every long flag's dest, and its action."""
    return {
        a.dest: a
        for a in parser._actions  # argparse keeps no public list of them
        if a.dest not in _NOT_SETTINGS and any(o.startswith("--") for o in a.option_strings)
    }


def parse_with_config(parser: argparse.ArgumentParser, argv: Sequence[str]) -> argparse.Namespace:
    """``parser.parse_args(argv)`` over the settings of its ``--config`` file, if any.

    Exits with the parser's usage and status 2 when the file is unreadable or holds an unknown
    key or a value its flag does not accept (as for a bad flag).
    """
    args = parser.parse_args(argv)
    path = getattr(args, CONFIG_DEST, None)
    if path is None:
        return args
    try:
        from_file = settings_from_file(parser, path)
    except ConfigFileError as exc:
        parser.error(str(exc))
    given = _given(parser, argv)
    for dest, value in vars(from_file).items():
        if dest not in given:
            setattr(args, dest, value)
    return args


def settings_from_file(parser: argparse.ArgumentParser, path: Path) -> argparse.Namespace:
    """The values a TOML file sets, parsed by the flags of ``parser`` (only those it sets).

    Raises:
        ConfigFileError: unreadable file, invalid TOML, an unknown key or a value not allowed.
    """
    table = _read(path)
    actions = settable(parser)
    tokens: list[str] = []
    for key, value in table.items():
        if key not in actions:
            raise ConfigFileError(_unknown(path, key, sorted(actions)))
        own = _tokens(path, key, value, actions[key])
        _parse(
            parser, own, f"config file {str(path)!r}: {key} = {value!r}"
        )  # each key alone: its own message
        tokens += own
    return _parse(parser, tokens, f"config file {str(path)!r}")


def _read(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigFileError(
            f"cannot read config file {str(path)!r}: {exc.strerror}; pass the path of a TOML file"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigFileError(f"config file {str(path)!r} is not valid TOML: {exc}; fix it") from None


def _unknown(path: Path, key: str, keys: list[str]) -> str:
    spelt = key.replace("-", "_")
    if spelt in keys:
        hint = f"write it as {spelt!r} ('_' for '-')"
    else:
        near = difflib.get_close_matches(key, keys, n=1)
        hint = f"did you mean {near[0]!r}?" if near else "remove it"
    return (
        f"config file {str(path)!r}: unknown key {key!r}; the keys are the program's flags "
        f"without '--' ({', '.join(keys)}); {hint}"
    )


def _tokens(path: Path, key: str, value: object, action: argparse.Action) -> list[str]:
    """The command-line words that say what ``key = value`` says."""
    flag = next(o for o in action.option_strings if o.startswith("--"))
    where = f"config file {str(path)!r}: {key} = {value!r}"
    if action.nargs == 0:  # a switch
        if not isinstance(value, bool):
            raise ConfigFileError(f"{where}; allowed true or false (the switch {flag})")
        return [flag] if value == bool(action.const) else []
    items = value if isinstance(value, list) else [value]
    if any(isinstance(v, bool | dict | list) for v in items):
        raise ConfigFileError(f"{where}; allowed a number or a text, or a list of them, as for {flag}")
    words = [str(v) for v in items]
    if isinstance(action, argparse._AppendAction):  # a repeatable flag: one flag per item
        return [f"{flag}={word}" for word in words]  # "=": a value may start with "-"
    if action.nargs in (None, "?"):
        if len(words) > 1:
            raise ConfigFileError(f"{where}; allowed one value, as for {flag}")
        return [f"{flag}={words[0]}"]
    return [flag, *words]


def _parse(parser: argparse.ArgumentParser, tokens: list[str], where: str) -> argparse.Namespace:
    with _only_given(parser):
        try:
            return parser.parse_args(tokens)
        except argparse.ArgumentError as exc:
            raise ConfigFileError(f"{where}: {exc.message}; see --help for what the flag takes") from None


def _given(parser: argparse.ArgumentParser, argv: Sequence[str]) -> set[str]:
    """The dests the command line sets itself."""
    with _only_given(parser):
        return set(vars(parser.parse_args(argv)))


@contextlib.contextmanager
def _only_given(parser: argparse.ArgumentParser) -> Iterator[None]:
    """Within: parsing leaves out every flag not given, requires none, raises ArgumentError."""
    saved = [(a, a.default, a.required) for a in parser._actions]
    exit_on_error = parser.exit_on_error
    try:
        for a, _default, _required in saved:
            a.default, a.required = argparse.SUPPRESS, False
        parser.exit_on_error = False
        yield
    finally:
        for a, default, required in saved:
            a.default, a.required = default, required
        parser.exit_on_error = exit_on_error
