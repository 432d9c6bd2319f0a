"""What a DelayLink (delay_link.py) does to the traffic: its shape (delay, jitter, cuts, buffers),
the directions of a forwarded connection, the loopback endpoints it may forward to, and the
command-line flags that ask for one (pdq-bench link, pdq-bench loop, pdq-loadtest).

Standard library only: a client-only install has it.
"""

from __future__ import annotations

import argparse
import enum
import math
import re
from dataclasses import dataclass

from pdqik.common.errors import CommonError

#: Bytes a direction holds back for their delay at most; beyond it the reader stops reading (the
#: sender then feels TCP's own back-pressure, as on a slow link).
DEFAULT_MAX_PENDING_BYTES = 4 << 20
_ENDPOINT = re.compile(r"^(?P<proto>tcp|tls)/(?P<host>[^:/\[\]]+):(?P<port>\d{1,5})$")
_LOOPBACK_HOSTS = re.compile(r"^(127\.\d{1,3}\.\d{1,3}\.\d{1,3}|localhost)$")


class LinkError(CommonError):
    """A link's shape is out of range, or its target is not a loopback TCP/TLS endpoint."""


class Direction(enum.Enum):
    """One direction of a forwarded connection."""

    UP = "up"  # from the side that connected to the link, to the target
    DOWN = "down"  # from the target back to the side that connected


@dataclass(frozen=True)
class LinkShape:
    """What the link does to the traffic.

    Attributes:
        delay_ms: One-way delay of every chunk, each direction, ms (>= 0).
        jitter_ms: Each chunk's delay is drawn uniformly in delay ± jitter, ms (0 <= J <= D).
        seed: Seed of the delay draws (None: a random one).
        cut_every_s: Close every connection this often, s (None: never; > 0).
        receive_buffer_bytes: SO_RCVBUF of both sockets of every connection, bytes (None: the
            kernel's): small values make a stalled direction back up at once.
        segment_bytes: TCP_MAXSEG of the link's sockets, bytes (None: loopback's ~64 KiB): e.g.
            1448, Ethernet's, so that the kernel's send buffers are sized as on a real network
            (Linux sizes them from the segment size: on loopback a stalled peer's sender holds
            ~1.3 MB in its kernel before its program feels it).
        max_pending_bytes: Bytes each direction of a connection holds back at most (> 0).
    """

    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    seed: int | None = None
    cut_every_s: float | None = None
    receive_buffer_bytes: int | None = None
    segment_bytes: int | None = None
    max_pending_bytes: int = DEFAULT_MAX_PENDING_BYTES

    def __post_init__(self) -> None:
        d, j = self.delay_ms, self.jitter_ms
        if not (math.isfinite(d) and math.isfinite(j) and d >= 0.0 and 0.0 <= j <= d):
            raise LinkError(
                f"delay {d!r} ms, jitter {j!r} ms: need finite values with 0 <= jitter <= delay, "
                f"e.g. delay_ms=10, jitter_ms=2"
            )
        if self.cut_every_s is not None and not self.cut_every_s > 0.0:
            raise LinkError(f"cut_every_s = {self.cut_every_s!r}: allowed > 0 s, or None for never")
        if self.receive_buffer_bytes is not None and not self.receive_buffer_bytes > 0:
            raise LinkError(f"receive_buffer_bytes = {self.receive_buffer_bytes!r}: allowed > 0, or None")
        if self.segment_bytes is not None and not 88 <= self.segment_bytes <= 65495:
            raise LinkError(f"segment_bytes = {self.segment_bytes!r}: allowed 88..65495, or None")
        if not self.max_pending_bytes > 0:
            raise LinkError(f"max_pending_bytes = {self.max_pending_bytes!r}: allowed > 0")

    def describe(self) -> str:
        """E.g. "10 ms ± 2 ms one way"."""
        return f"{self.delay_ms:g} ms ± {self.jitter_ms:g} ms one way"


def loopback_address(endpoint: str) -> tuple[str, str, int]:
    """(protocol, host, port) of a loopback endpoint such as "tcp/127.0.0.1:7447".

    Raises:
        LinkError: not tcp/ or tls/ with a loopback host (127.x.x.x, localhost) and a port.
    """
    found = _ENDPOINT.match(endpoint)
    port = int(found["port"]) if found else 0
    if found is None or not _LOOPBACK_HOSTS.match(found["host"]) or not 0 < port < 65536:
        raise LinkError(
            f"endpoint {endpoint!r}: a link forwards only to a loopback TCP or TLS endpoint, "
            f"e.g. tcp/127.0.0.1:7447"
        )
    return found["proto"], found["host"], port


def add_link_arguments(
    parser: argparse.ArgumentParser, prefix: str = "link-", required: bool = False
) -> None:
    """Adds ``--<prefix>delay-ms``, ``--<prefix>jitter-ms``, ``--<prefix>seed`` and
    ``--<prefix>cut-every-s``: a DelayLink between the program's clients and the server.

    Args:
        parser: The program's parser.
        prefix: "link-" in programs where the link is an option (pdq-bench loop, pdq-loadtest),
            "" where it is the subject (pdq-bench link).
        required: The delay must be given (else without it there is no link).
    """
    group = parser.add_argument_group("link", "a delaying TCP forwarder between the clients and the server")
    when = "" if required else "; with it, the clients connect through a forwarder (default: no forwarder)"
    group.add_argument(
        f"--{prefix}delay-ms",
        type=float,
        required=required,
        default=None,
        metavar="D",
        help=f"one-way delay of the link, each direction, ms{when}",
    )
    group.add_argument(
        f"--{prefix}jitter-ms",
        type=float,
        default=0.0,
        metavar="J",
        help="each chunk's delay is drawn uniformly in D ± J (order kept), ms (default 0)",
    )
    group.add_argument(
        f"--{prefix}seed", type=int, default=None, help="seed of the delay draws (default: random)"
    )
    group.add_argument(
        f"--{prefix}cut-every-s",
        type=float,
        default=None,
        metavar="S",
        help="lose the connection (close both sides) this often, s (default: never)",
    )


def link_shape_from_args(args: argparse.Namespace, prefix: str = "link-") -> LinkShape | None:
    """The LinkShape of add_link_arguments' flags, or None when no delay was given.

    Raises:
        LinkError: a value out of range, or link flags without the delay.
    """
    key = prefix.replace("-", "_")
    delay, jitter = getattr(args, f"{key}delay_ms"), getattr(args, f"{key}jitter_ms")
    seed, cut = getattr(args, f"{key}seed"), getattr(args, f"{key}cut_every_s")
    if delay is None:
        if jitter or seed is not None or cut is not None:
            raise LinkError(
                f"--{prefix}jitter-ms, --{prefix}seed and --{prefix}cut-every-s need --{prefix}delay-ms"
            )
        return None
    return LinkShape(delay_ms=delay, jitter_ms=jitter, seed=seed, cut_every_s=cut)
