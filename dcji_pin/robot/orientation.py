"""Orientation outputs: a frame's rotation (and its placement) as y = k(q), with exact C(q).

Two ``[output]`` types of a model file, for spherical and revolute chains alike:

* ``frame_orientation`` (``frame``, optional ``reference``): the rotation vector
  y = log₃(R_refᵀ R_f(q)) [rad] (r = 3) of the frame's world rotation R_f relative to the
  reference rotation R_ref = exp₃(reference) (default: the identity), in R_ref's axes, on the
  principal branch |y| ≤ π;
* ``frame_placement`` (``frame``, optional ``reference`` and ``position``): the frame's world
  position [m] along the ``position`` axes (default ["x", "y", "z"]; a ball on the plane:
  ["x", "y"]) and then that rotation vector (r = len(position) + 3).

A goal y_d of the rotation part is a rotation too, R_d = R_ref exp₃(y_d), and the error the
planner drives to zero is y − y_d. With y_d = 0 (the goal *is* the reference) that error is
exactly log₃(R_dᵀ R_f); otherwise it vanishes at the same rotation and agrees with
J_r⁻¹(y_d) log₃(R_dᵀ R_f) to first order.

The Jacobian, in the tangent space: R_f(q ⊕ δ) = R_f exp₃(J_ω δ) to first order (J_ω the
frame's angular Jacobian in its own axes, LOCAL), so

    ∂y/∂q = J_log₃(R_refᵀ R_f) J_ω,

J_log₃ = J_r⁻¹ (Pinocchio's ``Jlog3``), regular away from |y| = π; the position rows are the
linear rows of the LOCAL_WORLD_ALIGNED Jacobian.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ProblemError
from ..spec import OutputSpec
from .model import RobotModel

__all__ = ["ORIENTATION_TYPES", "OrientationOutput"]

ORIENTATION_TYPES = ("frame_orientation", "frame_placement")


class OrientationOutput:
    """A frame's rotation vector (``frame_orientation``) or position and rotation vector
    (``frame_placement``) as the output y = k(q) (module docstring).

    Args:
        robot: the robot.
        spec: the ``[output]`` table (type, frame, reference).

    Attributes:
        r: 3 or 6.
        names: ``frame.rx``, ... (and ``frame.x``, ... first for a placement).

    Raises:
        FrameNotFound: an unknown frame.
    """

    def __init__(self, robot: RobotModel, spec: OutputSpec):
        if spec.type not in ORIENTATION_TYPES:
            raise ProblemError("output", spec.type, f"must be one of {ORIENTATION_TYPES}")
        self.spec = spec
        self.robot = robot
        self.frame_id = robot.frame_id(spec.frame)
        self.position = spec.type == "frame_placement"
        self.axes = [("x", "y", "z").index(a) for a in (spec.names or ("x", "y", "z"))] \
            if self.position else []
        ref = np.zeros(3) if spec.reference is None else np.asarray(spec.reference, float)
        self.R_ref = pin.exp3(ref)
        axes = ("rx", "ry", "rz")
        self.names = [f"{spec.frame}.{'xyz'[i]}" for i in self.axes] \
            + [f"{spec.frame}.{a}" for a in axes]
        self.r = len(self.names)

    def _placement(self, q: np.ndarray, kinematics_done: bool) -> pin.SE3:
        model, data = self.robot.model, self.robot.data
        if not kinematics_done:
            pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
        return pin.updateFramePlacement(model, data, self.frame_id)

    def value(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """k(q), (r,): [position [m],] log₃(R_refᵀ R_f) [rad]."""
        M = self._placement(q, kinematics_done)
        y = pin.log3(self.R_ref.T @ M.rotation)
        return np.r_[M.translation[self.axes], y] if self.position else y

    def jacobian(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """C(q) = ∂k/∂q in the tangent space, (r, nv)."""
        model, data = self.robot.model, self.robot.data
        if not kinematics_done:
            pin.computeJointJacobians(model, data, np.asarray(q, dtype=float))
        R = pin.updateFramePlacement(model, data, self.frame_id).rotation
        J_local = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL)
        rot = pin.Jlog3(self.R_ref.T @ R) @ J_local[3:]
        if not self.position:
            return rot
        J_lwa = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        return np.vstack([J_lwa[self.axes], rot])
