"""A planning problem: drive a system from c0 to the output y_d over [0, T] (validated once)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .basis import Basis, make_basis
from .errors import ProblemError
from .spec import BasisSpec, bundled_models
from .system import System

__all__ = ["Problem", "model_reference"]


@dataclass
class Problem:
    """A planning problem: drive ``system`` from c0 to the output y_d over [0, T].

    Attributes:
        system: the driftless system.
        goal: y_d, (r,).
        basis: the control basis (m × s).
        c0: initial named coordinates (nv,).
        lam0: initial λ (s,).
        model: a name for reports (the model file).
    """

    system: System
    goal: np.ndarray
    basis: Basis
    c0: np.ndarray
    lam0: np.ndarray
    model: str = ""

    @classmethod
    def from_system(cls, system: System, goal=None, T: float | None = None,
                    harmonics: int | None = None, family: str | None = None,
                    normalized: bool | None = None, c0: dict | np.ndarray | None = None,
                    lam0=None) -> Problem:
        """The model file's default problem, with any field overridden.

        Args:
            system: the system (its model file's ``[problem]`` gives the defaults).
            goal: y_d (r,) in the output's units.
            T: the horizon [s].
            harmonics, family, normalized: the basis (see :func:`dcji_pin.basis.make_basis`).
            c0: the initial named coordinates, as {name: value} (missing names are 0) or
                (nv,) values in :attr:`RobotModel.coordinate_names
                <dcji_pin.model.RobotModel.coordinate_names>` order (not a Pinocchio q).
            lam0: the initial λ (s,), or "zero".

        Raises:
            ProblemError: a wrong dimension, a non-finite value, T <= 0, s < r, ...
        """
        spec = system.spec.problem if system.spec is not None else None
        if spec is None and (goal is None or T is None):
            raise ProblemError("goal", goal, "the system has no default problem: give goal and T")
        goal = _floats("goal", spec.goal if goal is None else goal)
        if goal.shape != (system.r,):
            names = ", ".join(system.output_map.names)
            raise ProblemError("goal", goal.tolist(),
                               f"expected {system.r} values ({names})")
        if not np.all(np.isfinite(goal)):
            raise ProblemError("goal", goal.tolist(), "must be finite (no NaN or inf)")
        T = _floats("T", spec.T if T is None else T)
        if T.shape != () or not (math.isfinite(T) and T > 0):
            raise ProblemError("T", T.tolist(), "the horizon must be a finite number > 0")
        bspec = (spec.basis if spec is not None else None) or BasisSpec()
        T = float(T)
        if harmonics is not None and (isinstance(harmonics, bool)
                                      or not isinstance(harmonics, (int, np.integer))):
            raise ProblemError("harmonics", harmonics, "must be an integer >= 0")
        bspec = BasisSpec(family or bspec.family,
                          bspec.harmonics if harmonics is None else int(harmonics),
                          bspec.normalized if normalized is None else bool(normalized))
        basis = make_basis(bspec, T, system.m)
        if basis.s < system.r:
            raise ProblemError("basis", basis.s, f"s = {basis.s} < r = {system.r}: the basis is "
                                                 f"too small for the output")
        if c0 is None:
            c0 = system.c0()
        elif isinstance(c0, dict):
            try:
                c0 = system.robot.coordinates_from_dict(c0)
            except (TypeError, ValueError):
                raise ProblemError("q0", c0, "expected numbers") from None
        else:
            c0 = _floats("q0", c0)
        if c0.shape != (system.nv,):
            raise ProblemError("q0", np.asarray(c0).tolist(),
                               f"expected {system.nv} coordinates "
                               f"({', '.join(system.robot.coordinate_names)})")
        if not np.all(np.isfinite(c0)):
            raise ProblemError("q0", c0.tolist(), "must be finite (no NaN or inf)")
        if lam0 is None:
            lam0 = spec.lam0 if spec is not None else "zero"
        if isinstance(lam0, str):
            if lam0 != "zero":
                raise ProblemError("lam0", lam0, "must be 'zero' or s numbers")
            lam0 = np.zeros(basis.s)
        lam0 = _floats("lam0", lam0)
        if lam0.shape != (basis.s,):
            raise ProblemError("lam0", lam0.tolist(), f"expected s = {basis.s} numbers")
        if not np.all(np.isfinite(lam0)):
            raise ProblemError("lam0", lam0.tolist(), "must be finite (no NaN or inf)")
        model = str(system.spec.path) if system.spec is not None else ""
        return cls(system, goal, basis, c0, lam0, model)



def _floats(field: str, value) -> np.ndarray:
    """``value`` as a float array; ProblemError naming ``field`` when it is not numbers."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(field, value, "expected numbers") from None


def model_reference(model_path: str | os.PathLike) -> str:
    """What a result records as its ``model``: a bundled model's name, or the absolute path.

    Args:
        model_path: the model file (as ``Problem.model`` holds it: ``spec.path``).
    """
    path = Path(model_path).resolve()
    for name, bundled in bundled_models().items():
        if bundled.resolve() == path:
            return name
    return str(path)
