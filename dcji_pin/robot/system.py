"""The driftless control system q̇ = G(q) u with output y = k(q) (paper, eq. 2).

The inputs are m linear functionals of the velocity, u = S(q) v (a joint velocity, or a
component of a frame's velocity in its own axes or in the world's). With the Pfaffian rows
A(q) (l × nv) the input matrix is

    G(q) = N(q)⁻¹ [0; I_m],     N(q) = [A(q); S(q)]  (nv × nv),

so that A G = 0 and S G = I. Differentiating N(q) G(q) u = [0; u] at fixed u gives the exact

    ∂(G(q)u)/∂q = −N(q)⁻¹ ∂(N(q) v)/∂q |_{v = G(q)u},

whose right-hand side is a combination of the rows' frame-velocity derivatives: exact, no
finite differences. The rows of A and S are one
:class:`~dcji_pin.robot.wheel_constraints.VelocityRows` stack, so one Pinocchio pass (the frames'
Jacobians) gives N. The derivative itself is formed, for all stages of a rollout at once, by
:class:`~dcji_pin.motion.tape.StageTape`. Derivatives with respect to q are taken in the tangent
space (nv columns); all joints being abelian (see :mod:`dcji_pin.robot.model`), they equal
derivatives in the named coordinates.

Also here: the reduced inertia F(q) = Gᵀ M G (eq. 24) and the output k(q) with C(q) = ∂k/∂q
(the output maps: :mod:`dcji_pin.robot.outputs`, re-exported here).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pinocchio as pin

from ..errors import (
    ConstraintRankError,
    InputCountError,
    JointNotFound,
    ModelFileError,
    SingularInputError,
)
from ..model_file import read_model_file
from ..model_problem import start_configuration, start_coordinates
from ..spec import FRAME_COMPONENTS, InputSpec, ModelSpec
from .model import RobotModel, check_names, load_robot
from .orientation import ORIENTATION_TYPES, OrientationOutput
from .outputs import Output, PythonOutput
from .python_objects import constraint_rows, input_row, output_object
from .tolerances import COND_MAX
from .wheel_constraints import (
    REFERENCE_OF_AXES,
    Constraints,
    Term,
    VelocityRows,
    check_rows,
    finite_configuration,
)

__all__ = ["COND_MAX", "Output", "PythonOutput", "System", "load"]



def _input_rows(robot: RobotModel, specs: tuple[InputSpec, ...]) -> VelocityRows:
    rows, python = [], []
    for s in specs:
        if s.object is not None:  # a row written in Python (type = "python")
            if s.rows is None:
                raise ModelFileError("", f"inputs[{len(rows)}]", "a type = \"python\" input "
                                     "without its object: load the model file with "
                                     "dcji_pin.load")
            python.append((len(rows), s.rows))
            rows.append(([], None))
        elif s.joint is not None:
            jid = robot.joint_id(s.joint)
            joint = robot.model.joints[jid]
            if joint.nv != 1:
                raise JointNotFound(s.joint, robot.joint_names, "is not a 1-dof joint")
            e = np.zeros(robot.nv)
            e[joint.idx_v] = 1.0
            rows.append(([], e))
        else:
            fid = robot.frame_id(s.frame)
            ref = REFERENCE_OF_AXES[s.axes]
            rows.append(([Term(fid, ref, FRAME_COMPONENTS.index(s.component), 1.0)], None))
    return VelocityRows(robot.nv, rows, python)


class System:
    """A non-holonomic system: robot, constraints A(q), inputs S(q), output k(q).

    Args:
        robot: the :class:`~dcji_pin.robot.model.RobotModel`.
        constraints: the :class:`~dcji_pin.robot.wheel_constraints.Constraints`.
        inputs: the input specifications (m,).
        output: the :class:`Output` (k(q) and C(q)); ``output(q)`` evaluates it.
        spec: the model file it came from (or None).
        inertia: M(q) as a function (nq,) -> (nv, nv) [kg, kg·m, kg·m²] in place of CRBA on
            the URDF (None: CRBA, the physical default). ``dcji-pin paper`` passes the
            paper's printed M(q) here to run it through the same planner.
    """

    def __init__(self, robot: RobotModel, constraints: Constraints,
                 inputs: tuple[InputSpec, ...], output: Output, spec: ModelSpec | None = None,
                 inertia: Callable[[np.ndarray], np.ndarray] | None = None):
        self.robot = robot
        self.constraints = constraints
        self.inputs = tuple(inputs)
        self.output_map = output
        self.spec = spec
        self.inertia = inertia
        expected = robot.nv - constraints.rank
        if len(self.inputs) != expected or expected <= 0:
            raise InputCountError(len(self.inputs), expected, robot.nv, constraints.rank)
        self.S_rows = _input_rows(robot, self.inputs)
        # [A_raw; S] (l_raw + m, nv): one pass over the frames gives both
        self.rows = VelocityRows.concatenate(robot.nv, constraints.raw, self.S_rows)
        self._zero_nv = np.zeros(robot.nv)
        self._zero_I = np.vstack([np.zeros((self.l, self.m)), np.eye(self.m)])  # (nv, m)

    def with_inertia(self, inertia: Callable[[np.ndarray], np.ndarray] | None) -> System:
        """The same system with M(q) = ``inertia(q)`` (None: CRBA); shares the robot's data."""
        return System(self.robot, self.constraints, self.inputs, self.output_map, self.spec,
                      inertia)

    def centred_on(self, goal: np.ndarray) -> System:
        """The system whose output is measured on the chart centred at ``goal`` (r,), when
        the output has one (an orientation output's ``centred``: its error y − y_d is then
        log₃(R_dᵀ R), :mod:`dcji_pin.robot.orientation`); else this system. Shares the robot;
        the last one made is kept."""
        centred = getattr(self.output_map, "centred", None)
        if centred is None:
            return self
        out = centred(goal)
        if out is self.output_map:
            return self
        key = getattr(out, "centre", None)
        last = getattr(self, "_last_centred", None)
        if last is not None and key is not None \
                and np.array_equal(getattr(last.output_map, "centre", None), key):
            return last
        system = System(self.robot, self.constraints, self.inputs, out, self.spec, self.inertia)
        self._last_centred = system
        return system

    # ------------------------------------------------------------------ sizes
    @property
    def nq(self) -> int:
        """Dimension of q."""
        return self.robot.nq

    @property
    def nv(self) -> int:
        """Dimension of v (and of the named coordinates)."""
        return self.robot.nv

    @property
    def l(self) -> int:  # noqa: E743 - the paper's symbol
        """Number of independent constraints, rank A."""
        return self.constraints.rank

    @property
    def m(self) -> int:
        """Number of inputs, nv − l."""
        return self.robot.nv - self.constraints.rank

    @property
    def r(self) -> int:
        """Output dimension."""
        return self.output_map.r

    @property
    def input_labels(self) -> list[str]:
        """A label per input."""
        return [s.label for s in self.inputs]

    # ------------------------------------------------------------------ matrices at q
    def _N(self, q: np.ndarray):
        """N = [A; S] at q after computeJointJacobians; also returns W (rank reduction)."""
        q = finite_configuration(q)
        model, data = self.robot.model, self.robot.data
        pin.computeJointJacobians(model, data, q)
        NS = self.rows.matrix(model, data, q)  # [A_raw; S]
        l_raw = self.constraints.raw.n
        A_raw = NS[:l_raw]
        A, W = self.constraints.reduce(A_raw, q)
        N = NS if W is None else np.vstack([A, NS[l_raw:]])
        return N, W, A_raw

    def invert_rows(self, N: np.ndarray, q: np.ndarray, A_raw: np.ndarray) -> np.ndarray:
        """N⁻¹ (nv, nv) of N = [A; S] at q, after the 1-norm condition check.

        Raises:
            ConstraintRankError: rank A_raw(q) differs from the rank at load.
            SingularInputError: cond₁ N > :data:`COND_MAX` (the inputs do not span ker A).
        """
        try:
            Ninv = np.linalg.inv(N)
            cond = np.abs(N).sum(axis=0).max() * np.abs(Ninv).sum(axis=0).max()
        except np.linalg.LinAlgError:
            Ninv, cond = None, np.inf
        if not np.isfinite(cond) or cond > COND_MAX:
            if not self.constraints.redundant:
                sigma_a = np.linalg.svd(A_raw, compute_uv=False)
                rank = self.constraints.rank_of(sigma_a)
                if rank != self.constraints.rank:
                    raise ConstraintRankError(q, rank, self.constraints.rank, sigma_a)
            sigma = np.linalg.svd(N, compute_uv=False)
            raise SingularInputError(q, sigma[-1], f"condition number {cond:.2e} > {COND_MAX:.0e}")
        return Ninv

    def A(self, q: np.ndarray) -> np.ndarray:
        """Pfaffian matrix A(q), (l, nv)."""
        return self.constraints.A(np.asarray(q, dtype=float))

    def S(self, q: np.ndarray) -> np.ndarray:
        """Input functionals S(q) (u = S v), (m, nv).

        Raises:
            ProblemError: q is not finite.
        """
        model, data = self.robot.model, self.robot.data
        q = finite_configuration(q)
        pin.computeJointJacobians(model, data, q)
        return self.S_rows.matrix(model, data, q)

    def G(self, q: np.ndarray) -> np.ndarray:
        """Input matrix G(q), (nv, m): columns span ker A(q), S G = I.

        Raises:
            SingularInputError: [A; S] is singular at q.
            ConstraintRankError: rank A(q) differs from the rank at load.
        """
        q = np.asarray(q, dtype=float)
        N, _, A_raw = self._N(q)
        return self.invert_rows(N, q, A_raw) @ self._zero_I

    def M_batch(self, Q: np.ndarray) -> np.ndarray:
        """M(q) at every row of Q (n, nq): (n, nv, nv), as :meth:`M` row by row."""
        Q = np.asarray(Q, dtype=float)
        out = np.empty((len(Q), self.nv, self.nv))
        if self.inertia is not None:
            for i, q in enumerate(Q):
                out[i] = self.inertia(q)
            return out
        model, data, crba = self.robot.model, self.robot.data, pin.crba
        for i, q in enumerate(Q):
            out[i] = crba(model, data, q)  # upper triangle
        return np.triu(out) + np.swapaxes(np.triu(out, 1), 1, 2)

    def M(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix M(q), (nv, nv): CRBA, or ``inertia(q)`` when the system has one."""
        q = finite_configuration(q)
        if self.inertia is not None:
            return np.asarray(self.inertia(q), dtype=float)
        return self.robot.M(q)

    def F(self, q: np.ndarray) -> np.ndarray:
        """Reduced inertia F(q) = Gᵀ(q) M(q) G(q) (eq. 24), (m, m), symmetric positive definite."""
        G = self.G(q)
        F = G.T @ self.M(q) @ G
        return 0.5 * (F + F.T)

    def output(self, q: np.ndarray) -> np.ndarray:
        """y = k(q), (r,).

        Raises:
            ProblemError: q is not finite (as every function of q here).
        """
        return self.output_map.value(finite_configuration(q))

    def output_jacobian(self, q: np.ndarray) -> np.ndarray:
        """C(q) = ∂k/∂q, (r, nv).

        Raises:
            ProblemError: q is not finite.
        """
        return self.output_map.jacobian(finite_configuration(q))

    def q0(self) -> np.ndarray:
        """The model file's default initial configuration q0 (nq,)
        (:func:`dcji_pin.model_problem.start_configuration`)."""
        return start_configuration(self.spec, self.robot)

    @property
    def input_scale(self) -> np.ndarray:
        """The inputs' typical sizes (m,) [input units]: the model file's
        ``problem.input_scale`` (one number: every input), else 1 each.

        Raises:
            InputCountError: the model file gives neither 1 nor m numbers.
        """
        given = self.spec.problem.input_scale if self.spec is not None else None
        if given is None:
            return np.ones(self.m)
        if len(given) not in (1, self.m):
            raise ModelFileError(str(self.spec.path), "problem.input_scale",
                                 f"expected 1 or m = {self.m} numbers, got {len(given)}")
        return np.broadcast_to(np.asarray(given, dtype=float), (self.m,)).copy()

    def c0(self) -> np.ndarray:
        """The model file's default initial named coordinates c0 (nv,)
        (:func:`dcji_pin.model_problem.start_coordinates`)."""
        return start_coordinates(self.spec, self.robot)




def _python_input(robot: RobotModel, u: InputSpec, path, key: str, q0: np.ndarray) -> InputSpec:
    """``u`` with its object (a ``type = "python"`` input, its ∂(s v)/∂q checked against
    central differences), or ``u`` itself."""
    if u.object is None:
        return u
    row = input_row(robot, u, path, key)
    check_rows(robot, row, q0)
    return replace(u, rows=row)


def load(path) -> System:
    """Load a model file (path, or a bundled model's name) into a :class:`System`.

    Raises:
        ModelFileError, URDFError, FrameNotFound, JointNotFound, RobotDataMissing,
        InputCountError, ConstraintRankError: see :mod:`dcji_pin.errors`.
    """
    spec = read_model_file(path)
    robot = load_robot(spec.robot)
    check_names(robot, spec)  # errors that name the file and the key
    q0 = start_configuration(spec, robot)
    python = [constraint_rows(robot, c, spec.path, f"constraints[{i}]")
              for i, c in enumerate(spec.constraints) if c.type == "python"]
    constraints = Constraints(robot, spec.constraints, q0, rows=python)
    inputs = tuple(_python_input(robot, u, spec.path, f"inputs[{i}]", q0)
                   for i, u in enumerate(spec.inputs))
    if spec.output.type == "python":
        output = output_object(robot, spec.output, spec.path)
    elif spec.output.type in ORIENTATION_TYPES:
        output = OrientationOutput(robot, spec.output)
    else:
        output = Output(robot, spec.output)
    system = System(robot, constraints, inputs, output, spec)
    system.G(q0)  # a singular input choice at q0 is an error at load
    from .actuators import actuators_of

    actuators_of(system)  # an actuator naming no joint or frame is an error at load
    return system
