r"""Exact derivatives of the torques τ(q, u, u̇) of eq. 23 in c, u and u̇ (square S).

τ = S⁻¹ Gᵀ h,  S = Gᵀ B,  h = rnea(q, v, a),  v = G u. The acceleration is written without
second derivatives of G: from N(q) G(q) = [0; I] along q̇ = v, (∂(G u)/∂q) v = −N⁻¹ Ṅ v, so

    a = G u̇ − N⁻¹ γ_N(q, v),     γ_N = Ṅ(q, v) v

(the rows' drift: the frames' accelerations at q̈ = 0, as
:func:`dcji_pin.motion.simulate.constraint_drift` forms them)

and every derivative is a first derivative that Pinocchio gives exactly:

* ∂h/∂q, ∂h/∂v and ∂h/∂a = M: ``computeRNEADerivatives``;
* ∂γ_N/∂q, ∂γ_N/∂v: ``getFrameAccelerationDerivatives`` (LOCAL rows: the spatial
  acceleration; LOCAL_WORLD_ALIGNED rows: the classical one, a_lin + ω × v_lin, with
  ``getFrameVelocityDerivatives``);
* ∂(N x)/∂q at a fixed x: ``getFrameVelocityDerivatives`` at velocity x;
* ∂G/∂q_k: column j is ∂(G e_j)/∂q_k = −N⁻¹ ∂(N G e_j)/∂q_k;
* ∂B/∂q for a frame actuator: the frame's LOCAL Jacobian is X J_joint (X the frame's
  placement's inverse action), so ∂J_f/∂q = X ∂J_joint/∂q (``getJointKinematicHessian``).

Then dτ = S⁻¹ (dy − dS τ) with y = Gᵀ h, dy = dGᵀ h + Gᵀ dh and dS = dGᵀ B + Gᵀ dB.
Rows written in Python (:class:`~dcji_pin.robot.wheel_constraints.PfaffianRows`) and n_a ≠ m
are refused.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import ProblemError, SingularActuation
from ..robot.actuators import actuators_of

if TYPE_CHECKING:
    from ..robot.system import System

__all__ = ["TorqueDerivatives", "torque_derivatives", "torques_and_derivatives"]


class TorqueDerivatives:
    """τ and its exact partial derivatives at (q, u, u̇) (module docstring).

    Args:
        system: the system (with n_a = m actuators, rows from the model file only).

    Raises:
        ProblemError: n_a ≠ m, or the system has constraint rows written in Python.
    """

    def __init__(self, system: System):
        self.system = system
        self.act = actuators_of(system)
        if self.act.n != system.m:
            raise ProblemError("actuators", self.act.names,
                               f"the torque gradients need as many actuators as inputs "
                               f"(n_a = {self.act.n}, m = {system.m})")
        if system.rows.python:
            raise ProblemError("constraints", "python", "the torque gradients need the rows "
                                                        "of the model file (no PfaffianRows)")
        model = system.robot.model
        self._frames = []  # (column, joint id, X (6, 6), wrench row)
        for i, fid, row in self.act._frames:
            frame = model.frames[fid]
            self._frames.append((i, frame.parentJoint, frame.placement.inverse().action, row))
        self._ref = {"LOCAL": pin.LOCAL, "LOCAL_WORLD_ALIGNED": pin.LOCAL_WORLD_ALIGNED}

    def _frame(self, fid: int, ref: str, drift: bool):
        """A row frame's (value, ∂/∂q, ∂/∂v) of its velocity (``drift`` False) or its drift
        (the spatial acceleration in LOCAL, the classical one in LOCAL_WORLD_ALIGNED) at the
        state of the last ``computeForwardKinematicsDerivatives``.

        LOCAL_WORLD_ALIGNED values are R x_L (R: the frame's rotation, x_L the LOCAL value);
        since R turns with q, ∂(R x_L)/∂q = R ∂x_L/∂q − [R x_L]× J_ω per half (J_ω: the
        frame's angular Jacobian in world axes)."""
        model, data = self.system.robot.model, self.system.robot.data
        local = pin.LOCAL
        v_q, v_v = pin.getFrameVelocityDerivatives(model, data, fid, local)
        if drift:
            _, a_q, a_v, _ = pin.getFrameAccelerationDerivatives(model, data, fid, local)
            acc = pin.getFrameAcceleration(model, data, fid, local).vector
            if ref == "LOCAL":
                return acc, a_q, a_v
            vel = pin.getFrameVelocity(model, data, fid, local)
            w, vl = vel.angular, vel.linear
            x = np.concatenate([acc[:3] + np.cross(w, vl), acc[3:]])  # classical, LOCAL
            x_q, x_v = a_q.copy(), a_v.copy()
            wx, vx = pin.skew(w), pin.skew(vl)
            x_q[:3] += wx @ v_q[:3] - vx @ v_q[3:]
            x_v[:3] += wx @ v_v[:3] - vx @ v_v[3:]
        else:
            x = pin.getFrameVelocity(model, data, fid, local).vector
            if ref == "LOCAL":
                return x, v_q, v_v
            x_q, x_v = v_q, v_v
        R = data.oMf[fid].rotation
        J_w = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[3:]
        xw = np.concatenate([R @ x[:3], R @ x[3:]])
        xw_q = np.vstack([R @ x_q[:3] - pin.skew(xw[:3]) @ J_w,
                          R @ x_q[3:] - pin.skew(xw[3:]) @ J_w])
        xw_v = np.vstack([R @ x_v[:3], R @ x_v[3:]])
        return xw, xw_q, xw_v

    def _rows(self, q: np.ndarray, x: np.ndarray):
        """N(q) = [A; S] (rows reduced by rank, W kept fixed) and ∂(N x)/∂q (nv, nv) at a
        fixed x; and W (None: no reduction)."""
        system = self.system
        model, data = system.robot.model, system.robot.data
        rows = system.rows
        pin.computeForwardKinematicsDerivatives(model, data, q, x, np.zeros(system.nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        NS = rows.matrix(model, data, q)
        dJ = np.zeros((6 * len(rows.keys), system.nv))
        for k, (fid, ref) in enumerate(rows.keys):
            dJ[6 * k:6 * k + 6] = self._frame(fid, ref, drift=False)[1]
        dNS = rows.combination @ dJ
        l_raw = system.constraints.raw.n
        _, W = system.constraints.reduce(NS[:l_raw], q)
        if W is not None:
            Wf = np.zeros((system.nv, rows.n))
            Wf[:system.l, :l_raw] = W
            Wf[system.l:, l_raw:] = np.eye(system.m)
            return Wf @ NS, Wf @ dNS, Wf
        return NS, dNS, None

    def _drift(self, q: np.ndarray, v: np.ndarray, W):
        """γ_N = Ṅ v (nv,), ∂γ_N/∂q, ∂γ_N/∂v (nv, nv) at (q, v) (W fixed)."""
        system = self.system
        model, data = system.robot.model, system.robot.data
        rows = system.rows
        nv = system.nv
        pin.computeForwardKinematicsDerivatives(model, data, q, v, np.zeros(nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        n_k = len(rows.keys)
        g, g_q, g_v = np.zeros(6 * n_k), np.zeros((6 * n_k, nv)), np.zeros((6 * n_k, nv))
        for k, (fid, ref) in enumerate(rows.keys):
            sl = slice(6 * k, 6 * k + 6)
            g[sl], g_q[sl], g_v[sl] = self._frame(fid, ref, drift=True)
        G_, Gq, Gv = (rows.combination @ x for x in (g, g_q, g_v))
        if W is not None:
            G_, Gq, Gv = W @ G_, W @ Gq, W @ Gv
        return G_, Gq, Gv

    def _dB(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """∂(B(q) τ)/∂q at a fixed τ, (nv, nv)."""
        system = self.system
        out = np.zeros((system.nv, system.nv))
        if not self._frames:
            return out
        model, data = system.robot.model, system.robot.data
        pin.computeJointKinematicHessians(model, data, q)
        for i, joint, X, row in self._frames:
            H = pin.getJointKinematicHessian(model, data, joint, pin.LOCAL)  # (6, nv, nv)
            dJrow = np.einsum("a,aij->ij", X[row], H)  # [j, k] = ∂J_f[row, j]/∂q_k
            out += tau[i] * dJrow
        return out

    def at(self, q: np.ndarray, u: np.ndarray, udot: np.ndarray):
        """(τ (n_a,), ∂τ/∂c (n_a, nv), ∂τ/∂u (n_a, m), ∂τ/∂u̇ (n_a, m)) at one sample.

        Raises:
            SingularActuation: S(q) is singular.
        """
        system = self.system
        robot = system.robot
        model, data = robot.model, robot.data
        nv, m, l = system.nv, system.m, system.l  # noqa: E741
        Nq, _, W = self._rows(q, np.zeros(nv))
        Ninv = np.linalg.inv(Nq)
        G = Ninv[:, l:]
        v = G @ u
        gam, gam_q, gam_v = self._drift(q, v, W)
        a = G @ udot - Ninv @ gam
        # ∂G/∂q_k column j = −N⁻¹ ∂(N G e_j)/∂q_k;  dG[:, j, k]
        dG = np.empty((nv, m, nv))
        for j in range(m):
            dG[:, j, :] = -Ninv @ self._rows(q, G[:, j])[1]
        # ∂(N⁻¹ x)/∂q at fixed x = −N⁻¹ ∂(N y)/∂q with y = N⁻¹ x
        y = Ninv @ gam
        dNinv_gam = -Ninv @ self._rows(q, y)[1]
        pin.computeRNEADerivatives(model, data, q, v, a)
        h_q, h_v = data.dtau_dq.copy(), data.dtau_dv.copy()
        M = np.triu(data.M) + np.triu(data.M, 1).T
        h = pin.rnea(model, data, q, v, a)
        pin.computeJointJacobians(model, data, q)
        B = self.act.B(q, jacobians_ready=True)
        S = G.T @ B
        try:
            Sinv = np.linalg.inv(S)
        except np.linalg.LinAlgError:
            Sinv = None
        sigma = np.linalg.svd(S, compute_uv=False)
        if Sinv is None or not sigma[-1] > 1e-9 * max(float(sigma[0]), 1.0):
            raise SingularActuation(q, float(sigma[-1]), self.act.names)
        tau = Sinv @ (G.T @ h)
        v_q = np.einsum("ijk,j->ik", dG, u)          # ∂v/∂q
        a_qv = np.einsum("ijk,j->ik", dG, udot) - dNinv_gam - Ninv @ gam_q  # ∂a/∂q at fixed v
        a_v = -Ninv @ gam_v
        h_c = h_q + h_v @ v_q + M @ (a_qv + a_v @ v_q)
        h_u = (h_v + M @ a_v) @ G
        h_ud = M @ G
        dy_c = np.einsum("ijk,i->jk", dG, h) + G.T @ h_c
        dS_tau = np.einsum("ijk,i->jk", dG, B @ tau) + G.T @ self._dB(q, tau)
        tau_c = Sinv @ (dy_c - dS_tau)
        return tau, tau_c, Sinv @ (G.T @ h_u), Sinv @ (G.T @ h_ud)


def torque_derivatives(system: System) -> TorqueDerivatives:
    """The :class:`TorqueDerivatives` of a system (kept on it: built once)."""
    found = getattr(system, "_torque_derivatives", None)
    if found is None:
        found = TorqueDerivatives(system)
        system._torque_derivatives = found
    return found


def torques_and_derivatives(system, q: np.ndarray, u: np.ndarray, udot: np.ndarray):
    """τ (n, n_a), ∂τ/∂c (n, n_a, nv), ∂τ/∂u (n, n_a, m), ∂τ/∂u̇ (n, n_a, m) at n samples."""
    td = torque_derivatives(system)
    parts = [td.at(qi, ui, udi) for qi, ui, udi in zip(q, u, udot, strict=True)]
    return tuple(np.array([p[k] for p in parts]) for k in range(4))
