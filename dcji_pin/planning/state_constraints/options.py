"""The options of the state-constraint stage
(:func:`~dcji_pin.planning.state_constraints.stage.enforce`)."""

from __future__ import annotations

from dataclasses import dataclass

from ...errors import ProblemError
from ..checks import choice, integers, nonnegative, positive

__all__ = ["METHODS", "EnforceOptions"]


METHODS = ("imbalanced", "nullspace")
"""The constraint stage's methods (:mod:`dcji_pin.planning.state_constraints.stage`)."""


@dataclass(frozen=True)
class EnforceOptions:
    """Options of :func:`~dcji_pin.planning.state_constraints.stage.enforce`.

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
        choice(self, "method", METHODS)
        positive(self, ("factor", "overshoot", "error_cap", "sigma_factor"))
        if self.factor < 1:
            raise ProblemError("factor", self.factor, "must be >= 1")
        nonnegative(self, ("damping", "singular_keep"))
        integers(self, (("max_iterations", 1), ("backtracks", 1)))
        return self
