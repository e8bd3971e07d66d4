"""Joint limits: the URDF's ``<limit lower upper>``.

Each revolute or prismatic joint with ``lower < upper`` in its URDF ``<limit>`` gives a :class:`JointLimit`
on its named coordinate (rad or m); continuous joints and the planar base have none, and a
``<limit>`` without ``lower``/``upper`` (both 0 by the URDF's default) is taken as no limit.
The limits are read from the Pinocchio model (``lowerPositionLimit``/``upperPositionLimit``),
which holds the URDF's values, also after joints are locked. The limits a motion crosses:
:mod:`dcji_pin.motion.limit_violations`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .urdf import BASE_JOINTS

if TYPE_CHECKING:
    from .model import RobotModel

__all__ = ["JointLimit", "joint_limits"]

_LIMITED = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
            "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


@dataclass(frozen=True)
class JointLimit:
    """The position limits of one joint's coordinate.

    Attributes:
        joint: the joint's name (= its coordinate's name).
        lower: the lower limit [rad or m].
        upper: the upper limit [rad or m].
        unit: "rad" (revolute) or "m" (prismatic).
    """

    joint: str
    lower: float
    upper: float
    unit: str


def joint_limits(robot: RobotModel) -> dict[str, JointLimit]:
    """The position limits of the robot's revolute and prismatic joints, by coordinate name."""
    model = robot.model
    out: dict[str, JointLimit] = {}
    for coord in robot.coordinates:
        if coord.joint in BASE_JOINTS and robot.has_planar_base:
            continue
        jid = model.getJointId(coord.joint)
        joint = model.joints[jid]
        kind = joint.shortname()
        if kind not in _LIMITED:
            continue
        lo = float(model.lowerPositionLimit[joint.idx_q])
        hi = float(model.upperPositionLimit[joint.idx_q])
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            continue
        unit = "m" if kind.startswith("JointModelP") else "rad"
        out[coord.name] = JointLimit(coord.joint, lo, hi, unit)
    return out
