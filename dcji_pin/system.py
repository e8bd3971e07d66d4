"""The driftless control system q̇ = G(q) u with output y = k(q) (paper, eq. 2).

The inputs are m linear functionals of the velocity, u = S(q) v (a joint velocity, or a
component of a frame's body-frame velocity). With the Pfaffian rows A(q) (l × nv) the input
matrix is

    G(q) = N(q)⁻¹ [0; I_m],     N(q) = [A(q); S(q)]  (nv × nv),

so that A G = 0 and S G = I. Differentiating N(q) G(q) u = [0; u] at fixed u gives the exact

    ∂(G(q)u)/∂q = −N(q)⁻¹ ∂(N(q) v)/∂q |_{v = G(q)u},

whose right-hand side is a combination of the rows' frame-velocity derivatives: exact, no
finite differences. The rows of A and S are one :class:`~dcji_pin.constraints.VelocityRows`
stack, so one Pinocchio pass (the frames' Jacobians) gives N. A :class:`StageTape` is a
rollout's inner loop: it records v = G(q)u stage by stage and forms G and ∂(G u)/∂q for all
stages at once afterwards, from the recorded frame Jacobians (the motion cross products
that Pinocchio's ``computeForwardKinematicsDerivatives`` computes, batched); tests check it
against Pinocchio's ``getFrameVelocityDerivatives``
(:func:`~dcji_pin.constraints.frame_velocity_derivative`) and central differences.
Derivatives with respect to q are taken in the tangent space (nv columns); all joints being
abelian (see :mod:`dcji_pin.model`), they equal derivatives in the named coordinates.

Also here: the reduced inertia F(q) = Gᵀ M G (eq. 24) and the output k(q) with C(q) = ∂k/∂q.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from .constraints import (
    RANK_RTOL,
    Constraints,
    Term,
    VelocityRows,
    finite_configuration,
    levi_civita,
)
from .errors import ConstraintRankError, InputCountError, JointNotFound, SingularInputError
from .model import RobotModel, load_robot
from .spec import FRAME_COMPONENTS, InputSpec, ModelSpec, OutputSpec, read_model_file

__all__ = ["COND_MAX", "Output", "StageEval", "StageTape", "System", "load"]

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
        self._tape: StageTape | None = None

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
        """Input functionals S(q) (u = S v), (m, nv).

        Raises:
            ProblemError: q is not finite.
        """
        model, data = self.robot.model, self.robot.data
        pin.computeJointJacobians(model, data, finite_configuration(q))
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
        """G(q), v = G(q)u and ∂(G(q)u)/∂q at once (one stage of a :class:`StageTape`).

        Raises:
            ProblemError: q is not finite.
            SingularInputError / ConstraintRankError: as :meth:`G`.
        """
        q = finite_configuration(q)
        if self._tape is None:
            self._tape = StageTape(self, 1)
        tape = self._tape
        tape.reset()
        v = tape.velocity(q, np.asarray(u, dtype=float))
        _, G, D = tape.finish()
        return StageEval(G[0].copy(), v.copy(), D[0].copy())

    def tape(self, capacity: int) -> StageTape:
        """A :class:`StageTape` for up to ``capacity`` stages (a rollout's inner loop)."""
        return StageTape(self, capacity)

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
        q = finite_configuration(q)
        if self.inertia_fn is not None:
            return np.asarray(self.inertia_fn(q), dtype=float)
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
        """The model file's default initial configuration q0 (nq,)."""
        c0 = self.c0()
        return self.robot.q_from_coordinates(c0)

    def c0(self) -> np.ndarray:
        """The model file's default initial named coordinates c0 (nv,)."""
        values = self.spec.problem.q0 if self.spec is not None else {}
        return self.robot.coordinates_from_dict(values)


def _motion_cross() -> np.ndarray:
    """E (6, 6, 6) with (a ×ₘ b)_i = Σ E_iαβ a_α b_β for motions a, b = (v, ω).

    a ×ₘ b = (ω_a × v_b + v_a × ω_b, ω_a × ω_b): Pinocchio's ``Motion.cross``.
    """
    eps = levi_civita()
    E = np.zeros((6, 6, 6))
    E[0:3, 3:6, 0:3] = eps
    E[0:3, 0:3, 3:6] = eps
    E[3:6, 3:6, 3:6] = eps
    return E


class _Bilinear:
    """Σ_p Q[r, p] x[a_p] y[b_p]: the rows' combination of products of two stacked motions.

    Built from terms (row r, index a into x, index b into y, coefficient); equal (a, b) pairs
    share one product, so only the products the rows use are ever formed.
    """

    def __init__(self, n_rows: int, terms: list[tuple[int, int, int, float]]):
        pairs: dict[tuple[int, int], int] = {}
        entries = []
        for r, a, b, coef in terms:
            if coef != 0.0:
                entries.append((r, pairs.setdefault((a, b), len(pairs)), coef))
        self.a = np.array([a for a, _ in pairs], dtype=int)
        self.b = np.array([b for _, b in pairs], dtype=int)
        self.Q = np.zeros((n_rows, len(pairs)))
        for r, p, coef in entries:
            self.Q[r, p] += coef


class StageTape:
    """The RK4 stages of one rollout: v = G(q)u in the loop, G and ∂(G u)/∂q after it, batched.

    A rollout needs v at every stage at once (the state depends on it), but G and ∂(G u)/∂q
    only after the loop (for J and the metric R). So ``velocity(q, u)`` does the least a stage
    needs and records it, and :meth:`finish` does the rest for all recorded stages at once,
    as batched matrix products.

    ``velocity(q (nq,), u (m,)) -> v (nv,)`` (a fresh array), in the loop: one Pinocchio pass
    (``computeJointJacobians``), the Jacobians J_f (6, nv) of the rows' frames (LOCAL or
    LOCAL_WORLD_ALIGNED), the rows N = [A; S] = Σ c_f,i [J_f]_i, and [v, N⁻¹] = N⁻¹ [[0; u], I]
    by one LU (LAPACK gesv). A stage whose rows are not finite (a diverging motion) gives a
    NaN velocity.

    :meth:`finish`: the 1-norm condition check of :meth:`System.G`, G = N⁻¹[0; I], and
    ∂(N v)/∂q, from the frame Jacobians alone. Column k of J_f is Ad ξ_k, the motion of dof k
    (Ad: the frame's adjoint, world to LOCAL or to LOCAL_WORLD_ALIGNED); and ∂(J_f v)/∂q_k is
    Ad (ᵒv_λ(k) ×ₘ ξ_k), with ᵒv_λ(k) = Σ_{i moves the body carrying joint k} ξ_i v_i — what
    Pinocchio's ``computeForwardKinematicsDerivatives`` keeps as dVdq. Since Ad is a Lie
    algebra automorphism, Ad (a ×ₘ b) = (Ad a) ×ₘ (Ad b), so for every frame

        ∂(J_f v)/∂q_k = (J_f M_v)_k ×ₘ (J_f)_k    (M_v[i, k] = v_i when dof i moves the body
                                                   that carries the joint of dof k, else 0)

    in LOCAL, and less [ν]× J_ω (ν = J_f v, J_ω its angular rows) in LOCAL_WORLD_ALIGNED, whose
    frame turns with q (:func:`~dcji_pin.constraints.lwa_derivative_from_local`). Only the
    products that the rows combine are formed (:class:`_Bilinear`); then
    ∂(G u)/∂q = −N⁻¹ ∂(N v)/∂q. This needs one-dof (abelian) joints, which
    :mod:`dcji_pin.model` guarantees; ``tests/test_system_derivatives.py`` checks it against
    Pinocchio's ``getFrameVelocityDerivatives`` and against central differences.

    A singular N raises :class:`SingularInputError` (or :class:`ConstraintRankError` when
    rank A changed): in the loop when LU breaks down, else from :meth:`finish` for the first
    stage whose condition number exceeds :data:`COND_MAX`. The tape shares the system's
    Pinocchio data: one recording at a time.

    Args:
        system: the system.
        capacity: the most stages one recording holds.
    """

    def __init__(self, system: System, capacity: int):
        model = system.robot.model
        self.system = system
        self.capacity = int(capacity)
        nv, l, m = system.nv, system.l, system.m  # noqa: E741
        self._l, self._l_raw = l, system.constraints.raw.n
        self._redundant = system.constraints.redundant
        rows = system.rows
        for j in range(1, model.njoints):
            if model.joints[j].nv != 1:  # pragma: no cover - model.py refuses such joints
                raise ValueError(f"joint {model.names[j]!r} has {model.joints[j].nv} dofs")
        # M_v = parent_support * v: dof i moves the body that carries the joint of dof k
        parent_support = np.zeros((nv, nv))
        for j in range(1, model.njoints):
            for i in model.supports[model.parents[j]]:
                if i:
                    parent_support[model.joints[i].idx_v, model.joints[j].idx_v] = 1.0
        self._parent_support = parent_support
        # the rows' products: (J M_v)[a] (J)[b] for the motion cross product of every frame,
        # ν[a] (J)[b] for the turning of the LOCAL_WORLD_ALIGNED ones
        E, eps = _motion_cross(), levi_civita()
        cross_terms, turn_terms = [], []
        for key, (_, ref) in enumerate(rows.keys):
            o = 6 * key
            for r, comp in zip(*np.nonzero(rows.combination[:, o:o + 6])):
                c = float(rows.combination[r, o + comp])
                for al, be in zip(*np.nonzero(E[comp])):
                    cross_terms.append((r, o + al, o + be, c * E[comp, al, be]))
                if ref == "LOCAL_WORLD_ALIGNED":  # − ([ν_lin]× J_ω ; [ν_ang]× J_ω)
                    half, i = divmod(comp, 3)
                    for j_, k_ in zip(*np.nonzero(eps[i])):
                        turn_terms.append((r, o + 3 * half + j_, o + 3 + k_, -c * eps[i, j_, k_]))
                elif ref != "LOCAL":  # pragma: no cover - the rows use LOCAL and LWA only
                    raise ValueError(f"unsupported reference frame {ref!r}")
        self._cross = _Bilinear(rows.n, cross_terms)
        self._turn = _Bilinear(rows.n, turn_terms) if turn_terms else None
        cap, n_k = self.capacity, len(rows.keys)
        self._q = np.empty((cap, system.nq))
        self._x = np.empty((cap, nv, nv + 1))  # [v, N⁻¹]
        self._J = np.empty((cap, 6 * n_k, nv))  # the frames' Jacobians, stacked
        self._NS = np.empty((cap, rows.n, nv))  # [A_raw; S]
        self._N = np.empty((cap, nv, nv)) if self._redundant else self._NS
        self._W = np.zeros((cap, nv, rows.n)) if self._redundant else None
        if self._redundant:
            self._W[:, l:, self._l_raw:] = np.eye(m)
        self.n = 0
        self.velocity = self._velocity_kernel()

    def reset(self) -> None:
        """Forget the recorded stages."""
        self.n = 0

    @property
    def q(self) -> np.ndarray:
        """The recorded configurations, (n, nq) (a view: the next recording overwrites it)."""
        return self._q[:self.n]

    @property
    def v(self) -> np.ndarray:
        """The recorded velocities v = G(q)u, (n, nv) (a view, like :attr:`q`)."""
        return self._x[:self.n, :, 0]

    def _velocity_kernel(self):
        """``velocity(q, u)`` as a closure over everything it uses (the loop's hot path)."""
        system = self.system
        model, data = system.robot.model, system.robot.data
        nv, l, l_raw = system.nv, self._l, self._l_raw
        joint_jacobians, frame_jacobian = pin.computeJointJacobians, pin.getFrameJacobian
        gesv, isfinite, matmul = _GESV, np.isfinite, np.matmul
        ref_of = {"LOCAL": pin.LOCAL, "LOCAL_WORLD_ALIGNED": pin.LOCAL_WORLD_ALIGNED}
        keys = [(slice(6 * k, 6 * k + 6), fid, ref_of[ref])
                for k, (fid, ref) in enumerate(system.rows.keys)]
        comb = system.rows.combination
        const, has_const = system.rows.constant, bool(np.any(system.rows.constant))
        Qs, Xs, Js, NSs = self._q, self._x, self._J, self._NS
        redundant, reduce = self._redundant, self._reduce
        rhs = np.zeros((nv, nv + 1))
        rhs[:, 1:] = np.eye(nv)
        tape = self

        def velocity(q, u):
            i = tape.n
            joint_jacobians(model, data, q)
            J = Js[i]
            for sl, fid, rf in keys:
                J[sl] = frame_jacobian(model, data, fid, rf)
            NS = matmul(comb, J, out=NSs[i])
            if has_const:
                NS += const
            N = reduce(i, NS, q) if redundant else NS
            rhs[l:, 0] = u
            _, _, x, info = gesv(N, rhs)
            if info != 0:
                if isfinite(N).all():  # exactly singular: raises (else inverts)
                    x = system._invert(N, q, NS[:l_raw]) @ rhs
                else:
                    x = np.full((nv, nv + 1), np.nan)  # a diverged motion
            Qs[i] = q
            Xs[i] = x
            tape.n = i + 1
            return x[:, 0]

        return velocity

    def _reduce(self, i: int, NS: np.ndarray, q: np.ndarray) -> np.ndarray:
        """N = [W A_raw; S] with W = U_lᵀ (the first l left singular vectors of A_raw)."""
        l, l_raw = self._l, self._l_raw
        A_raw = NS[:l_raw]
        W = self._W[i]
        if not np.all(np.isfinite(A_raw)):
            W[:l, :l_raw] = np.nan
        else:
            U, sigma, _, info = _GESVD(A_raw, compute_uv=1, full_matrices=0)
            tol = RANK_RTOL * max(sigma[0], 1.0)
            if (info != 0 or l == 0 or not sigma[l - 1] > tol
                    or (l < sigma.size and sigma[l] > tol)):
                # raises ConstraintRankError on a change of rank
                W[:l, :l_raw] = self.system.constraints.reduce(A_raw, q)[1]
            else:
                W[:l, :l_raw] = U[:, :l].T
        return np.matmul(W, NS, out=self._N[i])

    def _singular(self, i: int):
        """Raise the error of stage i, whose N is too badly conditioned."""
        system, q = self.system, self._q[i]
        N = self._N[i]
        system._invert(N, q, system.constraints.raw_matrix(q))  # raises
        raise SingularInputError(  # pragma: no cover - _invert raised
            q, np.linalg.svd(N, compute_uv=False)[-1], "ill-conditioned")

    def finish(self, derivatives: bool = True):
        """G and ∂(G u)/∂q at the recorded stages, up to the first non-finite one.

        Returns:
            (n, G (n, nv, m), D (n, nv, nv) or None): n stages (all of them unless the motion
            went non-finite), G(q_i) and ∂(G(q)u_i)/∂q at q_i.

        Raises:
            SingularInputError / ConstraintRankError: for the first recorded stage whose
                [A; S] has a condition number above :data:`COND_MAX`.
        """
        n = self.n
        x = self._x[:n]
        ok = np.isfinite(x[:, :, 0]).all(axis=1)
        if not ok.all():
            n = int(np.argmin(ok))
            x = x[:n]
        N, Ninv = self._N[:n], x[:, :, 1:]
        cond = np.abs(N).sum(axis=1).max(axis=1) * np.abs(Ninv).sum(axis=1).max(axis=1)
        bad = ~(cond <= COND_MAX)
        if bad.any():
            self._singular(int(np.argmax(bad)))
        G = Ninv[:, :, self._l:]
        if not derivatives:
            return n, G, None
        J, v = self._J[:n], x[:, :, 0]
        cross = self._cross
        Mv = self._parent_support * v[:, :, None]  # (n, nv, nv)
        dNS = cross.Q @ ((J[:, cross.a] @ Mv) * J[:, cross.b])  # ∂(N v)/∂q (n, rows, nv)
        if self._turn is not None:
            turn = self._turn
            nu = J[:, turn.a] @ v[:, :, None]  # (n, pairs, 1)
            dNS += turn.Q @ (nu * J[:, turn.b])
        if self._redundant:
            dNS = self._W[:n] @ dNS
        return n, G, -(Ninv @ dNS)


_GESV, _GESVD = lapack.dgesv, lapack.dgesvd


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
