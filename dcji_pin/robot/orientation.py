"""Orientation outputs: a frame's rotation (and its placement) as y = k(q), with exact C(q).

Two ``[output]`` types of a model file, for spherical and revolute chains alike:

* ``frame_orientation`` (``frame``, optional ``reference``): the rotation vector
  y = log₃(R_refᵀ R_f(q)) [rad] (r = 3) of the frame's world rotation R_f relative to the
  reference rotation R_ref = exp₃(reference) (default: the identity), in R_ref's axes, on the
  principal branch |y| ≤ π;
* ``frame_placement`` (``frame``, optional ``reference`` and ``position``): the frame's world
  position [m] along the ``position`` axes (default ["x", "y", "z"]; a ball on the plane:
  ["x", "y"]) and then that rotation vector (r = len(position) + 3).

A goal y_d of the rotation part is a rotation too, R_d = R_ref exp₃(y_d). The planner drives
y − y_d to zero, and a problem (:class:`~dcji_pin.planning.problem.Problem`) measures its output
on the chart centred at its goal (:meth:`OrientationOutput.centred`):

    y = y_d + log₃(R_dᵀ R_f(q)),

so the error y − y_d is exactly log₃(R_dᵀ R_f), the geodesic one, for every goal; it equals
log₃(R_refᵀ R_f) where R_f = R_d, and is that same map when the goal is the reference
(y_d = 0, the output unchanged).

The Jacobian, in the tangent space: R_f(q ⊕ δ) = R_f exp₃(J_ω δ) to first order (J_ω the
frame's angular Jacobian in its own axes, LOCAL), so

    ∂y/∂q = J_log₃(R_cᵀ R_f) J_ω      (R_c = R_d on a goal's chart, else R_ref),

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
        centre: the rotation part y_c (3,) [rad] of the goal whose chart y = y_c +
            log₃(R_cᵀ R_f), R_c = R_ref exp₃(y_c), measures the output (None: y =
            log₃(R_refᵀ R_f)); made by :meth:`centred`.

    Attributes:
        r: 3 or 6.
        names: ``frame.rx``, ... (and ``frame.x``, ... first for a placement).
        centre: y_c (3,), or None.

    Raises:
        FrameNotFound: an unknown frame.
    """

    def __init__(self, robot: RobotModel, spec: OutputSpec, centre: np.ndarray | None = None):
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
        self.centre = None if centre is None else np.array(centre, dtype=float).reshape(3)
        # the rotation the log is taken from: R_ref, or the goal's R_d = R_ref exp₃(y_c)
        self._R_c = self.R_ref if self.centre is None else self.R_ref @ pin.exp3(self.centre)
        axes = ("rx", "ry", "rz")
        self.names = [f"{spec.frame}.{'xyz'[i]}" for i in self.axes] \
            + [f"{spec.frame}.{a}" for a in axes]
        self.r = len(self.names)

    def centred(self, goal: np.ndarray) -> OrientationOutput:
        """The output on the chart centred at ``goal`` (r,): y = y_d + log₃(R_dᵀ R_f) with
        R_d = R_ref exp₃(y_d), y_d the goal's rotation part, so that y − y_d = log₃(R_dᵀ R_f);
        the output without a centre (this one, or the one it was made from) when y_d = 0."""
        rot = np.asarray(goal, dtype=float).reshape(-1)[len(self.axes):]
        if rot.shape != (3,) or not np.all(np.isfinite(rot)):
            raise ProblemError("goal", np.asarray(goal).tolist(),
                               f"expected {self.r} finite values ({', '.join(self.names)})")
        if self.centre is not None and np.array_equal(rot, self.centre):
            return self
        if not np.any(rot):
            return self if self.centre is None else OrientationOutput(self.robot, self.spec)
        return OrientationOutput(self.robot, self.spec, rot)

    def _placement(self, q: np.ndarray, kinematics_done: bool) -> pin.SE3:
        model, data = self.robot.model, self.robot.data
        if not kinematics_done:
            pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
        return pin.updateFramePlacement(model, data, self.frame_id)

    def value(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """k(q), (r,): [position [m],] log₃(R_refᵀ R_f) [rad], or y_c + log₃(R_cᵀ R_f) on a
        goal's chart."""
        M = self._placement(q, kinematics_done)
        y = pin.log3(self._R_c.T @ M.rotation)
        if self.centre is not None:
            y = self.centre + y
        return np.r_[M.translation[self.axes], y] if self.position else y

    def jacobian(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """C(q) = ∂k/∂q in the tangent space, (r, nv): J_log₃(R_cᵀ R_f) J_ω^LOCAL."""
        model, data = self.robot.model, self.robot.data
        if not kinematics_done:
            pin.computeJointJacobians(model, data, np.asarray(q, dtype=float))
        R = pin.updateFramePlacement(model, data, self.frame_id).rotation
        J_local = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL)
        rot = pin.Jlog3(self._R_c.T @ R) @ J_local[3:]
        if not self.position:
            return rot
        J_lwa = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        return np.vstack([J_lwa[self.axes], rot])
