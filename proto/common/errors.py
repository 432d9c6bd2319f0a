"""The common helpers' exceptions: one root, one subclass per failure."""

from __future__ import annotations


class CommonError(Exception):
    """Root of every error raised by `pdqik.common`."""


class ClockError(CommonError):
    """A loop rate or spin window is outside its allowed range."""


class PathError(CommonError, ValueError):
    """A target path parameter is outside its allowed range (also a ValueError)."""


class StatisticsError(CommonError, ValueError):
    """Samples or histograms that cannot be summarised (also a ValueError)."""


class ConfigFileError(CommonError):
    """A program's config file is unreadable, or holds an unknown key or a value not allowed."""


class PollError(CommonError, ValueError):
    """A bounded wait's timeout or interval is outside its allowed range (also a ValueError)."""
