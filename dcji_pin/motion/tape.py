"""The stages of one rollout: v = G(q)u in the loop, G and ∂(G u)/∂q after it, batched.

:class:`StageTape` is the rollout's inner loop (:mod:`dcji_pin.motion.rollout`); :func:`stage`
evaluates one (q, u) the same way, for tests and tools.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from ..errors.inputs import SingularInputError
from ..robot.tolerances import COND_MAX, RANK_RTOL, finite_configuration

if TYPE_CHECKING:
    from ..robot.system import System

__all__ = ["NodeStages", "StageEval", "StageTape", "levi_civita", "stage"]


@dataclass
class StageEval:
    """Everything the rollout needs at one (q, u).

    Attributes:
        G: input matrix, (nv, m).
        v: velocity G(q) u, (nv,).
        dGu: ∂(G(q) u)/∂q at fixed u, (nv, nv).
    """

    G: np.ndarray
    v: np.ndarray
    dGu: np.ndarray


def levi_civita() -> np.ndarray:
    """ε (3, 3, 3): (x × y)_i = Σ_jk ε_ijk x_j y_k."""
    eps = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[i, j, k], eps[i, k, j] = 1.0, -1.0
    return eps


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


@dataclass(frozen=True)
class NodeStages:
    """The rollout's stages at its N + 1 step nodes (the first stage of every RK4 step, then
    the end point): what the running costs of :mod:`dcji_pin.motion.costs` would otherwise
    evaluate again.

    Attributes:
        q: configurations q(c_n), (N+1, nq).
        v: velocities G(q_n) u_n, (N+1, nv).
        G: input matrices G(q_n), (N+1, nv, m).
        dGu: ∂(G(q) u_n)/∂q at q_n, (N+1, nv, nv), or None (a rollout without J).
        M: inertia M(q_n), (N+1, nv, nv), or None (a rollout without R).
    """

    q: np.ndarray
    v: np.ndarray
    G: np.ndarray
    dGu: np.ndarray | None
    M: np.ndarray | None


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

    :meth:`finish`: the 1-norm condition check of :meth:`~dcji_pin.robot.system.System.G`,
    G = N⁻¹[0; I], and
    ∂(N v)/∂q, from the frame Jacobians alone. Column k of J_f is Ad ξ_k, the motion of dof k
    (Ad: the frame's adjoint, world to LOCAL or to LOCAL_WORLD_ALIGNED); and ∂(J_f v)/∂q_k is
    Ad (ᵒv_λ(k) ×ₘ ξ_k), with ᵒv_λ(k) = Σ_{i moves the body carrying joint k} ξ_i v_i — what
    Pinocchio's ``computeForwardKinematicsDerivatives`` keeps as dVdq. Since Ad is a Lie
    algebra automorphism, Ad (a ×ₘ b) = (Ad a) ×ₘ (Ad b), so for every frame

        ∂(J_f v)/∂q_k = (J_f M_v)_k ×ₘ (J_f)_k    (M_v[i, k] = v_i when dof i moves the body
                                                   that carries the joint of dof k, else 0)

    in LOCAL, and less [ν]× J_ω (ν = J_f v, J_ω its angular rows) in LOCAL_WORLD_ALIGNED, whose
    frame turns with q (:func:`~dcji_pin.studies.reference.derivatives.lwa_derivative_from_local`).
    Only the products that the rows combine are formed (:class:`_Bilinear`); then
    ∂(G u)/∂q = −N⁻¹ ∂(N v)/∂q. This needs one-dof (abelian) joints, which
    :mod:`dcji_pin.robot.model` guarantees; ``tests/robot/test_system_derivatives.py`` checks it
    against Pinocchio's ``getFrameVelocityDerivatives`` and against central differences.

    Rows written in Python (:class:`~dcji_pin.robot.wheel_constraints.PfaffianRows`) are added in
    the loop (their ``A(q)``) and in :meth:`finish` (their ``dAv(q, v)``, stage by stage); a
    system without them pays one empty-tuple test per stage.

    A singular N raises :class:`SingularInputError` (or :class:`ConstraintRankError` when
    rank A changed): in the loop when LU breaks down, else from :meth:`finish` for the first
    stage whose condition number exceeds :data:`~dcji_pin.robot.system.COND_MAX`. The tape shares
    the system's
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
        # M_v = parent_support * v: dof i moves the body that carries the joint of dof k (a
        # dof of a joint before it on the path from the root; not another dof of its joint)
        parent_support = np.zeros((nv, nv))
        for j in range(1, model.njoints):
            kj = slice(model.joints[j].idx_v, model.joints[j].idx_v + model.joints[j].nv)
            for i in model.supports[model.parents[j]]:
                if i:
                    ki = slice(model.joints[i].idx_v, model.joints[i].idx_v + model.joints[i].nv)
                    parent_support[ki, kj] = 1.0
        self._parent_support = parent_support
        # the rows' products: (J M_v)[a] (J)[b] for the motion cross product of every frame,
        # ν[a] (J)[b] for the turning of the LOCAL_WORLD_ALIGNED ones
        E, eps = _motion_cross(), levi_civita()
        cross_terms, turn_terms = [], []
        for key, (_, ref) in enumerate(rows.keys):
            o = 6 * key
            for r, comp in zip(*np.nonzero(rows.combination[:, o:o + 6]), strict=True):
                c = float(rows.combination[r, o + comp])
                for al, be in zip(*np.nonzero(E[comp]), strict=True):
                    cross_terms.append((r, o + al, o + be, c * E[comp, al, be]))
                if ref == "LOCAL_WORLD_ALIGNED":  # − ([ν_lin]× J_ω ; [ν_ang]× J_ω)
                    half, i = divmod(comp, 3)
                    for j_, k_ in zip(*np.nonzero(eps[i]), strict=True):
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

    @property
    def rows(self) -> np.ndarray:
        """N(q) = [A(q); S(q)] at the recorded stages, (n, nv, nv) (a view, like :attr:`q`)."""
        return self._N[:self.n]

    def sigma_min(self) -> np.ndarray:
        """The smallest singular value of N(q) at each recorded stage, (n,)."""
        return np.linalg.svd(self.rows, compute_uv=False)[:, -1]

    def _velocity_kernel(self):
        """``velocity(q, u)`` as a closure over everything it uses (the loop's hot path)."""
        system = self.system
        model, data = system.robot.model, system.robot.data
        nv, l, l_raw = system.nv, self._l, self._l_raw  # noqa: E741 - the paper's l
        joint_jacobians, frame_jacobian = pin.computeJointJacobians, pin.getFrameJacobian
        gesv, isfinite, matmul = _GESV, np.isfinite, np.matmul
        ref_of = {"LOCAL": pin.LOCAL, "LOCAL_WORLD_ALIGNED": pin.LOCAL_WORLD_ALIGNED}
        keys = [(slice(6 * k, 6 * k + 6), fid, ref_of[ref])
                for k, (fid, ref) in enumerate(system.rows.keys)]
        comb = system.rows.combination
        const, has_const = system.rows.constant, bool(np.any(system.rows.constant))
        python = tuple((first, first + obj.n, obj.A) for first, obj in system.rows.python)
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
            if python:  # rows from Python (constraints.PfaffianRows)
                for first, last, A in python:
                    NS[first:last] += A(q)
            N = reduce(i, NS, q) if redundant else NS
            rhs[l:, 0] = u
            _, _, x, info = gesv(N, rhs)
            if info != 0:
                if isfinite(N).all():  # exactly singular: raises (else inverts)
                    x = system.invert_rows(N, q, NS[:l_raw]) @ rhs
                else:
                    x = np.full((nv, nv + 1), np.nan)  # a diverged motion
            Qs[i] = q
            Xs[i] = x
            tape.n = i + 1
            return x[:, 0]

        return velocity

    def _reduce(self, i: int, NS: np.ndarray, q: np.ndarray) -> np.ndarray:
        """N = [W A_raw; S] with W = U_lᵀ (the first l left singular vectors of A_raw)."""
        l, l_raw = self._l, self._l_raw  # noqa: E741 - the paper's l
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
        system.invert_rows(N, q, system.constraints.raw_matrix(q))  # raises
        raise SingularInputError(  # pragma: no cover - invert_rows raised
            q, np.linalg.svd(N, compute_uv=False)[-1], "ill-conditioned")

    def finish(self, derivatives: bool = True):
        """G and ∂(G u)/∂q at the recorded stages, up to the first non-finite one.

        Returns:
            (n, G (n, nv, m), D (n, nv, nv) or None): n stages (all of them unless the motion
            went non-finite), G(q_i) and ∂(G(q)u_i)/∂q at q_i.

        Raises:
            SingularInputError / ConstraintRankError: for the first recorded stage whose
                [A; S] has a condition number above :data:`~dcji_pin.robot.system.COND_MAX`.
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
        for first, obj in self.system.rows.python:  # ∂(A v)/∂q of the rows from Python
            Q, block = self._q[:n], dNS[:, first:first + obj.n]
            for i in range(n):
                block[i] += obj.dAv(Q[i], v[i])
        if self._redundant:
            dNS = self._W[:n] @ dNS
        return n, G, -(Ninv @ dNS)


_GESV, _GESVD = lapack.dgesv, lapack.dgesvd


def stage(system: System, q: np.ndarray, u: np.ndarray) -> StageEval:
    """G(q), v = G(q)u and ∂(G(q)u)/∂q at one (q (nq,), u (m,)), exactly as a rollout forms them.

    Raises:
        ProblemError: q is not finite.
        SingularInputError / ConstraintRankError: as :meth:`~dcji_pin.robot.system.System.G`.
    """
    q = finite_configuration(q)
    tape = StageTape(system, 1)
    v = tape.velocity(q, np.asarray(u, dtype=float))
    _, G, D = tape.finish()
    return StageEval(G[0].copy(), v.copy(), D[0].copy())
