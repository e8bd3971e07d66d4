"""An accurate, adaptive integration of the flow λ' = −J#(λ) e in θ, then Newton steps.

scipy's ``solve_ivp`` (DOP853) integrates until ‖e‖ ≤ ``switch_error`` (θ = log(‖e0‖ /
switch_error)); the Newton steps to ``tol`` then move λ by O(‖e‖) only.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ...errors import Diverged, IterationLimit

if TYPE_CHECKING:
    from .base import Continuation

__all__ = ["run"]


def run(run: Continuation):
    from scipy.integrate import solve_ivp

    opt = run.options
    lam0, E0, _ = run.start()
    if run.e0_norm < opt.tol:
        return lam0, E0, 0
    theta_end = math.log(max(run.e0_norm / opt.switch_error, 1.0))
    counter = {"n": 0, "error": run.e0_norm}

    def rhs(_theta, lam):
        counter["n"] += 1
        if counter["n"] > opt.max_iterations:
            raise IterationLimit(opt.max_iterations, counter["error"], opt.tol, run.partial())
        E = run.evaluate(lam, counter["n"])
        e = run.error(E)
        counter["error"] = float(np.linalg.norm(e))
        run.check(counter["n"], counter["error"], stall=False)
        return -(run.sharp(E, counter["n"]).Jsharp @ e)

    sol = solve_ivp(rhs, (0.0, theta_end), lam0, method="DOP853", rtol=opt.flow_rtol,
                    atol=opt.flow_rtol * max(1.0, float(np.abs(lam0).max())))
    if not sol.success:
        raise Diverged(counter["n"], float("nan"), f"solve_ivp failed: {sol.message}",
                       run.partial())
    lam = sol.y[:, -1]
    it = 1
    E = run.evaluate(lam, it)
    err = float(np.linalg.norm(run.error(E)))
    run.record(it, err, lam, theta_end, speed_max=E.speed_max)
    return run.newton(lam, E, it, opt.max_iterations)
