"""Errors while planning (a Jacobian inverse, the schemes, the certification, the budget), and
of the result folders, sweeps and viewer after it."""

from __future__ import annotations

import math
import os

from .inputs import DcjiError

__all__ = [
    "ConstraintViolation",
    "Diverged",
    "ExtraMissing",
    "FolderLocked",
    "IntegrationError",
    "IterationLimit",
    "NoRoute",
    "PlanningError",
    "ResultError",
    "RolloutBudget",
    "SingularJacobian",
    "SingularMatrixError",
    "Stalled",
    "SweepError",
    "TimeLimit",
    "ViewerError",
]


class SingularMatrixError(DcjiError):
    """A matrix that a Jacobian inverse must invert is singular to working precision.

    Raised by :mod:`dcji_pin.planning.inverses` when neither Cholesky nor LU can factor the mobility
    matrix J Jᵀ, D = J R⁻¹ Jᵀ (e.g. J has a zero row) or the metric R; the planner turns it
    into :class:`SingularJacobian` (or switches to the damped inverse).

    Attributes:
        matrix: which matrix ("J Jᵀ", "J R⁻¹ Jᵀ", "R", ...).
        sigma_min: its smallest eigenvalue, clipped at 0 (symmetric positive semi-definite).
        sigma_max: its largest eigenvalue.
    """

    def __init__(self, matrix: str, sigma_min: float, sigma_max: float):
        self.matrix = matrix
        self.sigma_min = float(sigma_min)
        self.sigma_max = float(sigma_max)
        super().__init__(f"{matrix} is singular: sigma_min = {self.sigma_min:.3e}, "
                         f"sigma_max = {self.sigma_max:.3e}")


class ViewerError(DcjiError):
    """The viewer cannot run: a dependency is missing or broken, or its server failed.

    Attributes:
        missing: what is missing or broken (an importable module name, or "meshcat server").
        hint: how to fix it (an install command, or the server's own error output).
    """

    def __init__(self, missing: str, hint: str, reason: str | None = None):
        self.missing = missing
        self.hint = hint
        self.reason = reason or f"'{missing}' is not installed"
        super().__init__(f"viewer: {self.reason}; {hint}")


class ResultError(DcjiError):
    """A result folder or file cannot be used (missing, not JSON, wrong layout, unwritable).

    Attributes:
        path: the folder or file.
        reason: what is wrong with it.
    """

    def __init__(self, path: str | os.PathLike[str], reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class SweepError(DcjiError):
    """A sweep cannot start: a bad sweep file, output folder or scheduler address.

    Attributes:
        path: the sweep file, output folder or scheduler address.
        key: the dotted key at fault ("" for the whole thing).
        reason: what is wrong.
    """

    def __init__(self, path: str | os.PathLike[str], key: str, reason: str):
        self.path = str(path)
        self.key = key
        self.reason = reason
        where = f" [{key}]" if key else ""
        super().__init__(f"{self.path}{where}: {reason}")


class PlanningError(DcjiError):
    """The planner stopped without a plan. ``result`` keeps the partial history."""

    def __init__(self, message: str, result: object = None):
        self.result = result
        super().__init__(message)


class SingularJacobian(PlanningError):
    """A mobility matrix lost rank during planning.

    Attributes:
        iteration: the iteration at which it happened.
        sigma_min: smallest singular value of the mobility matrix.
        threshold: the threshold it fell below (singular_rtol × sigma_max).
        sigma_max: the largest singular value (nan when not known).
    """

    def __init__(self, iteration: int, sigma_min: float, threshold: float, result: object = None,
                 hint: str = "", sigma_max: float = float("nan")):
        self.iteration = iteration
        self.sigma_min = float(sigma_min)
        self.threshold = float(threshold)
        self.sigma_max = float(sigma_max)
        self.hint = hint
        relative = (f" (singular_rtol × sigma_max, sigma_max = {self.sigma_max:.3g})"
                    if math.isfinite(self.sigma_max) else "")
        super().__init__(
            f"singular Jacobian at iteration {iteration}: sigma_min of the mobility matrix "
            f"= {self.sigma_min:.3g} <= {self.threshold:.3g}{relative}"
            + (f"; {hint}" if hint else ""),
            result,
        )


class Diverged(PlanningError):
    """The error grew without bound or a value became non-finite.

    Attributes:
        iteration: the iteration.
        error: ‖e‖ there (may be nan / inf).
    """

    def __init__(self, iteration: int, error: float, reason: str, result: object = None):
        self.iteration = iteration
        self.error = float(error)
        super().__init__(f"diverged at iteration {iteration}: {reason} (‖e‖ = {error:.3e})",
                         result)


class IterationLimit(PlanningError):
    """The planner reached its iteration limit before the tolerance.

    Attributes:
        iterations: the limit.
        error: ‖e‖ at the end.
        tol: the tolerance asked for.
    """

    def __init__(self, iterations: int, error: float, tol: float, result: object = None):
        self.iterations = iterations
        self.error = float(error)
        self.tol = float(tol)
        super().__init__(
            f"iteration limit {iterations} reached with ‖e‖ = {error:.3e} > tol = {tol:.1e}",
            result,
        )


class Stalled(PlanningError):
    """‖e‖ has not dropped over a window of iterations: the plan stopped early.

    Attributes:
        iteration: the iteration at which it stopped.
        error: ‖e‖ there.
        best: the smallest ‖e‖ reached, at iteration ``best_iteration``.
        window: the window [iterations] without a drop of ‖e‖ by 1 %.
    """

    def __init__(self, iteration: int, error: float, best: float, best_iteration: int,
                 window: int, result: object = None):
        self.iteration = iteration
        self.error = float(error)
        self.best = float(best)
        self.best_iteration = best_iteration
        self.window = window
        super().__init__(f"stalled at iteration {iteration}: ‖e‖ = {self.error:.3e} has not "
                         f"dropped below 0.99 × {self.best:.3e} (iteration {best_iteration}) "
                         f"in {window} iterations", result)


class IntegrationError(PlanningError):
    """The plan's controls do not reach the goal on the continuous system within tolerance.

    The planner refines its RK4 grid until the controls, integrated by an accurate
    independent integrator, land within ``tol`` of the goal; this is raised when the grid
    limit is reached first, or when the accurate integration itself fails.

    Attributes:
        error: the continuous end-point error ‖k(q(T)) − y_d‖ reached (nan if none).
        tol: ``tol_continuous``, the tolerance asked for.
        steps: the RK4 step count of the last grid tried (0 if none).
    """

    def __init__(self, error: float, tol: float, steps: int, reason: str, result: object = None):
        self.error = float(error)
        self.tol = float(tol)
        self.steps = int(steps)
        super().__init__(f"{reason} (continuous ‖e‖ = {self.error:.3e}, "
                         f"tol_continuous = {self.tol:.1e}, {self.steps} RK4 steps)", result)


class ConstraintViolation(PlanningError):
    """A state or input constraint cannot be met: the problem is infeasible up front (goal
    inside an obstacle, start in collision, input bounds too small for the motion in T), or
    the constraint stage (:func:`dcji_pin.planning.state_constraints.enforce`) could not drive it to
    zero with the end point kept.

    Attributes:
        constraint: the constraint's name ("base / circle (0.5, 0) r 0.15", ...).
        worst: its worst slack (clearance [m], joint-limit margin [rad or m], u_max − |u|),
            negative when violated.
        t: when the worst value is reached [s] (nan when it is not a time: the goal).
        reason: what was found.
    """

    def __init__(self, constraint: str, worst: float, t: float, reason: str,
                 result: object = None):
        self.constraint = constraint
        self.worst = float(worst)
        self.t = float(t)
        self.reason = reason
        at = f" at t = {self.t:.4g} s" if self.t == self.t else ""
        super().__init__(f"{constraint}: {reason} (worst slack {self.worst:.4g}{at})", result)


class RolloutBudget(PlanningError):
    """The plan used up its budget of rollouts (``PlannerOptions.max_rollouts``) over every
    path and grid it tried (raised as the subclass :class:`PlanBudget`), or one alternative
    used up its share of work (``attempt_work``): a deterministic bound on the work of a plan.

    Attributes:
        rollouts: rollouts run when it stopped.
        budget: ``max_rollouts``.
        error: ‖e‖ of the last iterate (nan when none was made).
        work, work_budget: for an alternative's share: the work reached and its budget, in
            rollouts of the first grid's step count (nan for the plan's budget).
        plan_work: for the plan's budget: its work when it stopped (rollouts weighted by
            their grids' steps relative to ``steps``).
    """

    def __init__(self, rollouts: int, budget: int, error: float, result: object = None,
                 work: float = float("nan"), work_budget: float = float("nan"),
                 plan_work: float = float("nan")):
        self.rollouts = rollouts
        self.budget = budget
        self.error = float(error)
        self.work = float(work)
        self.work_budget = float(work_budget)
        self.plan_work = float(plan_work)
        if not self.plan_wide:
            what = (f"an alternative's work budget used up: {self.work:.0f} rollouts' worth "
                    f"(of {self.work_budget:g} allowed; {rollouts} rollouts in all)")
        elif self.plan_work > rollouts:
            what = (f"rollout budget used up: {self.plan_work:.0f} rollouts' worth of work "
                    f"on refined grids ({rollouts} rollouts; max_rollouts = {budget})")
        else:
            what = f"rollout budget used up: {rollouts} rollouts (max_rollouts = {budget})"
        super().__init__(f"{what} with ‖e‖ = {self.error:.3e}", result)

    @property
    def plan_wide(self) -> bool:
        """Whether the plan's own budget ran out (not an alternative's share of work): a
        :class:`PlanBudget`, or one made without ``work``."""
        return isinstance(self, PlanBudget) or self.work != self.work


class PlanBudget(RolloutBudget):
    """The plan's own budget (``PlannerOptions.max_rollouts``) ran out, over every path and
    grid: no alternative is tried after it. A :class:`RolloutBudget` with ``work`` and
    ``work_budget`` nan.

    Attributes:
        rollouts, budget, error, plan_work: as :class:`RolloutBudget`.
    """

    def __init__(self, rollouts: int, budget: int, error: float, result: object = None,
                 plan_work: float = float("nan")):
        super().__init__(rollouts, budget, error, result, plan_work=plan_work)


class ExtraMissing(DcjiError):
    """An optional part of dcji-pin needs a package that is not installed.

    Attributes:
        extra: the extra that installs it (``pip install "dcji-pin[extra]"``).
        module: the module that failed to import.
        what: the part that needs it ("--global", ...).
    """

    def __init__(self, extra: str, module: str, what: str):
        self.extra = extra
        self.module = module
        self.what = what
        super().__init__(f"{what} needs the '{module}' package, which is not installed; "
                         f"install it with: pip install \"dcji-pin[{extra}]\"")


class NoRoute(PlanningError):
    """The global search (:mod:`dcji_pin.planning.global_route`) found no route within its time.

    Attributes:
        planner: the OMPL planner that searched ("rrtstar", ...).
        seconds: how long it searched [s].
        time: the search time it was given [s].
        reason: what was found (an approximate route's distance from the goal, say).
    """

    def __init__(self, planner: str, seconds: float, time: float, reason: str,
                 result: object = None):
        self.planner = planner
        self.seconds = float(seconds)
        self.time = float(time)
        self.reason = reason
        super().__init__(f"no route: OMPL's {planner} found none in {self.seconds:.3g} s "
                         f"(time = {self.time:g} s): {reason}", result)


class TimeLimit(PlanningError):
    """The plan ran past ``PlannerOptions.time_limit`` (checked before every rollout and in
    the long loops, :mod:`dcji_pin.motion.deadline`).

    Attributes:
        seconds: the time used when it stopped [s].
        limit: the limit [s].
        error: ‖e‖ of the last iterate (nan when none was made).
        where: where it stopped ("before a rollout", "in the accurate integration").
    """

    def __init__(self, seconds: float, limit: float, error: float, where: str = "",
                 result: object = None):
        self.seconds = float(seconds)
        self.limit = float(limit)
        self.error = float(error)
        self.where = where
        at = f" {where}" if where else ""
        super().__init__(f"time limit reached{at}: {self.seconds:.2f} s (time_limit = "
                         f"{self.limit:g} s) with ‖e‖ = {self.error:.3e}", result)


class FolderLocked(DcjiError):
    """Another process is writing the output folder (:mod:`dcji_pin.results.lock`).

    Attributes:
        folder: the output folder.
        lock: its lock file.
        pid: the holder's process id (None when the lock file does not say).
        holder: who holds it ("pid 123 on host (dcji-pin plan ...)").
    """

    def __init__(self, folder: str | os.PathLike[str], lock: str | os.PathLike[str],
                 pid: int | None, holder: str):
        self.folder = str(folder)
        self.lock = str(lock)
        self.pid = pid
        self.holder = holder
        super().__init__(f"{self.folder}: another dcji-pin run is writing it ({holder}; lock "
                         f"{self.lock}); wait for it to finish or choose another folder")
