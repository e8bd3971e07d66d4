"""The exception tree of dcji-pin.

Every error a user can cause derives from :class:`DcjiError` and carries the offending data
as attributes, so that a caller (or the CLI, which prints ``str(error)`` on one line) can tell
what went wrong without parsing a message.

::

    DcjiError
    ├── ModelError                 URDF / model file / robot-data problems
    │   ├── URDFError              missing or malformed URDF (path, reason)
    │   ├── ModelFileError         bad TOML model file (path, key, reason)
    │   │   └── PythonObjectError  ... its `object = "module:attribute"` is unusable (reference)
    │   ├── FrameNotFound          unknown frame (name, valid frames)
    │   │   └── OptionFrameNotFound  ... named by a CLI option (option, words, occurrence)
    │   ├── JointNotFound          unknown joint (name, valid joints)
    │   ├── RobotDataMissing       example-robot-data file not found (package, path)
    │   ├── UnsupportedJoint       a joint dcji-pin cannot plan with (joint, kind, hint)
    │   └── DerivativeMismatch     a Python Jacobian disagrees with central differences
    ├── NonholonomicSystemError    the non-holonomic system cannot be formed at q
    │   ├── ConstraintRankError    rank of A(q) differs from the rank at load (q, rank, expected)
    │   ├── InputCountError        number of inputs != nv - rank A (count, expected)
    │   ├── SingularInputError     [A; S] singular at q (q, sigma_min)
    │   └── SingularActuation      S = GᵀB has rank < m at q (q, sigma_min, actuators)
    ├── ProblemError               bad planning problem (field, value, reason)
    │   ├── MemoryLimit            the estimated memory exceeds the limit (estimate, limit)
    │   └── OutOfRange             a goal or horizon no plan can come of (field, rule)
    ├── SingularMatrixError        a Jacobian inverse cannot invert a matrix (matrix, sigma_min)
    ├── ResultError                a result folder/file is unusable (path, reason)
    ├── SweepError                 a bad sweep file, output folder or scheduler (path, key, reason)
    ├── FolderLocked               another process writes the output folder (folder, pid)
    ├── ViewerError                meshcat missing or its server failed (missing, hint)
    ├── ExtraMissing               an optional part's package is not installed (extra, module)
    └── PlanningError              the planner failed (keeps the partial history)
        ├── SingularJacobian       mobility matrix lost rank (iteration, sigma_min)
        ├── Diverged               the error grew / a value went non-finite (iteration, error)
        ├── IterationLimit         no convergence within the limit (iterations, error)
        ├── Stalled                ‖e‖ has not dropped over a window (iteration, error, best)
        ├── IntegrationError       controls miss the goal on the continuous system (error, steps)
        ├── ConstraintViolation    an obstacle, joint limit or input bound cannot be met
        │                          (constraint, worst, t)
        ├── RolloutBudget          an alternative used up its work, or the plan its rollouts
        │   │                      (rollouts, budget, error, work)
        │   └── PlanBudget         the plan used up its rollouts (max_rollouts, plan_work)
        ├── NoRoute                the global search found no route (planner, seconds, time)
        └── TimeLimit              the plan ran past its time limit (seconds, limit, error)
"""

from __future__ import annotations

from .inputs import (
    ConstraintRankError,
    DcjiError,
    DerivativeMismatch,
    FrameNotFound,
    InputCountError,
    JointNotFound,
    MemoryLimit,
    ModelError,
    ModelFileError,
    NonholonomicSystemError,
    OptionFrameNotFound,
    OutOfRange,
    ProblemError,
    PythonObjectError,
    RobotDataMissing,
    SingularActuation,
    SingularInputError,
    UnsupportedJoint,
    URDFError,
)
from .planning import (
    ConstraintViolation,
    Diverged,
    ExtraMissing,
    FolderLocked,
    IntegrationError,
    IterationLimit,
    NoRoute,
    PlanBudget,
    PlanningError,
    ResultError,
    RolloutBudget,
    SingularJacobian,
    SingularMatrixError,
    Stalled,
    SweepError,
    TimeLimit,
    ViewerError,
)

__all__ = [
    "ConstraintRankError",
    "ConstraintViolation",
    "DcjiError",
    "DerivativeMismatch",
    "Diverged",
    "ExtraMissing",
    "FolderLocked",
    "FrameNotFound",
    "InputCountError",
    "IntegrationError",
    "IterationLimit",
    "JointNotFound",
    "MemoryLimit",
    "ModelError",
    "ModelFileError",
    "NoRoute",
    "NonholonomicSystemError",
    "OptionFrameNotFound",
    "OutOfRange",
    "PlanBudget",
    "PlanningError",
    "ProblemError",
    "PythonObjectError",
    "ResultError",
    "RobotDataMissing",
    "RolloutBudget",
    "SingularActuation",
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
