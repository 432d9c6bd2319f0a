"""Settings of the live Rerun viewer, and the command-line flags that set them.

The server's CLI calls ``add_rerun_arguments(parser)`` and, after parsing,
``viewer_options_from_args(args)``:

    --rerun off | spawn | connect [URL] | serve | save FILE.rrd
    --rerun-memory-limit 2GiB       (serve: the gRPC server's buffer; spawn: the viewer's)
    --rerun-every N                 (send every Nth frame of each robot; default 1 = all)
    --rerun-ring-frames 65536       (the ring between loop and logger, all robots together)
    --rerun-bind 127.0.0.1          (serve/spawn: listen address; loopback unless told)
    --rerun-grpc-port 9876 --rerun-web-port 9090
    --rerun-logger-priority idle    (the logger's CPU priority: idle | low | normal)
"""

from __future__ import annotations

import argparse
import ipaddress
import re
from dataclasses import dataclass
from pathlib import Path

from pdqik.server.viewer.errors import ViewerError

MODES = ("off", "spawn", "connect", "serve", "save")
LOGGER_PRIORITIES = ("idle", "low", "normal")
DEFAULT_CONNECT_URL = "rerun+http://127.0.0.1:9876/proxy"
LOOPBACK = "127.0.0.1"
#: Logger batches per second: a live viewer wants fresh data, a file only wants cheap writes.
LIVE_BATCH_HZ = 10.0
SAVE_BATCH_HZ = 2.0
_MEMORY = re.compile(r"^\d+(\.\d+)?\s*(B|kB|KB|MB|GB|TB|KiB|MiB|GiB|TiB|%)$")
_URL = re.compile(r"^rerun(\+https?)?://[^/\s]+/proxy$")


def _check_int(name: str, value: int, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ViewerError(f"viewer option {name} = {value!r}, allowed an integer in [{low}, {high}]")


def _check_float(name: str, value: float, low: float, high: float) -> None:
    if not isinstance(value, (int, float)) or not low <= value <= high:
        raise ViewerError(f"viewer option {name} = {value!r}, allowed a number in [{low}, {high}]")


@dataclass(frozen=True, slots=True)
class ViewerOptions:
    """What the viewer records, where it sends it and how.

    Attributes:
        mode: "off", "spawn" (a native viewer), "connect" (to ``url``), "serve" (gRPC server
            and web viewer on ``bind``) or "save" (to the .rrd file ``path``).
        url: Viewer to connect to (mode "connect"), rerun+http://HOST:PORT/proxy.
        path: Recording file (mode "save"), ending in .rrd.
        memory_limit: Buffer limit ("2GiB", "50%"): the gRPC server's in "serve", the native
            viewer's in "spawn"; None = Rerun's default (1GiB / 75%).
        every: Send one frame in ``every`` of each robot (1 = every frame), 1..1_000_000.
        bind: Listen address of the gRPC and web servers ("serve") and of a spawned viewer.
        grpc_port: gRPC port ("serve", "spawn"), 1..65535.
        web_port: Web viewer HTTP port ("serve"), 1..65535.
        ring_frames: Frames the shared-memory ring holds, all robots together (65536 = 65 s
            of one robot at 1 kHz: a logger held off the CPU, or a file writer stalled, for
            less than that loses nothing; 20 MB for a 3-section robot, touched at start).
        batch_hz: How often the logger sends a batch, Hz; None = SAVE_BATCH_HZ for "save"
            and LIVE_BATCH_HZ for the live modes (see ``batch_rate_hz``).
        samples_per_section: Segments drawn per section arc.
        trail_frames: Achieved tip positions kept in the tip trail.
        startup_timeout_s: How long ``Viewer.start`` waits for the logger to be ready, s.
        application_id: Rerun application id (the viewer keeps one blueprint per id).
        logger_priority: CPU priority of the logger process once ready (the viewers it
            starts keep normal priority; docs/viewer.md): "idle"
            (SCHED_IDLE, only CPU time nothing else wants; "low" where refused), "low"
            (nice 19) or "normal". Measured on the 2-vCPU machine with pdq-bench loop
            --compare-rerun at 1 kHz: a normal-priority logger doubled the loop's tick
            lateness p99 and raised the client's round-trip p99 from 0.4-0.5 ms to 2.3-2.4 ms;
            under SCHED_IDLE both stayed within the run-to-run noise and no frame was
            dropped. A logger starved by a fully loaded machine drops frames (counted).
    """

    mode: str = "off"
    url: str = DEFAULT_CONNECT_URL
    path: Path | None = None
    memory_limit: str | None = None
    every: int = 1
    bind: str = LOOPBACK
    grpc_port: int = 9876
    web_port: int = 9090
    ring_frames: int = 65536
    batch_hz: float | None = None
    samples_per_section: int = 16
    trail_frames: int = 1000
    startup_timeout_s: float = 60.0
    application_id: str = "pdqik"
    logger_priority: str = "idle"

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ViewerError(f"viewer mode {self.mode!r} is not one of {', '.join(MODES)}")
        if self.logger_priority not in LOGGER_PRIORITIES:
            raise ViewerError(
                f"viewer logger priority {self.logger_priority!r} is not one of "
                f"{', '.join(LOGGER_PRIORITIES)}"
            )
        if self.mode == "save" and (self.path is None or Path(self.path).suffix != ".rrd"):
            raise ViewerError(
                f"viewer mode save needs a file ending in .rrd, got {self.path!r}; "
                "pass e.g. --rerun save out/run.rrd"
            )
        if self.mode == "connect" and not _URL.match(self.url):
            raise ViewerError(
                f"viewer URL {self.url!r} is not of the form "
                f"rerun+http://HOST:PORT/proxy (e.g. {DEFAULT_CONNECT_URL})"
            )
        if self.memory_limit is not None and not _MEMORY.match(self.memory_limit):
            raise ViewerError(
                f"viewer memory limit {self.memory_limit!r} is not a size such as 512MB, 2GiB or 50%"
            )
        try:
            ipaddress.ip_address(self.bind)
        except ValueError:
            raise ViewerError(
                f"viewer bind address {self.bind!r} is not an IP address; pass "
                f"{LOOPBACK} (this host only) or 0.0.0.0 (every interface)"
            ) from None
        _check_int("every", self.every, 1, 1_000_000)
        _check_int("grpc_port", self.grpc_port, 1, 65535)
        _check_int("web_port", self.web_port, 1, 65535)
        _check_int("ring_frames", self.ring_frames, 2, 1 << 22)
        _check_int("samples_per_section", self.samples_per_section, 1, 256)
        _check_int("trail_frames", self.trail_frames, 2, 1_000_000)
        if self.batch_hz is not None:
            _check_float("batch_hz", self.batch_hz, 0.5, 1000.0)
        _check_float("startup_timeout_s", self.startup_timeout_s, 0.1, 600.0)

    @property
    def batch_rate_hz(self) -> float:
        """The logger's batch rate, Hz: ``batch_hz``, or by mode when None. A file has no one
        watching, so "save" sends 500-frame batches (at 1 kHz): the logger's cost per frame
        falls with the batch size (2-vCPU machine: 57 us of step() per frame in 50-frame
        batches, 16 us in 500-frame batches), and the loop's late ticks with it."""
        if self.batch_hz is not None:
            return self.batch_hz
        return SAVE_BATCH_HZ if self.mode == "save" else LIVE_BATCH_HZ

    @property
    def enabled(self) -> bool:
        """False in mode "off" (nothing is started, recording is a no-op)."""
        return self.mode != "off"

    @property
    def connect_host(self) -> str:
        """The address a local client uses to reach what binds ``bind``."""
        return LOOPBACK if ipaddress.ip_address(self.bind).is_unspecified else self.bind

    @property
    def grpc_url(self) -> str:
        """The gRPC proxy URL of mode "serve" (or of the spawned viewer)."""
        return f"rerun+http://{self.connect_host}:{self.grpc_port}/proxy"

    @property
    def web_url(self) -> str:
        """The page to open in a browser in mode "serve"."""
        from urllib.parse import quote

        return f"http://{self.connect_host}:{self.web_port}/?url={quote(self.grpc_url, safe='')}"


class _RerunModeAction(argparse.Action):
    """Parses ``--rerun MODE [ARG]`` into (mode, arg or None)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        mode, rest = values[0], values[1:]
        if mode not in MODES:
            raise argparse.ArgumentError(self, f"mode {mode!r} is not one of {', '.join(MODES)}")
        takes = {"connect": (0, 1), "save": (1, 1)}.get(mode, (0, 0))
        if not takes[0] <= len(rest) <= takes[1]:
            usage = {"connect": "connect [URL]", "save": "save FILE.rrd"}.get(mode, mode)
            raise argparse.ArgumentError(self, f"{' '.join(values)!r}: use --rerun {usage}")
        setattr(namespace, self.dest, (mode, rest[0] if rest else None))


def add_rerun_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds the viewer's flags (--rerun, --rerun-memory-limit, --rerun-every, ...) to ``parser``."""
    d = ViewerOptions()
    g = parser.add_argument_group("live viewer (Rerun)")
    g.add_argument(
        "--rerun",
        nargs="+",
        action=_RerunModeAction,
        default=("off", None),
        metavar="MODE",
        help="off | spawn | connect [URL] | serve | save FILE.rrd (default off)",
    )
    g.add_argument(
        "--rerun-memory-limit",
        default=None,
        metavar="SIZE",
        help="buffer limit, e.g. 2GiB or 50%% (serve: gRPC server; spawn: viewer)",
    )
    g.add_argument(
        "--rerun-every",
        type=int,
        default=d.every,
        metavar="N",
        help="send every Nth frame of each robot (default %(default)s: all)",
    )
    g.add_argument(
        "--rerun-ring-frames",
        type=int,
        default=d.ring_frames,
        metavar="N",
        help="frames the shared-memory ring between the loop and the logger holds, "
        "all robots together (default %(default)s: 65 s of one robot at 1 kHz); a "
        "full ring drops frames and counts them, the loop never waits",
    )
    g.add_argument(
        "--rerun-batch-hz",
        type=float,
        default=d.batch_hz,
        metavar="HZ",
        help=f"how often the logger sends what the ring holds, Hz (default "
        f"{SAVE_BATCH_HZ:g} for save, {LIVE_BATCH_HZ:g} for the live modes); fewer, "
        "larger batches cost the logger less CPU per frame",
    )
    g.add_argument(
        "--rerun-bind",
        default=d.bind,
        metavar="IP",
        help="listen address for serve/spawn (default %(default)s: this host only; "
        "0.0.0.0 exposes the stream to the network)",
    )
    g.add_argument(
        "--rerun-grpc-port",
        type=int,
        default=d.grpc_port,
        metavar="PORT",
        help="gRPC port for serve/spawn (default %(default)s)",
    )
    g.add_argument(
        "--rerun-web-port",
        type=int,
        default=d.web_port,
        metavar="PORT",
        help="web viewer port for serve (default %(default)s)",
    )
    g.add_argument(
        "--rerun-logger-priority",
        choices=LOGGER_PRIORITIES,
        default=d.logger_priority,
        help="CPU priority of the logger process: idle (SCHED_IDLE), low (nice 19) "
        "or normal (default %(default)s: the loop and its clients come first; on a "
        "fully loaded machine the logger may then drop frames, counted)",
    )


def viewer_options_from_args(args: argparse.Namespace) -> ViewerOptions:
    """The ViewerOptions of parsed flags.

    Raises:
        ViewerError: a flag's value is out of range.
    """
    mode, arg = args.rerun
    extra: dict = {}
    if mode == "connect" and arg:
        extra["url"] = arg
    if mode == "save":
        extra["path"] = Path(arg)
    return ViewerOptions(
        mode=mode,
        memory_limit=args.rerun_memory_limit,
        every=args.rerun_every,
        bind=args.rerun_bind,
        grpc_port=args.rerun_grpc_port,
        web_port=args.rerun_web_port,
        logger_priority=args.rerun_logger_priority,
        ring_frames=args.rerun_ring_frames,
        batch_hz=args.rerun_batch_hz,
        **extra,
    )
