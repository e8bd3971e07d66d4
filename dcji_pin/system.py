"""The driftless control system q̇ = G(q) u with output y = k(q) (paper, eq. 2).

The inputs are m linear functionals of the velocity, u = S(q) v (a joint velocity, or a
component of a frame's body-frame velocity). With the Pfaffian rows A(q) (l × nv) the input
matrix is

    G(q) = N(q)⁻¹ [0; I_m],     N(q) = [A(q); S(q)]  (nv × nv),

so that A G = 0 and S G = I. Differentiating N(q) G(q) u = [0; u] at fixed u gives the exact

    ∂(G(q)u)/∂q = −N(q)⁻¹ ∂(N(q) v)/∂q |_{v = G(q)u},

whose right-hand side is a combination of Pinocchio's frame-velocity derivatives
(``computeForwardKinematicsDerivatives`` + ``getFrameVelocityDerivatives``, see
:func:`~dcji_pin.constraints.frame_velocity_derivative`): no finite differences.
The rows of A and S are one :class:`~dcji_pin.constraints.VelocityRows` stack, so one pass
over the frames gives N and one more (at v) its derivative; :meth:`System.kernels` are these
two passes as plain functions, the inner loop of a rollout.
Derivatives with respect to q are taken in the tangent space (nv columns); all joints being
abelian (see :mod:`dcji_pin.model`), they equal derivatives in the named coordinates.

Also here: the reduced inertia F(q) = Gᵀ M G (eq. 24) and the output k(q) with C(q) = ∂k/∂q.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from .constraints import (
    RANK_RTOL,
    Constraints,
    Term,
    VelocityRows,
    finite_configuration,
    frame_velocity_derivative,
    lwa_derivative_from_local,
)
from .errors import ConstraintRankError, InputCountError, JointNotFound, SingularInputError
from .model import RobotModel, load_robot
from .spec import FRAME_COMPONENTS, InputSpec, ModelSpec, OutputSpec, read_model_file

__all__ = ["COND_MAX", "Output", "StageEval", "StageKernels", "System", "load"]

COND_MAX = 1e10
"""[A; S] counts as singular when its 1-norm condition number exceeds this."""


@dataclass
class StageEval:
    """Everything the rollout needs at one (q, u).

    Attributes:
        G: input matrix, (nv, m).
        v: velocity G(q) u, (nv,).
        dGu: ∂(G(q) u)/∂q, (nv, nv).
    """

    G: np.ndarray
    v: np.ndarray
    dGu: np.ndarray


class StageKernels(NamedTuple):
    """The rollout's inner loop at one (q, u), as plain functions (see :meth:`System.kernels`).

    Attributes:
        full: (q (nq,), u (m,)) -> (G (nv, m), v = G u (nv,), ∂(G u)/∂q (nv, nv)).
        velocity: (q, u) -> (G, v), without the derivative pass.
    """

    full: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
    velocity: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


class Output:
    """The output map y = k(q) (r,) and its Jacobian C(q) = ∂k/∂q (r, nv).

    ``base_pose``: (x [m], y [m], θ [rad]) of the planar base, θ continuous (read from the
    base coordinates, never from atan2). ``frame_position``: a frame's world position [m].
    """

    def __init__(self, robot: RobotModel, spec: OutputSpec):
        self.spec = spec
        self.robot = robot
        if spec.type == "base_pose":
            self.idx_v = robot.base_v_indices
            self.idx_q = robot.base_q_indices
            self.r = 3
            self.names = ["x", "y", "theta"]
            self.frame_id = None
        else:
            self.frame_id = robot.frame_id(spec.frame)
            self.r = 3
            self.names = [f"{spec.frame}.{a}" for a in "xyz"]

    def value(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """k(q), (r,). With ``kinematics_done`` the robot's data already holds FK at q."""
        if self.frame_id is None:
            return np.asarray(q, dtype=float)[self.idx_q].copy()
        model, data = self.robot.model, self.robot.data
        if not kinematics_done:
            pin.forwardKinematics(model, data, q)
        return pin.updateFramePlacement(model, data, self.frame_id).translation.copy()

    def jacobian(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """C(q) = ∂k/∂q in the tangent space, (r, nv)."""
        if self.frame_id is None:
            C = np.zeros((3, self.robot.nv))
            C[np.arange(3), self.idx_v] = 1.0
            return C
        model, data = self.robot.model, self.robot.data
        if not kinematics_done:
            pin.computeJointJacobians(model, data, q)
        J = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J[:3].copy()


def _input_rows(robot: RobotModel, specs: tuple[InputSpec, ...]):
    rows = []
    for s in specs:
        if s.joint is not None:
            jid = robot.joint_id(s.joint)
            joint = robot.model.joints[jid]
            if joint.nv != 1:
                raise JointNotFound(s.joint, robot.joint_names, "is not a 1-dof joint")
            e = np.zeros(robot.nv)
            e[joint.idx_v] = 1.0
            rows.append(([], e))
        else:
            fid = robot.frame_id(s.frame)
            rows.append(([Term(fid, "LOCAL", FRAME_COMPONENTS.index(s.component), 1.0)], None))
    return rows


class System:
    """A non-holonomic system: robot, constraints A(q), inputs S(q), output k(q).

    Attributes:
        robot: the :class:`~dcji_pin.model.RobotModel`.
        constraints: the :class:`~dcji_pin.constraints.Constraints`.
        inputs: the input specifications (m,).
        output_map: the :class:`Output` (k(q) and C(q)); ``output(q)`` evaluates it.
        spec: the model file it came from (or None).
    """

    def __init__(self, robot: RobotModel, constraints: Constraints,
                 inputs: tuple[InputSpec, ...], output: Output, spec: ModelSpec | None = None):
        self.robot = robot
        self.constraints = constraints
        self.inputs = tuple(inputs)
        self.output_map = output
        self.spec = spec
        self.inertia_fn = None  # optional override of M(q): (nq,) -> (nv, nv)
        expected = robot.nv - constraints.rank
        if len(self.inputs) != expected or expected <= 0:
            raise InputCountError(len(self.inputs), expected, robot.nv, constraints.rank)
        self.S_rows = VelocityRows(robot.nv, _input_rows(robot, self.inputs))
        # [A_raw; S] (l_raw + m, nv): one pass over the frames gives both
        self.rows = VelocityRows.concatenate(robot.nv, constraints.raw, self.S_rows)
        self._zero_nv = np.zeros(robot.nv)
        self._zero_I = np.vstack([np.zeros((self.l, self.m)), np.eye(self.m)])  # (nv, m)
        self._kernels: StageKernels | None = None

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
        NS = self.rows.matrix(model, data)  # [A_raw; S]
        l_raw = self.constraints.raw.n
        A_raw = NS[:l_raw]
        A, W = self.constraints.reduce(A_raw, q)
        N = NS if W is None else np.vstack([A, NS[l_raw:]])
        return N, W, A_raw

    def _invert(self, N: np.ndarray, q: np.ndarray, A_raw: np.ndarray) -> np.ndarray:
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
        """Input functionals S(q) (u = S v), (m, nv)."""
        model, data = self.robot.model, self.robot.data
        pin.computeJointJacobians(model, data, np.asarray(q, dtype=float))
        return self.S_rows.matrix(model, data)

    def G(self, q: np.ndarray) -> np.ndarray:
        """Input matrix G(q), (nv, m): columns span ker A(q), S G = I.

        Raises:
            SingularInputError: [A; S] is singular at q.
            ConstraintRankError: rank A(q) differs from the rank at load.
        """
        q = np.asarray(q, dtype=float)
        N, _, A_raw = self._N(q)
        return self._invert(N, q, A_raw) @ self._zero_I

    def evaluate(self, q: np.ndarray, u: np.ndarray) -> StageEval:
        """G(q), v = G(q)u and ∂(G(q)u)/∂q at once (two kinematics passes: the second needs v).

        Raises:
            ProblemError: q is not finite.
            SingularInputError / ConstraintRankError: as :meth:`G`.
        """
        q = finite_configuration(q)
        G, v, dGu = self.kernels().full(q, np.asarray(u, dtype=float))
        return StageEval(G, v, dGu)

    def kernels(self) -> StageKernels:
        """The two passes of :meth:`evaluate` as plain functions, for a rollout's inner loop.

        ``full(q, u)``: computeJointJacobians, the frames' Jacobians into one stack, N = [A; S]
        (reduced by rank when the rows are redundant), N⁻¹ by LU (LAPACK getrf/getri) with
        the 1-norm condition check of :meth:`G`, v = G u; then
        computeForwardKinematicsDerivatives at (q, v) and ∂(N v)/∂q from the frames' velocity
        derivatives, ∂(G u)/∂q = −N⁻¹ ∂(N v)/∂q. ``velocity(q, u)`` stops after v.

        The caller guarantees a finite q (nq,) (``evaluate`` checks it); a singular N or a
        change of rank raises as :meth:`G` does. The functions share scratch space with this
        system's Pinocchio data: one rollout at a time. The arrays they return are fresh.
        """
        if self._kernels is None:
            self._kernels = _make_kernels(self)
        return self._kernels

    def M_batch(self, Q: np.ndarray) -> np.ndarray:
        """M(q) at every row of Q (n, nq): (n, nv, nv), as :meth:`M` row by row."""
        Q = np.asarray(Q, dtype=float)
        out = np.empty((len(Q), self.nv, self.nv))
        if self.inertia_fn is not None:
            for i, q in enumerate(Q):
                out[i] = self.inertia_fn(q)
            return out
        model, data, crba = self.robot.model, self.robot.data, pin.crba
        for i, q in enumerate(Q):
            out[i] = crba(model, data, q)  # upper triangle
        return np.triu(out) + np.swapaxes(np.triu(out, 1), 1, 2)

    def dGu(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """∂(G(q)u)/∂q at fixed u, (nv, nv), exact (Pinocchio kinematic derivatives)."""
        return self.evaluate(np.asarray(q, dtype=float), np.asarray(u, dtype=float)).dGu

    def M(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix M(q), (nv, nv): CRBA, or ``inertia_fn(q)`` when one is set.

        ``inertia_fn`` exists to run the paper's printed M(q) through the same planner
        (``dcji-pin paper`` reports both); the physical CRBA matrix is the default.
        """
        if self.inertia_fn is not None:
            return np.asarray(self.inertia_fn(q), dtype=float)
        return self.robot.M(q)

    def F(self, q: np.ndarray) -> np.ndarray:
        """Reduced inertia F(q) = Gᵀ(q) M(q) G(q) (eq. 24), (m, m), symmetric positive definite."""
        G = self.G(q)
        F = G.T @ self.M(q) @ G
        return 0.5 * (F + F.T)

    def output(self, q: np.ndarray) -> np.ndarray:
        """y = k(q), (r,)."""
        return self.output_map.value(np.asarray(q, dtype=float))

    def output_jacobian(self, q: np.ndarray) -> np.ndarray:
        """C(q) = ∂k/∂q, (r, nv)."""
        return self.output_map.jacobian(np.asarray(q, dtype=float))

    def q0(self) -> np.ndarray:
        """The model file's default initial configuration q0 (nq,)."""
        c0 = self.c0()
        return self.robot.q_from_coordinates(c0)

    def c0(self) -> np.ndarray:
        """The model file's default initial named coordinates c0 (nv,)."""
        values = self.spec.problem.q0 if self.spec is not None else {}
        return self.robot.coordinates_from_dict(values)


def _make_kernels(system: System) -> StageKernels:
    """The closures of :meth:`System.kernels` (everything they use bound once)."""
    model, data = system.robot.model, system.robot.data
    rows = system.rows
    nv, l, m = system.nv, system.l, system.m  # noqa: E741
    l_raw = system.constraints.raw.n
    redundant = system.constraints.redundant
    comb, neg_comb, const = rows.combination, -rows.combination, rows.constant
    has_const = bool(np.any(const))
    stack = np.zeros((6 * len(rows.keys), nv))  # the frames' Jacobians, 6 rows a frame
    dstack = np.zeros_like(stack)  # their velocity derivatives at v
    local, lwa, other = [], [], []
    for k, (fid, ref) in enumerate(rows.keys):
        group = {"LOCAL": local, "LOCAL_WORLD_ALIGNED": lwa}.get(ref, other)
        group.append((fid, slice(6 * k, 6 * k + 6), ref))
    ref_of = {"LOCAL": pin.LOCAL, "LOCAL_WORLD_ALIGNED": pin.LOCAL_WORLD_ALIGNED,
              "WORLD": pin.WORLD}
    jac_keys = [(fid, sl, ref_of[ref]) for fid, sl, ref in local + lwa + other]
    getrf, getri, lange, gesvd = lapack.dgetrf, lapack.dgetri, lapack.dlange, lapack.dgesvd
    joint_jacobians, frame_jacobian = pin.computeJointJacobians, pin.getFrameJacobian
    fk_derivatives = pin.computeForwardKinematicsDerivatives
    velocity_derivatives = pin.getFrameVelocityDerivatives
    frame_placement = pin.updateFramePlacement
    LOCAL = pin.LOCAL
    zero = np.zeros(nv)
    reduce, invert = system.constraints.reduce, system._invert
    W_full = np.zeros((nv, l_raw + m))  # blockdiag(W, I_m): [A_raw; S] -> [W A_raw; S]
    W_full[l:, l_raw:] = np.eye(m)

    def inverse(q):
        joint_jacobians(model, data, q)
        for fid, sl, rf in jac_keys:
            stack[sl] = frame_jacobian(model, data, fid, rf)
        NS = comb @ stack
        if has_const:
            NS += const
        if redundant:
            A_raw = NS[:l_raw]
            U, sigma, _, info = gesvd(A_raw, compute_uv=1, full_matrices=0)
            tol = RANK_RTOL * max(sigma[0], 1.0)
            if (info != 0 or l == 0 or not sigma[l - 1] > tol
                    or (l < sigma.size and sigma[l] > tol)):
                _, W = reduce(A_raw, q)  # raises ConstraintRankError on a change of rank
                W_full[:l, :l_raw] = W
            else:
                W_full[:l, :l_raw] = U[:, :l].T
            N = W_full @ NS
        else:
            N = NS
        lu, piv, info = getrf(N)
        if info == 0:
            Ninv, info = getri(lu, piv)
        if info != 0 or not lange("1", N) * lange("1", Ninv) <= COND_MAX:
            Ninv = invert(N, q, NS[:l_raw])  # raises SingularInputError / ConstraintRankError
        return Ninv

    def velocity(q, u):
        G = inverse(q)[:, l:]
        return G, G @ u

    def full(q, u):
        Ninv = inverse(q)
        G = Ninv[:, l:]
        v = G @ u
        fk_derivatives(model, data, q, v, zero)
        for fid, sl, _ in local:
            dstack[sl] = velocity_derivatives(model, data, fid, LOCAL)[0]
        for fid, sl, _ in lwa:
            dstack[sl] = lwa_derivative_from_local(
                velocity_derivatives(model, data, fid, LOCAL)[0], stack[sl],
                frame_placement(model, data, fid).rotation, v)
        for fid, sl, ref in other:  # pragma: no cover - the rows use LOCAL and LWA only
            dstack[sl] = frame_velocity_derivative(model, data, fid, ref, v)
        dN = neg_comb @ dstack  # −∂(N_raw v)/∂q
        if redundant:
            dN = W_full @ dN
        return G, v, Ninv @ dN

    return StageKernels(full, velocity)


def load(path) -> System:
    """Load a model file (path, or a bundled model's name) into a :class:`System`.

    Raises:
        ModelFileError, URDFError, FrameNotFound, JointNotFound, RobotDataMissing,
        InputCountError, ConstraintRankError: see :mod:`dcji_pin.errors`.
    """
    spec = read_model_file(path)
    robot = load_robot(spec.robot)
    c0 = robot.coordinates_from_dict(spec.problem.q0)
    q0 = robot.q_from_coordinates(c0)
    constraints = Constraints(robot, spec.constraints, q0)
    output = Output(robot, spec.output)
    system = System(robot, constraints, spec.inputs, output, spec)
    system.G(q0)  # a singular input choice at q0 is an error at load
    return system
