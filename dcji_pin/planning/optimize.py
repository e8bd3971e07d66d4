"""Lower a running cost among the λ that reach the goal: min φ(λ) subject to K(λ) = y_d.

The objective is φ(λ) = C(λ) + μ Σ_i C_i(λ): the cost (:mod:`dcji_pin.motion.costs`, e.g. the
energy E = λᵀ R(λ) λ) plus the ``keep`` penalty costs (zero where their constraints hold,
:mod:`dcji_pin.motion.costs`), weighted by μ so that the optimisation does not trade a
violation for a cheaper motion. Every rollout gives K, J, R, φ and ∇φ at once
(:func:`dcji_pin.motion.costs.evaluate`). The returned λ is always a plan on the grid,
‖K(λ) − y_d‖ ≤ tol: the last point is brought there by Newton steps λ ← λ − J# e of the
planner's inverse.

Methods (``method``). Both SQPs solve the KKT system ``[H Jᵀ; J 0] (δ, ν) = (−∇φ, −e)``
with H the damped (Powell) BFGS approximation of the Hessian of the Lagrangian
φ + νᵀ(K − y_d), started at H₀ = 2 R(λ₀) and updated with the change of ∇φ + Jᵀν along each
accepted step:

* ``"sqp"`` (default): the iterates may leave K = y_d (the step's own −e row brings them
  back, quadratically near the optimum). A step is accepted by an Armijo line search on the
  merit function m(λ) = φ(λ) + ρ ‖K(λ) − y_d‖ (ρ ≥ 1.1 ‖ν‖, never lowered); a rejected
  trial λ_t = λ + αδ gets one second-order correction λ_t + δ̂, δ̂ from
  ``[H Jᵀ; J 0] (δ̂, ·) = (0, −e(λ_t))`` (the same KKT matrix: a step raises ‖e‖ by
  O(α² ‖δ‖²), the Maratos effect near the optimum), tried before α is halved. Where
  the BFGS model is good (the body-input trident snake) about one rollout an iteration.
* ``"sqp-feasible"``: every trial point λ + αδ is first corrected onto ‖e‖ ≤ tol by Newton
  steps (so every accepted point is a plan), and accepted when φ is lower there: two or
  three rollouts an iteration.
* ``"gauss-newton"``: as ``sqp-feasible`` with H = 2 R(λ) at every iterate (the Hessian of
  λᵀRλ at fixed R: it leaves out how R moves with λ).
* ``"flow"``: explicit Euler steps of the null-space flow
  λ' = −J# e − (I − J# J) W⁻¹ ∇φ with the DC metric W = R and J# = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹, of a
  fixed step γ = ``flow_step`` (halved when φ does not drop), each corrected onto tol. With
  W = R it is the Gauss–Newton step scaled: that step is the flow's Euler step of γ = ½.

All stop when the model's predicted decrease ½ δᵀ H δ of a full step is below
``ftol`` · φ (``"sqp"``: and ‖e‖ ≤ ``stop_error``), a first-order point on K = y_d; or
after ``max_iterations`` steps; or when no step length lowers φ (the merit); or, "stalled",
when φ falls too slowly (``OptimizeOptions.stall``). The comparison that chose the default
is ``benchmarks/bench_energy.py`` (docs, "Minimum-energy plans").
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import DcjiError, ProblemError, RolloutBudget, TimeLimit
from ..motion.costs import CostValues, RunningCost, evaluate
from .checks import choice, integers, nonnegative, positive

if TYPE_CHECKING:
    from ..motion.rollout import Endogenous

__all__ = ["METHODS", "Curvature", "OptimizeOptions", "minimize"]

METHODS = ("sqp", "sqp-feasible", "gauss-newton", "flow")
"""The methods of :func:`minimize` (the module docstring)."""

RHO_FACTOR = 1.1
"""``"sqp"``: the merit's weight ρ is raised to RHO_FACTOR · ‖ν‖ when it is below (δ is a
descent direction of m for any ρ > ‖ν‖; a weight closer to ‖ν‖ lets the iterates stray
further from K = y_d: on the paper's problem, 81 rollouts instead of 136 with a factor 2 for
the joint inputs, 17 instead of 15 for the body inputs)."""
ARMIJO = 1e-4
"""``"sqp"``: the sufficient decrease m(λ + αδ) ≤ m(λ) + ARMIJO · α · Dm of the line search
(Dm < 0: the merit's directional derivative along δ)."""


@dataclass(frozen=True)
class OptimizeOptions:
    """Options of :func:`minimize`.

    Attributes:
        method: one of :data:`METHODS` (the module docstring).
        mu: weight of the ``keep`` penalty costs in φ [cost units per penalty unit].
        max_iterations: most accepted steps.
        ftol: stop when the predicted decrease ½ δᵀ H δ ≤ ftol · φ.
        stop_error: ``"sqp"``: stop only at ‖e‖ ≤ stop_error too [output units]; the last
            point is then corrected to tol by Newton steps.
        flow_step: ``flow``: the Euler step γ.
        max_halvings: how often a step is halved before the optimisation stops.
        inner_tol: the feasible methods: the corrections between steps stop at
            ‖e‖ ≤ max(tol, inner_tol); the last point is corrected to tol (0: every accepted
            point is within tol).
        max_step: a step is shortened to ‖Δλ‖ ≤ max_step · max(‖λ‖, 1) before its line
            search (H₀ = 2R knows nothing of the penalties' curvature, and little of how R
            moves with λ: the first steps would be far too long).
        max_newton: most Newton corrections after one step (and at the end).
        stall: stop when the last ``stall_window`` steps lowered φ by less than
            ``stall_window`` · stall · φ (0: never); stall_window: those steps.
    """

    method: str = "sqp"
    mu: float = 1e3
    max_iterations: int = 200
    ftol: float = 1e-6
    stop_error: float = 1e-6
    flow_step: float = 0.25
    max_halvings: int = 12
    max_step: float = 0.5
    inner_tol: float = 0.0
    max_newton: int = 8
    stall: float = 0.0
    stall_window: int = 10

    def validate(self) -> OptimizeOptions:
        """Check every field; raises ProblemError naming the field."""
        choice(self, "method", METHODS)
        nonnegative(self, ("mu", "ftol", "flow_step", "max_step", "inner_tol", "stall"))
        positive(self, ("stop_error",))
        integers(self, ((name, 1) for name in ("max_iterations", "max_halvings", "max_newton",
                                               "stall_window")))
        return self


@dataclass
class Curvature:
    """The SQPs' BFGS model H (s, s) of the Lagrangian's Hessian, carried from one
    :func:`minimize` to the next: from a coarse grid's optimisation to the fine grid's
    (:mod:`dcji_pin.planning.pipeline`), where it starts the SQP instead of 2 R(λ₀).

    Attributes:
        H: the model; None until an SQP has run (then H₀ = 2 R(λ₀)).
    """

    H: np.ndarray | None = None

    def start(self, R: np.ndarray) -> np.ndarray:
        """H₀: the carried model when it has R's shape, else 2 R."""
        if self.H is not None and self.H.shape == R.shape:
            return self.H.copy()
        return 2.0 * R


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


def _kkt(H: np.ndarray, J: np.ndarray) -> np.ndarray:
    """The KKT matrix [H Jᵀ; J 0] ((s + r), (s + r))."""
    r = J.shape[0]
    return np.block([[H, J.T], [J, np.zeros((r, r))]])


def _direction(method: str, p: _Point, H: np.ndarray | None):
    """(δ (s,), ν (r,) or None, the predicted decrease ½ δᵀ H δ of the full step).

    H: the SQP's Hessian (s, s); None: 2 R(λ) (Gauss–Newton and the flow's metric).
    """
    J, R, g, e = p.E.J, p.E.R, p.grad, p.e
    s = R.shape[0]
    if H is None:
        H = 2.0 * R
    if method != "flow":
        sol = np.linalg.solve(_kkt(H, J), np.r_[-g, -e])
        delta, nu = sol[:s], sol[s:]
        return delta, nu, 0.5 * float(delta @ H @ delta)
    # flow: −J# e − (I − J# J) R⁻¹ g, J# = R⁻¹Jᵀ(J R⁻¹ Jᵀ)⁻¹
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


class _Search:
    """What every method shares: rollouts at λ (a :class:`_Point`), Newton corrections onto
    K = y_d with the planner's inverse, the records in ctx's history."""

    def __init__(self, ctx, costs: Sequence[RunningCost], opts: OptimizeOptions):
        self.ctx, self.costs, self.opts = ctx, list(costs), opts
        self.tol, self.goal = ctx.options.tol, ctx.plan_leg.goal
        self.iteration = ctx.next_iteration

    def point(self, lam: np.ndarray, metric: bool = True) -> _Point:
        """The rollout at λ with φ, ∇φ (and R(λ) with ``metric``)."""
        self.ctx.charge()
        cv = evaluate(self.ctx.rollout, lam, self.costs, gradient=True, metric=metric)
        return _Point(lam, cv, self.opts.mu, self.goal)

    def trial(self, lam: np.ndarray, metric: bool = True) -> _Point | None:
        """The point at a trial λ; None when its rollout fails (a singular configuration)
        or is not finite."""
        try:
            p = self.point(lam, metric)
        except (RolloutBudget, TimeLimit):
            raise
        except DcjiError:
            return None
        return p if p.finite else None

    def correct(self, p: _Point | None, phi_max: float = math.inf,
                tol: float | None = None) -> _Point | None:
        """Newton steps of the planner's inverse until ‖e‖ ≤ tol; None when they fail: a
        non-finite point, φ above ``phi_max``, or ‖e‖ not halved by a step (out of
        Newton's quadratic range: a shorter step is cheaper than more corrections)."""
        tol = self.tol if tol is None else tol
        for _ in range(self.opts.max_newton):
            if p is None or not p.finite or p.phi > phi_max:
                return None
            if p.err <= tol:
                return p
            if p.E.R is None:  # the planner's inverse may need the metric
                p = self.trial(p.lam)
                if p is None:
                    return None
            try:
                res = self.ctx.sharp(p.E, self.iteration)
            except DcjiError:
                return None
            q = self.trial(p.lam - res.Jsharp @ p.e)
            if q is None or not (q.err < 0.5 * p.err or q.err <= tol):
                return None
            p = q
        return p if p is not None and p.finite and p.err <= tol else None

    def record(self, k: int, p: _Point, alpha: float) -> None:
        self.ctx.record(self.iteration + k, p.err, p.lam, alpha, speed_max=p.E.speed_max)


def _stalled(opts: OptimizeOptions, phis: list[float], phi: float) -> bool:
    """Append a new accepted point's φ to ``phis``; whether they stalled (``stall``)."""
    phis.append(phi)
    n = opts.stall_window
    return (opts.stall > 0 and len(phis) > n
            and phis[-1 - n] - phis[-1] <= n * opts.stall * abs(phis[-1]))


def _max_alpha(opts: OptimizeOptions, p: _Point, delta: np.ndarray, step: float) -> float:
    """The first step length: ``step``, shortened to ‖αδ‖ ≤ max_step · max(‖λ‖, 1)."""
    return min(step, opts.max_step * max(float(np.linalg.norm(p.lam)), 1.0)
               / max(float(np.linalg.norm(delta)), 1e-300))


def _merit_sqp(search: _Search, p: _Point, curvature: Curvature):
    """``"sqp"``: BFGS SQP on the merit m = φ + ρ‖e‖ (the module docstring).

    The trial points are evaluated without R (only H₀ uses it); the last point is brought
    onto tol by Newton steps with the KKT matrix's right inverse of J (min-norm in H).

    Returns (the last point, the best point within tol, iterations, why it stopped)."""
    opts, tol = search.opts, search.tol
    s = p.lam.size
    H = curvature.start(p.E.R)
    rho = 0.0
    exact = p if p.err <= tol else None
    iterations, stopped, phis = 0, "max_iterations", [p.phi]
    while iterations < opts.max_iterations:
        kkt = _kkt(H, p.E.J)
        sol = np.linalg.solve(kkt, np.r_[-p.grad, -p.e])
        delta, nu = sol[:s], sol[s:]
        predicted = 0.5 * float(delta @ H @ delta)
        if (predicted <= opts.ftol * max(abs(p.phi), 1e-300)
                and p.err <= max(opts.stop_error, tol)):
            stopped = "converged"
            break
        rho = max(rho, RHO_FACTOR * float(np.linalg.norm(nu)))
        slope = float(p.grad @ delta) - rho * p.err  # Dm along δ (< 0)
        merit0 = p.phi + rho * p.err
        alpha = _max_alpha(opts, p, delta, 1.0)
        accepted = None
        for _ in range(opts.max_halvings):
            bound = merit0 + ARMIJO * alpha * min(slope, 0.0)
            trial = search.trial(p.lam + alpha * delta, metric=False)  # R: only H₀ uses it
            if trial is not None and trial.phi + rho * trial.err <= bound:
                accepted = trial
                break
            if trial is not None:  # its second-order correction
                hat = np.linalg.solve(kkt, np.r_[np.zeros(s), -trial.e])[:s]
                soc = search.trial(trial.lam + hat, metric=False)
                if soc is not None and soc.phi + rho * soc.err <= bound:
                    accepted = soc
                    break
            alpha *= 0.5
        if accepted is None:
            stopped = "no decrease"
            break
        y = accepted.grad - p.grad + (accepted.E.J - p.E.J).T @ nu  # ∇ₗL(λ₊, ν) − ∇ₗL(λ, ν)
        H = _bfgs(H, accepted.lam - p.lam, y)
        p = accepted
        if p.err <= tol and (exact is None or p.phi < exact.phi):
            exact = p
        iterations += 1
        search.record(iterations, p, alpha)
        if _stalled(opts, phis, p.phi) and p.err <= max(opts.stop_error, tol):
            stopped = "stalled"
            break
    for _ in range(opts.max_newton):  # onto tol: Newton steps with the right inverse of the KKT
        if p.err <= tol:
            break
        hat = np.linalg.solve(_kkt(H, p.E.J), np.r_[np.zeros(s), -p.e])[:s]
        q = search.trial(p.lam + hat)
        if q is None or not (q.err < 0.5 * p.err or q.err <= tol):
            break
        p = q
    curvature.H = H
    return p, exact, iterations, stopped


def _feasible(search: _Search, p: _Point, method: str, curvature: Curvature):
    """``"sqp-feasible"``, ``"gauss-newton"``, ``"flow"``: every trial corrected onto K = y_d
    (to ``inner_tol``), accepted when φ is lower there (the module docstring).

    Returns (the last point, the last point within tol, iterations, why it stopped)."""
    opts, tol = search.opts, search.tol
    exact = p
    inner = max(tol, opts.inner_tol)
    step = opts.flow_step if method == "flow" else 1.0
    H = curvature.start(p.E.R) if method == "sqp-feasible" else None
    iterations, stopped, phis = 0, "max_iterations", [p.phi]
    while iterations < opts.max_iterations:
        delta, nu, predicted = _direction(method, p, H)
        if predicted <= opts.ftol * max(abs(p.phi), 1e-300):
            stopped = "converged"
            break
        alpha = _max_alpha(opts, p, delta, step)
        accepted = None
        for _ in range(opts.max_halvings):
            trial = search.correct(search.trial(p.lam + alpha * delta), 2.0 * abs(p.phi), inner)
            if trial is not None and trial.phi < p.phi:
                accepted = trial
                break
            alpha *= 0.5
        if accepted is None:
            stopped = "no decrease"
            break
        if method == "flow":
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
        search.record(iterations, p, alpha)
        if _stalled(opts, phis, p.phi):
            stopped = "stalled"
            break
    if H is not None:
        curvature.H = H
    return p, exact, iterations, stopped


def minimize(ctx, lam: np.ndarray, E: Endogenous, cost: RunningCost,
             keep: Sequence[RunningCost] = (), options: OptimizeOptions | None = None,
             curvature: Curvature | None = None):
    """Lower ``cost`` (+ μ Σ ``keep``) among the λ with K(λ) = y_d, from a plan λ.

    Args:
        ctx: the planner's :class:`~dcji_pin.planning.schemes.base.Continuation` (its rollout
            and grid, its inverse for the Newton corrections, ``options.tol``, ``goal``).
        lam: the start λ (s,) on ctx's grid: a plan, or a point near K = y_d that Newton
            steps of ctx's inverse bring there (``"sqp"`` also starts from further off).
        E: its rollout (only its K is read: the optimisation evaluates λ again).
        cost: the running cost to lower.
        keep: penalty costs to hold at zero (added as μ · Σ C_i).
        options: :class:`OptimizeOptions` (default: SQP).
        curvature: the SQPs' start model H₀ (:class:`Curvature`: 2 R(λ₀) unless it holds
            one of this problem's size); the SQPs leave their last H in it.

    Returns:
        (λ, its rollout (K, J, trajectory, Ξ; R, except for an SQP iterate that met tol
        without a Newton correction), report): ‖K(λ) − y_d‖ ≤ tol on ctx's grid;
        the report {"objective", "before", "after", "iterations", "rollouts", "seconds",
        "method", "objective_phi_before", "objective_phi_after", "stopped", "keep", "error",
        "steps", "start_error"} ("before": the cost at the start, for the feasible methods at
        its Newton correction when the start was off K = y_d; "start_error": its ‖e‖). When
        no step lowers φ the start comes back (corrected onto tol if it was not).

    Raises:
        ProblemError: bad options, or the start is not on K = y_d and no Newton correction
            brings it (or, for ``"sqp"``, the optimisation) there.
    """
    opts = (options or OptimizeOptions()).validate()
    t0 = time.perf_counter()
    rollouts0 = ctx.rollouts
    search = _Search(ctx, [cost, *keep], opts)
    curvature = Curvature() if curvature is None else curvature
    tol = search.tol
    first = search.trial(np.asarray(lam, dtype=float).copy())
    if first is None:
        raise ProblemError("lam", None, "the optimisation's start gives no finite rollout")
    if opts.method == "sqp":  # from where it is (a start off K = y_d is not corrected first)
        start = first if first.err <= tol else None
        p, exact, iterations, stopped = _merit_sqp(search, first, curvature)
    else:
        start = search.correct(first)
        if start is None:
            raise ProblemError("lam", None, "the optimisation's start is not on K = y_d and "
                               "Newton steps did not bring it there")
        p, exact, iterations, stopped = _feasible(search, start, opts.method, curvature)
    if p.err > tol:  # onto tol; if that fails, the best point within tol, or the start's
        p = search.correct(p) or exact or search.correct(first)
        if p is None:
            raise ProblemError("lam", None, "the optimisation's start is not on K = y_d and "
                               "neither Newton steps nor the optimisation brought it there")
    if start is not None and p.phi > start.phi:  # the corrected end costs more: keep the plan
        p, stopped = start, "no decrease"

    before = start if start is not None else first
    report = {"objective": cost.name, "before": before.cost, "after": p.cost,
              "start_error": first.err,
              "objective_phi_before": before.phi, "objective_phi_after": p.phi,
              "iterations": iterations, "rollouts": ctx.rollouts - rollouts0,
              "seconds": time.perf_counter() - t0, "method": opts.method, "stopped": stopped,
              "keep": {c.name: float(v) for c, v in zip(keep, p.cv.values[1:], strict=True)},
              "error": p.err, "steps": ctx.rollout.steps}
    return p.lam, p.E, report
