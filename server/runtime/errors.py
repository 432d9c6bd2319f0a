"""The runtime's exceptions, under the server package's root `ServerError`."""

from __future__ import annotations

from pdqik.server.core.errors import ServerError


class TelemetryError(ServerError):
    """A telemetry window, histogram range or sample value is outside its allowed range."""


class ServerOptionsError(ServerError):
    """A server setting (rate, deadline, stale time, ...) is outside its allowed range."""


class ServerStartError(ServerError):
    """The server cannot start: robot ids clash, or the transport cannot be opened."""
