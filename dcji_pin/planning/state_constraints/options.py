"""The options of the state-constraint stage
(:func:`~dcji_pin.planning.state_constraints.stage.enforce`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...errors import ProblemError

__all__ = ["METHODS", "EnforceOptions"]


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


METHODS = ("imbalanced", "nullspace")
"""The constraint stage's methods (:mod:`dcji_pin.planning.state_constraints.stage`)."""


@dataclass(frozen=True)
class EnforceOptions:
    """Options of :func:`enforce`.

    Attributes:
        method: "imbalanced" (extra outputs, damped constraint rows) or "nullspace".
        rows: "imbalanced": one extra output z = Σ_i z_i ("sum", ż = Σ φ) or
            one per constraint ("each").
        factor: the penalties ask for factor · σ of slack (σ: the margin), the test for σ.
        overshoot: ω_max, the largest multiple of the constraint part of a step (the step's
            multiple ω doubles after each accepted step, halves on each rejected trial).
        damping: μ on the normalised constraint rows.
        max_iterations: accepted steps before :class:`~dcji_pin.errors.ConstraintViolation`.
        backtracks: halvings of a rejected step before giving up.
        error_cap: a step may not raise ‖e‖ above error_cap · max(‖e0‖, 1e-3).
        sigma_factor: a step may not lower the smallest σ_min of N(q) = [A; S] over the
            rollout's stages below sigma_factor times the plain plan's (a motion driven
            toward a singular configuration of the system, where the RK4 map and the
            continuous motion part ways).
        singular_keep: one more penalty keeps σ_min of N(q) at the nodes above
            singular_keep times the plain plan's (asking for ``factor`` times that) in a
            second pass, when the guard above stopped the first
            (:class:`~dcji_pin.planning.state_constraints.singular.SingularityPenalty`); 0: no
            second pass.
    """

    method: str = "imbalanced"
    rows: str = "sum"
    factor: float = 2.0
    overshoot: float = 8.0
    damping: float = 1e-2
    max_iterations: int = 100
    backtracks: int = 12
    error_cap: float = 0.1
    sigma_factor: float = 0.1
    singular_keep: float = 0.25

    def validate(self) -> EnforceOptions:
        """Check the fields; ProblemError naming the field."""
        if self.rows not in ("sum", "each"):
            raise ProblemError("rows", self.rows, "must be 'sum' or 'each'")
        if self.method not in METHODS:
            raise ProblemError("method", self.method, f"must be one of {', '.join(METHODS)}")
        for name in ("factor", "overshoot", "error_cap", "sigma_factor"):
            x = getattr(self, name)
            if not (_number(x) and math.isfinite(x) and x > 0):
                raise ProblemError(name, x, "must be a finite number > 0")
        if self.factor < 1:
            raise ProblemError("factor", self.factor, "must be >= 1")
        for name in ("damping", "singular_keep"):
            x = getattr(self, name)
            if not (_number(x) and math.isfinite(x) and x >= 0):
                raise ProblemError(name, x, "must be a finite number >= 0")
        for name in ("max_iterations", "backtracks"):
            x = getattr(self, name)
            if isinstance(x, bool) or not (isinstance(x, int) and x >= 1):
                raise ProblemError(name, x, "must be an integer >= 1")
        return self
