"""The checks of the options' fields: each raises :class:`~dcji_pin.errors.ProblemError`
naming the field that fails."""

from __future__ import annotations

import math

import numpy as np

from ..errors import ProblemError

__all__ = ["choice", "integers", "nonnegative", "positive"]


def _number(x) -> bool:
    return isinstance(x, (int, float, np.floating, np.integer))


def positive(group, names) -> None:
    """Each of ``names`` a finite number > 0."""
    for name in names:
        x = getattr(group, name)
        if not (_number(x) and math.isfinite(x) and x > 0):
            raise ProblemError(name, x, "must be a finite number > 0")


def nonnegative(group, names) -> None:
    """Each of ``names`` a finite number >= 0."""
    for name in names:
        x = getattr(group, name)
        if not (_number(x) and math.isfinite(x) and x >= 0):
            raise ProblemError(name, x, "must be a finite number >= 0")


def integers(group, lows) -> None:
    """Each (name, low) of ``lows`` an integer >= low."""
    for name, low in lows:
        x = getattr(group, name)
        if isinstance(x, bool) or not (isinstance(x, (int, np.integer)) and x >= low):
            raise ProblemError(name, x, f"must be an integer >= {low}")


def choice(group, name: str, valid: tuple[str, ...]) -> None:
    """The field ``name`` one of ``valid``."""
    if getattr(group, name) not in valid:
        raise ProblemError(name, getattr(group, name), f"must be one of {', '.join(valid)}")
