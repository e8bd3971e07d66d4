"""The stages after the plain plan: keep the state constraints, lower the objective, certify.

When the problem has state constraints (obstacles, joint limits, input bounds:
:attr:`Problem.has_state_constraints <dcji_pin.problem.Problem.has_state_constraints>`) or
the options name an objective (``PlannerOptions.optimize``), the plan λ* of the chosen inverse
is moved along K(λ) = y_d:

1. :func:`dcji_pin.state_constraints.enforce` drives every constraint's penalty to zero;
2. :func:`dcji_pin.optimize.minimize` lowers the objective (:func:`objective`: the energy,
   or a user's :class:`~dcji_pin.functional.RunningCost`), holding the penalties
   near zero (``keep``, soft terms), and ``enforce`` runs once more when there are
   constraints, so the optimised plan meets them as the stage asks;
3. :func:`dcji_pin.certify.certify` certifies the end point on the continuous system again
   (a finer grid runs the scheme and both stages again when Newton cannot correct it);
4. :func:`dcji_pin.state_constraints.report` checks every constraint on the accurate motion
   (its samples on the final grid's nodes and between them): a violation is a
   :class:`~dcji_pin.errors.ConstraintViolation`, never a success.

:func:`optimize_from_start` does without the plain plan: the merit SQP of
:func:`dcji_pin.optimize.minimize` runs from λ0 itself (its −e row drives K to y_d while the
objective drops), then stages 1 (after it), 3 and 4 as above. On the paper's problem it
needs 24 (body inputs) and 111 (joint inputs) rollouts where the plain plan and the
optimisation after it need 52 and 120 (``benchmarks/bench_energy.py``). A start where the SQP
does not reach K = y_d is a :class:`~dcji_pin.errors.Diverged`, after which the planner's
own path (scheme, stages) remains.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .certify import Certificate, certify
from .errors import Diverged, ProblemError
from .functional import Energy, RunningCost, SavedCost
from .optimize import minimize
from .rollout import Endogenous
from .schemes import Continuation
from .state_constraints import Penalty, build, enforce, report
from .state_constraints.report import require

__all__ = ["OBJECTIVE_COSTS", "check_constraints", "objective", "optimize_from_start",
           "run_stages"]

OBJECTIVE_COSTS: dict[str, Callable[[], RunningCost]] = {"energy": Energy}
"""The running cost of each ``PlannerOptions.optimize`` name."""


def objective(optimize: str | RunningCost) -> RunningCost:
    """The running cost ``PlannerOptions.optimize`` names (:data:`OBJECTIVE_COSTS`) or is.

    Raises:
        ProblemError: a :class:`~dcji_pin.functional.SavedCost` (a user's cost read back from
            results.json by name only), which cannot be evaluated.
    """
    if isinstance(optimize, SavedCost):
        raise ProblemError("optimize", optimize.name, optimize.reason)
    return OBJECTIVE_COSTS[optimize]() if isinstance(optimize, str) else optimize


def _improve(ctx: Continuation, lam: np.ndarray, E: Endogenous, records: dict):
    """Stages 1 and 2 on ctx's grid; their records go into ``records``."""
    problem, options = ctx.problem, ctx.options
    if problem.has_state_constraints:
        lam, E, records["constraints"] = enforce(ctx, lam, E)
    if options.optimize is not None:
        keep = [Penalty(con) for con in build(problem)]
        lam, E, records["objective"] = minimize(ctx, lam, E, objective(options.optimize),
                                                keep=keep)
        if problem.has_state_constraints:   # the optimiser holds them only as soft penalties
            lam, E, records["constraints_after_objective"] = enforce(ctx, lam, E)
    return lam, E


def run_stages(ctx: Continuation, scheme, lam: np.ndarray, E: Endogenous, iterations: int,
               cert: Certificate) -> tuple[np.ndarray, Endogenous, int, Certificate, dict]:
    """The stages on the certified plan λ (see the module); returns (λ, its rollout,
    iterations, the new :class:`~dcji_pin.certify.Certificate`, the stages' records:
    ``"constraints"``, ``"objective"`` and ``"constraints_after_objective"``, each present
    when its stage ran). Without
    constraints or objective, the plan comes back unchanged with no records.

    Raises:
        ConstraintViolation: a constraint cannot be met (see
            :func:`dcji_pin.state_constraints.enforce`).
        IntegrationError: the moved plan does not certify up to ``steps_max``.
    """
    problem, options = ctx.problem, ctx.options
    if not (problem.has_state_constraints or options.optimize is not None):
        return lam, E, iterations, cert, {}
    records: dict = {}
    lam, E = _improve(ctx, lam, E, records)

    def replan(c: Continuation):
        lam_r, E_r, it = scheme(c)
        lam_r, E_r = _improve(c, lam_r, E_r, records)
        return lam_r, E_r, max(it, c.history[-1].iteration if c.history else it)

    iterations = max(iterations, ctx.history[-1].iteration if ctx.history else iterations)
    lam, E, iterations, cert = certify(ctx, lam, E, iterations, replan)
    return lam, E, iterations, cert, records


def check_constraints(ctx: Continuation, trajectory, cert: Certificate) -> list[dict]:
    """Every constraint's worst value on the accurate motion (:func:`report`, between the
    nodes too); raises :class:`~dcji_pin.errors.ConstraintViolation` for the worst violated
    one. Empty when the problem has no state constraints."""
    if not ctx.problem.has_state_constraints:
        return []
    entries = report(ctx.problem, trajectory, cert.motion)
    require(entries, ctx.partial())
    return entries


def _from_start(ctx: Continuation) -> tuple[np.ndarray, Endogenous, int, dict]:
    """The SQP from ctx's λ0 (start-at-rest rule included) on ctx's grid, then the
    constraint stage; Diverged when it does not reach K = y_d."""
    problem, options = ctx.problem, ctx.options
    lam0, E0, _ = ctx.start()
    keep = [Penalty(con) for con in build(problem)]
    records: dict = {}
    try:
        lam, E, records["objective"] = minimize(ctx, lam0, E0, objective(options.optimize),
                                                keep=keep)
    except ProblemError as exc:
        if exc.field != "lam":  # pragma: no cover - bad options are raised before
            raise
        raise Diverged(ctx.history[-1].iteration if ctx.history else 0, float("nan"),
                       f"the SQP from lam0 did not reach K = y_d ({exc})",
                       ctx.partial()) from None
    if problem.has_state_constraints:
        lam, E, records["constraints_after_objective"] = enforce(ctx, lam, E)
    iterations = ctx.history[-1].iteration if ctx.history else 0
    return lam, E, iterations, records


def optimize_from_start(ctx: Continuation) -> tuple[np.ndarray, Endogenous, int, Certificate,
                                                    dict]:
    """The optimised plan without the plain plan: ``options.optimize`` lowered by the merit
    SQP from λ0, certified on the continuous system (see the module).

    Args:
        ctx: a fresh :class:`~dcji_pin.schemes.base.Continuation` of a problem whose
            options name an objective.

    Returns:
        (λ, its rollout, iterations, the :class:`~dcji_pin.certify.Certificate`, the
        records: ``"objective"``, and ``"constraints_after_objective"`` with state
        constraints), as :func:`run_stages` returns them.

    Raises:
        ProblemError: ``options.optimize`` is None, or a
            :class:`~dcji_pin.functional.SavedCost`.
        Diverged: the SQP from λ0 does not reach K = y_d (on a refined grid too).
        ConstraintViolation, IntegrationError: as :func:`run_stages`.
    """
    if ctx.options.optimize is None:
        raise ProblemError("optimize", None, "optimize_from_start needs an objective")
    lam, E, iterations, records = _from_start(ctx)

    def replan(c: Continuation):
        lam_r, E_r, it, rec = _from_start(c)
        records.update(rec)
        return lam_r, E_r, it

    lam, E, iterations, cert = certify(ctx, lam, E, iterations, replan)
    return lam, E, iterations, cert, records
