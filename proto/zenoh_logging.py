"""Zenoh's own log, switched on from the environment as Zenoh's programs do.

Zenoh logs through Rust's ``tracing``, filtered by the ``RUST_LOG`` environment variable
(``RUST_LOG=debug``, ``RUST_LOG=zenoh::net=trace``, ...) and written to stdout, not through
Python's logging. Without a call to ``zenoh.init_log_from_env_or`` it writes nothing at all, not
even its errors; every pdqik program makes that call once, before it opens a session, with the
fallback Zenoh's own examples use: errors only.
"""

from __future__ import annotations

import zenoh

#: The level of Zenoh's log lines when RUST_LOG is not set.
ZENOH_LOG_FALLBACK = "error"


def init_zenoh_logging() -> None:
    """Switches Zenoh's log on: RUST_LOG's filter, else errors only. Later calls change nothing."""
    zenoh.init_log_from_env_or(ZENOH_LOG_FALLBACK)
