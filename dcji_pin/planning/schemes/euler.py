"""The paper's scheme: λ_{i+1} = λ_i − γΔθ J#(λ_i) e_i with a fixed γΔθ (eq. 22).

γΔθ = 0.1 (the default) takes ≈ 140 iterations to ‖e‖ < 1e-6 from the paper's problem;
γΔθ = 1 is Newton's method, which lands on a *different* solution (not the flow's limit).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...errors import IterationLimit
from .base import Scheme
from .values import Iterate, Leg

if TYPE_CHECKING:
    from .base import Continuation

__all__ = ["Euler", "run"]


class Euler(Scheme):
    """λ_{i+1} = λ_i − γΔθ J#(λ_i) e_i, γΔθ = ``gamma_dtheta``, until ‖e‖ < ``tol``."""

    name = "euler"

    def run(self, state: Continuation, leg: Leg) -> Iterate:
        opt = state.options
        lam, E, e = state.start(leg)
        err = state.e0_norm
        it = 0
        while err >= opt.tol:
            if it >= opt.max_iterations:
                raise IterationLimit(opt.max_iterations, err, opt.tol, state.partial())
            res = state.sharp(E, it)
            lam = state.step(lam, -opt.gamma_dtheta * (res.Jsharp @ e), it, leg)
            it += 1
            E = state.evaluate(lam, it)
            e = state.error(E, leg.goal)
            err = float(np.linalg.norm(e))
            state.check(it, err)
            state.record(it, err, lam, opt.gamma_dtheta, res.sigma_min, E.speed_max)
        return Iterate(lam, E, it)


def run(state: Continuation, leg: Leg | None = None) -> Iterate:
    """:class:`Euler` on ``state`` along ``leg`` (default: the plan's)."""
    return Euler().run(state, state.plan_leg if leg is None else leg)
