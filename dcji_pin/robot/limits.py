"""Joint limits: the URDF's ``<limit lower upper>``.

Each revolute or prismatic joint with ``lower < upper`` in its URDF ``<limit>`` gives a
:class:`JointLimit` on its named coordinate (rad or m); continuous joints and the planar base have
none, and a ``<limit>`` without ``lower``/``upper`` (both 0 by the URDF's default) is taken as no
limit. The limits are read from the Pinocchio model (``lowerPositionLimit``/``upperPositionLimit``),
which holds the URDF's values, also after joints are locked.

This module is the one home of the limits: the bounds, the coordinate they bound and its
indices in c (nv) and q (nq), and the slack of each side (:class:`LimitSide`). The limits a
motion crosses (:mod:`dcji_pin.motion.limit_violations`) and the planner's joint-limit
constraints (:class:`dcji_pin.planning.state_constraints.terms.JointLimitSide`) both read them
here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .urdf import BASE_JOINTS, SPHERICAL_BASE_JOINTS

if TYPE_CHECKING:
    from .model import RobotModel

__all__ = ["SIDES", "JointLimit", "LimitSide", "joint_limits"]

SIDES = ("lower", "upper")
"""The two sides of a joint limit, in the order reported."""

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
        index: the coordinate's index in c and v (0 ≤ index < nv; −1: not given).
        index_q: its index in q (0 ≤ index_q < nq; −1: not given).
    """

    joint: str
    lower: float
    upper: float
    unit: str
    index: int = -1
    index_q: int = -1

    def side(self, side: str) -> LimitSide:
        """The ``side`` ("lower" or "upper") of the limit."""
        if side not in SIDES:
            raise ValueError(f"a joint limit's side is 'lower' or 'upper', not {side!r}")
        return LimitSide(self.joint, side, self.lower if side == "lower" else self.upper,
                         self.unit, self.index)

    def sides(self) -> tuple[LimitSide, LimitSide]:
        """The lower and the upper side."""
        return self.side("lower"), self.side("upper")


@dataclass(frozen=True)
class LimitSide:
    """One side of a joint limit: the slack s = c_j − lower ("lower") or upper − c_j
    ("upper") [rad or m], ≥ 0 inside the limit.

    Attributes:
        coordinate: the coordinate's name (= the joint's).
        side: "lower" or "upper".
        bound: the limit on that side [rad or m].
        unit: "rad" or "m".
        index: the coordinate's index in c and v (nv).
    """

    coordinate: str
    side: str
    bound: float
    unit: str
    index: int = -1

    @property
    def sign(self) -> float:
        """∂s/∂c_j: +1 on the lower side, −1 on the upper."""
        return 1.0 if self.side == "lower" else -1.0

    def slack(self, c_j: np.ndarray) -> np.ndarray:
        """s = sign · (c_j − bound) at values c_j of the coordinate (any shape)."""
        return self.sign * (c_j - self.bound)


def joint_limits(robot: RobotModel) -> dict[str, JointLimit]:
    """The position limits of the robot's revolute and prismatic joints, by coordinate name."""
    model = robot.model
    out: dict[str, JointLimit] = {}
    for coord in robot.coordinates:
        if (coord.joint in BASE_JOINTS and robot.has_planar_base) \
                or (coord.joint in SPHERICAL_BASE_JOINTS and robot.root == "xy_spherical"):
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
        out[coord.name] = JointLimit(coord.joint, lo, hi, unit, coord.idx_v, joint.idx_q)
    return out
