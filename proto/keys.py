"""Zenoh key expressions of one robot, all under one prefix.

Layout, with ``<p>`` the prefix (default ``pdq``) and ``<r>`` the robot id::

    <p>/<r>/target     Target        client puts, server subscribes
    <p>/<r>/solution   Solution      server puts
    <p>/<r>/error      ErrorReply    server puts, one per rejected Target
    <p>/<r>/status     ServerStatus  server puts periodically
    <p>/<r>/info       RobotInfo     server queryable
    <p>/<r>/solve      Solution      server queryable, query payload is a Target
    <p>/<r>/alive      liveliness token held while the server serves <r>

Robot ids are one key chunk of ``[A-Za-z0-9_-]`` so that they can never contain
Zenoh's separators or wildcards (``/ * $ ? #``) and a subscriber on
``<p>/*/alive`` sees exactly one chunk per robot.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pdqik.proto.errors import InvalidKeyPrefixError, InvalidRobotIdError

DEFAULT_PREFIX = "pdq"
MAX_ROBOT_ID_LENGTH = 64
_CHUNK = r"[A-Za-z0-9_-]+"
_ROBOT_ID_RE = re.compile(_CHUNK)
_PREFIX_RE = re.compile(rf"{_CHUNK}(?:/{_CHUNK})*")
_ALLOWED = "letters A-Z a-z, digits 0-9, '_' and '-'"


def validate_robot_id(robot_id: str) -> str:
    """Checks that ``robot_id`` is usable as one key chunk.

    Args:
        robot_id: The robot id, 1 to MAX_ROBOT_ID_LENGTH characters of
            ``[A-Za-z0-9_-]``.

    Returns:
        ``robot_id`` unchanged.

    Raises:
        InvalidRobotIdError: empty, too long, not a str, or with other characters.
    """
    if not isinstance(robot_id, str):
        raise InvalidRobotIdError(
            f"robot id must be a str, got {type(robot_id).__name__} {robot_id!r}; "
            f"pass the robot's name as text, e.g. 'arm1'"
        )
    if not robot_id or len(robot_id) > MAX_ROBOT_ID_LENGTH:
        raise InvalidRobotIdError(
            f"robot id {robot_id!r} has {len(robot_id)} characters; allowed are 1 to "
            f"{MAX_ROBOT_ID_LENGTH} of {_ALLOWED}; choose a shorter, non-empty id"
        )
    if _ROBOT_ID_RE.fullmatch(robot_id) is None:
        bad = sorted({c for c in robot_id if _ROBOT_ID_RE.fullmatch(c) is None})
        raise InvalidRobotIdError(
            f"robot id {robot_id!r} contains {''.join(bad)!r}; allowed are only "
            f"{_ALLOWED} (no '/', '*', '$', '?', '#', spaces or dots); "
            f"rename the robot, e.g. {re.sub(r'[^A-Za-z0-9_-]', '_', robot_id)!r}"
        )
    return robot_id


def validate_prefix(prefix: str) -> str:
    """Checks that ``prefix`` is one or more plain key chunks joined by '/'.

    Args:
        prefix: Key prefix such as ``"pdq"`` or ``"lab2/pdq"``.

    Returns:
        ``prefix`` unchanged.

    Raises:
        InvalidKeyPrefixError: empty chunks, leading/trailing '/', wildcards or
            other characters.
    """
    if not isinstance(prefix, str) or _PREFIX_RE.fullmatch(prefix) is None:
        raise InvalidKeyPrefixError(
            f"key prefix {prefix!r} is not valid; it must be one or more chunks of "
            f"{_ALLOWED}, joined by single '/' with none at either end "
            f"(e.g. {DEFAULT_PREFIX!r} or 'lab2/{DEFAULT_PREFIX}')"
        )
    return prefix


@dataclass(frozen=True, slots=True)
class RobotKeys:
    """All key expressions of one robot. Build with ``RobotKeys.for_robot``.

    Attributes:
        robot_id: The validated robot id.
        prefix: The validated key prefix.
        target: Key the client puts Target messages on.
        solution: Key the server puts Solution messages on.
        error: Key the server puts ErrorReply messages on.
        status: Key the server puts ServerStatus messages on.
        info: Queryable answering RobotInfo.
        solve: Queryable answering a Target query with a Solution.
        alive: Liveliness token of the server serving this robot.
    """

    robot_id: str
    prefix: str
    target: str
    solution: str
    error: str
    status: str
    info: str
    solve: str
    alive: str

    @classmethod
    def for_robot(cls, robot_id: str, prefix: str = DEFAULT_PREFIX) -> RobotKeys:
        """Builds the keys ``<prefix>/<robot_id>/...``.

        Raises:
            InvalidRobotIdError: see validate_robot_id.
            InvalidKeyPrefixError: see validate_prefix.
        """
        base = f"{validate_prefix(prefix)}/{validate_robot_id(robot_id)}"
        return cls(
            robot_id=robot_id,
            prefix=prefix,
            target=f"{base}/target",
            solution=f"{base}/solution",
            error=f"{base}/error",
            status=f"{base}/status",
            info=f"{base}/info",
            solve=f"{base}/solve",
            alive=f"{base}/alive",
        )


def alive_wildcard(prefix: str = DEFAULT_PREFIX) -> str:
    """Key expression matching every robot's liveliness token (``<p>/*/alive``)."""
    return f"{validate_prefix(prefix)}/*/alive"


def target_wildcard(prefix: str = DEFAULT_PREFIX) -> str:
    """Key expression matching every robot's target key (``<p>/*/target``)."""
    return f"{validate_prefix(prefix)}/*/target"


def robot_id_from_key(key_expr: str, prefix: str = DEFAULT_PREFIX) -> str:
    """Extracts the robot id from a concrete key such as ``pdq/arm1/alive``.

    Args:
        key_expr: A key under ``prefix`` with exactly one chunk after the robot id.
        prefix: The key prefix the key was built with.

    Returns:
        The validated robot id.

    Raises:
        InvalidRobotIdError: the key is not ``<prefix>/<robot>/<leaf>`` or the
            robot chunk is not a valid robot id.
    """
    head = f"{validate_prefix(prefix)}/"
    rest = key_expr[len(head) :] if key_expr.startswith(head) else ""
    robot_id, slash, leaf = rest.partition("/")
    if not slash or not leaf or "/" in leaf:
        raise InvalidRobotIdError(
            f"key {key_expr!r} is not of the form '{head}<robot>/<leaf>'; "
            f"pass a key built by RobotKeys.for_robot(..., prefix={prefix!r})"
        )
    return validate_robot_id(robot_id)
