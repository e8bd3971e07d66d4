"""Outputs: coordinates, a frame's planar pose, Python-defined k(q) with C(q).

Values are checked against quantities computed another way (the named coordinates, the
frame's placement by forward kinematics), Jacobians against central differences in the
named coordinates.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from toml_writer import write_model

import dcji_pin
from dcji_pin.errors import (
    DerivativeMismatch,
    JointNotFound,
    ModelError,
    ModelFileError,
    ProblemError,
)
from dcji_pin.robot.outputs import Output, PythonOutput
from dcji_pin.spec import OutputSpec


@pytest.fixture(scope="module")
def tiago():
    return dcji_pin.load("tiago").robot


@pytest.fixture(scope="module")
def diff():
    return dcji_pin.load("diff_drive").robot


def central(robot, f, c, h=1e-6):
    return np.column_stack([(f(robot.q_from_coordinates(c + h * e))
                             - f(robot.q_from_coordinates(c - h * e))) / (2 * h)
                            for e in np.eye(robot.nv)])


def test_coordinates_output_reads_each_coordinate_and_unwraps_none(diff):
    out = Output(diff, OutputSpec("coordinates", names=("theta", "left_wheel_joint", "x")))
    assert out.names == ["theta", "left_wheel_joint", "x"] and out.r == 3
    rng = np.random.default_rng(0)
    for _ in range(5):
        c = rng.uniform(-3, 3, diff.nv)
        q = diff.q_from_coordinates(c)
        i = [diff.coordinate_index(n) for n in out.names]
        expected = c[i].copy()
        expected[1] = math.remainder(expected[1], 2 * math.pi)  # a continuous joint, (−π, π]
        np.testing.assert_allclose(out.value(q), expected, atol=1e-12)
        np.testing.assert_allclose(out.jacobian(q), central(diff, out.value, c), atol=1e-8)


def test_frame_pose_is_the_frames_planar_pose(tiago):
    out = Output(tiago, OutputSpec("frame_pose", frame="arm_tool_link"))
    assert out.names == ["arm_tool_link.x", "arm_tool_link.y", "arm_tool_link.yaw"]
    rng = np.random.default_rng(1)
    data = tiago.model.createData()
    fid = tiago.model.getFrameId("arm_tool_link")
    for _ in range(4):
        c = rng.uniform(-1, 1, tiago.nv)
        c[tiago.coordinate_index("theta")] = rng.uniform(-4, 4)
        q = tiago.q_from_coordinates(c)
        pin.framesForwardKinematics(tiago.model, data, q)
        M = data.oMf[fid]
        y = out.value(q)
        np.testing.assert_allclose(y[:2], M.translation[:2], atol=1e-12)
        # the yaw is the frame's, continuous about the base heading θ
        assert math.isclose(math.remainder(y[2] - math.atan2(M.rotation[1, 0], M.rotation[0, 0]),
                                           2 * math.pi), 0.0, abs_tol=1e-12)
        assert abs(y[2] - c[tiago.coordinate_index("theta")]) <= math.pi
        np.testing.assert_allclose(out.jacobian(q), central(tiago, out.value, c), atol=1e-7)


def test_a_model_file_with_the_new_outputs(tmp_path):
    urdf = dcji_pin.model_file.data_dir("urdf") / "diff_drive.urdf"
    base = {"robot": {"urdf": str(urdf)},
            "constraints": [{"type": "rolling", "joint": "left_wheel_joint", "radius": 0.05},
                            {"type": "rolling", "joint": "right_wheel_joint", "radius": 0.05}],
            "inputs": [{"joint": "left_wheel_joint", "name": "wl"},
                       {"joint": "right_wheel_joint", "name": "wr"}]}
    s = dcji_pin.load(write_model(tmp_path, {**base, "output": {
        "type": "coordinates", "names": ["x", "y", "theta", "left_wheel_joint"]}}))
    assert s.output_map.names == ["x", "y", "theta", "left_wheel_joint"] and s.r == 4
    assert s.input_labels == ["wl", "wr"]
    s = dcji_pin.load(write_model(tmp_path, {**base, "output": {"type": "frame_pose",
                                                                "frame": "caster"}}))
    assert s.output_map.names == ["caster.x", "caster.y", "caster.yaw"]
    for output, key in (({"type": "coordinates", "names": []}, "output.names"),
                        ({"type": "coordinates", "names": ["x", "x"]}, "output.names"),
                        ({"type": "coordinates", "frame": "caster", "names": ["x"]}, "output"),
                        ({"type": "frame_pose"}, "output"),
                        ({"type": "pose"}, "output.type")):
        with pytest.raises(ModelFileError) as info:
            dcji_pin.load(write_model(tmp_path, {**base, "output": output}))
        assert info.value.key == key
    with pytest.raises(JointNotFound) as info:
        dcji_pin.load(write_model(tmp_path, {**base, "output": {"type": "coordinates",
                                                                "names": ["x", "hitch"]}}))
    assert info.value.key == "output.names[1]" and "theta" in info.value.joints


def test_base_pose_needs_a_planar_base(tmp_path):
    robot = dcji_pin.robot.model.load_robot(dcji_pin.spec.RobotSpec(
        dcji_pin.model_file.data_dir("urdf") / "diff_drive.urdf", root="fixed"))
    with pytest.raises(ModelError, match="no planar base"):
        Output(robot, OutputSpec("base_pose"))


def test_python_output_is_checked_against_central_differences(diff):
    it, il = diff.coordinate_index("theta"), diff.coordinate_index("left_wheel_joint")
    iq = diff.base_q_indices[2]
    jq = diff.model.joints[diff.joint_id("left_wheel_joint")].idx_q

    def k(q):  # θ and the wheel's sine: smooth in the wheel's (cos, sin)
        return np.array([q[iq], q[jq + 1]])

    def C(q):
        out = np.zeros((2, diff.nv))
        out[0, it] = 1.0
        out[1, il] = q[jq]  # d sin(φ)/dφ = cos φ
        return out

    out = PythonOutput(diff, k, C, ["theta", "sin_left"])
    q = diff.q_from_coordinates(np.r_[0.1, 0.2, 0.3, 0.7, -0.4])
    np.testing.assert_allclose(out.value(q), [0.3, math.sin(0.7)], atol=1e-12)

    def C_wrong(q):
        bad = C(q)
        bad[1, il] = -q[jq]
        return bad

    with pytest.raises(DerivativeMismatch) as info:
        PythonOutput(diff, k, C_wrong, ["theta", "sin_left"])
    assert "output C(q)" in str(info.value) and info.value.error > info.value.tol
    with pytest.raises(ProblemError, match=r"shape \(2, 5\)"):
        PythonOutput(diff, k, lambda q: np.zeros((2, 3)), ["theta", "sin_left"])
