"""pdqik's messages as JSON in zenoh-cli (PyPI ``zenoh-cli``), installed with the ``[tools]`` extra
(``pip install '.[tools]'`` in the pdqik checkout).

zenoh-cli finds codecs through the entry points ``zenoh_cli.codecs.decoders`` and
``zenoh_cli.codecs.encoders``; pdqik's are both named ``pdqik``::

    zenoh --config proto/zenoh-client.json5 subscribe -k 'pdq/**' --decoder pdqik --line '{key} {value}'
    zenoh --config proto/zenoh-client.json5 get -s pdq/paper3/info --decoder pdqik
    zenoh --config proto/zenoh-client.json5 get -s pdq/paper3/solve --encoder pdqik --decoder pdqik \\
        -v '{"x_mm": 19.8, "z_mm": 148.5}'
    zenoh --config proto/zenoh-client.json5 put -k pdq/paper3/target --encoder pdqik \\
        -v '{"x_mm": 19.8, "z_mm": 148.5}'

The decoder picks the message by the key's last chunk (KEY_MESSAGES) and writes it on one line in
protobuf's JSON mapping, with the .proto's field names and every field, zeros included. The
encoder reads a Target's fields as JSON and fills in what a person leaves out (TARGET_DEFAULTS):
the protocol version, the robot id of the key, the client id ``zenoh-cli``, a sequence that rises
from one call to the next, and the identity orientation.

zenoh-cli prints a traceback for any exception a codec raises, so the encoder it calls is
``cli_encode``: a value that is not a valid Target ends zenoh-cli with one line on stderr that
names the error and what to write instead, and the usage-error exit status 2, before anything
is sent (with ``--line``, the first such line ends the run; the lines before it were sent).
"""

from __future__ import annotations

import json
import sys
import time

from google.protobuf import json_format
from google.protobuf.message import DecodeError as ProtobufDecodeError
from google.protobuf.message import Message

from pdqik.common.cli import EXIT_USAGE
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_target
from pdqik.proto.errors import DecodeError, ProtocolError
from pdqik.proto.version import PROTOCOL_VERSION

#: The message on each key leaf (``<p>/<r>/<leaf>``).
KEY_MESSAGES: dict[str, type[Message]] = {
    "target": pb.Target,
    "solution": pb.Solution,
    "error": pb.ErrorReply,
    "status": pb.ServerStatus,
    "info": pb.RobotInfo,
    "solve": pb.Solution,
}
#: The client id of the encoder's Targets unless the JSON names one.
CLI_CLIENT_ID = "zenoh-cli"
#: What the encoder fills in when the JSON leaves it out (the robot id comes from the key, the
#: sequence from the wall clock: microseconds since 1970, rising from one call to the next).
TARGET_DEFAULTS = {"protocol_version": PROTOCOL_VERSION, "client_id": CLI_CLIENT_ID, "qw": 1.0}
_TARGET_LEAVES = ("target", "solve")
_QUATERNION = ("qw", "qx", "qy", "qz")


def _leaf(key: object) -> str:
    return str(key).rstrip("/").rsplit("/", 1)[-1]


def decode(key: object, value: bytes) -> str:
    """One line of JSON for the pdqik message ``value`` published or replied on ``key``.

    Raises:
        DecodeError: the key's leaf carries no pdqik message, or the bytes are not that message.
    """
    leaf = _leaf(key)
    message = KEY_MESSAGES.get(leaf)
    if message is None:
        raise DecodeError(
            f"key {str(key)!r} ends in {leaf!r}, which carries no pdqik message; the pdqik decoder "
            f"reads <prefix>/<robot>/{{{','.join(KEY_MESSAGES)}}}"
        )
    try:
        decoded = message.FromString(value)
    except ProtobufDecodeError as exc:
        raise DecodeError(
            f"{len(value)} bytes on {str(key)!r} are not a {message.DESCRIPTOR.full_name}: {exc}; "
            f"use --decoder base64 to see them"
        ) from None
    fields = json_format.MessageToDict(
        decoded,
        preserving_proto_field_name=True,
        always_print_fields_with_no_presence=True,
        unquote_int64_if_possible=True,
    )
    return json.dumps(fields, separators=(",", ":"))


def encode(key: object, value: str) -> bytes:
    """A serialized Target for ``key`` (``<p>/<r>/target`` or ``<p>/<r>/solve``) from JSON text.

    Raises:
        DecodeError: the key takes no Target, or the text is not a JSON object of Target fields.
        pdqik.proto.errors.ProtocolError: the Target is not valid (the subclass names the field).
    """
    parts = str(key).rstrip("/").split("/")
    if len(parts) < 3 or parts[-1] not in _TARGET_LEAVES:
        raise DecodeError(
            f"the pdqik encoder writes Targets: put on <prefix>/<robot>/target or get "
            f"<prefix>/<robot>/solve, not {str(key)!r}"
        )
    try:
        fields = json.loads(value)
        if not isinstance(fields, dict):
            raise TypeError(f"a JSON {type(fields).__name__}")
        target = json_format.ParseDict(_with_defaults(fields, parts[-2]), pb.Target())
    except (ValueError, TypeError, json_format.ParseError) as exc:
        raise DecodeError(
            f"{value!r} is not a Target as JSON ({exc}); write its fields, e.g. "
            f'{{"x_mm": 19.8, "y_mm": 0.0, "z_mm": 148.5}}'
        ) from None
    data = target.SerializeToString()
    decode_target(data, expected_robot_id=parts[-2])  # the server's own checks, said here first
    return data


def cli_encode(key: object, value: str) -> bytes:
    """encode() for zenoh-cli (its ``--encoder pdqik``): an invalid value ends the program with one
    line on stderr, ``zenoh --encoder pdqik: <Error>: <message>``, and exit status 2, no traceback.

    Raises:
        SystemExit: the value is not a valid Target for ``key`` (code EXIT_USAGE).
    """
    try:
        return encode(key, value)
    except ProtocolError as exc:
        print(f"zenoh --encoder pdqik: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        raise SystemExit(EXIT_USAGE) from None


def _with_defaults(fields: dict, robot_id: str) -> dict:
    out = {"robot_id": robot_id, "sequence": time.time_ns() // 1000, **TARGET_DEFAULTS}
    if any(q in fields for q in _QUATERNION):
        del out["qw"]  # a quaternion given is taken whole
    out.update(fields)
    return out
