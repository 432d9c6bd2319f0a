"""The server package's exceptions: one root (`ServerError`) for `pdqik.server`, one subclass
per failure. The solver core's live here; the runtime and the viewer add theirs in their own
``errors`` modules, under the same root."""

from __future__ import annotations


class ServerError(Exception):
    """Root of every error raised by `pdqik.server` (core, runtime and viewer)."""


class RobotFileError(ServerError):
    """A robot file is missing, unreadable, or holds a value outside its allowed range."""


class InvalidPoseError(ServerError):
    """A target pose given to the solver is not well formed (NaN/inf, wrong shape, quaternion
    far from unit norm). The wire has its own: `pdqik.proto.errors.InvalidTargetError`."""


class InvalidConfigurationError(ServerError):
    """A configuration (theta/phi per section) has the wrong shape or non-finite values."""


class SolverOptionsError(ServerError):
    """A solver option is outside its allowed range."""


class SolverBuildError(ServerError):
    """Generating or compiling the solver's C code failed."""
