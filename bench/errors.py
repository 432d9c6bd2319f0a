"""The benchmarks' exceptions: one root, one subclass per failure."""

from __future__ import annotations


class BenchError(Exception):
    """Root of every error raised by `pdqik.bench`."""


class BenchOptionsError(BenchError):
    """A benchmark flag is outside its allowed range."""


class MetricsError(BenchError, ValueError):
    """Inputs of an evaluation metric have the wrong shape or non-finite values."""


class EvaluationError(BenchError):
    """An evaluation run was asked for something it cannot do."""


class PlotError(BenchError):
    """A plot cannot be drawn from the data given."""


class DensityError(BenchError):
    """The feasible-solution map was asked for something it cannot do."""


class PublishError(BenchError):
    """A run folder cannot be published: not a full run, not committed, or files missing."""
