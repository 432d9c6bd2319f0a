"""The caps of protocol 2 on what a peer may send, and the helpers that enforce them.

Every Target payload is checked against MAX_TARGET_PAYLOAD_BYTES before any decoding (a
length compare); every string field has at most MAX_STRING_CHARS characters; every string
that is echoed back (in an error message, a robot id) goes through ``clip``, so that an
over-long one is never sent back whole. The best-effort field scan of malformed bytes reads
at most SCAN_LIMIT_BYTES (proto/field_scan.py).
"""

from __future__ import annotations

import re

from pdqik.proto.errors import InvalidClientIdError, TooLargeError

#: Largest Target payload accepted, bytes. A canonical Target with 64-character ids takes
#: about 220 bytes; the rest is room for fields added later.
MAX_TARGET_PAYLOAD_BYTES = 1024
#: Largest robot_id and client_id, characters.
MAX_STRING_CHARS = 64
#: A Target's maximum age (Target.max_age_ms) when it sets none (0), ms: what a teleoperation
#: link may lag before a command is no longer worth following.
DEFAULT_MAX_TARGET_AGE_MS = 100.0
#: The largest max_age_ms a Target may set, ms.
MAX_TARGET_AGE_MS = 10_000.0
#: The field scan of malformed bytes looks at most at this many leading bytes.
SCAN_LIMIT_BYTES = MAX_TARGET_PAYLOAD_BYTES
_CLIENT_ID_RE = re.compile(r"[A-Za-z0-9_-]{1,64}")
_ALLOWED = "1 to 64 of letters A-Z a-z, digits 0-9, '_' and '-'"


def clip(text: str, limit: int = MAX_STRING_CHARS) -> str:
    """``text`` as it may be echoed: whole up to ``limit`` characters, else its first ``limit``
    characters, an ellipsis and its length, e.g. ``'aaaa…' (1048576 chars)``."""
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}… ({len(text)} chars)"


def check_payload_size(size: int, what: str = "Target") -> None:
    """Raises TooLargeError when a ``size``-byte payload is over MAX_TARGET_PAYLOAD_BYTES."""
    if size > MAX_TARGET_PAYLOAD_BYTES:
        raise TooLargeError(
            f"{size}-byte {what} payload is over the {MAX_TARGET_PAYLOAD_BYTES}-byte cap; "
            f"a Target takes about 220 bytes: send one serialized pdqik Target per put"
        )


def validate_client_id(client_id: str, sequence: int | None = None) -> str:
    """Checks a client id (1..64 of [A-Za-z0-9_-]); returns it unchanged.

    Raises:
        TooLargeError: longer than MAX_STRING_CHARS.
        InvalidClientIdError: empty, or with other characters.
    """
    if len(client_id) > MAX_STRING_CHARS:
        raise TooLargeError(
            f"client_id {clip(client_id)} is over the {MAX_STRING_CHARS}-character cap; "
            f"choose {_ALLOWED}, e.g. 16 random hex digits",
            sequence=sequence,
        )
    if _CLIENT_ID_RE.fullmatch(client_id) is None:
        what = "empty (not set)" if not client_id else f"{clip(client_id)}, which has other characters"
        raise InvalidClientIdError(
            f"Target sequence {sequence}: client_id is {what}; protocol 2 requires {_ALLOWED}, "
            f"one per client session (the pdqik RobotClient picks 16 random hex digits)",
            sequence=sequence,
        )
    return client_id
