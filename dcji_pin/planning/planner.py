"""The Jacobian continuation planner (paper, eqs. 20–22 and 41): choose a scheme, run it, certify.

The endogenous flow λ'(θ) = −γ J#(λ) (K(λ) − y_d) makes the error decay as
e(θ) = e0 e^{−γθ}; the plan is its limit θ → ∞. :func:`plan` runs one of the schemes of
:mod:`dcji_pin.planning.schemes` (``homotopy``, ``flow``, ``euler``) on an RK4 grid of
``options.steps`` steps, then certifies the end point on the continuous system
(:mod:`dcji_pin.planning.certify`), refining the grid as needed, and returns a :class:`PlanResult`
whose trajectory and metrics are those of the accurate motion.

When the scheme fails on the straight output segment from K(λ0) to y_d (or its plan does
not certify), the planner tries up to ``options.restarts`` alternatives
(:func:`~dcji_pin.planning.recovery.alternatives`): bent paths through a waypoint y_m in the
output space (a corner of the box from K(λ0) to y_d, or a seeded random point), planned to
from λ0 and then on to y_d from there, and the straight path from other, seeded starts;
``PlanResult.strategy`` says which produced the plan. If every one fails, the first failure
is raised, with the attempts in ``error.result["attempts"]``; ``max_rollouts`` bounds the
work of the whole plan (:class:`~dcji_pin.errors.PlanBudget`, a
:class:`~dcji_pin.errors.RolloutBudget`).

It stops with a specific error: :class:`~dcji_pin.errors.SingularJacobian` (σ_min of the
mobility matrix below ``singular_rtol`` · σ_max), :class:`~dcji_pin.errors.Diverged`
(non-finite values, or ‖e‖ > ``divergence_factor`` · ‖e0‖),
:class:`~dcji_pin.errors.IterationLimit`, :class:`~dcji_pin.errors.IntegrationError` (the
controls miss the goal on the continuous system at ``steps_max``).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ..errors import (
    ConstraintRankError,
    ConstraintViolation,
    Diverged,
    IntegrationError,
    IterationLimit,
    PlanBudget,
    PlanningError,
    RolloutBudget,
    SingularInputError,
    SingularJacobian,
    Stalled,
)
from ..motion.limit_violations import limit_violations
from ..motion.metrics import metrics as path_metrics
from ..motion.resources import check_memory, estimate_plan
from .certify import Certificate, certify
from .global_route.stage import plan_global
from .options import SCHEMES, PlannerOptions, with_options
from .pipeline import (
    check_constraints,
    coarse_steps,
    optimize_from_start,
    optimize_on_grids,
    run_stages,
)
from .problem import Problem
from .recovery import (
    Alternative,
    Strategy,
    alternatives,
    corner,
    corner_subsets,
    moving_start,
    waypoint,
)
from .result import FORMAT, FORMAT_VERSION, PlanResult
from .scales import check_scales
from .schemes import SCHEME_RUN, Continuation, Iterate, IterationRecord, Leg, ProgressFn, Scheme
from .state_constraints import check_feasible
from .torques import torques_along

if TYPE_CHECKING:
    from ..motion.trajectory import Trajectory

__all__ = ["FORMAT", "FORMAT_VERSION", "SCHEMES", "Alternative", "IterationRecord", "PlanResult",
           "PlannerOptions", "PlanningError", "Problem", "Strategy", "alternatives",
           "check_bounds", "corner", "corner_subsets", "moving_start", "plan", "waypoint",
           "with_options"]


def _conditioning(ctx: Continuation, lam: np.ndarray, traj: Trajectory) -> dict[str, float]:
    """σ_min of the mobility matrix over the iterations, of N(q) and max ‖ċ‖ along the motion."""
    sig = [h.sigma_min for h in ctx.history if math.isfinite(h.sigma_min)]
    ctx.rollout.evaluate(lam, jacobian=False, metric=False)  # N(q) at every stage, on the tape
    tape = ctx.rollout.tape
    rows_sigma = tape.sigma_min()  # (4N + 1,)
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
"""The failures after which the planner tries the alternatives (``options.restarts``); an
alternative's own :class:`~dcji_pin.errors.RolloutBudget` (``attempt_work``) too."""


def _run(ctx: Continuation, scheme: Scheme, steps: int | None = None, certified: bool = True,
         route=None) -> tuple[Iterate, Certificate | None, Strategy]:
    """Plan and certify on the straight output path; after a failure, the alternatives
    (:func:`~dcji_pin.planning.recovery.alternatives`): bent paths and other starts.

    Each alternative may use at most ``attempt_work`` (rollouts weighted by their grids'
    step counts; on a grid of ``steps`` < ``options.steps``, that many rollouts of it), and
    the whole plan ``max_rollouts`` rollouts (:class:`~dcji_pin.errors.PlanBudget`).
    ``steps``: the grid (default ``options.steps``); without ``certified`` the plan is the
    scheme's on that grid, not certified (the start of :func:`~dcji_pin.planning.pipeline.
    optimize_on_grids`), and its certificate None.

    ``route``: a global route's plan (:func:`dcji_pin.planning.global_route.track.follow_route`:
    called as ``route(ctx, scheme)``, it returns the :class:`Iterate` along the route), tried
    instead of the straight path and without the alternatives.

    Returns (the :class:`Iterate`, its :class:`~dcji_pin.planning.certify.Certificate`, the
    :class:`Strategy`).
    """
    problem, options = ctx.problem, ctx.options
    grid = options.steps if steps is None else steps
    work = options.attempt_work * min(grid / options.steps, 1.0)

    def certified_plan(found: Iterate, replan) -> tuple[Iterate, Certificate | None]:
        if not certified:
            return found, None
        return certify(ctx, found, replan)

    def straight(c: Continuation) -> Iterate:
        return scheme.run(c, c.plan_leg)

    if ctx.rollout.steps != grid:
        ctx.use_grid(grid)
    if route is not None:
        return (*certified_plan(route(ctx, scheme), lambda c: route(c, scheme)),
                Strategy("global"))
    try:
        return (*certified_plan(straight(ctx), straight), Strategy("straight"))
    except (*RECOVERABLE, RolloutBudget) as exc:
        if options.restarts == 0 or isinstance(exc, RolloutBudget):
            if isinstance(exc, RolloutBudget) and isinstance(exc.result, dict):
                exc.result["attempts"] = [{"path": "straight", "failure": "RolloutBudget",
                                           "message": str(exc), "rollouts": ctx.rollouts}]
            raise
        first = exc
    attempts = [{"path": "straight", "failure": type(first).__name__, "message": str(first),
                 "rollouts": ctx.rollouts}]
    at_waypoint: dict[str, np.ndarray] = {}

    def legs(alt: Alternative) -> Iterate:
        """The scheme from λ0 to the waypoint, then from there to y_d; or from the other
        start to y_d (on ctx's grid)."""
        goal = ctx.plan_leg.goal
        try:
            if not alt.bent:
                out = scheme.run(ctx, Leg(goal, alt.lam0))
                at_waypoint["start"] = ctx.lam0_used
                return out
            lam_m = scheme.run(ctx, Leg(alt.waypoint, ctx.plan_leg.lam0)).lam
            at_waypoint["lam"], at_waypoint["start"] = lam_m, ctx.lam0_used
            return scheme.run(ctx, Leg(goal, lam_m))
        finally:
            ctx.keep_start(at_waypoint.get("start"))

    label, before = "straight", 0
    try:
        for alt in alternatives(ctx.y0, problem.goal, problem.lam0, options.seed,
                                options.restart_perturbation, options.restarts,
                                problem.lam_scale):
            label = alt.label
            ctx.events.append(f"{attempts[-1]['failure']} on the {attempts[-1]['path']} path; "
                              + alt.describe(options.restart_perturbation))
            ctx.restart(grid)
            before = ctx.rollouts
            with ctx.within(work):
                try:
                    out = certified_plan(legs(alt), lambda _ctx, alt=alt: legs(alt))
                    if alt.bent:
                        how = Strategy("waypoint", waypoint=alt.waypoint,
                                       lam_waypoint=at_waypoint["lam"], alternative=label,
                                       attempts=attempts)
                    else:
                        how = Strategy("restart", alternative=label, attempts=attempts)
                    return (*out, how)
                except PlanBudget:
                    raise
                except (*RECOVERABLE, RolloutBudget) as exc:
                    attempts.append({"path": label, "failure": type(exc).__name__,
                                     "message": str(exc), "rollouts": ctx.rollouts - before})
    except PlanBudget as exc:
        attempts.append({"path": label, "failure": "RolloutBudget", "message": str(exc),
                         "rollouts": ctx.rollouts - before})
        first = exc
    else:
        first.extend(f"; {len(attempts) - 1} alternatives (bent paths, other starts) failed too")
    if isinstance(getattr(first, "result", None), dict):
        first.result.update(attempts=attempts, history=list(ctx.history),
                            events=list(ctx.events))
    raise first


def _attempt(ctx: Continuation, run, what: str, instead: str, work: float):
    """``run()`` (an optimised plan, as :func:`~dcji_pin.planning.pipeline.run_stages` returns it)
    within ``work`` (rollouts of ``steps`` RK4 steps), or None after a typed failure (recorded in
    ``ctx.events`` as ``what`` failed, ``instead`` next; ctx is reset to the plan's grid and
    inverse)."""
    before = ctx.rollouts
    with ctx.within(work):
        try:
            return run()
        except PlanBudget:
            raise
        except (*RECOVERABLE, ConstraintViolation, RolloutBudget) as exc:
            ctx.events.append(f"{what}: {type(exc).__name__} after {ctx.rollouts - before} "
                              f"rollouts ({exc}); {instead}")
            ctx.restart(ctx.options.steps)
            return None


def check_bounds(problem: Problem, options: PlannerOptions, memory_option: str = "memory_limit",
                 tol_option: str = "tol_continuous") -> None:
    """Refuse a plan before anything is allocated: a goal, start or horizon outside the
    rules of :mod:`dcji_pin.planning.scales` (OutOfRange), or an estimated memory above
    ``options.memory_limit`` (MemoryLimit, :mod:`dcji_pin.motion.resources`); the options are named
    ``memory_option`` and ``tol_option`` in the messages."""
    check_scales(problem.goal, problem.c0, problem.basis.T, options.tol_continuous, tol_option)
    check_memory(estimate_plan(problem.system, problem.basis.k, options.steps,
                               options.steps_max, options.optimize is not None),
                 options.memory_limit, memory_option)


def plan(problem: Problem, options: PlannerOptions | None = None,
         progress: ProgressFn | None = None, route=None) -> PlanResult:
    """Plan a motion: find λ with k(q(T)) = y_d on the continuous system, by continuation.

    Args:
        problem: the :class:`~dcji_pin.planning.problem.Problem`.
        options: the :class:`~dcji_pin.planning.options.PlannerOptions` (defaults: DCJI, homotopy,
            tol 1e-9 on the RK4 map, tol_continuous 1e-6 on the continuous system).
        progress: called with each :class:`~dcji_pin.planning.schemes.base.IterationRecord` as it
            is made.
        route: a global route's plan to start from instead of the straight path (see
            :func:`_run`). With ``problem.global_route`` set and no route, the global stage
            plans (:func:`dcji_pin.planning.global_route.plan_global`: OMPL's route first).

    Raises:
        SingularJacobian, Diverged, IterationLimit, IntegrationError: see the module
            docstring; each keeps the partial history in ``error.result``.
        SingularInputError, ConstraintRankError: the system is singular along the motion.
        ConstraintViolation: an obstacle, joint limit or input bound of the problem cannot be
            met, up front or on the accurate motion (:mod:`dcji_pin.planning.pipeline`).
        TimeLimit: the plan ran past ``options.time_limit``.
        OutOfRange, MemoryLimit: refused up front (:func:`check_bounds`).
    """
    options = (options or PlannerOptions()).validate()
    check_bounds(problem, options)
    if route is None and getattr(problem, "global_route", None) is not None:
        return plan_global(problem, options, progress, plan)  # it plans here with a route
    if problem.has_state_constraints:
        check_feasible(problem)   # a goal inside an obstacle fails before any planning
    ctx = Continuation(problem, options, progress)
    scheme = SCHEME_RUN[options.scheme]
    first, strategy = None, Strategy("straight")
    coarse = (coarse_steps(options, problem.basis)
              if options.optimize is not None and not problem.has_state_constraints else 0)
    from_start = (options.optimize is not None and options.optimize_start == "lam0"
                  and route is None)
    if coarse:
        coarse_strategy = [Strategy("optimize_from_start")]  # the plain plan's, once it ran

        def plain(c: Continuation) -> Iterate:
            """The plan of the inverse on the coarse grid, alternatives included."""
            found, _, coarse_strategy[0] = _run(c, scheme, coarse, certified=False, route=route)
            return found

        first = _attempt(ctx, lambda: optimize_on_grids(ctx, scheme, coarse, plain),
                         f"the optimisation from the coarse grid of {coarse} steps",
                         f"all of it on {options.steps} steps"
                         + (" from the plan" if from_start else "") + " instead",
                         math.inf if not from_start
                         else options.attempt_work * coarse / options.steps)
        strategy = replace(coarse_strategy[0], coarse_steps=coarse)
    elif from_start:
        first = _attempt(ctx, lambda: optimize_from_start(ctx), "optimize_start 'lam0'",
                         "optimising from the plan instead", options.attempt_work)
        strategy = Strategy("optimize_from_start")
    if first is not None:
        found, cert, stages = first
    else:
        found, cert, strategy = _run(ctx, scheme, route=route)
        found, cert, stages = run_stages(ctx, found, cert)
    lam, E, iterations = found
    final_error = float(np.linalg.norm(E.K - problem.goal))
    if not math.isfinite(final_error):  # pragma: no cover - the schemes check every rollout
        raise Diverged(iterations, final_error, "the final rollout is not finite", ctx.partial())
    traj = cert.motion.sample(problem.system, problem.basis, ctx.rollout.t)
    constraints = check_constraints(ctx, traj, cert)
    conditioning = _conditioning(ctx, lam, traj)
    seconds = time.perf_counter() - ctx.t0
    mets = path_metrics(traj) if "x" in traj.coordinate_names else {}
    strategy = replace(strategy, lam0=ctx.lam0_used)
    violations = limit_violations(problem.system.robot, traj)
    traj, dynamics = torques_along(problem, lam, traj, ctx.events, options.kernel)
    return PlanResult(problem, options, lam, final_error, iterations, ctx.rollouts - 1,
                      seconds, ctx.history, traj, mets, ctx.events, cert, conditioning,
                      strategy.to_dict(), violations, constraints, stages, dynamics)
