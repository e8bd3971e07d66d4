"""The joint limits a motion crosses: :func:`limit_violations` checks a
:class:`~dcji_pin.motion.trajectory.Trajectory`'s samples c(t) against the URDF's limits
(:func:`dcji_pin.robot.limits.joint_limits`, each side's slack
:meth:`~dcji_pin.robot.limits.LimitSide.slack`) and returns one :class:`LimitViolation` per
limit crossed: the joint, the limit, the worst value and when.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..robot.limits import joint_limits

if TYPE_CHECKING:
    from ..robot.model import RobotModel
    from .trajectory import Trajectory

__all__ = ["LimitViolation", "format_violations", "limit_violations"]


@dataclass(frozen=True)
class LimitViolation:
    """A joint limit that a motion crosses.

    Attributes:
        joint: the joint (= coordinate) name.
        side: "lower" or "upper".
        limit: the limit's value [rad or m].
        worst: the value furthest beyond it [rad or m].
        t_worst: when the worst value is reached [s].
        t_first: the first sample beyond the limit [s].
        t_last: the last sample beyond it [s].
        excess: |worst − limit| [rad or m].
        unit: "rad" or "m".
    """

    joint: str
    side: str
    limit: float
    worst: float
    t_worst: float
    t_first: float
    t_last: float
    excess: float
    unit: str

    def as_dict(self) -> dict:
        """A JSON-ready dict of the fields."""
        return asdict(self)

    def __str__(self) -> str:
        cmp = "<" if self.side == "lower" else ">"
        return (f"{self.joint} {cmp} {self.side} limit {self.limit:.6g} {self.unit}: worst "
                f"{self.worst:.6g} {self.unit} at t = {self.t_worst:.4g} s (beyond it from "
                f"t = {self.t_first:.4g} to {self.t_last:.4g} s)")


def limit_violations(robot: RobotModel, trajectory: Trajectory,
                     tol: float = 0.0) -> list[LimitViolation]:
    """Every joint limit the trajectory's samples c(t) cross by more than ``tol``.

    Args:
        robot: the robot (its URDF limits, :func:`joint_limits`).
        trajectory: the motion (t (N,), named coordinates c (N, nv)).
        tol: a margin [rad or m]: a value counts as beyond a limit when it is more than
            ``tol`` beyond it.

    Returns:
        One :class:`LimitViolation` per (joint, side) crossed, in coordinate order (empty:
        the motion keeps every limit at its samples).

    Raises:
        ValueError: the trajectory lacks a limited coordinate of the robot.
    """
    out: list[LimitViolation] = []
    t = np.asarray(trajectory.t, dtype=float)
    for name, lim in joint_limits(robot).items():
        if name not in trajectory.coordinate_names:
            raise ValueError(f"the trajectory has no coordinate '{name}' (it has "
                             f"{', '.join(trajectory.coordinate_names)})")
        c = trajectory.column(name)
        for side in lim.sides():
            beyond = -side.slack(c)   # how far beyond the bound [rad or m]
            bad = np.flatnonzero(beyond > tol)
            if bad.size == 0:
                continue
            i = int(bad[np.argmax(beyond[bad])])
            out.append(LimitViolation(name, side.side, side.bound, float(c[i]), float(t[i]),
                                      float(t[bad[0]]), float(t[bad[-1]]),
                                      float(abs(c[i] - side.bound)), side.unit))
    return out


def format_violations(violations: list[LimitViolation]) -> list[str]:
    """One line per violation (for a CLI summary); ["none"] when there are none."""
    return [str(v) for v in violations] or ["none"]
