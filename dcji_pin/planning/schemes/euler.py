"""The paper's scheme: λ_{i+1} = λ_i − γΔθ J#(λ_i) e_i with a fixed γΔθ (eq. 22).

γΔθ = 0.1 (the default) takes ≈ 140 iterations to ‖e‖ < 1e-6 from the paper's problem;
γΔθ = 1 is Newton's method, which lands on a *different* solution (not the flow's limit).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...errors import IterationLimit

if TYPE_CHECKING:
    from .base import Continuation

__all__ = ["run"]


def run(run: Continuation):
    opt = run.options
    lam, E, e = run.start()
    err = run.e0_norm
    it = 0
    while err >= opt.tol:
        if it >= opt.max_iterations:
            raise IterationLimit(opt.max_iterations, err, opt.tol, run.partial())
        res = run.sharp(E, it)
        lam = run.step(lam, -opt.gamma_dtheta * (res.Jsharp @ e), it)
        it += 1
        E = run.evaluate(lam, it)
        e = run.error(E)
        err = float(np.linalg.norm(e))
        run.check(it, err)
        run.record(it, err, lam, opt.gamma_dtheta, res.sigma_min, E.speed_max)
    return lam, E, it
