"""The compiled rollout: C++ on Pinocchio (``src/kernel.cpp``, the module ``_dcji_pin_kernel``).

:class:`~dcji_pin.motion.rollout.Rollout` runs its RK4 loop, the stages' G(q), ∂(G u)/∂q, the
discrete variational equation (Ξ), M(q) by CRBA and the metric R in the compiled kernel
when it can, and in Python (the reference path) otherwise; both compute the same K, J, R, Ξ
and trajectory to rounding (``tests/test_kernel.py``). Which one runs:

* ``PlannerOptions.kernel`` / ``Rollout(kernel=...)``: ``"auto"`` (the default: compiled when
  it can run the system, else Python), ``"compiled"`` (the same, but a system the kernel
  cannot run is an error) or ``"python"``;
* the environment variable ``DCJI_PIN_KERNEL=python`` (or ``compiled``) overrides ``"auto"``.

The kernel gets the robot as arrays (joint types, placements, axes, inertias, armature; the
frames of the rows as joint and placement) and builds its own ``pinocchio::Model`` from them,
so it shares nothing with the Python bindings' objects. What stays in Python: the output
k(q_T) and C(q_T) (one evaluation per rollout, so a :class:`~dcji_pin.robot.outputs.PythonOutput`
works as it is), a system's own ``inertia(q)`` (M at the nodes, handed to the kernel's R),
and every error: a stage the kernel finds singular, ill-conditioned, of another rank, or a
motion that diverges, is run again by the Python path, which raises (or reports) as always.
What the kernel cannot run falls back to Python with one logged line naming the part and why:
rows written in Python (:class:`~dcji_pin.robot.wheel_constraints.PfaffianRows`), a joint
type outside the abelian ones of :mod:`dcji_pin.robot.model`, or a kernel that was not built (a
checkout used without ``pip install .``).
"""

from __future__ import annotations

import logging
import os
from typing import TYPE_CHECKING

import numpy as np

from ..errors.inputs import ProblemError
from ..robot.tolerances import COND_MAX, RANK_RTOL

if TYPE_CHECKING:
    from ..robot.system import System

try:
    import _dcji_pin_kernel as _ext
    _MISSING = None
except ImportError as _exc:  # a checkout used without `pip install .`
    _ext = None
    _MISSING = f"the compiled kernel is not built ({_exc}); pip install . builds it"
if _ext is not None and not all(hasattr(_ext.Kernel, f) for f in ("stages", "sigma_min")):
    _MISSING = (f"the compiled kernel at {_ext.__file__} is older than this checkout (it lacks "
                "Kernel.stages); pip install . rebuilds it")
    _ext = None

__all__ = ["ENV", "KERNELS", "CompiledSystem", "KernelTape", "available", "choose",
           "compiled_system"]

KERNELS = ("auto", "compiled", "python")
"""The values of ``PlannerOptions.kernel`` and of ``DCJI_PIN_KERNEL``."""
ENV = "DCJI_PIN_KERNEL"
"""The environment variable that overrides ``kernel = "auto"``."""

_log = logging.getLogger("dcji_pin.kernel")
_said: set[str] = set()
_REF = {"LOCAL": 0, "LOCAL_WORLD_ALIGNED": 1}
_STATUS = {1: "diverged", 2: "singular", 3: "ill-conditioned", 4: "rank changed"}


def available() -> bool:
    """Whether the compiled kernel is importable."""
    return _ext is not None


def _say(reason: str) -> None:
    if reason not in _said:
        _said.add(reason)
        _log.warning("dcji-pin: the rollout runs in Python: %s", reason)


def choose(kernel: str | None) -> str:
    """The kernel asked for: ``kernel`` unless it is ``"auto"`` or None, then ``DCJI_PIN_KERNEL``.

    Raises:
        ProblemError: an unknown value.
    """
    kernel = "auto" if kernel is None else kernel
    if kernel not in KERNELS:
        raise ProblemError("kernel", kernel, f"must be one of {', '.join(KERNELS)}")
    if kernel == "auto":
        env = os.environ.get(ENV, "auto").strip().lower() or "auto"
        if env not in KERNELS:
            raise ProblemError(ENV, env, f"must be one of {', '.join(KERNELS)}")
        kernel = env
    return kernel


class CompiledSystem:
    """A :class:`~dcji_pin.robot.system.System` in the compiled kernel (its model and rows).

    Attributes:
        system: the system.
        ext: the kernel's ``Kernel`` object.
        python_inertia: whether M(q) comes from the system's ``inertia(q)`` (else CRBA in C++).
    """

    def __init__(self, system: System, ext_kernel):
        self.system = system
        self.ext = ext_kernel
        self.python_inertia = system.inertia is not None


def _why_not(system: System) -> str | None:
    """Why the kernel cannot run ``system`` (None when it can)."""
    if _ext is None:
        return _MISSING
    if system.rows.python:
        names = ", ".join(type(obj).__name__ for _, obj in system.rows.python)
        return f"the constraint rows {names} are written in Python (PfaffianRows)"
    model = system.robot.model
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        if kind not in _KINDS:
            return f"joint {model.names[j]!r} is a {kind}, which the compiled kernel lacks"
    return None


_KINDS = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelPX", "JointModelPY",
          "JointModelPZ", "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
          "JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned",
          "JointModelRevoluteUnboundedUnaligned"}

_cache: dict[int, tuple[System, CompiledSystem]] = {}


def _build(system: System) -> CompiledSystem:
    robot = system.robot
    model = robot.model
    nj = model.njoints - 1
    kinds, parents = [], []
    place = np.zeros((nj, 4, 4))
    axes = np.zeros((nj, 3))
    mass, lever, rot = np.zeros(nj), np.zeros((nj, 3)), np.zeros((nj, 3, 3))
    for j in range(1, model.njoints):
        joint = model.joints[j]
        kinds.append(joint.shortname())
        parents.append(int(model.parents[j]))
        place[j - 1] = model.jointPlacements[j].homogeneous
        axis = getattr(joint.extract(), "axis", None)
        if axis is not None:
            axes[j - 1] = np.asarray(axis, dtype=float).reshape(3)
        inertia = model.inertias[j]
        mass[j - 1], lever[j - 1], rot[j - 1] = inertia.mass, inertia.lever, inertia.inertia
    rows = system.rows
    key_joints, key_place, key_refs = [], np.zeros((len(rows.keys), 4, 4)), []
    for i, (fid, ref) in enumerate(rows.keys):
        frame = model.frames[fid]
        key_joints.append(int(frame.parentJoint))
        key_place[i] = frame.placement.homogeneous
        key_refs.append(_REF[ref])
    from .tape import StageTape  # (here: the kernel sits beside the tape, not above it)

    tape = StageTape(system, 1)  # its tables of d(N v)/dq: the same products as Python's
    cross, turn = tape._cross, tape._turn
    ta = [] if turn is None else turn.a.tolist()
    tb = [] if turn is None else turn.b.tolist()
    Qt = np.zeros((rows.n, 0)) if turn is None else turn.Q
    identity = robot.nq == robot.nv and not np.any(robot.q_neutral)
    ext = _ext.Kernel(kinds, parents, place, axes, mass, lever, rot,
                      np.asarray(model.armature, dtype=float), np.asarray(robot.q_neutral),
                      bool(identity), key_joints, key_place, key_refs, rows.combination,
                      rows.constant, int(system.l), bool(system.constraints.redundant),
                      cross.a.tolist(), cross.b.tolist(), cross.Q, ta, tb, Qt,
                      tape._parent_support, RANK_RTOL, COND_MAX)
    return CompiledSystem(system, ext)


def compiled_system(system: System, kernel: str | None = "auto") -> CompiledSystem | None:
    """The compiled form of ``system`` (cached per system), or None for the Python path.

    Raises:
        ProblemError: ``kernel = "compiled"`` but the kernel cannot run the system.
    """
    kernel = choose(kernel)
    if kernel == "python":
        return None
    why = _why_not(system)
    if why is not None:
        if kernel == "compiled":
            raise ProblemError("kernel", kernel, why)
        _say(why)
        return None
    hit = _cache.get(id(system))
    if hit is None or hit[0] is not system:
        hit = (system, _build(system))
        _cache[id(system)] = hit
    return hit[1]


class KernelTape:
    """The stages of the last compiled rollout: q, v and N = [A; S], as
    :class:`~dcji_pin.motion.tape.StageTape` shows them (views, overwritten by the next rollout)."""

    def __init__(self, capacity: int, nq: int, nv: int, m: int, ext_kernel=None):
        self._ext = ext_kernel
        self._q = np.empty((capacity, nq))
        self._v = np.empty((capacity, nv))
        self._N = np.empty((capacity, nv, nv))
        self._G = np.empty((capacity, nv, m))
        self._D = np.empty((capacity, nv, nv))
        self.n = 0

    @property
    def q(self) -> np.ndarray:
        """The configurations, (n, nq)."""
        return self._q[:self.n]

    @property
    def v(self) -> np.ndarray:
        """The velocities G(q) u, (n, nv)."""
        return self._v[:self.n]

    @property
    def rows(self) -> np.ndarray:
        """N(q) = [A(q); S(q)], (n, nv, nv)."""
        return self._N[:self.n]

    def sigma_min(self) -> np.ndarray:
        """The smallest singular value of N(q) at each stage, (n,) (in C++: rotations of its
        rows, as the kernel's rank reduction)."""
        if self._ext is None:
            return np.linalg.svd(self.rows, compute_uv=False)[:, -1]
        out = np.empty(self.n)
        self._ext.sigma_min(self.rows, out)
        return out


class CompiledRollout:
    """The buffers of one :class:`~dcji_pin.motion.rollout.Rollout` on the compiled kernel."""

    def __init__(self, compiled: CompiledSystem, steps: int, s: int):
        sysm = compiled.system
        self.compiled = compiled
        self.tape = KernelTape(4 * steps + 1, sysm.nq, sysm.nv, sysm.m, compiled.ext)
        self.C = np.empty((steps + 1, sysm.nv))
        self.Xi_nodes = np.empty((steps + 1, sysm.nv, s))
        self.Xi_end = np.empty((1, sysm.nv, s))
        self.q_T = np.empty(sysm.nq)
        self.c_T = np.empty(sysm.nv)
        self.info = np.empty(2)
        self.R = np.empty((s, s))
        self.M = np.empty((steps + 1, sysm.nv, sysm.nv))

    def evaluate(self, ro, lam: np.ndarray, U_node: np.ndarray, U_mid: np.ndarray,
                 jacobian: bool, metric: bool, trajectory: bool, sensitivities: bool):
        """One rollout of ``ro`` (a :class:`~dcji_pin.motion.rollout.Rollout`) at λ, as its
        ``_evaluate``: the fields of its :class:`~dcji_pin.motion.rollout.Endogenous` after λ
        (K, J, R, trajectory, c_T, speed_max, Ξ, nodes); None when a stage failed (the Python
        path then runs it and raises)."""
        from .tape import NodeStages
        from .trajectory import Trajectory

        sysm, N, tape = ro.system, ro.steps, self.tape
        ext = self.compiled.ext
        sens = jacobian and sensitivities
        Xi_out = self.Xi_nodes if sens else self.Xi_end
        status = ext.run(ro.c0, U_node, U_mid, ro._f_stage, ro.h, N, jacobian,
                         trajectory or metric, sens, tape._q, tape._v, tape._N, tape._G,
                         tape._D, self.C, Xi_out, self.q_T, self.c_T, self.info)
        tape.n = int(self.info[1]) if status == 0 else 0
        if status != 0:
            return None
        q_T = self.q_T.copy()
        K = sysm.output_map.value(q_T)
        J = Xi_nodes = None
        if jacobian:
            J = sysm.output_map.jacobian(q_T) @ Xi_out[-1]
            Xi_nodes = self.Xi_nodes.copy() if sens else None
        R = traj = at_nodes = None
        if trajectory or metric:
            nodes = slice(0, 4 * N + 1, 4)
            G_nodes, q_nodes = tape._G[nodes], tape._q[nodes]
            M = None
            if metric:
                if self.compiled.python_inertia:
                    M = sysm.M_batch(q_nodes)
                else:
                    ext.inertia(q_nodes, self.M)
                    M = self.M
                ext.metric(G_nodes, M, ro._f_node, ro._w, self.R)
                R = self.R.copy()
                M = M.copy()
            if trajectory:
                U = U_node.copy()
                v_nodes = tape._v[nodes].copy()
                traj = Trajectory(ro.t.copy(), self.C.copy(), U,
                                  tuple(sysm.robot.coordinate_names), tuple(sysm.input_labels),
                                  v_nodes)
                at_nodes = NodeStages(q_nodes.copy(), v_nodes, G_nodes.copy(),
                                      tape._D[nodes].copy() if jacobian else None, M)
        return K, J, R, traj, self.c_T.copy(), float(self.info[0]), Xi_nodes, at_nodes


def velocity_function(system: System, kernel: str | None = "auto"):
    """``velocity(c (nv,), u (m,)) -> v = G(q(c)) u (nv,)`` on the compiled kernel, for the
    continuous integration (:mod:`dcji_pin.motion.continuous`), or None for the Python path.

    As the Python stage: a motion whose rows are not finite gives NaN; a singular stage is
    run again in Python, which raises.
    """
    compiled = compiled_system(system, kernel)
    if compiled is None:
        return None
    from .tape import StageTape

    ext, nv = compiled.ext, system.nv
    tape = StageTape(system, 1)
    robot = system.robot
    identity = robot.nq == robot.nv and not np.any(robot.q_neutral)

    def velocity(c: np.ndarray, u: np.ndarray) -> np.ndarray:
        v = np.empty(nv)
        status = ext.velocity(c, u, v)
        if status == 0:
            return v
        if status == 1:
            return np.full(nv, np.nan)
        tape.n = 0  # the Python stage raises its error
        return tape.velocity(c if identity else robot.q_from_coordinates(c), u)

    return velocity


def stages_function(system: System, kernel: str | None = "auto"):
    """``stages(Q (n, nq), U (n, m)) -> (G (n, nv, m), D (n, nv, nv))``: G(q_i) and
    ∂(G(q) u_i)/∂q at q_i on the compiled kernel, or None for the Python path. The function
    returns None for samples where a stage fails (the Python tape then raises its error)."""
    compiled = compiled_system(system, kernel)
    if compiled is None:
        return None
    ext, nv, m = compiled.ext, system.nv, system.m

    def stages(Q: np.ndarray, U: np.ndarray):
        Q = np.ascontiguousarray(Q, dtype=float)
        U = np.ascontiguousarray(U, dtype=float)
        G, D = np.empty((len(Q), nv, m)), np.empty((len(Q), nv, nv))
        return (G, D) if ext.stages(Q, U, G, D) == 0 else None

    return stages
