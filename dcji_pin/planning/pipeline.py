"""The stages after the plain plan: keep the state constraints, lower the objective, certify.

When the problem has state constraints (obstacles, joint limits, input bounds:
:attr:`Problem.has_state_constraints <dcji_pin.planning.problem.Problem.has_state_constraints>`) or
the options name an objective (``PlannerOptions.optimize``), the plan λ* of the chosen inverse
is moved along K(λ) = y_d:

1. :func:`dcji_pin.planning.state_constraints.enforce` drives every constraint's penalty to zero;
2. :func:`dcji_pin.planning.optimize.minimize` lowers the objective (:func:`objective`: the energy,
   or a user's :class:`~dcji_pin.motion.costs.RunningCost`), holding the penalties
   near zero (``keep``, soft terms), and ``enforce`` runs once more when there are
   constraints, so the optimised plan meets them as the stage asks;
3. :func:`dcji_pin.planning.certify.certify` certifies the end point on the continuous system again
   (where Newton cannot correct the moved plan on a finer grid, stages 1 and 2 run there
   again from it);
4. :func:`dcji_pin.planning.state_constraints.report` checks every constraint on the accurate motion
   (its samples on the final grid's nodes and between them): a violation is a
   :class:`~dcji_pin.errors.ConstraintViolation`, never a success.

:func:`optimize_from_start` does without the plain plan: the merit SQP of
:func:`dcji_pin.planning.optimize.minimize` runs from λ0 itself (its −e row drives K to y_d while
the objective drops), then stages 1 (after it), 3 and 4 as above. A start where the SQP does not
reach K = y_d is a :class:`~dcji_pin.errors.Diverged`, after which the planner's own path
(scheme, stages) remains.

:func:`optimize_on_grids` (the planner's default with an objective) runs the plan, or the SQP
from λ0, and stages 1 and 2 on a coarse grid (:func:`coarse_steps`), then stages 1 and 2
again on the plan's grid from the coarse optimum (the SQP keeps its BFGS model,
:class:`~dcji_pin.planning.optimize.Curvature`), then 3 and 4 (where the certification's Newton
cannot correct the optimum on a refined grid, stages 1 and 2 run there again from it, not
the scheme from λ0). The measured comparison of the ways is
``benchmarks/bench_energy.py`` (docs, "Minimum-energy plans").
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..errors import Diverged, ProblemError
from ..motion.costs import Energy, RunningCost, SavedCost
from ..motion.torque_cost import TorqueCost
from .certify import Certificate, certify
from .optimize import Curvature, OptimizeOptions, minimize
from .schemes.values import Iterate
from .state_constraints import Penalty, build, enforce, report
from .state_constraints.report import require

if TYPE_CHECKING:
    from ..motion.rollout import Endogenous
    from .schemes.base import Continuation, Scheme

__all__ = ["OBJECTIVE_COSTS", "OBJECTIVE_OPTIONS", "check_constraints", "coarse_steps", "objective",
           "optimize_from_start", "optimize_on_grids", "run_stages"]

OBJECTIVE_COSTS: dict[str, Callable[[], RunningCost]] = {"energy": Energy,
                                                         "torque": TorqueCost}
"""The running cost of each ``PlannerOptions.optimize`` name."""

OBJECTIVE_OPTIONS: dict[str, OptimizeOptions] = {"torque": OptimizeOptions(stall=1e-3)}
"""The optimiser's options of a ``PlannerOptions.optimize`` name, where not the defaults:
the torques' minimum lies at the end of a long flat valley (on the paper's problem ∫ τᵀ τ dt
still falls after 200 SQP steps), so their SQP stops when 10 steps lowered it by less
than 1 % (:class:`~dcji_pin.planning.optimize.OptimizeOptions` ``stall``). Used where the
``minimize`` group of the options is left at its defaults."""


def objective(optimize: str | RunningCost) -> RunningCost:
    """The running cost ``PlannerOptions.optimize`` names (:data:`OBJECTIVE_COSTS`) or is.

    Raises:
        ProblemError: a :class:`~dcji_pin.motion.costs.SavedCost` (a user's cost read back from
            results.json by name only), which cannot be evaluated.
    """
    if isinstance(optimize, SavedCost):
        raise ProblemError("optimize", optimize.name, optimize.reason)
    return OBJECTIVE_COSTS[optimize]() if isinstance(optimize, str) else optimize


def _improve(ctx: Continuation, lam: np.ndarray, E: Endogenous, records: dict,
             curvature: Curvature | None = None):
    """Stages 1 and 2 on ctx's grid; their records go into ``records``."""
    problem, options = ctx.problem, ctx.options
    if problem.has_state_constraints:
        lam, E, records["constraints"] = enforce(ctx, lam, E, options.enforce)
    if options.optimize is not None:
        keep = [Penalty(con) for con in build(problem)]
        lam, E, records["objective"] = _minimize(ctx, lam, E, objective(options.optimize),
                                                 keep, curvature)
        if problem.has_state_constraints:   # the optimiser holds them only as soft penalties
            lam, E, records["constraints_after_objective"] = enforce(ctx, lam, E, options.enforce)
    return lam, E


def run_stages(ctx: Continuation, found: Iterate, cert: Certificate
               ) -> tuple[Iterate, Certificate, dict]:
    """The stages on the certified plan ``found`` (see the module); returns (the moved
    :class:`~dcji_pin.planning.schemes.values.Iterate`, the new
    :class:`~dcji_pin.planning.certify.Certificate`, the stages' records: ``"constraints"``,
    ``"objective"`` and ``"constraints_after_objective"``, each present when its stage ran).
    Without constraints or objective, the plan comes back unchanged with no records.

    Raises:
        ConstraintViolation: a constraint cannot be met (see
            :func:`dcji_pin.planning.state_constraints.enforce`).
        IntegrationError: the moved plan does not certify up to ``steps_max``.
    """
    problem, options = ctx.problem, ctx.options
    if not (problem.has_state_constraints or options.optimize is not None):
        return found, cert, {}
    records: dict = {}
    curvature = Curvature()
    lam, E = _improve(ctx, found.lam, found.E, records, curvature)
    moved = Iterate(lam, E, max(found.iteration, ctx.last_iteration))
    found, cert = certify(ctx, moved, _from_here(lam, records, curvature))
    return found, cert, records


def _from_here(lam: np.ndarray, records: dict, curvature: Curvature):
    """The certification's replan on a refined grid after the stages: stages 1 and 2 again
    from λ (the moved plan: the finer grid's is near it), not the scheme from λ0 and both
    stages after it."""
    def replan(c: Continuation) -> Iterate:
        lam_r, E_r = _improve(c, lam, c.evaluate(lam, c.last_iteration), records, curvature)
        return Iterate(lam_r, E_r, c.last_iteration)
    return replan


def check_constraints(ctx: Continuation, trajectory, cert: Certificate) -> list[dict]:
    """Every constraint's worst value on the accurate motion (:func:`report`, between the
    nodes too); raises :class:`~dcji_pin.errors.ConstraintViolation` for the worst violated
    one. Empty when the problem has no state constraints."""
    if not ctx.problem.has_state_constraints:
        return []
    entries = report(ctx.problem, trajectory, cert.motion)
    require(entries, ctx.partial())
    return entries


def _minimize(ctx: Continuation, lam: np.ndarray, E: Endogenous, cost: RunningCost,
              keep: list, curvature: Curvature | None, what: str = "the optimisation"):
    """:func:`~dcji_pin.planning.optimize.minimize`; Diverged when it does not reach K = y_d."""
    try:
        options = ctx.options.minimize
        named = OBJECTIVE_OPTIONS.get(ctx.options.optimize) \
            if isinstance(ctx.options.optimize, str) else None
        if named is not None and options == OptimizeOptions():  # unless the group is set
            options = named
        return minimize(ctx, lam, E, cost, keep=keep, options=options, curvature=curvature)
    except ProblemError as exc:
        if exc.field != "lam":  # pragma: no cover - bad options are raised before
            raise
        raise Diverged(ctx.last_iteration, float("nan"),
                       f"{what} did not reach K = y_d ({exc})",
                       ctx.partial()) from None


def _from_start(ctx: Continuation, curvature: Curvature | None = None
                ) -> tuple[Iterate, dict]:
    """The SQP from the problem's λ0 (start-at-rest rule included) on ctx's grid, then the
    constraint stage; Diverged when it does not reach K = y_d."""
    problem, options = ctx.problem, ctx.options
    lam0, E0, _ = ctx.start(ctx.plan_leg)
    keep = [Penalty(con) for con in build(problem)]
    records: dict = {}
    lam, E, records["objective"] = _minimize(ctx, lam0, E0, objective(options.optimize),
                                             keep, curvature, "the SQP from lam0")
    if problem.has_state_constraints:
        lam, E, records["constraints_after_objective"] = enforce(ctx, lam, E, options.enforce)
    return Iterate(lam, E, ctx.last_iteration), records


def optimize_from_start(ctx: Continuation) -> tuple[Iterate, Certificate, dict]:
    """The optimised plan without the plain plan: ``options.optimize`` lowered by the merit
    SQP from λ0, certified on the continuous system (see the module).

    Args:
        ctx: a fresh :class:`~dcji_pin.planning.schemes.base.Continuation` of a problem whose
            options name an objective.

    Returns:
        (the :class:`~dcji_pin.planning.schemes.values.Iterate`, the
        :class:`~dcji_pin.planning.certify.Certificate`, the records: ``"objective"``, and
        ``"constraints_after_objective"`` with state constraints), as :func:`run_stages`
        returns them.

    Raises:
        ProblemError: ``options.optimize`` is None, or a
            :class:`~dcji_pin.motion.costs.SavedCost`.
        Diverged: the SQP from λ0 does not reach K = y_d (on a refined grid too).
        ConstraintViolation, IntegrationError: as :func:`run_stages`.
    """
    if ctx.options.optimize is None:
        raise ProblemError("optimize", None, "optimize_from_start needs an objective")
    found, records = _from_start(ctx)

    def replan(c: Continuation) -> Iterate:
        again, rec = _from_start(c)
        records.update(rec)
        return again

    found, cert = certify(ctx, found, replan)
    return found, cert, records


def coarse_steps(options, basis) -> int:
    """The coarse grid of an optimisation (``PlannerOptions.coarse_steps``), or 0 for none.

    ``None`` (the default) gives ⌈steps / 4⌉, at least 2k (k basis functions per input, so
    that the metric R(λ) is resolved), rounded up to an even count (Simpson's rule); a grid
    not coarser than ``steps`` means none.

    Raises:
        ProblemError: a given ``coarse_steps`` below k (R(λ) would be singular there).
    """
    n = options.coarse_steps
    if n is None:
        n = max(-(-options.steps // 4), 2 * basis.k)
        n += n % 2
    elif 0 < n < basis.k:
        raise ProblemError("coarse_steps", n, f"a grid of fewer steps than the basis's "
                                              f"{basis.k} functions per input makes the "
                                              f"metric R(λ) singular; use 0 or >= {basis.k}")
    return int(n) if 0 < n < options.steps else 0


def _joined(coarse: dict, fine: dict) -> dict:
    """The objective record of an optimisation on two grids: the fine grid's, with the
    start ("before") of the coarse one and the sums of both."""
    out = dict(fine)
    for key in ("before", "objective_phi_before", "start_error"):
        out[key] = coarse[key]
    for key in ("iterations", "rollouts", "seconds"):
        out[key] = coarse[key] + fine[key]
    out["before_steps"] = coarse["steps"]
    out["grids"] = [{k: rec[k] for k in ("steps", "iterations", "rollouts", "after", "error",
                                         "stopped")} for rec in (coarse, fine)]
    return out


def optimize_on_grids(ctx: Continuation, scheme: Scheme, coarse: int,
                      plain: Callable[[Continuation], Iterate] | None = None
                      ) -> tuple[Iterate, Certificate, dict]:
    """The optimised plan by grid sequencing: its start and most of the optimisation on a
    coarse grid, the rest on the plan's grid, then the certification.

    On ``coarse`` RK4 steps: the plain plan (``plain(ctx)`` -> an
    :class:`~dcji_pin.planning.schemes.values.Iterate`, by default ``scheme`` on ctx's grid;
    the planner passes its own, with the alternatives to the straight path, on ctx's grid;
    not certified: it is not returned) and stages 1 and 2 after it, or with
    ``optimize_start = "lam0"`` the SQP from λ0. A rollout there costs about coarse / steps
    of one on the plan's grid, and the optimum of the coarse discretisation lies within its
    discretisation error (O(h⁴)) of the fine one's. Then on ``options.steps``: stages 1 and 2
    again from the coarse optimum, the SQP starting with the coarse run's BFGS model
    (:class:`~dcji_pin.planning.optimize.Curvature`), so that a few iterations finish it;
    then :func:`~dcji_pin.planning.certify.certify` as always, except that a refined grid
    where Newton cannot correct the optimum runs stages 1 and 2 again from it, not the
    scheme from λ0.

    The planner uses it for problems without state constraints (the constraint stage is
    not reliable on the coarse grid: the joint-input trident snake within its joint limits
    fails there); it runs stages 1 and 2 there too when called on a problem with them.

    Returns:
        as :func:`run_stages`; ``records["objective"]`` has the coarse start's cost as
        "before" (``before_steps``: its grid), the sums of both grids' iterations, rollouts
        and seconds, and each grid's own in ``grids``; ``records["coarse"]`` the coarse
        grid's records.

    Raises:
        Diverged and the scheme's errors on either grid (the planner then goes its
        one-grid way); ConstraintViolation, IntegrationError: as :func:`run_stages`.
    """
    options = ctx.options
    if options.optimize is None:
        raise ProblemError("optimize", None, "optimize_on_grids needs an objective")
    curvature = Curvature()
    coarse_records: dict = {}
    ctx.use_grid(coarse)
    if options.optimize_start == "lam0":
        found, coarse_records = _from_start(ctx, curvature)
        lam, E = found.lam, found.E
    else:
        found = plain(ctx) if plain is not None else scheme.run(ctx, ctx.plan_leg)
        lam, E = _improve(ctx, found.lam, found.E, coarse_records, curvature)
    ctx.use_grid(options.steps)
    records: dict = {}
    lam, E = _improve(ctx, lam, E, records, curvature)
    records["objective"] = _joined(coarse_records["objective"], records["objective"])
    records["coarse"] = coarse_records
    moved = Iterate(lam, E, max(found.iteration, ctx.last_iteration))
    found, cert = certify(ctx, moved, _from_here(lam, records, curvature))
    return found, cert, records
