"""The actuators of a system: the control matrix B(q) (nv × n_a) of its equations of motion.

M(q) q̈ + N(q, q̇) = B(q) τ + Aᵀ(q) λ_c: τ (n_a,) are the motors' forces [N] and torques
[N·m]. A joint actuator's column of B is the unit vector of the joint's velocity; a frame
actuator's (``frame`` + ``component``, :class:`dcji_pin.spec.ActuatorSpec`) is J_f(q)ᵀ e_c, J_f the
frame's LOCAL Jacobian (6 × nv) and e_c the wrench component, so that its power is
τ_i (J_f q̇)_c. :func:`actuators_of` builds them from a system's model file once.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import FrameNotFound, JointNotFound, ProblemError
from ..spec import WRENCH_COMPONENTS, ActuatorSpec
from .tolerances import finite_configuration

__all__ = ["Actuators", "actuators_of", "effort_bounds"]


class Actuators:
    """The actuators of a robot: B(q) (nv, n_a), their names and effort limits.

    Args:
        robot: the :class:`~dcji_pin.robot.model.RobotModel`.
        specs: the actuators (n_a,).
        path: the model file that names them (for the errors), or None.

    Raises:
        JointNotFound: a joint actuator names no 1-dof joint (the file and the key named).
        FrameNotFound: a frame actuator names no frame.
    """

    def __init__(self, robot, specs: tuple[ActuatorSpec, ...], path: str | None = None):
        self.robot = robot
        self.specs = tuple(specs)
        model = robot.model
        one_dof = [n for n in robot.joint_names if model.joints[model.getJointId(n)].nv == 1]
        self._constant = np.zeros((robot.nv, len(self.specs)))
        self._frames: list[tuple[int, int, int]] = []  # (column, frame id, wrench row)
        self._limits = np.full(len(self.specs), math.inf)
        for i, s in enumerate(self.specs):
            key = f"actuators[{i}]"
            if s.joint is not None:
                if s.joint not in one_dof:
                    why = "is not a 1-dof joint" if model.existJointName(s.joint) else "not found"
                    raise JointNotFound(s.joint, one_dof, why, path, f"{key}.joint")
                idx = model.joints[model.getJointId(s.joint)].idx_v
                self._constant[idx, i] = 1.0
                effort = float(model.effortLimit[idx])
                if math.isfinite(effort) and effort > 0:
                    self._limits[i] = effort
            else:
                if not model.existFrame(s.frame):
                    raise FrameNotFound(s.frame, robot.frame_names, path, f"{key}.frame")
                self._frames.append((i, model.getFrameId(s.frame),
                                     WRENCH_COMPONENTS.index(s.component)))

    @property
    def n(self) -> int:
        """Number of actuators n_a."""
        return len(self.specs)

    @property
    def names(self) -> list[str]:
        """The actuators' names (n_a,)."""
        return [s.label for s in self.specs]

    @property
    def columns(self) -> list[str]:
        """Their trajectory.csv columns ``tau_<name>`` (n_a,)."""
        return [s.column for s in self.specs]

    @property
    def units(self) -> list[str]:
        """Each τ_i's unit: "N" (a prismatic joint, a force component) or "N·m"."""
        model = self.robot.model
        out = []
        for s in self.specs:
            if s.joint is not None:
                kind = model.joints[model.getJointId(s.joint)].shortname()
                out.append("N" if "JointModelP" in kind else "N·m")
            else:
                out.append("N" if s.component.startswith("f") else "N·m")
        return out

    @property
    def effort_limits(self) -> np.ndarray:
        """The URDF's ``<limit effort>`` of each joint actuator (n_a,); inf where none is
        given (frame actuators, joints without an effort limit)."""
        return self._limits.copy()

    def B(self, q: np.ndarray, jacobians_ready: bool = False) -> np.ndarray:
        """The control matrix B(q), (nv, n_a).

        Args:
            q: the configuration (nq,).
            jacobians_ready: ``computeJointJacobians`` has been run at q on the robot's data.
        """
        B = self._constant.copy()
        if self._frames:
            model, data = self.robot.model, self.robot.data
            if not jacobians_ready:
                pin.computeJointJacobians(model, data, finite_configuration(q))
                pin.updateFramePlacements(model, data)
            for i, fid, row in self._frames:
                B[:, i] = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[row]
        return B


def actuators_of(system) -> Actuators:
    """The :class:`Actuators` of a system's model file (built once, kept on the system); none
    (n_a = 0) for a system without a model file or without ``[[actuators]]``.

    Raises:
        JointNotFound, FrameNotFound: an actuator names no such joint or frame.
    """
    found = getattr(system, "_actuators", None)
    if found is None:
        spec = system.spec
        specs = spec.actuators if spec is not None else ()
        found = Actuators(system.robot, specs, str(spec.path) if spec is not None else None)
        system._actuators = found
    return found


def effort_bounds(system, spec, effort_limits, effort_max) -> tuple[bool, np.ndarray | None]:
    """(effort_limits, effort_max) of a problem, validated (see ``Problem.from_system``).

    Raises:
        ProblemError: effort limits asked for a system without actuators or without any
            finite bound, or effort_max of the wrong size or not > 0.
    """
    if effort_limits is None:
        effort_limits = bool(spec.effort_limits) if spec is not None else False
    if not isinstance(effort_limits, (bool, np.bool_)):
        raise ProblemError("effort_limits", effort_limits, "must be true or false")
    if effort_max is None and spec is not None:
        effort_max = spec.effort_max
    act = actuators_of(system)
    if effort_max is not None:
        try:
            effort_max = np.asarray(effort_max, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ProblemError("effort_max", effort_max, "expected numbers") from None
        if effort_max.shape != (act.n,) or act.n == 0:
            raise ProblemError("effort_max", effort_max.tolist(),
                               f"expected {act.n} bounds, one per actuator "
                               f"({', '.join(act.names) or 'none'})")
        if np.any(np.isnan(effort_max)) or not np.all(effort_max > 0):
            raise ProblemError("effort_max", effort_max.tolist(), "every bound must be > 0 "
                                                                  "(inf: none)")
    if not effort_limits:
        return False, effort_max
    if act.n == 0:
        raise ProblemError("effort_limits", True, "the model file has no [[actuators]]")
    bounds = act.effort_limits if effort_max is None else effort_max
    if not np.any(np.isfinite(bounds)):
        raise ProblemError("effort_limits", True, "no actuator has an effort limit (the "
                                                  "URDF's <limit effort>, or effort_max)")
    return True, np.asarray(bounds, dtype=float)
