"""Joint limits: read from the URDF's <limit>, and the violations of a motion reported exactly."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import dcji_pin
from dcji_pin.motion.limit_violations import format_violations, limit_violations
from dcji_pin.motion.trajectory import Trajectory
from dcji_pin.robot.limits import JointLimit, joint_limits


@pytest.fixture(scope="module")
def tiago():
    return dcji_pin.load("tiago").robot


def test_limits_are_the_urdfs(tiago):
    """Every limited, unlocked joint of TIAGo, against the URDF's own text."""
    root = ET.parse(tiago.urdf).getroot()
    expected = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if (j.get("type") in ("revolute", "prismatic") and lim is not None
                and j.get("name") in tiago.coordinate_names):
            lo, hi = float(lim.get("lower", 0)), float(lim.get("upper", 0))
            if lo < hi:
                expected[j.get("name")] = (lo, hi, "m" if j.get("type") == "prismatic" else "rad")
    got = {n: (lim.lower, lim.upper, lim.unit) for n, lim in joint_limits(tiago).items()}
    assert got == expected
    assert "torso_lift_joint" not in got  # locked
    assert not any(n.startswith("wheel") for n in got)  # continuous: no limits


def test_violations_say_which_limit_the_worst_value_and_when(tiago):
    lim = joint_limits(tiago)["arm_2_joint"]
    t = np.linspace(0.0, 4.0, 401)
    c = np.zeros((t.size, tiago.nv))
    i = tiago.coordinate_index("arm_2_joint")
    # a wave through both limits: above from t = 0.5 to 1.5 (worst at 1), below 2.5 .. 3.5
    amp = 0.2
    c[:, i] = np.where(t < 2, lim.upper + amp * np.sin(np.pi * (t - 0.5)),
                       lim.lower - amp * np.sin(np.pi * (t - 2.5)))
    for name, value in (("arm_1_joint", 1.0), ("arm_4_joint", 1.0)):
        c[:, tiago.coordinate_index(name)] = value  # inside their limits
    traj = Trajectory(t, c, np.zeros((t.size, 9)), tuple(tiago.coordinate_names), ())
    found = limit_violations(tiago, traj)
    assert [(v.joint, v.side) for v in found] == [("arm_2_joint", "lower"),
                                                  ("arm_2_joint", "upper")]
    down, up = found
    assert (up.limit, down.limit) == (lim.upper, lim.lower)
    assert up.worst == pytest.approx(lim.upper + amp) and up.t_worst == pytest.approx(1.0)
    assert down.worst == pytest.approx(lim.lower - amp) and down.t_worst == pytest.approx(3.0)
    assert (up.t_first, up.t_last) == (pytest.approx(0.51), pytest.approx(1.49))
    assert up.excess == pytest.approx(amp) and up.unit == "rad"
    json.dumps([v.as_dict() for v in found])  # results.json-ready
    assert format_violations(found)[1].startswith("arm_2_joint > upper limit")
    # a margin larger than the excess hides them; an empty report reads "none"
    assert limit_violations(tiago, traj, tol=0.25) == []
    assert format_violations([]) == ["none"]


def test_a_trajectory_without_a_limited_coordinate_is_refused(tiago):
    t = np.linspace(0, 1, 3)
    traj = Trajectory(t, np.zeros((3, 3)), np.zeros((3, 1)), ("x", "y", "theta"), ())
    with pytest.raises(ValueError, match="arm_1_joint"):
        limit_violations(tiago, traj)


def test_a_robot_without_limits_reports_none():
    robot = dcji_pin.load("diff_drive").robot
    assert joint_limits(robot) == {}
    assert isinstance(JointLimit("j", -1.0, 1.0, "rad"), JointLimit)
