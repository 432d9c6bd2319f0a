"""Certificates for the TLS tests, made by the script the README shows (docs/secure/make-certs,
openssl), plus the broken ones a user might try (a self-signed certificate, another CA's)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from debian import ensure_program

REPO = Path(__file__).resolve().parents[2]
MAKE_CERTS = REPO / "docs" / "secure" / "make-certs"
OPENSSL_TIMEOUT_S = 60.0


def make_certs(folder: Path, *names: str, san: str | None = None) -> Path:
    """``docs/secure/make-certs folder names...`` (a CA kept across calls); returns ``folder``.

    Args:
        folder: Where ca.pem and NAME.pem / NAME.key go.
        names: Leaf names (none: the script's default, router pdq-server operator).
        san: The leaves' subjectAltName (None: the script's default, 127.0.0.1 and localhost).
    """
    ensure_program(("openssl",), "openssl")
    env = {**os.environ, **({"SAN": san} if san else {})}
    subprocess.run(
        ["bash", str(MAKE_CERTS), str(folder), *names],
        check=True,
        capture_output=True,
        env=env,
        timeout=OPENSSL_TIMEOUT_S,
    )
    return folder


def self_signed(folder: Path, name: str) -> tuple[Path, Path]:
    """A self-signed certificate for 127.0.0.1 and localhost: (NAME.pem, NAME.key)."""
    ensure_program(("openssl",), "openssl")
    folder.mkdir(parents=True, exist_ok=True)
    cert, key = folder / f"{name}.pem", folder / f"{name}.key"
    subprocess.run(
        [
            *("openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes"),
            *("-keyout", str(key), "-out", str(cert), "-days", "2", "-subj", f"/CN={name}"),
            *("-addext", "subjectAltName=IP:127.0.0.1,DNS:localhost"),
        ],
        check=True,
        capture_output=True,
        timeout=OPENSSL_TIMEOUT_S,
    )
    return cert, key
