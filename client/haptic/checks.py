"""Range checks for the haptic settings: each failure is a ClientOptionsError that names the
setting, its value, the allowed range and what to do."""

from __future__ import annotations

import math

from pdqik.client.errors import ClientOptionsError


def check_range(name: str, value: object, low: float, high: float, unit: str, hint: str = "") -> float:
    """``value`` as a float when it is a finite number in [low, high], else a named error.

    Args:
        name: The setting's name (with its unit, e.g. ``wall_stiffness_n_per_mm``).
        value: What was given.
        low: Smallest allowed value.
        high: Largest allowed value (math.inf: no upper bound).
        unit: The unit, for the message ("N/mm", "s").
        hint: What to do, appended to the message.
    """
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not low <= value <= high:  # type: ignore[operator]
        top = "" if high == math.inf else f" to {high:g}"
        tail = f"; {hint}" if hint else ""
        raise ClientOptionsError(f"{name} = {value!r}, allowed {low:g}{top} {unit}{tail}")
    return float(value)  # type: ignore[arg-type]


def check_positive(name: str, value: object, unit: str, hint: str = "") -> float:
    """``value`` when it is a finite number > 0, else a named error."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not value > 0.0:  # type: ignore[operator]
        tail = f"; {hint}" if hint else ""
        raise ClientOptionsError(f"{name} = {value!r}, allowed a finite number > 0 {unit}{tail}")
    return float(value)  # type: ignore[arg-type]
