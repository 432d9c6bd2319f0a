"""The files a Zenoh configuration names: a relative path is taken from the configuration file's
folder, whatever the current directory; missing ones are named before a session opens."""

from __future__ import annotations

import json
import os

import pytest

from pdqik.proto.config_files import FILE_KEYS, file_problems, named_files, problem, unreadable, user_name
from pdqik.proto.transport import TlsFilesError, TransportOptions, zenoh_config

TLS = "transport/link/tls"


def _deployment(folder):
    """A folder with a config file naming certs/ca.pem and passwords.txt relatively."""
    (folder / "certs").mkdir(parents=True)
    (folder / "certs" / "ca.pem").write_text("ca")
    (folder / "passwords.txt").write_text("u:p\n")
    config = folder / "router.json5"
    config.write_text(
        '{ mode: "router", transport: { link: { tls: { root_ca_certificate: "certs/ca.pem" } },'
        ' auth: { usrpwd: { dictionary_file: "passwords.txt" } } } }'
    )
    return config


def test_relative_paths_are_taken_from_the_files_folder_not_the_current_directory(tmp_path, monkeypatch):
    config_file = _deployment(tmp_path / "deploy")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    config = zenoh_config(TransportOptions(config_file=config_file))
    assert named_files(config) == {
        f"{TLS}/root_ca_certificate": str(tmp_path / "deploy" / "certs" / "ca.pem"),
        "transport/auth/usrpwd/dictionary_file": str(tmp_path / "deploy" / "passwords.txt"),
    }
    assert file_problems(config) == ([], []) and problem(config) is None


def test_a_config_file_given_by_a_relative_path_still_resolves_from_its_own_folder(tmp_path, monkeypatch):
    _deployment(tmp_path / "deploy")
    monkeypatch.chdir(tmp_path)
    config = zenoh_config(
        TransportOptions(config_file=tmp_path.joinpath("deploy", "router.json5").relative_to(tmp_path))
    )
    assert json.loads(config.get_json(f"{TLS}/root_ca_certificate")) == str(
        tmp_path / "deploy" / "certs" / "ca.pem"
    )


def test_an_absolute_path_is_kept_and_a_missing_relative_one_is_named_where_it_was_looked_for(tmp_path):
    config_file = _deployment(tmp_path)
    text = config_file.read_text().replace('"certs/ca.pem"', f'"{tmp_path}/certs/ca.pem"')
    config_file.write_text(text.replace('"passwords.txt"', '"nope/passwords.txt"'))
    with pytest.raises(
        TlsFilesError,
        match=rf"dictionary_file '{tmp_path}/nope/passwords.txt'.* do not exist; "
        r".*a relative path is taken from that file's folder",
    ):
        zenoh_config(TransportOptions(config_file=config_file))


def test_the_unreadable_advice_names_the_user_and_the_group_option():
    text = unreadable("the files x")
    assert text.startswith(f"the files x cannot be read by user {user_name()}: give that user")
    assert "GROUP=<group> docs/secure/make-certs" in text and f"uid {os.geteuid()}" in user_name()


def test_every_file_setting_is_a_setting_zenoh_knows():
    import zenoh

    for key in FILE_KEYS:
        assert zenoh.Config().get_json(key) == "null", key
