"""Frame-velocity derivatives from Pinocchio's own algorithms: the tests' reference for the tape.

:class:`~dcji_pin.motion.tape.StageTape` forms ∂(N(q) v)/∂q from the recorded frame Jacobians
alone. These functions compute the same from ``computeForwardKinematicsDerivatives`` +
``getFrameVelocityDerivatives``, an independent path, so the tests can compare them.

In pin 4.1 the LOCAL_WORLD_ALIGNED derivative that ``getFrameVelocityDerivatives`` returns is
not the derivative of J_f^LWA(q) v through ``pin.integrate`` (it is off by O(1) against
central differences, on plain 1-dof chains too), so LWA rows are differentiated from the
LOCAL ones: with R the frame's rotation, ν = R ν_local and ∂ν/∂q = R ∂ν_local/∂q − [ν]× J_ω,
J_ω the frame's angular Jacobian in world axes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ...motion.tape import levi_civita

if TYPE_CHECKING:
    from ...robot.wheel_constraints import VelocityRows

__all__ = ["frame_velocity_derivative", "lwa_derivative_from_local", "rows_derivative"]

_CROSS = -levi_civita().reshape(3, 9)
"""(a @ _CROSS).reshape(3, 3) = [a]× for a row a (3,): [a]×_ij = −ε_ijk a_k."""


def lwa_derivative_from_local(d_local: np.ndarray, J_lwa: np.ndarray, R: np.ndarray,
                              v: np.ndarray) -> np.ndarray:
    """∂(J_f^LWA(q) v)/∂q (6, nv) from the LOCAL derivative, at fixed v.

    ν = R ν_loc, so ∂ν/∂q = R ∂ν_loc/∂q − [ν]× J_ω for the linear and the angular halves
    alike (J_ω = J_lwa[3:], the angular Jacobian in world axes, 3 × nv).

    Args:
        d_local: ∂(J_f^LOCAL v)/∂q, (6, nv).
        J_lwa: J_f^LOCAL_WORLD_ALIGNED at the same q, (6, nv).
        R: the frame's rotation in the world, (3, 3).
        v: the velocity (nv,).
    """
    nv = d_local.shape[1]
    nu = (J_lwa @ v).reshape(2, 3)  # (linear, angular) frame velocity in world axes
    skews = (nu @ _CROSS).reshape(2, 3, 3)  # [ν_lin]×, [ν_ang]×
    out = R @ d_local.reshape(2, 3, nv) - skews @ J_lwa[3:]
    return out.reshape(6, nv)


def frame_velocity_derivative(model: pin.Model, data: pin.Data, frame_id: int, ref: str,
                              v: np.ndarray) -> np.ndarray:
    """∂(J_f(q) v)/∂q at fixed v, in the tangent space: (6, nv) [(m/s, rad/s) per unit of q].

    Needs ``pin.computeForwardKinematicsDerivatives(model, data, q, v, 0)`` first (which also
    fills the joint Jacobians). LOCAL comes from Pinocchio; LOCAL_WORLD_ALIGNED is rotated
    from it (:func:`lwa_derivative_from_local`).
    """
    d_local = pin.getFrameVelocityDerivatives(model, data, frame_id, pin.LOCAL)[0]
    if ref == "LOCAL":
        return d_local
    if ref != "LOCAL_WORLD_ALIGNED":
        raise ValueError(f"unknown reference frame {ref!r}")
    J_lwa = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
    R = pin.updateFramePlacement(model, data, frame_id).rotation
    return lwa_derivative_from_local(d_local, J_lwa, R, v)


def rows_derivative(rows: VelocityRows, model: pin.Model, data: pin.Data,
                    v: np.ndarray) -> np.ndarray:
    """∂(rows(q) v)/∂q at fixed v (nv,), (n, nv), after computeForwardKinematicsDerivatives."""
    if not rows.keys:
        return np.zeros((rows.n, rows.nv))
    stack = np.vstack([frame_velocity_derivative(model, data, fid, ref, v)
                       for fid, ref in rows.keys])
    return rows.combination @ stack
