"""Typed fields of a parsed TOML or JSON object, with errors that name the file and the key.

One reader serves every file the project reads: model files (:mod:`dcji_pin.spec`, raising
:class:`~dcji_pin.errors.ModelFileError`) and result folders (:mod:`dcji_pin.planning.result`,
raising :class:`~dcji_pin.errors.ResultError`). A key is dotted from its table
(``problem.basis.harmonics``, ``history[3].lam``); numbers may be written as small
expressions of π (:func:`parse_number`), and JSON's ``null`` reads as nan where a
non-finite number is allowed.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .errors import DcjiError

__all__ = ["FieldReader", "parse_number"]

_NUM = r"[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?"
_EXPR = re.compile(rf"^\s*([-+])?\s*(?:({_NUM})\s*\*?\s*)?(pi)?\s*(?:/\s*({_NUM}))?\s*$")


def parse_number(value: Any, where: str = "value") -> float:
    """A float from a number or a small expression of π ("pi", "-pi/2", "2*pi", "0.5").

    Raises:
        ValueError: not a number or such an expression.
    """
    if isinstance(value, bool):
        raise ValueError(f"{where}: expected a number, got a boolean")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        match = _EXPR.match(value)
        if match and (match.group(2) or match.group(3)):
            sign, coef, pi, den = match.groups()
            x = float(coef) if coef else 1.0
            if pi:
                x *= math.pi
            if den:
                x /= float(den)
            return -x if sign == "-" else x
    raise ValueError(f"{where}: expected a number or an expression like 'pi/2', got {value!r}")


def _kind_names(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(k.__name__ for k in kinds)


class FieldReader:
    """Reads typed fields of one file's parsed object.

    Args:
        path: the file the object was read from.
        error: makes the exception for a (key, reason) pair.

    Every method takes ``data`` (the table), ``key`` (the table's dotted name, "" at the top)
    and ``name`` (the field in it), and raises ``error(key.name, reason)`` on a bad field.
    """

    def __init__(self, path: str | Path, error: Callable[[str, str], DcjiError]):
        self.path = path
        self._error = error

    def fail(self, key: str, reason: str) -> DcjiError:
        """The exception for ``key`` (to be raised by the caller)."""
        return self._error(key, reason)

    @staticmethod
    def where(key: str, name: str | int) -> str:
        """The dotted key of ``name`` in the table ``key`` (``a.b``, ``a[2]``)."""
        if isinstance(name, int):
            return f"{key}[{name}]"
        return f"{key}.{name}" if key else name

    def table(self, data: Any, key: str, allowed: set[str],
              required: set[str] = frozenset()) -> dict:
        """``data`` itself, checked to be a table with only ``allowed`` and all ``required`` keys."""
        if not isinstance(data, dict):
            raise self.fail(key, f"expected a table, got {type(data).__name__}")
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise self.fail(key, f"unknown key(s) {', '.join(unknown)}; allowed: "
                                 f"{', '.join(sorted(allowed))}")
        missing = sorted(required - set(data))
        if missing:
            raise self.fail(key, f"missing required key(s) {', '.join(missing)}")
        return data

    def _present(self, data: dict, key: str, name: str, required: bool) -> bool:
        if name in data:
            return True
        if required:
            raise self.fail(self.where(key, name), "is missing")
        return False

    def typed(self, data: dict, key: str, name: str, kind: type | tuple[type, ...],
              default=None, required: bool = False):
        """The field, of type ``kind`` (a bool is not an int), or ``default`` when absent."""
        if not self._present(data, key, name, required):
            return default
        value = data[name]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
            raise self.fail(self.where(key, name), f"expected {_kind_names(kind)}, got "
                                                   f"{type(value).__name__} {value!r}")
        return value

    def number(self, data: dict, key: str, name: str, default=None, required: bool = False,
               finite: bool = True) -> float | None:
        """The field as a float (:func:`parse_number`; ``null`` is nan unless ``finite``)."""
        if not self._present(data, key, name, required):
            return default
        value = data[name]
        where = self.where(key, name)
        if value is None and not finite:
            return float("nan")
        try:
            x = parse_number(value, str(name))
        except ValueError as exc:
            raise self.fail(where, str(exc)) from None
        if finite and not math.isfinite(x):
            raise self.fail(where, f"must be finite, got {x}")
        return x

    def vector(self, data: dict, key: str, name: str, size: int | None = None,
               required: bool = True) -> np.ndarray | None:
        """The field as a finite float vector (``size`` values when given)."""
        value = self.typed(data, key, name, list, None, required)
        if value is None:
            return None
        where = self.where(key, name)
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise self.fail(where, "expected a list of numbers")
        x = np.array(value, dtype=float)
        if size is not None and x.shape != (size,):
            raise self.fail(where, f"expected {size} values, got {x.size}")
        if not np.all(np.isfinite(x)):
            raise self.fail(where, "must be finite")
        return x

    def strings(self, data: dict, key: str, name: str, required: bool = True) -> list[str] | None:
        """The field as a list of strings."""
        value = self.typed(data, key, name, list, None, required)
        if value is not None and not all(isinstance(v, str) for v in value):
            raise self.fail(self.where(key, name), "expected a list of strings")
        return None if value is None else list(value)

    def choice(self, data: dict, key: str, name: str, options: tuple[str, ...], default=None):
        """The field, one of ``options``, or ``default`` when absent."""
        value = self.typed(data, key, name, str, default)
        if value is not None and value not in options:
            raise self.fail(self.where(key, name),
                            f"must be one of {', '.join(options)}, got {value!r}")
        return value
