"""The files a Zenoh configuration names: TLS certificates and keys, the password dictionary.

Zenoh opens them relative to the process's current directory. In a ``--zenoh-config`` file of
yours, pdqik takes a relative path from the file's own folder instead (``resolve_relative``), so
that one folder holds a deployment's files and its configuration files name them as
``certs/ca.pem`` (docs/secure): the folder is then the one setting, wherever it is and whoever
runs the programs. ``zenohd`` reads the same files when started in that folder.

Before a session opens, ``file_problems`` says which of them do not exist or cannot be read by
the user the program runs as, which Zenoh itself reports only as a failed session.
"""

from __future__ import annotations

import json
import os
import pwd
from pathlib import Path

import zenoh

#: The settings that name a file, relative to the configuration's root.
FILE_KEYS = (
    "transport/link/tls/root_ca_certificate",
    "transport/link/tls/listen_certificate",
    "transport/link/tls/listen_private_key",
    "transport/link/tls/connect_certificate",
    "transport/link/tls/connect_private_key",
    "transport/auth/usrpwd/dictionary_file",
    "transport/auth/pubkey/public_key_file",
    "transport/auth/pubkey/private_key_file",
    "transport/auth/pubkey/known_keys_file",
)


def named_files(config: zenoh.Config) -> dict[str, str]:
    """Every file setting of FILE_KEYS that ``config`` sets: {key: path as written}."""
    out = {}
    for key in FILE_KEYS:
        value = json.loads(config.get_json(key))
        if isinstance(value, str) and value:
            out[key] = value
    return out


def resolve_relative(config: zenoh.Config, folder: Path) -> None:
    """Makes every relative file path of ``config`` absolute, taken from ``folder`` (the folder of
    the configuration file it came from); absolute paths are left as they are."""
    for key, value in named_files(config).items():
        path = Path(value).expanduser()
        if not path.is_absolute():
            config.insert_json5(key, json.dumps(str(folder.absolute() / path)))


def user_name() -> str:
    """The name of the user this process runs as (its uid when the name is unknown)."""
    uid = os.geteuid()
    try:
        return f"{pwd.getpwuid(uid).pw_name} (uid {uid})"
    except KeyError:
        return f"uid {uid}"


def file_problems(config: zenoh.Config) -> tuple[list[str], list[str]]:
    """(missing, unreadable): the files ``config`` names that do not exist, and those that exist
    but this process may not read, each as ``"key 'path'"``."""
    missing, unreadable = [], []
    for key, value in named_files(config).items():
        text = f"{key} {value!r}"
        try:
            exists = Path(value).is_file()
        except PermissionError:  # a folder on its way that this user may not enter
            unreadable.append(text)
            continue
        if not exists:
            missing.append(text)
        elif not os.access(value, os.R_OK):
            unreadable.append(text)
    return missing, unreadable


def unreadable(what: str) -> str:
    """``what`` + " cannot be read by user ...: give ..." (the advice is the same for a
    configuration file and the files it names)."""
    return (
        f"{what} cannot be read by user {user_name()}: give that user, or a group it is in, read "
        "access to the file(s) and their folders (GROUP=<group> docs/secure/make-certs; README, "
        '"Secure deployment")'
    )


def problem(config: zenoh.Config) -> str | None:
    """What is wrong with the files ``config`` names, with what to do, or None when nothing is."""
    missing, unreadable_files = file_problems(config)
    if missing:
        return (
            f"the TLS files {', '.join(missing)} do not exist; generate them (docs/secure/make-certs) "
            "or fix the paths in the Zenoh configuration file (a relative path is taken from that "
            "file's folder)"
        )
    if unreadable_files:
        return unreadable(f"the files {', '.join(unreadable_files)}")
    return None
