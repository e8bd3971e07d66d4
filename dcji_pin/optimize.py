"""Lower a running cost among the λ that reach the goal: min φ(λ) subject to K(λ) = y_d.

The objective is φ(λ) = C(λ) + μ Σ_i C_i(λ): the cost (:mod:`dcji_pin.functional`, e.g. the
energy E = λᵀ R(λ) λ) plus the ``keep`` penalty costs (zero where their constraints hold,
:mod:`dcji_pin.functional`), weighted by μ so that the optimisation does not trade a
violation for a cheaper motion. Every rollout gives K, J, R, φ and ∇φ at once
(:func:`dcji_pin.functional.evaluate`); after every step Newton steps λ ← λ − J# e of the
planner's inverse bring the error back to ‖e‖ ≤ tol, so every accepted point is a plan.

Methods (``method``), each stepping from a point on K = y_d:

* ``"sqp"`` (default): the SQP step of the KKT system ``[H Jᵀ; J 0] (δ, ν) = (−∇φ, −e)``,
  with a backtracking line search on φ at the corrected point (α = 1, ½, ¼, ...), and H the
  damped (Powell) BFGS approximation of the Hessian of the Lagrangian φ + νᵀ(K − y_d),
  started at H₀ = 2 R(λ₀) and updated with the change of ∇φ + Jᵀν along each accepted step.
* ``"gauss-newton"``: the same step with H = 2 R(λ) at every iterate (the Hessian of
  λᵀRλ at fixed R: it leaves out how R moves with λ).
* ``"flow"``: explicit Euler steps of the null-space flow of the issue,
  λ' = −J# e − (I − J# J) W⁻¹ ∇φ with the DC metric W = R and J# = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹, of a
  fixed step γ = ``flow_step`` (halved when φ does not drop). With W = R it is the SQP step
  scaled: the Gauss–Newton step is the flow's Euler step of γ = ½.

All stop when the model's predicted decrease ½ δᵀ H δ of a full step is below
``ftol`` · φ (a first-order point on K = y_d in the metric R), or after ``max_iterations``
steps, or when no step length lowers φ. The comparison that chose the default is
``benchmarks/bench_energy.py`` (docs, "Minimum-energy plans").
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import DcjiError, ProblemError
from .functional import CostValues, RunningCost, evaluate
from .rollout import Endogenous

__all__ = ["METHODS", "OptimizeOptions", "minimize"]

METHODS = ("sqp", "gauss-newton", "flow")
"""The methods of :func:`minimize` (the module docstring)."""


@dataclass(frozen=True)
class OptimizeOptions:
    """Options of :func:`minimize`.

    Attributes:
        method: "sqp" or "flow" (the module docstring).
        mu: weight of the ``keep`` penalty costs in φ [cost units per penalty unit].
        max_iterations: most accepted steps.
        ftol: stop when the predicted decrease ½ δᵀ H δ ≤ ftol · φ.
        flow_step: ``flow``: the Euler step γ.
        max_halvings: how often a step is halved before the optimisation stops.
        inner_tol: the corrections between steps stop at ‖e‖ ≤ max(tol, inner_tol); the
            last point is corrected to tol (0: every accepted point is within tol).
        max_step: a step is shortened to ‖Δλ‖ ≤ max_step · max(‖λ‖, 1) before its line
            search (H₀ = 2R knows nothing of the penalties' curvature, and little of how R
            moves with λ: the first steps would be far too long).
        max_newton: most Newton corrections after one step.
    """

    method: str = "sqp"
    mu: float = 1e3
    max_iterations: int = 200
    ftol: float = 1e-6
    flow_step: float = 0.25
    max_halvings: int = 12
    max_step: float = 0.5
    inner_tol: float = 0.0
    max_newton: int = 8

    def validate(self) -> OptimizeOptions:
        """Check every field; raises ProblemError naming the field."""
        if self.method not in METHODS:
            raise ProblemError("method", self.method, f"must be one of {', '.join(METHODS)}")
        for name in ("mu", "ftol", "flow_step", "max_step", "inner_tol"):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and x >= 0):
                raise ProblemError(name, x, "must be a finite number >= 0")
        for name in ("max_iterations", "max_halvings", "max_newton"):
            x = getattr(self, name)
            if isinstance(x, bool) or not (isinstance(x, int) and x >= 1):
                raise ProblemError(name, x, "must be an integer >= 1")
        return self


class _Point:
    """λ on the grid with its rollout, φ, ∇φ and the cost's own value."""

    def __init__(self, lam: np.ndarray, cv: CostValues, mu: float, goal: np.ndarray):
        self.lam = lam
        self.cv = cv
        self.E: Endogenous = cv.endogenous
        self.e = self.E.K - goal
        self.err = float(np.linalg.norm(self.e))
        self.cost = float(cv.values[0])
        self.phi = float(cv.values[0] + mu * cv.values[1:].sum())
        self.grad = cv.gradient[0] + mu * cv.gradient[1:].sum(axis=0)

    @property
    def finite(self) -> bool:
        return (math.isfinite(self.phi) and math.isfinite(self.err)
                and bool(np.all(np.isfinite(self.grad))) and bool(np.all(np.isfinite(self.E.J))))


def _direction(method: str, p: _Point, H: np.ndarray | None):
    """(δ (s,), ν (r,) or None, the predicted decrease ½ δᵀ H δ of the full step).

    H: the SQP's Hessian (s, s); None: 2 R(λ) (Gauss–Newton and the flow's metric).
    """
    J, R, g, e = p.E.J, p.E.R, p.grad, p.e
    s, r = R.shape[0], J.shape[0]
    if H is None:
        H = 2.0 * R
    if method != "flow":
        kkt = np.block([[H, J.T], [J, np.zeros((r, r))]])
        sol = np.linalg.solve(kkt, np.r_[-g, -e])
        delta, nu = sol[:s], sol[s:]
        return delta, nu, 0.5 * float(delta @ H @ delta)
    else:  # flow: −J# e − (I − J# J) R⁻¹ g, J# = R⁻¹Jᵀ(J R⁻¹ Jᵀ)⁻¹
        RiJt = np.linalg.solve(R, J.T)
        Jsharp = RiJt @ np.linalg.inv(J @ RiJt)
        Rig = np.linalg.solve(R, g)
        delta = -Jsharp @ e - (Rig - Jsharp @ (J @ Rig))
    half = 0.5 * delta  # the Gauss–Newton SQP step
    return delta, None, 0.5 * float(half @ H @ half)


def _bfgs(H: np.ndarray, step: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Powell's damped BFGS update of H (s, s) with the step and the gradient change (s,)."""
    Hs = H @ step
    sHs = float(step @ Hs)
    sy = float(step @ y)
    if not sHs > 0:
        return H
    theta = 1.0 if sy >= 0.2 * sHs else 0.8 * sHs / (sHs - sy)
    r = theta * y + (1.0 - theta) * Hs
    H = H - np.outer(Hs, Hs) / sHs + np.outer(r, r) / float(step @ r)
    return 0.5 * (H + H.T)


def minimize(ctx, lam: np.ndarray, E: Endogenous, cost: RunningCost,
             keep: Sequence[RunningCost] = (), options: OptimizeOptions | None = None):
    """Lower ``cost`` (+ μ Σ ``keep``) among the λ with K(λ) = y_d, from a plan λ.

    Args:
        ctx: the planner's :class:`~dcji_pin.schemes.base.Continuation` (its rollout and grid,
            its inverse for the Newton corrections, ``options.tol``, ``goal``).
        lam: the plan λ (s,) on ctx's grid.
        E: its rollout (only its K is read: the optimisation evaluates λ again).
        cost: the running cost to lower.
        keep: penalty costs to hold at zero (added as μ · Σ C_i).
        options: :class:`OptimizeOptions` (default: SQP).

    Returns:
        (λ, its rollout (K, J, R, trajectory, Ξ), report): ‖K(λ) − y_d‖ ≤ tol on ctx's grid;
        the report {"objective", "before", "after", "iterations", "rollouts", "seconds",
        "method", "objective_phi_before", "objective_phi_after", "stopped", "keep"}.
        When no step lowers φ the given λ comes back (corrected onto tol if it was not).

    Raises:
        ProblemError: bad options; IterationLimit-like failures of the first correction raise
            :class:`~dcji_pin.errors.Diverged` from ctx.
    """
    opts = (options or OptimizeOptions()).validate()
    t0 = time.perf_counter()
    rollouts0 = ctx.rollouts
    costs = [cost, *keep]
    tol, goal = ctx.options.tol, ctx.goal
    iteration = ctx.history[-1].iteration + 1 if ctx.history else 0

    def point(x: np.ndarray) -> _Point:
        return _Point(x, evaluate(ctx.rollout, x, costs, gradient=True, metric=True),
                      opts.mu, goal)

    def correct(p: _Point, phi_max: float = math.inf, tol: float = tol) -> _Point | None:
        """Newton steps of the planner's inverse until ‖e‖ ≤ tol; None when they fail: a
        non-finite point, φ above ``phi_max``, or ‖e‖ not halved by a step (out of
        Newton's quadratic range: a shorter step is cheaper than more corrections)."""
        for _ in range(opts.max_newton):
            if not p.finite or p.phi > phi_max:
                return None
            if p.err <= tol:
                return p
            try:
                res = ctx.sharp(p.E, iteration)
            except DcjiError:
                return None
            q = point(p.lam - res.Jsharp @ p.e)
            if not (q.err < 0.5 * p.err or q.err <= tol):
                return None
            p = q
        return p if p.finite and p.err <= tol else None

    start = correct(point(np.asarray(lam, dtype=float).copy()))
    if start is None:
        raise ProblemError("lam", None, "the optimisation's start is not on K = y_d and "
                           "Newton steps did not bring it there")
    p = exact = start
    inner = max(tol, opts.inner_tol)
    before, phi_before = p.cost, p.phi
    step = opts.flow_step if opts.method == "flow" else 1.0
    H = None
    if opts.method == "sqp":
        H = 2.0 * p.E.R
    iterations, stopped = 0, "max_iterations"
    while iterations < opts.max_iterations:
        delta, nu, predicted = _direction(opts.method, p, H)
        if predicted <= opts.ftol * max(abs(p.phi), 1e-300):
            stopped = "converged"
            break
        alpha = min(step, opts.max_step * max(float(np.linalg.norm(p.lam)), 1.0)
                    / max(float(np.linalg.norm(delta)), 1e-300))
        accepted = None
        for _ in range(opts.max_halvings):
            trial = correct(point(p.lam + alpha * delta), 2.0 * abs(p.phi), inner)
            if trial is not None and trial.phi < p.phi:
                accepted = trial
                break
            alpha *= 0.5
        if accepted is None:
            stopped = "no decrease"
            break
        if opts.method == "flow":
            step = alpha  # the flow keeps its (halved) step
        else:
            step = min(1.0, 2.0 * alpha)  # the next line search starts near this one
        if H is not None:  # ∇ₗL(λ₊, ν) − ∇ₗL(λ, ν)
            y = accepted.grad - p.grad + (accepted.E.J - p.E.J).T @ nu
            H = _bfgs(H, accepted.lam - p.lam, y)
        p = accepted
        if p.err <= tol:
            exact = p
        iterations += 1
        ctx.record(iteration + iterations, p.err, p.lam, alpha, speed_max=p.E.speed_max)
    if p.err > tol:  # onto tol; if that fails, the last accepted point within tol
        p = correct(p) or exact
    report = {"objective": cost.name, "before": before, "after": p.cost,
              "objective_phi_before": phi_before, "objective_phi_after": p.phi,
              "iterations": iterations, "rollouts": ctx.rollouts - rollouts0,
              "seconds": time.perf_counter() - t0, "method": opts.method, "stopped": stopped,
              "keep": {c.name: float(v) for c, v in zip(keep, p.cv.values[1:], strict=True)},
              "error": p.err, "steps": ctx.rollout.steps}
    return p.lam, p.E, report
