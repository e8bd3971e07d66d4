"""The Jacobian continuation planner (paper, eqs. 20–22 and 41): choose a scheme, run it, certify.

The endogenous flow λ'(θ) = −γ J#(λ) (K(λ) − y_d) makes the error decay as
e(θ) = e0 e^{−γθ}; the plan is its limit θ → ∞. :func:`plan` runs one of the schemes of
:mod:`dcji_pin.schemes` (``homotopy``, ``flow``, ``euler``) on an RK4 grid of
``options.steps`` steps, then certifies the end point on the continuous system
(:mod:`dcji_pin.certify`), refining the grid as needed, and returns a :class:`PlanResult`
whose trajectory and metrics are those of the accurate motion.

When the scheme fails on the straight output segment from K(λ0) to y_d (or its plan does
not certify), the planner tries up to ``options.restarts`` bent paths: a seeded waypoint
y_m in the output space (:func:`waypoint`), planned to from λ0 and then on to y_d from
there; ``PlanResult.strategy`` says which path produced the plan. If every path fails, the
first failure is raised, with the attempts in ``error.result["attempts"]``.

It stops with a specific error: :class:`~dcji_pin.errors.SingularJacobian` (σ_min of the
mobility matrix below ``singular_rtol`` · σ_max), :class:`~dcji_pin.errors.Diverged`
(non-finite values, or ‖e‖ > ``divergence_factor`` · ‖e0‖),
:class:`~dcji_pin.errors.IterationLimit`, :class:`~dcji_pin.errors.IntegrationError` (the
controls miss the goal on the continuous system at ``steps_max``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .certify import certify
from .errors import (
    ConstraintRankError,
    Diverged,
    IntegrationError,
    IterationLimit,
    PlanningError,
    SingularInputError,
    SingularJacobian,
    Stalled,
)
from .inverses import make_inverse
from .limits import limit_violations
from .metrics import metrics as path_metrics
from .options import SCHEMES, PlannerOptions, with_options
from .plan_result import FORMAT, FORMAT_VERSION, PlanResult
from .problem import Problem
from .schemes import SCHEME_RUN, Continuation, IterationRecord, ProgressFn
from .stages import check_constraints, run_stages
from .trajectory import Trajectory

__all__ = ["FORMAT", "FORMAT_VERSION", "SCHEMES", "IterationRecord", "PlanResult",
           "PlannerOptions", "PlanningError", "Problem", "plan", "waypoint", "with_options"]


def _conditioning(ctx: Continuation, lam: np.ndarray, traj: Trajectory) -> dict[str, float]:
    """σ_min of the mobility matrix over the iterations, of N(q) and max ‖ċ‖ along the motion."""
    sig = [h.sigma_min for h in ctx.history if math.isfinite(h.sigma_min)]
    ctx.rollout.evaluate(lam, jacobian=False, metric=False)  # N(q) at every stage, on the tape
    tape = ctx.rollout.tape
    rows_sigma = np.linalg.svd(tape.rows, compute_uv=False)[:, -1]  # (4N + 1,)
    i_rows = int(np.argmin(rows_sigma))
    i = np.arange(tape.n)  # stage i: step i // 4, at a = 0, ½, ½, 1 of it
    stage_t = ctx.rollout.h * (i // 4 + np.array([0.0, 0.5, 0.5, 1.0])[i % 4])
    speed = np.linalg.norm(traj.cdot, axis=1)
    i_speed = int(np.argmax(speed))
    return {"mobility_sigma_min": float(min(sig)) if sig else float("nan"),
            "rows_sigma_min": float(rows_sigma[i_rows]),
            "rows_sigma_min_t": float(min(stage_t[i_rows], traj.t[-1])),
            "speed_max": float(speed[i_speed]), "speed_max_t": float(traj.t[i_speed])}


RECOVERABLE = (Diverged, SingularJacobian, IterationLimit, Stalled, IntegrationError,
               SingularInputError, ConstraintRankError)
"""The failures after which the planner tries bent paths (``options.restarts``)."""


def waypoint(y0: np.ndarray, goal: np.ndarray, seed: int, k: int) -> np.ndarray:
    """The k-th waypoint (k = 1, 2, …) of a bent output path from y0 to y_d, (r,).

    y_m = y0 + ½ (y_d − y0) + ‖y_d − y0‖ ξ_k, ξ_k ~ U(−1, 1)^r from
    ``numpy.random.default_rng([seed, k])``: the midpoint, moved by up to the whole distance
    in each output component (reproducible). The scale was chosen on seeded joint-input
    trident snake goals that fail on the straight path: half the distance recovered 2 of 5,
    the whole distance 4 of 5.
    """
    xi = np.random.default_rng([seed, k]).uniform(-1.0, 1.0, goal.size)
    return y0 + 0.5 * (goal - y0) + float(np.linalg.norm(goal - y0)) * xi


def _run(ctx: Continuation, scheme):
    """Plan and certify on the straight output path; after a failure, on bent paths.

    Returns (λ, its rollout, iterations, :class:`~dcji_pin.certify.Certificate`, strategy).
    """
    problem, options = ctx.problem, ctx.options
    try:
        lam, E, iterations = scheme(ctx)
        return (*certify(ctx, lam, E, iterations, scheme), {"path": "straight"})
    except RECOVERABLE as exc:
        if options.restarts == 0:
            raise
        first = exc
    attempts = [{"path": "straight", "failure": type(first).__name__, "message": str(first)}]

    at_waypoint: dict[str, np.ndarray] = {}

    def legs(y_m: np.ndarray):
        """The scheme from λ0 to the waypoint, then from there to y_d (on ctx's grid)."""
        try:
            ctx.goal, ctx.lam0 = y_m, problem.lam0
            lam_m, _, _ = scheme(ctx)
            at_waypoint["lam"] = lam_m
            ctx.goal, ctx.lam0 = problem.goal, lam_m
            return scheme(ctx)
        finally:
            ctx.goal, ctx.lam0 = problem.goal, problem.lam0

    for k in range(1, options.restarts + 1):
        y_m = waypoint(ctx.y0, problem.goal, options.seed, k)
        ctx.events.append(f"{attempts[-1]['failure']} on the {attempts[-1]['path']} path; "
                          f"bent path {k} through the waypoint "
                          f"{np.array2string(y_m, precision=4)}")
        ctx.inverse = make_inverse(options.inverse, options.damping)
        ctx.use_grid(options.steps)
        try:
            lam, E, iterations = legs(y_m)
            out = certify(ctx, lam, E, iterations, lambda _ctx, y_m=y_m: legs(y_m))
            return (*out, {"path": "waypoint", "waypoint": y_m.tolist(),
                           "lam_waypoint": at_waypoint["lam"].tolist(), "attempts": attempts})
        except RECOVERABLE as exc:
            attempts.append({"path": f"waypoint {k}", "waypoint": y_m.tolist(),
                             "failure": type(exc).__name__, "message": str(exc)})
    first.args = (f"{first}; {options.restarts} bent paths through waypoints failed too",)
    if isinstance(getattr(first, "result", None), dict):
        first.result.update(attempts=attempts, history=list(ctx.history),
                            events=list(ctx.events))
    raise first


def plan(problem: Problem, options: PlannerOptions | None = None,
         progress: ProgressFn | None = None) -> PlanResult:
    """Plan a motion: find λ with k(q(T)) = y_d on the continuous system, by continuation.

    Args:
        problem: the :class:`~dcji_pin.problem.Problem`.
        options: the :class:`~dcji_pin.options.PlannerOptions` (defaults: DCJI, homotopy,
            tol 1e-9 on the RK4 map, tol_continuous 1e-6 on the continuous system).
        progress: called with each :class:`~dcji_pin.schemes.base.IterationRecord` as it
            is made.

    Raises:
        SingularJacobian, Diverged, IterationLimit, IntegrationError: see the module
            docstring; each keeps the partial history in ``error.result``.
        SingularInputError, ConstraintRankError: the system is singular along the motion.
        ConstraintViolation: an obstacle, joint limit or input bound of the problem cannot be
            met, up front or on the accurate motion (:mod:`dcji_pin.stages`).
    """
    options = (options or PlannerOptions()).validate()
    ctx = Continuation(problem, options, progress)
    scheme = SCHEME_RUN[options.scheme]
    lam, E, iterations, cert, strategy = _run(ctx, scheme)
    lam, E, iterations, cert, stages = run_stages(ctx, scheme, lam, E, iterations, cert)
    final_error = float(np.linalg.norm(E.K - problem.goal))
    if not math.isfinite(final_error):  # pragma: no cover - the schemes check every rollout
        raise Diverged(iterations, final_error, "the final rollout is not finite", ctx.partial())
    traj = cert.motion.sample(problem.system, problem.basis, ctx.rollout.t)
    constraints = check_constraints(ctx, traj, cert)
    conditioning = _conditioning(ctx, lam, traj)
    seconds = time.perf_counter() - ctx.t0
    mets = path_metrics(traj) if "x" in traj.coordinate_names else {}
    strategy["lam0"] = ctx.lam0_used.tolist()
    violations = limit_violations(problem.system.robot, traj)
    return PlanResult(problem, options, lam, final_error, iterations, ctx.rollouts - 1,
                      seconds, ctx.history, traj, mets, ctx.events, cert, conditioning, strategy,
                      violations, constraints, stages)
