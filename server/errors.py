"""The server package's exceptions: one root, one subclass per failure."""

from __future__ import annotations


class PdqError(Exception):
    """Root of every error raised by `pdqik.server`."""


class RobotFileError(PdqError):
    """A robot file is missing, unreadable, or holds a value outside its allowed range."""


class InvalidTargetError(PdqError):
    """A target pose is not well formed (NaN/inf, wrong shape, quaternion far from unit norm)."""


class InvalidConfigurationError(PdqError):
    """A configuration (theta/phi per section) has the wrong shape or non-finite values."""


class SolverOptionsError(PdqError):
    """A solver option is outside its allowed range."""


class SolverBuildError(PdqError):
    """Generating or compiling the solver's C code failed."""


class ClockError(PdqError):
    """A loop rate or spin window is outside its allowed range."""


class TelemetryError(PdqError):
    """A telemetry window, histogram range or sample value is outside its allowed range."""


class ServerOptionsError(PdqError):
    """A server setting (rate, deadline, stale time, ...) is outside its allowed range."""


class ServerStartError(PdqError):
    """The server cannot start: robot ids clash, or the transport cannot be opened."""
