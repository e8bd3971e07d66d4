"""The output map y = k(q) (r,) and its Jacobian C(q) = ∂k/∂q (r, nv) (paper, eq. 2).

:class:`Output` is the output of a model file's ``[output]`` table:

* ``base_pose``: (x [m], y [m], θ [rad]) of the planar base, θ continuous (read from the base
  coordinates, never from atan2);
* ``coordinates``: named coordinates (``names = ["x", "y", "theta", "hitch"]``), each read
  from its joint: a prismatic length [m] or revolute angle [rad] as it is, a continuous
  joint's angle from its (cos, sin) pair, in (−π, π];
* ``frame_position``: a frame's world position (x, y, z) [m];
* ``frame_pose``: a frame's planar pose, world (x [m], y [m]) and yaw [rad] =
  atan2(R₁₀, R₀₀) of its rotation R. On a planar base the yaw is made continuous as
  θ + wrap(yaw − θ) (θ the base heading, wrap into (−π, π]): it is continuous as long as the
  frame turns less than half a turn from the base.

:class:`PythonOutput` is an output written in Python, k(q) with its Jacobian C(q); C is
checked against central differences of k when it is made (:class:`~dcji_pin.errors.
DerivativeMismatch` if they disagree). Any object with ``r``, ``names``, ``spec``,
``value(q, kinematics_done=False)`` and ``jacobian(q, kinematics_done=False)`` can serve as
the output of a :class:`~dcji_pin.robot.system.System`.

Jacobians are taken in the tangent space (nv columns); every joint being abelian (see
:mod:`dcji_pin.robot.model`), they are derivatives in the named coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from ..errors import ModelError, ProblemError
from ..spec import OutputSpec
from .model import JACOBIAN_CHECK_STEP, RobotModel, check_jacobian

__all__ = ["JACOBIAN_CHECK_STEP", "Output", "PythonOutput", "check_jacobian"]

def _wrap(a: float) -> float:
    """a wrapped into (−π, π]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


class Output:
    """The output of a model file's ``[output]`` table: y = k(q) (r,), C(q) = ∂k/∂q (r, nv).

    Args:
        robot: the robot.
        spec: the ``[output]`` table (its type: see the module docstring).

    Attributes:
        r: the output dimension.
        names: one name per output component (r,).

    Raises:
        FrameNotFound: an unknown frame; JointNotFound: an unknown coordinate name;
        ModelError: ``base_pose`` on a robot without a planar base.
    """

    def __init__(self, robot: RobotModel, spec: OutputSpec):
        self.spec = spec
        self.robot = robot
        self.frame_id = None
        if spec.type == "base_pose":
            self._set_coordinates(["x", "y", "theta"])
        elif spec.type == "coordinates":
            self._set_coordinates(list(spec.names))
        elif spec.type in ("frame_position", "frame_pose"):
            self.frame_id = robot.frame_id(spec.frame)
            self.r = 3
            axes = ("x", "y", "z") if spec.type == "frame_position" else ("x", "y", "yaw")
            self.names = [f"{spec.frame}.{a}" for a in axes]
            self._theta_q = (int(robot.base_q_indices[2]) if robot.has_planar_base else None)
        else:
            raise ModelError(f"output type {spec.type!r} is not a model-file output")

    def _set_coordinates(self, names: list[str]) -> None:
        robot = self.robot
        if self.spec.type == "base_pose":
            robot.base_v_indices  # noqa: B018 - raises ModelError without a planar base
        self.names = list(names)
        self.r = len(names)
        self.idx_v = np.array([robot.coordinate_index(n) for n in names], dtype=int)
        idx_q, cont = [], []
        for n in names:
            coord = next(c for c in robot.coordinates if c.name == n)
            joint = robot.model.joints[robot.model.getJointId(coord.joint)]
            idx_q.append(joint.idx_q)
            cont.append(joint.nq == 2)
        self.idx_q = np.array(idx_q, dtype=int)
        self._continuous = np.array(cont, dtype=bool)
        self._any_continuous = bool(self._continuous.any())
        self._C = np.zeros((self.r, robot.nv))
        self._C[np.arange(self.r), self.idx_v] = 1.0

    def value(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """k(q), (r,). With ``kinematics_done`` the robot's data already holds FK at q."""
        q = np.asarray(q, dtype=float)
        if self.frame_id is None:
            y = q[self.idx_q].copy()
            if self._any_continuous:
                i = self.idx_q[self._continuous]
                y[self._continuous] = np.arctan2(q[i + 1], q[i])
            return y
        model, data = self.robot.model, self.robot.data
        if not kinematics_done:
            pin.forwardKinematics(model, data, q)
        M = pin.updateFramePlacement(model, data, self.frame_id)
        if self.spec.type == "frame_position":
            return M.translation.copy()
        R = M.rotation
        yaw = math.atan2(R[1, 0], R[0, 0])
        if self._theta_q is not None:
            theta = float(q[self._theta_q])
            yaw = theta + _wrap(yaw - theta)
        return np.array([M.translation[0], M.translation[1], yaw])

    def jacobian(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """C(q) = ∂k/∂q in the tangent space, (r, nv)."""
        if self.frame_id is None:
            return self._C.copy()
        model, data = self.robot.model, self.robot.data
        if not kinematics_done:
            pin.computeJointJacobians(model, data, np.asarray(q, dtype=float))
        J = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        if self.spec.type == "frame_position":
            return J[:3].copy()
        # d yaw = ω_z − R₂₀ (R₀₀ ω_x + R₁₀ ω_y) / (R₀₀² + R₁₀²), ω the world angular velocity
        R = pin.updateFramePlacement(model, data, self.frame_id).rotation
        den = R[0, 0] ** 2 + R[1, 0] ** 2
        d_yaw = J[5] - R[2, 0] * (R[0, 0] * J[3] + R[1, 0] * J[4]) / den
        return np.vstack([J[0], J[1], d_yaw])


class PythonOutput:
    """An output defined in Python: y = k(q) (r,) with its Jacobian C(q) = ∂k/∂q (r, nv).

    C is checked against central differences of k (along each named coordinate, see
    :func:`check_jacobian`) at every configuration of ``check_at`` when the output is made.

    Args:
        robot: the robot.
        k: q (nq,) ↦ y (r,).
        C: q (nq,) ↦ ∂k/∂q (r, nv), in the tangent space (= in the named coordinates).
        names: a name per output component (r,).
        check_at: configurations (each (nq,)) where C is checked; default: the neutral
            configuration and one at seeded random coordinates in [−1, 1].

    Raises:
        DerivativeMismatch: C disagrees with the central differences of k.
        ProblemError: k or C returns the wrong shape or a non-finite value.

    Example:
        The trailer's heading θ + hitch as a one-row output (both coordinates are revolute
        or the base's θ, so their values are entries of q)::

            iq = [robot.base_q_indices[2], robot.model.joints[robot.joint_id("hitch")].idx_q]
            row = np.zeros((1, robot.nv))
            row[0, [robot.coordinate_index("theta"), robot.coordinate_index("hitch")]] = 1.0
            out = PythonOutput(robot, lambda q: [q[iq[0]] + q[iq[1]]], lambda q: row,
                               ["trailer_yaw"])
    """

    def __init__(self, robot: RobotModel, k: Callable[[np.ndarray], np.ndarray],
                 C: Callable[[np.ndarray], np.ndarray], names: Sequence[str],
                 check_at: Sequence[np.ndarray] | None = None):
        self.robot = robot
        self._k, self._C = k, C
        self.names = list(names)
        self.r = len(self.names)
        self.spec = OutputSpec("python", names=tuple(self.names))
        if check_at is None:
            c = np.random.default_rng(0).uniform(-1.0, 1.0, robot.nv)
            check_at = (robot.q_neutral, robot.q_from_coordinates(c))
        for q in check_at:
            check_jacobian(robot, self.value, self.jacobian(q), q, "output C(q)")

    def value(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """k(q), (r,) (``kinematics_done`` is accepted and ignored)."""
        y = np.asarray(self._k(np.asarray(q, dtype=float)), dtype=float).reshape(-1)
        if y.shape != (self.r,):
            raise ProblemError("output", y.shape, f"k(q) must have shape ({self.r},)")
        return y

    def jacobian(self, q: np.ndarray, kinematics_done: bool = False) -> np.ndarray:
        """C(q), (r, nv) (``kinematics_done`` is accepted and ignored)."""
        C = np.asarray(self._C(np.asarray(q, dtype=float)), dtype=float)
        if C.shape != (self.r, self.robot.nv):
            raise ProblemError("output", C.shape,
                               f"C(q) must have shape ({self.r}, {self.robot.nv})")
        return C.copy()
