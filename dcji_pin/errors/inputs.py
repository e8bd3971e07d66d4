"""The base class :class:`DcjiError` of every dcji-pin error, and the errors of what a user gives:
robot descriptions (URDF, model file, robot data), the driftless system q̇ = G(q)u they make,
and planning problems."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "ConstraintRankError",
    "DcjiError",
    "DerivativeMismatch",
    "FrameNotFound",
    "InputCountError",
    "JointNotFound",
    "MemoryLimit",
    "ModelError",
    "ModelFileError",
    "NonholonomicSystemError",
    "OptionFrameNotFound",
    "OutOfRange",
    "ProblemError",
    "RobotDataMissing",
    "SingularActuation",
    "SingularInputError",
    "URDFError",
    "UnsupportedJoint",
    "format_bytes",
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

    def extend(self, text: str) -> None:
        """Append ``text`` to the message (``str(error)``)."""
        self.args = (f"{self}{text}",)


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


class PythonObjectError(ModelFileError):
    """A model file's ``object = "module:attribute"`` cannot be used.

    The module is missing, importing it failed, it has no such attribute, calling the
    attribute failed, or what it returned is not the kind of object the key needs.

    Attributes:
        path, key, reason: as :class:`ModelFileError` (the key ends in ``.object``).
        reference: the ``"module:attribute"`` as written.
    """

    def __init__(self, path: str, key: str, reference: str, reason: str):
        self.reference = reference
        super().__init__(path, key, f"{reference!r}: {reason}")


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
                   f"that cannot slide, an [[constraints]] type = \"angular\" row — a "
                   f"frame's angular velocity component held at zero —, or rows written in "
                   f"Python: type = \"python\", a PfaffianRows; each raises rank A by one)"
                   if count < expected else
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


class SingularActuation(NonholonomicSystemError):
    """S(q) = Gᵀ(q) B(q) (m × n_a) has rank < m: the actuators cannot drive every input at q.

    Attributes:
        q: the configuration (nq,).
        sigma_min: the m-th singular value of S(q).
        actuators: the actuators' names.
    """

    def __init__(self, q: np.ndarray, sigma_min: float, actuators: Sequence[str]):
        self.q = np.array(q, dtype=float)
        self.sigma_min = float(sigma_min)
        self.actuators = list(actuators)
        super().__init__(
            f"the actuators ({', '.join(self.actuators)}) cannot drive the inputs at q = "
            f"{_fmt_q(q)}: S = G^T B has sigma_min = {self.sigma_min:.3e} (rank < m)")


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


class MemoryLimit(ProblemError):
    """The memory a plan (or a figure of a result) would need, estimated from its sizes before
    anything is allocated (:mod:`dcji_pin.motion.resources`), exceeds the limit.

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
    (:mod:`dcji_pin.planning.scales`).

    Attributes:
        field, value: the input at fault.
        rule: the documented rule it breaks.
    """

    def __init__(self, field: str, value: object, rule: str):
        self.rule = rule
        super().__init__(field, value, rule)
