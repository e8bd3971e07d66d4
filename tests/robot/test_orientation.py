"""Orientation outputs (``frame_orientation``, ``frame_placement``): log₃ of a frame's rotation
and its exact Jacobian, on a revolute chain (the Euler-angle ball of ``test_angular_rows.py``)
and on a spherical joint (the shipped rolling ball), against central differences through
``pin.integrate`` and against an independent evaluation of log₃(R_refᵀ R)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from test_angular_rows import BALL, _model

import dcji_pin
from dcji_pin.errors import ModelFileError


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("orientation")
    (d / "ball.urdf").write_text(BALL)
    return d


REFERENCE = [0.3, -0.2, 0.5]


@pytest.mark.parametrize("output", [
    {"type": "frame_orientation", "frame": "ball"},
    {"type": "frame_orientation", "frame": "ball", "reference": REFERENCE},
    {"type": "frame_placement", "frame": "ball", "position": ["x", "y"]},
    {"type": "frame_placement", "frame": "rz", "reference": REFERENCE},
])
def test_revolute_chain(folder, output):
    system = dcji_pin.load(_model(folder, output=output, name="orientation.toml"))
    frame = output["frame"]
    position = output.get("position", ["x", "y", "z"]) if output["type"] == "frame_placement" \
        else []
    axes = [f"{frame}.{a}" for a in position] + [f"{frame}.r{a}" for a in "xyz"]
    assert system.output_map.names == axes and system.r == len(axes)
    R_ref = pin.exp3(np.array(output.get("reference", [0.0, 0.0, 0.0])))
    robot = system.robot
    rng = np.random.default_rng(2)
    for _ in range(4):
        c = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-3, 3), rng.uniform(-1.2, 1.2),
                  rng.uniform(-3, 3)]
        q = robot.q_from_coordinates(c)
        y = system.output(q)
        pin.framesForwardKinematics(robot.model, robot.data, q)
        M = robot.data.oMf[robot.frame_id(frame)]
        rot = y[len(position):]
        # y is a rotation vector of R_refᵀ R (|y| ≤ π), whatever the Euler angles were
        assert np.linalg.norm(rot) <= np.pi + 1e-12
        np.testing.assert_allclose(R_ref @ pin.exp3(rot), M.rotation, atol=1e-12)
        np.testing.assert_allclose(y[:len(position)],
                                   M.translation[["xyz".index(a) for a in position]], atol=1e-14)
        C = system.output_jacobian(q)
        num = robot.central_difference(system.output, q)
        np.testing.assert_allclose(C, num, atol=1e-7 * (1 + np.abs(num).max()))


def test_spherical_joint_and_the_goal_error(folder):
    system = dcji_pin.load("rolling_ball")
    robot = system.robot
    rng = np.random.default_rng(4)
    for _ in range(4):
        c = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-2.5, 2.5, 3)]
        q = robot.q_from_coordinates(c)
        y = system.output(q)
        num = robot.central_difference(system.output, q)
        np.testing.assert_allclose(system.output_jacobian(q), num,
                                   atol=1e-7 * (1 + np.abs(num).max()))
        # with the goal at the reference (identity), e = y − y_d is log₃(R_dᵀ R)
        R_d = np.eye(3)
        R = pin.Quaternion(q[2:6]).toRotationMatrix()
        np.testing.assert_allclose(y[2:] - 0.0, pin.log3(R_d.T @ R), atol=1e-12)


def test_bad_keys(folder):
    for output, key in (({"type": "frame_orientation"}, "output"),
                        ({"type": "frame_orientation", "frame": "ball", "reference": [1, 2]},
                         "output.reference"),
                        ({"type": "frame_placement", "frame": "ball", "position": ["x", "x"]},
                         "output.position"),
                        ({"type": "frame_placement", "frame": "ball", "position": ["w"]},
                         "output.position")):
        with pytest.raises(ModelFileError) as info:
            dcji_pin.load(_model(folder, output=output, name="bad.toml"))
        assert info.value.key == key, str(info.value)
