"""The options of :func:`dcji_pin.planning.planner.plan`: one frozen dataclass composed of
small validated groups (:mod:`dcji_pin.planning.option_groups`), built from the groups or from
their fields as flat keywords."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from ..errors import ProblemError
from .optimize import OptimizeOptions
from .option_groups import (
    OBJECTIVES,
    OPTIMIZE_STARTS,
    REFINE,
    SCHEMES,
    CertificationOptions,
    ContinuationOptions,
    LimitOptions,
    OptimizationOptions,
    RecoveryOptions,
)
from .state_constraints.options import EnforceOptions

__all__ = ["FLAT_FIELDS", "GROUPS", "OBJECTIVES", "OPTIMIZE_STARTS", "REFINE", "SCHEMES",
           "PlannerOptions", "with_options"]

GROUPS = {"continuation": ContinuationOptions, "certification": CertificationOptions,
          "recovery": RecoveryOptions, "optimization": OptimizationOptions,
          "limits": LimitOptions, "minimize": OptimizeOptions, "enforce": EnforceOptions}
"""The groups of :class:`PlannerOptions`, by field name."""
_FLAT_GROUPS = ("continuation", "certification", "recovery", "optimization", "limits")
_GROUP_OF = {f.name: group for group in _FLAT_GROUPS for f in fields(GROUPS[group])}
FLAT_FIELDS = tuple(_GROUP_OF)
"""The flat keywords of :class:`PlannerOptions`: the fields of its groups continuation,
certification, recovery, optimization and limits (``minimize`` and ``enforce`` are reached
as groups only: their field names repeat)."""


class _Defaults(type):
    """``PlannerOptions.tol`` and the like: a flat field's default."""

    def __getattr__(cls, name: str):
        group = _GROUP_OF.get(name)
        if group is None:
            raise AttributeError(f"type object {cls.__name__!r} has no attribute {name!r}")
        return getattr(GROUPS[group], name)


@dataclass(frozen=True, init=False)
class PlannerOptions(metaclass=_Defaults):
    """Options of :func:`plan`, in groups.

    ``PlannerOptions(tol=1e-8, steps=200)`` sets fields of the groups by their flat names
    (:data:`FLAT_FIELDS`) and ``options.tol`` reads them; ``PlannerOptions(minimize=
    OptimizeOptions(max_iterations=50))`` sets a whole group (a flat keyword given with its
    group changes that group's field). ``dataclasses.replace(options, tol=1e-8)`` works
    the same way.

    Attributes:
        continuation: the inverse and the scheme on the RK4 grid
            (:class:`~dcji_pin.planning.option_groups.ContinuationOptions`: inverse, scheme,
            tol, steps, damping, the homotopy's steps and orders, ...).
        certification: the certified end point
            (:class:`~dcji_pin.planning.option_groups.CertificationOptions`: tol_continuous,
            steps_max, refine, ...).
        recovery: the alternatives to the straight path
            (:class:`~dcji_pin.planning.option_groups.RecoveryOptions`: restarts, seed,
            attempt_work, ...).
        optimization: the running cost lowered after the plan
            (:class:`~dcji_pin.planning.option_groups.OptimizationOptions`: optimize,
            optimize_start, coarse_steps).
        limits: the plan's budgets, kernel and flags
            (:class:`~dcji_pin.planning.option_groups.LimitOptions`: max_rollouts, kernel,
            memory_limit, time_limit, flag_speed, flag_grid).
        minimize: the optimisation's solver
            (:class:`~dcji_pin.planning.optimize.OptimizeOptions`, given to
            :func:`~dcji_pin.planning.optimize.minimize` by the pipeline).
        enforce: the state-constraint stage
            (:class:`~dcji_pin.planning.state_constraints.EnforceOptions`, given to
            :func:`~dcji_pin.planning.state_constraints.enforce` by the pipeline).
    """

    continuation: ContinuationOptions = field(default_factory=ContinuationOptions)
    certification: CertificationOptions = field(default_factory=CertificationOptions)
    recovery: RecoveryOptions = field(default_factory=RecoveryOptions)
    optimization: OptimizationOptions = field(default_factory=OptimizationOptions)
    limits: LimitOptions = field(default_factory=LimitOptions)
    minimize: OptimizeOptions = field(default_factory=OptimizeOptions)
    enforce: EnforceOptions = field(default_factory=EnforceOptions)

    def __init__(self, continuation: ContinuationOptions | None = None,
                 certification: CertificationOptions | None = None,
                 recovery: RecoveryOptions | None = None,
                 optimization: OptimizationOptions | None = None,
                 limits: LimitOptions | None = None, minimize: OptimizeOptions | None = None,
                 enforce: EnforceOptions | None = None, **flat):
        given = {"continuation": continuation, "certification": certification,
                 "recovery": recovery, "optimization": optimization, "limits": limits,
                 "minimize": minimize, "enforce": enforce}
        for name in flat:
            if name not in _GROUP_OF:
                raise TypeError(f"PlannerOptions.__init__() got an unexpected keyword "
                                f"argument {name!r}")
        for name, cls in GROUPS.items():
            group = cls() if given[name] is None else given[name]
            changes = {k: v for k, v in flat.items() if _GROUP_OF[k] == name}
            if changes and isinstance(group, cls):
                group = replace(group, **changes)
            object.__setattr__(self, name, group)

    def __getattr__(self, name: str):
        group = _GROUP_OF.get(name)
        if group is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(object.__getattribute__(self, group), name)

    def validate(self) -> PlannerOptions:
        """Check every group and field; raises ProblemError naming the field (``steps``;
        ``minimize.method`` in the two groups whose fields are not flat; a group that is not
        of its class: the group's name)."""
        for name, cls in GROUPS.items():
            group = getattr(self, name)
            if not isinstance(group, cls):
                raise ProblemError(name, group, f"must be a {cls.__name__}")
            if name == "certification" and not (isinstance(self.steps_max, (int, np.integer))
                                                and self.steps_max >= self.steps):
                raise ProblemError("steps_max", self.steps_max,
                                   f"must be an integer >= steps = {self.steps}")
            try:
                group.validate()
            except ProblemError as exc:
                if name not in ("minimize", "enforce"):   # their fields are not flat
                    raise
                raise ProblemError(f"{name}.{exc.field}", exc.value, exc.reason) from None
        return self

    def to_dict(self) -> dict:
        """The options as plain data: every flat field by name (``optimize`` as given),
        ``minimize`` and ``enforce`` as tables; :meth:`from_dict` reads it back."""
        out = {name: getattr(self, name) for name in FLAT_FIELDS}
        for name in ("minimize", "enforce"):
            group = getattr(self, name)
            out[name] = {f.name: getattr(group, f.name) for f in fields(group)}
        return out

    @classmethod
    def from_dict(cls, data: dict) -> PlannerOptions:
        """The options of :meth:`to_dict`'s table (not validated); keys it does not know
        are left out (a table written by an older or newer version loads)."""
        flat = {k: v for k, v in data.items() if k in _GROUP_OF}
        groups = {}
        for name in ("minimize", "enforce"):
            table = data.get(name)
            if isinstance(table, dict):
                known = {f.name for f in fields(GROUPS[name])}
                groups[name] = GROUPS[name](**{k: v for k, v in table.items() if k in known})
        return cls(**groups, **flat)


def with_options(options: PlannerOptions, **changes) -> PlannerOptions:
    """A copy of ``options`` with fields changed (flat fields or groups; validated)."""
    return replace(options, **changes).validate()
