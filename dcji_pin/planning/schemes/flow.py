"""An accurate, adaptive integration of the flow λ' = −J#(λ) e in θ, then Newton steps.

scipy's ``solve_ivp`` (DOP853) integrates until ‖e‖ ≤ ``switch_error`` (θ = log(‖e0‖ /
switch_error)); the Newton steps to ``tol`` then move λ by O(‖e‖) only.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ...errors import Diverged, IterationLimit
from .base import Scheme
from .values import Iterate, Leg

if TYPE_CHECKING:
    from .base import Continuation

__all__ = ["Flow", "run"]


class Flow(Scheme):
    """DOP853 on λ' = −J#(λ) e in θ to ‖e‖ ≤ ``switch_error``, then Newton to ``tol``."""

    name = "flow"

    def run(self, state: Continuation, leg: Leg) -> Iterate:
        from scipy.integrate import solve_ivp

        opt = state.options
        lam0, E0, _ = state.start(leg)
        if state.e0_norm < opt.tol:
            return Iterate(lam0, E0, 0)
        theta_end = math.log(max(state.e0_norm / opt.switch_error, 1.0))
        counter = {"n": 0, "error": state.e0_norm}

        def rhs(_theta, lam):
            counter["n"] += 1
            if counter["n"] > opt.max_iterations:
                raise IterationLimit(opt.max_iterations, counter["error"], opt.tol,
                                     state.partial())
            E = state.evaluate(lam, counter["n"])
            e = state.error(E, leg.goal)
            counter["error"] = float(np.linalg.norm(e))
            state.check(counter["n"], counter["error"], stall=False)
            return -(state.sharp(E, counter["n"]).Jsharp @ e)

        sol = solve_ivp(rhs, (0.0, theta_end), lam0, method="DOP853", rtol=opt.flow_rtol,
                        atol=opt.flow_rtol * max(1.0, float(np.abs(lam0).max())))
        if not sol.success:
            raise Diverged(counter["n"], float("nan"), f"solve_ivp failed: {sol.message}",
                           state.partial())
        lam = sol.y[:, -1]
        it = 1
        E = state.evaluate(lam, it)
        err = float(np.linalg.norm(state.error(E, leg.goal)))
        state.record(it, err, lam, theta_end, speed_max=E.speed_max)
        return state.newton(lam, E, it, opt.max_iterations, leg)


def run(state: Continuation, leg: Leg | None = None) -> Iterate:
    """:class:`Flow` on ``state`` along ``leg`` (default: the plan's)."""
    return Flow().run(state, state.plan_leg if leg is None else leg)
