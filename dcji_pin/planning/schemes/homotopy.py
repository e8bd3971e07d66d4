"""The homotopy scheme (default): the flow in s = 1 − e^{−γθ}, a predictor–corrector on [0, 1].

With s = 1 − e^{−γθ} the flow λ' = −γ J#(λ) e becomes dλ/ds = −J#(λ) e0: the output moves
along the straight segment from K(λ0) to y_d and s = 1 is reached in finite "time". A
classical RK4 predictor in s with a Newton corrector (the same inverse) back onto the
segment for the first step, then one rollout a step (Adams–Bashforth–Moulton of order 3
with a linearised Newton projection, Δs ≤ 1/30, halved when the residual is too large),
then Newton steps at s = 1. It reaches the flow's limit (path length to ~1e-5) in 35–39
rollouts on the paper's four problems.

A stiff flow — an inverse that uses R with cond R(λ0) > ``stiff_condition`` (TIAGo with the
DCJI: 3.8e5) — is followed by the linearly implicit steps of :mod:`dcji_pin.planning.schemes.stiff`
instead.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ...errors import Diverged, IterationLimit
from .base import Scheme
from .stiff import Stiff
from .values import Iterate, Leg

if TYPE_CHECKING:
    from .base import Continuation

__all__ = ["Homotopy", "run"]


def _adams_weights(nodes: np.ndarray, a: float, b: float) -> np.ndarray:
    """Weights w with ∫_a^b p(s) ds = Σ_j w_j p(nodes_j) for polynomials of degree < len(nodes)."""
    scale = max(abs(b - a), 1e-300)
    x = (nodes - a) / scale  # local variable: a ↦ 0, b ↦ ±1
    n = len(nodes)
    V = np.vander(x, n, increasing=True)  # V[j, i] = x_j^i
    top = (b - a) / scale
    moments = np.array([top ** (i + 1) / (i + 1) for i in range(n)]) * scale
    return np.linalg.solve(V.T, moments)


class Homotopy(Scheme):
    """The flow in s = 1 − e^{−γθ}: a predictor–corrector on [0, 1], then Newton at s = 1."""

    name = "homotopy"

    def run(self, state: Continuation, leg: Leg) -> Iterate:
        """Predictor–corrector along s ∈ [0, 1] of dλ/ds = −J#(λ) e0 (see the module docstring).

        Start: one RK4 step of ``ds0`` (4 rollouts). Then each step costs one rollout: a
        variable-step Adams–Bashforth predictor (order ≤ ``order``) from the stored k_j = dλ/ds,
        one rollout at the predicted λ_p (K, J, R), the Adams–Moulton corrector with the new
        k = −J#(λ_p) e0, and a Newton projection onto K = y(s) linearised at λ_p:
        λ ← λ_AM − J#(λ_p) (K(λ_p) + J(λ_p)(λ_AM − λ_p) − y(s)). A step is accepted when the
        predicted point's residual ‖K(λ_p) − y(s)‖ ≤ ``corrector_tol`` · ‖e0‖, and the next step
        is scaled by (limit / residual)^(1/(p+1)). (A Milne estimate ‖λ_AM − λ_p‖ was tried: with
        k taken at λ_p it is dominated by the residual's own feedback and forces tiny steps.)
        """
        opt = state.options
        lam, E, e0 = state.start(leg)
        goal = leg.goal
        if state.e0_norm < opt.tol:
            return Iterate(lam, E, 0)
        if state.inverse.uses_metric and np.linalg.cond(E.R) > opt.stiff_condition:
            return Stiff().follow(state, leg, (lam, E, e0))
        res = state.sharp(E, 0)
        k1 = -(res.Jsharp @ e0)
        it = 0
        # ---- start: RK4 over [0, ds0]
        ds = min(opt.ds0, 1.0)
        while True:
            E2 = state.evaluate(lam + 0.5 * ds * k1, it)
            k2 = -(state.sharp(E2, it).Jsharp @ e0)
            E3 = state.evaluate(lam + 0.5 * ds * k2, it)
            k3 = -(state.sharp(E3, it).Jsharp @ e0)
            E4 = state.evaluate(lam + ds * k3, it)
            k4 = -(state.sharp(E4, it).Jsharp @ e0)
            lam_p = lam + (ds / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            Ep = state.evaluate(lam_p, it)
            r = state.error(Ep, goal + (1.0 - ds) * e0)
            rnorm = float(np.linalg.norm(r))
            if math.isfinite(rnorm) and rnorm <= opt.corrector_tol * state.e0_norm:
                break
            ds *= 0.5
            if ds < opt.ds_min:
                raise Diverged(it, rnorm, f"homotopy step fell below ds_min = {opt.ds_min:g}",
                               state.partial())
        resp = state.sharp(Ep, it)
        lam = lam_p - resp.Jsharp @ r
        it += 1
        s_now = ds
        state.record(it, float(np.linalg.norm(Ep.K - goal)), lam_p, ds, resp.sigma_min,
                     Ep.speed_max)
        nodes = [0.0, s_now]
        ks = [k1, -(resp.Jsharp @ e0)]
        # ---- Adams predictor-corrector, one rollout a step
        while s_now < 1.0 - 1e-15:
            if it >= opt.max_iterations:
                raise IterationLimit(opt.max_iterations,
                                     float(np.linalg.norm(state.error(Ep, goal))), opt.tol,
                                     state.partial())
            ds = min(ds, opt.ds_max, 1.0 - s_now)
            s_new = s_now + ds
            p = min(opt.order, len(nodes))
            hist_s = np.array(nodes[-p:])
            hist_k = np.array(ks[-p:])  # (p, s)
            lam_p = lam + _adams_weights(hist_s, s_now, s_new) @ hist_k
            Ep = state.evaluate(lam_p, it)
            target = goal + (1.0 - s_new) * e0
            r = state.error(Ep, target)
            rnorm = float(np.linalg.norm(r))
            limit = opt.corrector_tol * state.e0_norm
            factor = (limit / max(rnorm, 1e-300)) ** (1.0 / (p + 1)) if math.isfinite(rnorm) else 0
            if not (math.isfinite(rnorm) and rnorm <= limit):
                ds *= float(np.clip(0.8 * factor, 0.2, 0.5))
                if ds < opt.ds_min:
                    raise Diverged(it, rnorm,
                                   f"homotopy step fell below ds_min = {opt.ds_min:g}",
                                   state.partial())
                continue
            resp = state.sharp(Ep, it)
            k_new = -(resp.Jsharp @ e0)
            q = min(opt.order, len(nodes) + 1)
            am_s = np.array([*nodes[-(q - 1):], s_new]) if q > 1 else np.array([s_new])
            am_k = np.array([*ks[-(q - 1):], k_new]) if q > 1 else np.array([k_new])
            lam_am = lam + _adams_weights(am_s, s_now, s_new) @ am_k
            # Newton projection onto K = y(s), linearised at λ_p
            lam = lam_am - resp.Jsharp @ (r + Ep.J @ (lam_am - lam_p))
            it += 1
            s_now = s_new
            state.check(it, rnorm, stall=False)
            state.record(it, float(np.linalg.norm(Ep.K - goal)), lam_p, ds, resp.sigma_min,
                         Ep.speed_max)
            if opt.pece:
                # evaluate at the corrected point: k there, not at λ_p (2 rollouts a step)
                Ep = state.evaluate(lam, it)
                k_new = -(state.sharp(Ep, it).Jsharp @ e0)
            nodes.append(s_now)
            ks.append(k_new)
            ds *= float(np.clip(0.9 * factor, 0.5, 2.0))
        E = state.evaluate(lam, it)
        return state.newton(lam, E, it, opt.max_iterations, leg)


def run(state: Continuation, leg: Leg | None = None) -> Iterate:
    """:class:`Homotopy` on ``state`` along ``leg`` (default: the plan's)."""
    return Homotopy().run(state, state.plan_leg if leg is None else leg)
