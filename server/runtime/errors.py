"""The runtime's exceptions, under the server package's root `ServerError`."""

from __future__ import annotations

from pdqik.server.core.errors import ServerError


class TelemetryError(ServerError):
    """A telemetry window, histogram range or sample value is outside its allowed range."""


class ServerOptionsError(ServerError):
    """A server setting (rate, deadline, stale time, ...) is outside its allowed range."""


class ServerStartError(ServerError):
    """The server cannot start: robot ids clash, or the transport cannot be opened."""


class WireCodecError(ServerError):
    """The compiled wire codec was asked to write what it cannot (a client id over 64 bytes)."""


class RobotAlreadyServedError(ServerStartError):
    """Another server already holds the robot's liveliness token: one server per robot."""
