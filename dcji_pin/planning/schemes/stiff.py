"""Linearly implicit steps in s for stiff flows (the homotopy when R(λ) is ill-conditioned).

The homotopy follows dλ/ds = f(λ) = −J#(λ) e0 (:mod:`dcji_pin.planning.schemes.homotopy`). With the
DC inverse, directions of λ in which the metric R(λ) is small — the basis functions of an
input that weighs almost nothing, TIAGo's wrist — are moved freely by J# = R⁻¹ Jᵀ D⁻¹, and
∂f/∂λ has eigenvalues of −300 and +40 whose eigenvectors lie in the span of those
directions: the explicit Adams steps shrink to Δs ≈ 0.003 (262 rollouts). This scheme
treats that block implicitly. A step from s_n to s_n + h (one rollout, at the new point,
where the next step starts) is a linearised Newton correction of the homotopy constraint
K(λ) = y(s) = y_d + (1 − s) e0 plus a linearly implicit (Rosenbrock–Euler) step of the flow:

    λ_{n+1} = λ_n − J#(λ_n) (K(λ_n) − y(s_n)) + h k,   (I − h W) k = f(λ_n),

with W = B Vᵀ ≈ ∂f/∂λ (s, s) of rank q: V (s, q) the orthonormal eigenvectors of R(λ) with
eigenvalues below :data:`STIFF_EIGENVALUE` · λ_max(R) (the stiff subspace; nine on TIAGo:
the wrist's arm_5, arm_6, arm_7), B = ∂f/∂λ V (s, q) by forward differences (q rollouts).
(I − h W)⁻¹ is applied by the Woodbury formula in q dimensions:
k = f + h B (I_q − h Vᵀ B)⁻¹ Vᵀ f. B starts at 0 — explicit Euler steps, which stay stable
for h |μ| < 2 at an eigenvalue μ of ∂f/∂λ (Adams of order 3: < 0.55) — and is computed when a
step fails as described below.

Step control: the error estimate of a step is the difference between the Euler step and
the trapezoidal one, filtered by the implicit matrix as for stiff problems,
est = ‖(I − h W)⁻¹ (h / 2) (f(λ_{n+1}) − f(λ_n))‖; a step is accepted when
est ≤ :data:`STEP_TOL` · ‖λ_{n+1} − λ_n‖ and the new point's residual
‖K(λ_{n+1}) − y(s_{n+1})‖ ≤ ``corrector_tol`` · ‖e0‖. A rejected step is shrunk
(h ← h · clip(0.9 (tol / est)^{1/2}, 0.2, 0.5)); B is computed (again) at λ_n — only then —
when a step fails with a block computed at an earlier point (or none yet) and either its
estimate exceeds the tolerance :data:`REFRESH_RATIO` times or a shrunk step failed there
already. After an accepted step h is scaled by clip(0.9 (tol / est)^{1/2}, 0.5, 1.5) (kept
as it is after a rejection), up to ``ds_max``; the first step is ``ds0``; below ``ds_min``
the scheme fails (Diverged). At s = 1, Newton steps to ``tol``. The steps are first order:
on TIAGo the plan lies 0.03 in λ from the flow's limit (the explicit homotopy's 0.48); on the
paper's problems it would be 1e-3 off in path length, where Adams is 1e-5
(``docs/robustness.md``).

The planner uses this scheme in place of the explicit homotopy when the inverse uses R and
cond R(λ0) > ``stiff_condition`` (:class:`dcji_pin.planning.schemes.homotopy.Homotopy`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ...errors import Diverged, IterationLimit
from .base import Scheme
from .values import Iterate, Leg

if TYPE_CHECKING:
    from ...motion.rollout import Endogenous
    from .base import Continuation

__all__ = ["REFRESH_RATIO", "STEP_TOL", "STIFF_EIGENVALUE", "Stiff", "implicit_solve", "run",
           "stiff_subspace"]

STIFF_EIGENVALUE = 1e-3
"""Eigenvalues of R(λ) below STIFF_EIGENVALUE · λ_max(R) span the stiff subspace."""
STEP_TOL = 0.5
"""A step is accepted when its error estimate is at most STEP_TOL times its length ‖Δλ‖."""
REFRESH_RATIO = 4.0
"""A failed step's block B is computed again at once when est > REFRESH_RATIO · tolerance."""


def stiff_subspace(R: np.ndarray, ratio: float = STIFF_EIGENVALUE) -> np.ndarray:
    """V (s, q): orthonormal eigenvectors of R (s, s) with eigenvalues < ratio · λ_max(R)."""
    w, U = np.linalg.eigh(0.5 * (R + R.T))
    return U[:, w < ratio * w[-1]]


def implicit_solve(V: np.ndarray, B: np.ndarray, h: float, x: np.ndarray) -> np.ndarray:
    """(I − h B Vᵀ)⁻¹ x (s,) by the Woodbury formula: x + h B (I_q − h Vᵀ B)⁻¹ Vᵀ x.

    Args:
        V: (s, q) orthonormal columns (the stiff subspace); B: (s, q) = ∂f/∂λ V; h: the step.
    """
    if V.shape[1] == 0:
        return np.array(x, dtype=float)
    M = np.eye(V.shape[1]) - h * (V.T @ B)
    return x + h * (B @ np.linalg.solve(M, V.T @ x))


class Stiff(Scheme):
    """Linearly implicit steps along s ∈ [0, 1], then Newton (see the module docstring)."""

    name = "stiff"

    def run(self, state: Continuation, leg: Leg) -> Iterate:
        return self.follow(state, leg, state.start(leg))

    def follow(self, state: Continuation, leg: Leg,
               started: tuple[np.ndarray, Endogenous, np.ndarray]) -> Iterate:
        """The steps from a started leg: ``started`` = (λ0, its rollout, e0) as
        :meth:`Continuation.start <dcji_pin.planning.schemes.base.Continuation.start>` returns
        them."""
        opt = state.options
        lam, E, e0 = started
        goal = leg.goal
        if state.e0_norm < opt.tol:
            return Iterate(lam, E, 0)
        it = 0

        def flow(E_at):
            res = state.sharp(E_at, it)
            return -(res.Jsharp @ e0), res

        def block(at: np.ndarray, E_at, f_at: np.ndarray):
            V = stiff_subspace(E_at.R)
            eps = 1e-6 * max(1.0, float(np.linalg.norm(at)))
            B = np.column_stack([(flow(state.evaluate(at + eps * v, it))[0] - f_at) / eps
                                 for v in V.T]) if V.shape[1] else np.zeros((at.size, 0))
            return V, B

        f, res = flow(E)
        V = stiff_subspace(E.R)
        B = np.zeros_like(V)  # W = 0 until a step fails: explicit Euler steps
        fresh = False  # B was computed at the current λ
        s_now, h = 0.0, min(opt.ds0, opt.ds_max, 1.0)
        shrunk = False  # a step from the current λ failed and was shrunk
        refreshes = 0
        while s_now < 1.0 - 1e-15:
            if it >= opt.max_iterations:
                raise IterationLimit(opt.max_iterations,
                                     float(np.linalg.norm(state.error(E, goal))), opt.tol,
                                     state.partial())
            h = min(h, 1.0 - s_now)

            def implicit(x, V=V, B=B, h=h):
                return implicit_solve(V, B, h, x)

            r = state.error(E, goal + (1.0 - s_now) * e0)
            dlam = -(res.Jsharp @ r) + h * implicit(f)
            lam_new = state.step(lam, dlam, it, leg)
            E_new = state.evaluate(lam_new, it)
            f_new, res_new = flow(E_new)
            rho = float(np.linalg.norm(state.error(E_new, goal + (1.0 - s_now - h) * e0)))
            est = float(np.linalg.norm(implicit(0.5 * h * (f_new - f))))
            tol = STEP_TOL * float(np.linalg.norm(dlam))
            if not (math.isfinite(rho) and rho <= opt.corrector_tol * state.e0_norm and est <= tol):
                if not fresh and (shrunk or est > REFRESH_RATIO * tol):
                    V, B = block(lam, E, f)
                    fresh, shrunk = True, False
                    refreshes += 1
                    continue
                ratio = 0.9 * math.sqrt(tol / est) if est > 0 and math.isfinite(est) else 0.0
                h *= float(np.clip(ratio, 0.2, 0.5))
                shrunk = True
                if h < opt.ds_min:
                    raise Diverged(it, rho, f"stiff homotopy step fell below ds_min = "
                                            f"{opt.ds_min:g}", state.partial())
                continue
            it += 1
            s_now += h
            state.check(it, rho, stall=False)
            state.record(it, float(np.linalg.norm(E_new.K - goal)), lam_new, h, res_new.sigma_min,
                       E_new.speed_max)
            lam, E, f, res = lam_new, E_new, f_new, res_new
            if not shrunk:
                h *= float(np.clip(0.9 * math.sqrt(tol / est) if est > 0 else 1.5, 0.5, 1.5))
            h = min(h, opt.ds_max)
            fresh = shrunk = False
        state.events.append(f"stiff flow (cond R(lam0) > stiff_condition = "
                            f"{opt.stiff_condition:g}): linearly implicit homotopy, "
                            f"{V.shape[1]}-dimensional stiff block computed {refreshes} "
                            f"time{'' if refreshes == 1 else 's'}")
        return state.newton(lam, E, it, opt.max_iterations, leg)


def run(state: Continuation, started=None, leg: Leg | None = None) -> Iterate:
    """:class:`Stiff` on ``state`` along ``leg`` (default: the plan's); ``started``: (λ0, its
    rollout, e0) when :meth:`Continuation.start
    <dcji_pin.planning.schemes.base.Continuation.start>` has run already."""
    leg = state.plan_leg if leg is None else leg
    scheme = Stiff()
    return scheme.run(state, leg) if started is None else scheme.follow(state, leg, started)
