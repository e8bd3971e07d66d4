"""The exception tree of dcji-pin.

Every error a user can cause derives from :class:`DcjiError` and carries the offending data
as attributes, so that a caller (or the CLI, which prints ``str(error)`` on one line) can tell
what went wrong without parsing a message.

::

    DcjiError
    ├── ModelError                 URDF / model file / robot-data problems
    │   ├── URDFError              missing or malformed URDF (path, reason)
    │   ├── ModelFileError         bad TOML model file (path, key, reason)
    │   ├── FrameNotFound          unknown frame (name, valid frames)
    │   │   └── OptionFrameNotFound  ... named by a CLI option (option, words, occurrence)
    │   ├── JointNotFound          unknown joint (name, valid joints)
    │   ├── RobotDataMissing       example-robot-data file not found (package, path)
    │   ├── UnsupportedJoint       a joint dcji-pin cannot plan with (joint, kind, hint)
    │   └── DerivativeMismatch     a Python Jacobian disagrees with central differences
    ├── NonholonomicSystemError    the non-holonomic system cannot be formed at q
    │   ├── ConstraintRankError    rank of A(q) differs from the rank at load (q, rank, expected)
    │   ├── InputCountError        number of inputs != nv - rank A (count, expected)
    │   └── SingularInputError     [A; S] singular at q (q, sigma_min)
    ├── ProblemError               bad planning problem (field, value, reason)
    │   ├── MemoryLimit            the estimated memory exceeds the limit (estimate, limit)
    │   └── OutOfRange             a goal or horizon no plan can come of (field, rule)
    ├── SingularMatrixError        a Jacobian inverse cannot invert a matrix (matrix, sigma_min)
    ├── ResultError                a result folder/file is unusable (path, reason)
    ├── SweepError                 a bad sweep file, output folder or scheduler (path, key, reason)
    ├── FolderLocked               another process writes the output folder (folder, pid)
    ├── ViewerError                meshcat missing or its server failed (missing, hint)
    └── PlanningError              the planner failed (keeps the partial history)
        ├── SingularJacobian       mobility matrix lost rank (iteration, sigma_min)
        ├── Diverged               the error grew / a value went non-finite (iteration, error)
        ├── IterationLimit         no convergence within the limit (iterations, error)
        ├── Stalled                ‖e‖ has not dropped over a window (iteration, error, best)
        ├── IntegrationError       controls miss the goal on the continuous system (error, steps)
        ├── ConstraintViolation    an obstacle, joint limit or input bound cannot be met
        │                          (constraint, worst, t)
        ├── RolloutBudget          the plan used up its rollouts, or an alternative its work
        │                          (rollouts, budget, error, work)
        └── TimeLimit              the plan ran past its time limit (seconds, limit, error)
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

__all__ = [
    "ConstraintRankError",
    "ConstraintViolation",
    "DcjiError",
    "DerivativeMismatch",
    "Diverged",
    "FolderLocked",
    "FrameNotFound",
    "InputCountError",
    "IntegrationError",
    "IterationLimit",
    "JointNotFound",
    "MemoryLimit",
    "ModelError",
    "ModelFileError",
    "NonholonomicSystemError",
    "OptionFrameNotFound",
    "OutOfRange",
    "PlanningError",
    "ProblemError",
    "ResultError",
    "RobotDataMissing",
    "RolloutBudget",
    "SingularInputError",
    "SingularJacobian",
    "SingularMatrixError",
    "Stalled",
    "SweepError",
    "TimeLimit",
    "URDFError",
    "UnsupportedJoint",
    "ViewerError",
]


def _fmt_q(q: np.ndarray) -> str:
    return np.array2string(np.asarray(q, dtype=float), precision=4, separator=", ",
                           max_line_width=10_000)


def format_bytes(n: float) -> str:
    """``n`` bytes as B, KiB, MiB, GiB, TiB, PiB or EiB (4 significant digits)."""
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024.0:
            return f"{n:.4g} {unit}"
        n /= 1024.0
    return f"{n:.4g} EiB"


def _where(path: str | None, key: str | None) -> str:
    """ "model file <path> [<key>]: " (or its parts that are known, or "")."""
    if path is None and not key:
        return ""
    head = f"model file {path}" if path is not None else "model file"
    return head + (f" [{key}]" if key else "") + ": "


class DcjiError(Exception):
    """Base class of every dcji-pin error."""


class ModelError(DcjiError):
    """A robot description (URDF, model file, robot data) is unusable."""


class URDFError(ModelError):
    """A URDF is missing or cannot be parsed.

    Attributes:
        path: the URDF path as given.
        reason: what went wrong.
    """

    def __init__(self, path: str, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"URDF {self.path}: {reason}")


class ModelFileError(ModelError):
    """A TOML model file is missing, malformed or fails validation.

    Attributes:
        path: the model file.
        key: the dotted key at fault ("" for the whole file).
        reason: what is wrong with it.
    """

    def __init__(self, path: str, key: str, reason: str):
        self.path = str(path)
        self.key = key
        self.reason = reason
        where = f" [{key}]" if key else ""
        super().__init__(f"model file {self.path}{where}: {reason}")


class FrameNotFound(ModelError):
    """A frame name is not in the model.

    Attributes:
        name: the name asked for.
        frames: the valid frame names.
        path: the model file that named it (or None).
        key: the dotted key there, e.g. "constraints[1].frame" (or None).
    """

    def __init__(self, name: str, frames: Sequence[str], path: str | None = None,
                 key: str | None = None):
        self.name = name
        self.frames = list(frames)
        self.path = None if path is None else str(path)
        self.key = key
        super().__init__(f"{_where(self.path, key)}frame '{name}' not found; valid frames: "
                         f"{', '.join(self.frames)}")


class JointNotFound(ModelError):
    """A joint name is not in the model (or is not a 1-dof joint where one is needed).

    Attributes:
        name: the name asked for.
        joints: the valid joint names.
        path: the model file that named it (or None).
        key: the dotted key there, e.g. "problem.q0.phi_1" (or None).
    """

    def __init__(self, name: str, joints: Sequence[str], why: str = "not found",
                 path: str | None = None, key: str | None = None):
        self.name = name
        self.joints = list(joints)
        self.path = None if path is None else str(path)
        self.key = key
        super().__init__(f"{_where(self.path, key)}joint '{name}' {why}; valid joints: "
                         f"{', '.join(self.joints)}")


class RobotDataMissing(ModelError):
    """A robot file of the ``example-robot-data`` package cannot be found.

    Attributes:
        package: the Python distribution that should provide it.
        path: the relative path asked for.
        searched: the directories that were searched.
    """

    def __init__(self, package: str, path: str, searched: Sequence[str]):
        self.package = package
        self.path = path
        self.searched = list(searched)
        where = ", ".join(self.searched) or "no data directory found"
        super().__init__(
            f"robot file '{path}' of package '{package}' not found (searched: {where}); "
            f"install it with: pip install {package}"
        )


class UnsupportedJoint(ModelError):
    """A joint of the URDF that dcji-pin cannot plan with (a floating root, a spherical joint).

    Attributes:
        joint: the joint's name.
        kind: its Pinocchio type ("JointModelFreeFlyer", ...).
        hint: what to do about it.
    """

    def __init__(self, joint: str, kind: str, hint: str):
        self.joint = joint
        self.kind = kind
        self.hint = hint
        super().__init__(f"joint '{joint}' is a {kind}: {hint}")


class DerivativeMismatch(ModelError):
    """A Jacobian given from Python disagrees with central differences of its function.

    Attributes:
        what: what was checked ("output C(q)", "constraint d(A v)/dq", ...).
        q: the configuration of the check (nq,).
        error: max |given − central difference| there.
        tol: the tolerance it exceeded.
    """

    def __init__(self, what: str, q: np.ndarray, error: float, tol: float):
        self.what = what
        self.q = np.array(q, dtype=float)
        self.error = float(error)
        self.tol = float(tol)
        super().__init__(
            f"{what} disagrees with central differences at q = {_fmt_q(q)}: "
            f"max |error| = {self.error:.3e} > {self.tol:.1e}"
        )


class OptionFrameNotFound(FrameNotFound):
    """A frame named by a command-line option is not in the model.

    Attributes:
        name, frames: as :class:`FrameNotFound` (the name asked for, the valid names).
        option: the option, e.g. "--clearance-frame".
        words: the option's arguments as given, e.g. ("wheel_9", "0.02").
        occurrence: which use of a repeatable option it is (1, 2, ...).
    """

    def __init__(self, name: str, frames: Sequence[str], option: str,
                 words: Sequence[str] = (), occurrence: int = 1):
        super().__init__(name, frames)
        self.option = option
        self.words = tuple(words)
        self.occurrence = int(occurrence)
        given = " ".join((option, *self.words))
        self.args = (f"option {given} (use {self.occurrence}): frame '{name}' not found; "
                     f"valid frames: {', '.join(self.frames)}",)


class NonholonomicSystemError(DcjiError):
    """The driftless system q̇ = G(q)u cannot be formed at a configuration."""


class ConstraintRankError(NonholonomicSystemError):
    """rank A(q) differs from the rank found at the model's reference configuration.

    Attributes:
        q: the configuration (nq,).
        rank: rank of A(q) there.
        expected: the rank at load time.
        sigma: the singular values of A(q).
    """

    def __init__(self, q: np.ndarray, rank: int, expected: int, sigma: np.ndarray):
        self.q = np.array(q, dtype=float)
        self.rank = rank
        self.expected = expected
        self.sigma = np.array(sigma, dtype=float)
        super().__init__(
            f"rank of the constraints A(q) is {rank}, expected {expected}, at q = {_fmt_q(q)} "
            f"(singular values {_fmt_q(self.sigma)})"
        )


class InputCountError(NonholonomicSystemError):
    """The model file names a number of inputs other than m = nv - rank A.

    Attributes:
        count: number of inputs named.
        expected: nv - rank A.
        nv: velocity dimension.
        rank: rank of A.
    """

    def __init__(self, count: int, expected: int, nv: int, rank: int):
        self.count = count
        self.expected = expected
        self.nv = nv
        self.rank = rank
        if expected <= 0:
            msg = (f"the constraints leave no inputs: nv = {nv}, rank A = {rank}, "
                   f"m = nv - rank A = {expected}; remove a constraint (or add a joint)")
        else:
            d = abs(count - expected)
            fix = (f"add {d} input(s), or add {d} independent constraint(s) (a wheel or axle "
                   f"that cannot slide: each raises rank A by one)" if count < expected else
                   f"remove {d} input(s), or remove {d} constraint(s) if rank A is too small")
            msg = (f"{count} inputs named, but nv - rank A = {nv} - {rank} = {expected} "
                   f"inputs are needed: {fix}")
        super().__init__(msg)


class SingularInputError(NonholonomicSystemError):
    """[A(q); S(q)] is singular: the chosen inputs do not parametrise ker A(q) at q.

    Attributes:
        q: the configuration (nq,).
        sigma_min: smallest singular value of [A; S] (or a condition estimate's reciprocal).
    """

    def __init__(self, q: np.ndarray, sigma_min: float, detail: str = ""):
        self.q = np.array(q, dtype=float)
        self.sigma_min = float(sigma_min)
        extra = f" ({detail})" if detail else ""
        super().__init__(
            f"the input choice is singular at q = {_fmt_q(q)}: [A; S] has "
            f"sigma_min = {self.sigma_min:.3e}{extra}"
        )


class ProblemError(DcjiError):
    """A planning problem is malformed (wrong dimension, non-finite value, T <= 0, ...).

    Attributes:
        field: the offending field ("goal", "q0", "T", "basis", ...).
        value: the value given.
        reason: what is wrong.
    """

    def __init__(self, field: str, value: object, reason: str):
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}: {reason} (got {value!r})")


class SingularMatrixError(DcjiError):
    """A matrix that a Jacobian inverse must invert is singular to working precision.

    Raised by :mod:`dcji_pin.inverses` when neither Cholesky nor LU can factor the mobility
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
        threshold: the threshold it fell below.
    """

    def __init__(self, iteration: int, sigma_min: float, threshold: float, result: object = None,
                 hint: str = ""):
        self.iteration = iteration
        self.sigma_min = float(sigma_min)
        self.threshold = float(threshold)
        self.hint = hint
        super().__init__(
            f"singular Jacobian at iteration {iteration}: sigma_min of the mobility matrix "
            f"= {self.sigma_min:.3e} <= {self.threshold:.1e}" + (f"; {hint}" if hint else ""),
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
    the constraint stage (:func:`dcji_pin.state_constraints.enforce`) could not drive it to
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
    path and grid it tried, or one alternative used up its share of work
    (``attempt_work``): a deterministic bound on the work of a plan.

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
        if self.work == self.work:
            what = (f"an alternative's work budget used up: {self.work:.0f} rollouts' worth "
                    f"(of {self.work_budget:g} allowed; {rollouts} rollouts in all)")
        elif self.plan_work > rollouts:
            what = (f"rollout budget used up: {self.plan_work:.0f} rollouts' worth of work "
                    f"on refined grids ({rollouts} rollouts; max_rollouts = {budget})")
        else:
            what = f"rollout budget used up: {rollouts} rollouts (max_rollouts = {budget})"
        super().__init__(f"{what} with ‖e‖ = {self.error:.3e}", result)


class MemoryLimit(ProblemError):
    """The memory a plan (or a figure of a result) would need, estimated from its sizes before
    anything is allocated (:mod:`dcji_pin.resources`), exceeds the limit.

    Attributes:
        what: what was estimated ("the plan", "sweep task 3", "the result's figures").
        estimate: the estimate [bytes].
        limit: the limit [bytes].
        option: the setting that holds the limit (``memory_limit``, ``--memory-limit``).
        detail: the estimate's parts.
        default: whether the limit is the default (half of the available memory).
        hint: what to do, before the option's name in the message.
    """

    def __init__(self, what: str, estimate: float, limit: float, option: str, detail: str,
                 default: bool = False,
                 hint: str = "use fewer steps, harmonics or steps_max, or raise"):
        self.what = what
        self.estimate = float(estimate)
        self.limit = float(limit)
        self.option = option
        self.detail = detail
        self.default = bool(default)
        bound = format_bytes(self.limit) + (" (half of the available memory)" if default
                                            else "")
        reason = (f"{what} needs an estimated {detail}, more than the limit of {bound}; "
                  f"{hint} {option}")
        super().__init__(option, format_bytes(self.estimate), reason)
        self.args = (f"{option}: {reason}",)


class OutOfRange(ProblemError):
    """A goal or horizon outside what the model's numbers allow: no plan can come of it
    (:mod:`dcji_pin.scales`).

    Attributes:
        field, value: the input at fault.
        rule: the documented rule it breaks.
    """

    def __init__(self, field: str, value: object, rule: str):
        self.rule = rule
        super().__init__(field, value, rule)


class TimeLimit(PlanningError):
    """The plan ran past ``PlannerOptions.time_limit`` (checked before every rollout and in
    the long loops, :mod:`dcji_pin.deadline`).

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
    """Another process is writing the output folder (:mod:`dcji_pin.lock`).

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
