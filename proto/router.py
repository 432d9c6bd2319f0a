"""`pdq-router`: a Zenoh router for a deployment beyond one process pair.

    pdq-router [--listen tcp/127.0.0.1:7447] [--zenoh-config FILE.json5]

Servers and clients then run in client mode and connect to it (``--mode client --connect
ENDPOINT``): each reaches every other through the router, which forwards targets, solutions,
status, queries and liveliness, and enforces the access rules of its configuration (README,
"Secure deployment"). It is one Zenoh session in router mode, configured by the same helper
and flags as every other program (multicast scouting off, loopback unless told otherwise);
Eclipse's own router ``zenohd`` (``cargo install zenohd --locked``) takes the same JSON5 file.
It prints one line when it routes, runs until SIGINT or SIGTERM, then closes and exits 0.
A session that loses the router (router killed or restarted) reconnects by itself: it retries
50 ms after the loss, then at most every 250 ms (Zenoh's connect/retry, set in pdqik's own
configuration files; a --zenoh-config file of your own may set its own).

It imports only zenoh and the contract's transport helper, so a client-only install has it.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading

from pdqik.common.cli import EXIT_FAILURE, EXIT_OK, add_standard_arguments, configure_logging
from pdqik.proto.errors import ProtocolError
from pdqik.proto.transport import (
    TransportOptions,
    add_zenoh_arguments,
    open_session,
    options_from_args,
    zenoh_config,
)
from pdqik.proto.zenoh_logging import init_zenoh_logging

PROGRAM = "pdq-router"
_log = logging.getLogger("pdqik.router")

ROUTER_MODE = "router"
#: Zenoh holds a session's open for ``scouting/delay`` (500 ms by default) to meet peers first;
#: a router is the one the others connect to, so it says it routes at once (unless its
#: configuration file sets a delay of its own). Measured: open 502 ms -> 2 ms.
ROUTER_SCOUTING_DELAY_MS = 0
_SCOUTING_DELAY_KEY = "scouting/delay"
#: Printed once the router's session is open: what scripts and tests wait for.
READY_LINE = "pdq-router: routing"


def build_parser() -> argparse.ArgumentParser:
    """The command line of pdq-router."""
    p = argparse.ArgumentParser(
        prog=PROGRAM, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_standard_arguments(p)
    add_zenoh_arguments(p)
    return p


def router_options(args: argparse.Namespace) -> TransportOptions:
    """The router's transport options: router mode (the only one it runs in), listening on
    --listen, else the file's endpoints, else transport.DEFAULT_ENDPOINT.

    Raises:
        ProtocolError: an invalid endpoint.
    """
    options = options_from_args(args, role="server")
    return TransportOptions(
        role="server",
        config_file=options.config_file,
        mode=ROUTER_MODE,
        listen=options.listen,
        connect=options.connect,
        multicast_scouting=options.multicast_scouting,
    )


def run(options: TransportOptions, stop: threading.Event) -> None:
    """Opens the router's session, reports it, and holds it until ``stop`` is set.

    Raises:
        ProtocolError: the configuration is invalid or the session cannot open.
    """
    config = zenoh_config(options)
    if json.loads(config.get_json(_SCOUTING_DELAY_KEY)) is None:
        config.insert_json5(_SCOUTING_DELAY_KEY, json.dumps(ROUTER_SCOUTING_DELAY_MS))
    listen = json.loads(config.get_json("listen/endpoints"))
    with open_session(config, describe=listen) as session:
        print(f"{READY_LINE} on {', '.join(listen)} as {session.zid()}; Ctrl-C stops", flush=True)
        while not stop.wait(0.5):
            pass


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-router`; returns the process exit code (pdqik.common.cli)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.log_level, PROGRAM)
    init_zenoh_logging()
    if args.mode not in (None, ROUTER_MODE):
        parser.error(f"--mode {args.mode}: pdq-router runs in router mode only (leave --mode out)")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        run(router_options(args), stop)
    except ProtocolError as exc:
        _log.error("%s", exc)
        return EXIT_FAILURE
    print("pdq-router: stopped", flush=True)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
