"""The optional parts of the distribution (pyproject's extras) a program needs, checked at its start.

A client-only install (``pip install .``) has every console script, ``pdq-server`` and
``pdq-bench`` among them, but not casadi: those two check for it before they do anything, so that
the user reads one line naming the extra to install instead of a traceback from deep inside the
solver's code generation.

    require_extra("pdq-server", "server", "casadi")   # raises MissingExtraError when absent
"""

from __future__ import annotations

import importlib.util

from pdqik.common.errors import CommonError


class MissingExtraError(CommonError):
    """A program needs a package of an extra that is not installed."""


def missing_modules(*modules: str) -> list[str]:
    """The top-level modules of ``modules`` that cannot be imported (found without importing them)."""
    missing = []
    for name in modules:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):  # a parent that fails to import, or a broken sys.modules entry
            found = False
        if not found:
            missing.append(name)
    return missing


def require_extra(program: str, extra: str, *modules: str) -> None:
    """Raises MissingExtraError unless every one of ``modules`` can be imported.

    Args:
        program: The program's name, e.g. "pdq-server".
        extra: The extra of pyproject.toml that installs the modules, e.g. "server".
        modules: Top-level module names, e.g. "casadi".

    Raises:
        MissingExtraError: one of them is not installed (the message says what to install).
    """
    missing = missing_modules(*modules)
    if missing:
        raise MissingExtraError(
            f"{program} needs {', '.join(missing)}, which this install of pdqik leaves out; install "
            f"the {extra!r} extra: pip install '.[{extra}]' in the pdqik checkout"
        )
