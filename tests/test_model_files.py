"""Model files: validation of the TOML, and the errors a user can cause, with their data.

Each case writes a small model file into ``tmp_path`` that points at a shipped URDF by absolute
path, breaks one thing, and checks the exception type and the attributes it carries (key,
name, valid names, counts, q, sigma_min, package, ...).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from toml_writer import write_model

import dcji_pin
from dcji_pin.errors import (
    ConstraintRankError,
    FrameNotFound,
    InputCountError,
    JointNotFound,
    ModelFileError,
    RobotDataMissing,
    SingularInputError,
    URDFError,
)
from dcji_pin.model_file import parse_number, read_model_file
from dcji_pin.robot.model import load_robot

ROOT = Path(__file__).resolve().parents[1]
TRIDENT = ROOT / "urdf" / "trident_snake.urdf"
DIFF_DRIVE = ROOT / "urdf" / "diff_drive.urdf"
TIAGO = "tiago_description/robots/tiago_no_hand.urdf"


# ------------------------------------------------------------------ writing model files
def trident_joint() -> dict:
    """The trident snake with joint-velocity inputs (paper eq. 44): a valid model file."""
    return {
        "name": "trident_test",
        "robot": {"urdf": str(TRIDENT), "root": "planar"},
        "constraints": [{"type": "no_slip", "frame": f"wheel_{i}", "axis": "y"}
                        for i in (1, 2, 3)],
        "inputs": [{"joint": f"joint_{i}"} for i in (1, 2, 3)],
        "output": {"type": "base_pose"},
        "problem": {"q0": {"x": 0.0}, "goal": [0.5, 0.5, "pi"], "T": 2.0,
                    "basis": {"family": "trig", "harmonics": 2, "normalized": True}},
    }


def diff_drive() -> dict:
    """The differential drive with wheel-speed inputs: a valid model file."""
    return {
        "robot": {"urdf": str(DIFF_DRIVE)},
        "constraints": [{"type": "rolling", "joint": j, "radius": 0.05}
                        for j in ("left_wheel_joint", "right_wheel_joint")],
        "inputs": [{"joint": "left_wheel_joint"}, {"joint": "right_wheel_joint"}],
        "output": {"type": "base_pose"},
    }


def model_file_error(tmp_path: Path, data: dict) -> ModelFileError:
    path = write_model(tmp_path, data)
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(path)
    err = info.value
    assert err.path == str(path)
    return err


# ------------------------------------------------------------------ valid files
def test_valid_files_load(tmp_path):
    s = dcji_pin.load(write_model(tmp_path, trident_joint(), "t.toml"))
    assert (s.nq, s.nv, s.l, s.m, s.r) == (6, 6, 3, 3, 3)
    assert s.spec.name == "trident_test"
    d = dcji_pin.load(write_model(tmp_path, diff_drive(), "d.toml"))
    assert (d.nq, d.nv, d.l, d.m) == (7, 5, 3, 2)
    assert d.spec.name == "d"  # defaults to the file stem
    assert d.spec.problem.T == 1.0 and d.spec.problem.lam0 == "zero"
    assert d.spec.problem.basis.family == "trig" and d.spec.problem.basis.harmonics == 2


def test_relative_urdf_path_is_relative_to_the_model_file(tmp_path):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "snake.urdf").write_bytes(TRIDENT.read_bytes())
    (tmp_path / "models").mkdir()
    data = trident_joint()
    data["robot"]["urdf"] = "../robots/snake.urdf"
    s = dcji_pin.load(write_model(tmp_path / "models", data))
    assert s.robot.urdf == (tmp_path / "robots" / "snake.urdf").resolve()


# ------------------------------------------------------------------ unknown keys
@pytest.mark.parametrize(("where", "key"), [
    ((), ""),
    (("robot",), "robot"),
    (("constraints", 1), "constraints[1]"),
    (("inputs", 0), "inputs[0]"),
    (("output",), "output"),
    (("problem",), "problem"),
    (("problem", "basis"), "problem.basis"),
])
def test_unknown_keys_are_refused(tmp_path, where, key):
    data = trident_joint()
    table = data
    for part in where:
        table = table[part]
    table["colour"] = "red"
    err = model_file_error(tmp_path, data)
    assert err.key == key
    assert "unknown key(s) colour" in err.reason
    assert "allowed:" in err.reason


def test_keys_of_the_other_constraint_kind_are_refused(tmp_path):
    data = trident_joint()
    data["constraints"][0]["radius"] = 0.02  # a rolling key on a no_slip constraint
    err = model_file_error(tmp_path, data)
    assert err.key == "constraints[0]" and "radius" in err.reason


def test_an_input_naming_a_joint_and_a_frame_is_refused(tmp_path):
    data = trident_joint()
    data["inputs"][0]["frame"] = "base_link"
    err = model_file_error(tmp_path, data)
    assert err.key == "inputs[0]" and "frame" in err.reason


# ------------------------------------------------------------------ wrong types
@pytest.mark.parametrize(("path", "value", "key", "expected"), [
    (("name",), 3, "name", "str"),
    (("description",), ["a"], "description", "str"),
    (("robot", "root"), 1, "robot.root", "str"),
    (("robot", "urdf"), 5, "robot.urdf", "str"),
    (("robot", "lock_joints"), "joint_1", "robot.lock_joints", "list"),
    (("constraints",), {"type": "no_slip"}, "constraints", "list"),
    (("constraints", 0, "frame"), 1.5, "constraints[0].frame", "str"),
    (("inputs", 0, "joint"), True, "inputs[0].joint", "str"),
    (("problem", "q0"), [0.0], "problem.q0", "dict"),
    (("problem", "goal"), "pi", "problem.goal", "list"),
    (("problem", "basis", "harmonics"), "two", "problem.basis.harmonics", "int"),
    (("problem", "basis", "harmonics"), True, "problem.basis.harmonics", "int"),
    (("problem", "basis", "harmonics"), 2.0, "problem.basis.harmonics", "int"),
    (("problem", "basis", "normalized"), 1, "problem.basis.normalized", "bool"),
])
def test_wrong_types_are_refused(tmp_path, path, value, key, expected):
    data = trident_joint()
    table = data
    for part in path[:-1]:
        table = table[part]
    table[path[-1]] = value
    err = model_file_error(tmp_path, data)
    assert err.key == key
    assert f"expected {expected}" in err.reason


@pytest.mark.parametrize(("path", "value", "key"), [
    (("inputs", 0), "joint_1", "inputs[0]"),
    (("constraints", 2), 7, "constraints[2]"),
    (("robot",), "trident.urdf", "robot"),
    (("problem", "basis"), "trig", "problem.basis"),
])
def test_a_value_where_a_table_belongs_is_refused(tmp_path, path, value, key):
    data = trident_joint()
    table = data
    for part in path[:-1]:
        table = table[part]
    table[path[-1]] = value
    err = model_file_error(tmp_path, data)
    assert err.key == key and "expected a table" in err.reason


@pytest.mark.parametrize(("path", "value", "key", "words"), [
    (("problem", "T"), "soon", "problem.T", "expected a number"),
    (("problem", "T"), 0.0, "problem.T", "must be > 0"),
    (("problem", "T"), -2, "problem.T", "must be > 0"),
    (("problem", "T"), math.inf, "problem.T", "must be finite"),
    (("problem", "q0", "x"), "pie", "problem.q0.x", "expected a number"),
    (("problem", "q0", "x"), False, "problem.q0.x", "boolean"),
    (("problem", "goal", 2), "tau", "problem.goal[2]", "expected a number"),
    (("problem", "basis", "harmonics"), -1, "problem.basis.harmonics", "must be >= 0"),
    (("problem", "lam0"), "random", "problem.lam0", "zero"),
    (("problem", "lam0"), [0.0, "x"], "problem.lam0[1]", "expected a number"),
    (("problem", "basis", "family"), "fourier", "problem.basis.family", "trig, legendre"),
    (("robot", "root"), "floating", "robot.root", "planar, fixed"),
    (("robot", "lock_joints"), [1], "robot.lock_joints[0]", "joint name"),
    (("robot", "lock_values"), {"joint_1": "up"}, "robot.lock_values.joint_1", "number"),
    (("output", "type"), "pose", "output.type", "base_pose, frame_position"),
])
def test_bad_values_are_refused(tmp_path, path, value, key, words):
    data = trident_joint()
    table = data
    for part in path[:-1]:
        table = table[part]
    table[path[-1]] = value
    err = model_file_error(tmp_path, data)
    assert err.key == key
    assert words in err.reason


def test_bad_toml_and_missing_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[robot\nurdf = 'x'\n", encoding="utf-8")
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(path)
    assert info.value.key == "" and "not valid TOML" in info.value.reason
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(tmp_path / "nowhere.toml")
    assert "not a bundled model" in info.value.reason
    assert "trident_snake_body" in info.value.reason  # lists the bundled ones


# ------------------------------------------------------------------ missing fields
@pytest.mark.parametrize(("drop", "key", "words"), [
    (("output",), "", "missing required key(s) output"),
    (("robot",), "", "missing required key(s) robot"),
    (("inputs",), "", "missing required key(s) inputs"),
    (("constraints", 0, "type"), "constraints[0]", "missing required key(s) type"),
    (("constraints", 1, "frame"), "constraints[1]", "missing required key(s) frame"),
    (("output", "type"), "output", "missing required key(s) type"),
    (("robot", "urdf"), "robot", "give exactly one of"),
    (("inputs", 0, "joint"), "inputs[0]", "missing required key(s) component, frame"),
])
def test_missing_fields_are_named(tmp_path, drop, key, words):
    data = trident_joint()
    table = data
    for part in drop[:-1]:
        table = table[part]
    del table[drop[-1]]
    err = model_file_error(tmp_path, data)
    assert err.key == key
    assert words in err.reason


def test_rolling_needs_joint_and_radius(tmp_path):
    data = diff_drive()
    del data["constraints"][0]["radius"]
    err = model_file_error(tmp_path, data)
    assert err.key == "constraints[0]" and "radius" in err.reason
    data = diff_drive()
    data["constraints"][1]["radius"] = -0.05
    err = model_file_error(tmp_path, data)
    assert err.key == "constraints[1].radius" and "must be > 0" in err.reason


def test_frame_position_needs_a_frame(tmp_path):
    data = trident_joint()
    data["output"] = {"type": "frame_position"}
    err = model_file_error(tmp_path, data)
    assert err.key == "output" and "frame" in err.reason


@pytest.mark.parametrize("field", ["constraints", "inputs"])
def test_empty_lists_are_refused(tmp_path, field):
    data = trident_joint()
    data[field] = []
    err = model_file_error(tmp_path, data)
    assert err.key == field and "at least one" in err.reason


def test_urdf_and_example_robot_data_together_are_refused(tmp_path):
    data = trident_joint()
    data["robot"]["example_robot_data"] = TIAGO
    err = model_file_error(tmp_path, data)
    assert err.key == "robot" and "exactly one" in err.reason


# ------------------------------------------------------------------ constraint kinds
def test_bad_constraint_type(tmp_path):
    data = trident_joint()
    data["constraints"][2]["type"] = "sliding"
    err = model_file_error(tmp_path, data)
    assert err.key == "constraints[2].type"
    assert "no_slip, rolling" in err.reason and "'sliding'" in err.reason


def test_bad_no_slip_axis_and_input_component(tmp_path):
    data = trident_joint()
    data["constraints"][0]["axis"] = "w"
    err = model_file_error(tmp_path, data)
    assert err.key == "constraints[0].axis" and "x, y, z" in err.reason
    data = trident_joint()
    data["inputs"][0] = {"frame": "base_link", "component": "vq"}
    err = model_file_error(tmp_path, data)
    assert err.key == "inputs[0].component" and "vx, vy, vz, wx, wy, wz" in err.reason


# ------------------------------------------------------------------ names in the model
@pytest.mark.parametrize("where", ["constraint", "input", "output"])
def test_unknown_frame_lists_the_valid_frames(tmp_path, where):
    data = trident_joint()
    if where == "constraint":
        data["constraints"][1]["frame"] = "wheel_9"
    elif where == "input":
        data["inputs"][2] = {"frame": "wheel_9", "component": "wz"}
    else:
        data["output"] = {"type": "frame_position", "frame": "wheel_9"}
    with pytest.raises(FrameNotFound) as info:
        dcji_pin.load(write_model(tmp_path, data))
    err = info.value
    assert err.name == "wheel_9"
    assert {"base_link", "wheel_1", "wheel_2", "wheel_3", "link_1"} <= set(err.frames)
    assert "wheel_9" not in err.frames
    assert "wheel_1" in str(err)


@pytest.mark.parametrize("where", ["input", "rolling", "lock"])
def test_unknown_joint_lists_the_valid_joints(tmp_path, where):
    data = trident_joint() if where != "rolling" else diff_drive()
    if where == "input":
        data["inputs"][0]["joint"] = "joint_9"
    elif where == "rolling":
        data["constraints"][0]["joint"] = "joint_9"
    else:
        data["robot"]["lock_joints"] = ["joint_9"]
    with pytest.raises(JointNotFound) as info:
        dcji_pin.load(write_model(tmp_path, data))
    err = info.value
    assert err.name == "joint_9"
    assert err.joints and "joint_9" not in err.joints
    expected = "left_wheel_joint" if where == "rolling" else "joint_1"
    assert expected in err.joints


def test_rolling_on_a_fixed_joint_is_refused(tmp_path):
    data = diff_drive()
    data["constraints"][0]["joint"] = "caster_joint"  # fixed joints are frames, not joints
    with pytest.raises(JointNotFound) as info:
        dcji_pin.load(write_model(tmp_path, data))
    assert info.value.name == "caster_joint"


def test_unknown_coordinate_in_q0(tmp_path):
    data = trident_joint()
    data["problem"]["q0"] = {"phi_1": 0.3}
    with pytest.raises(JointNotFound) as info:
        dcji_pin.load(write_model(tmp_path, data))
    err = info.value
    assert err.name == "phi_1"
    assert err.joints == ["x", "y", "theta", "joint_1", "joint_2", "joint_3"]


def test_lock_values_of_a_joint_not_locked(tmp_path):
    data = trident_joint()
    data["robot"]["lock_values"] = {"joint_1": 0.2}
    with pytest.raises(JointNotFound) as info:
        dcji_pin.load(write_model(tmp_path, data))
    assert info.value.name == "joint_1" and info.value.joints == []


def test_missing_urdf(tmp_path):
    data = trident_joint()
    data["robot"]["urdf"] = str(tmp_path / "nowhere.urdf")
    with pytest.raises(URDFError) as info:
        dcji_pin.load(write_model(tmp_path, data))
    assert info.value.path == str(tmp_path / "nowhere.urdf")
    assert info.value.reason == "no such file"


# ------------------------------------------------------------------ input count
def test_input_count_must_be_nv_minus_rank(tmp_path):
    data = trident_joint()
    data["inputs"] = data["inputs"][:2]
    with pytest.raises(InputCountError) as info:
        dcji_pin.load(write_model(tmp_path, data))
    err = info.value
    assert (err.count, err.expected, err.nv, err.rank) == (2, 3, 6, 3)
    data = diff_drive()
    data["inputs"].append({"frame": "base_link", "component": "vx"})
    with pytest.raises(InputCountError) as info:
        dcji_pin.load(write_model(tmp_path, data))
    err = info.value
    assert (err.count, err.expected, err.nv, err.rank) == (3, 2, 5, 3)


def test_redundant_rows_count_once(tmp_path):
    """The differential drive's 4 rolling rows have rank 3: 2 inputs, not 1."""
    data = diff_drive()
    data["inputs"] = data["inputs"][:1]
    with pytest.raises(InputCountError) as info:
        dcji_pin.load(write_model(tmp_path, data))
    assert (info.value.expected, info.value.rank) == (2, 3)


def test_constraints_that_leave_no_inputs(tmp_path):
    """Rolling wheels plus a caster that can slide neither way: rank 5 = nv, m = 0."""
    data = diff_drive()
    data["constraints"] += [{"type": "no_slip", "frame": "caster", "axis": "x"},
                            {"type": "no_slip", "frame": "caster", "axis": "y"}]
    data["inputs"] = data["inputs"][:1]
    with pytest.raises(InputCountError) as info:
        dcji_pin.load(write_model(tmp_path, data))
    err = info.value
    assert (err.count, err.expected, err.nv, err.rank) == (1, 0, 5, 5)
    assert "leave no inputs" in str(err)


# ------------------------------------------------------------------ example-robot-data
def test_missing_example_robot_data_file_names_the_package(tmp_path):
    data = {
        "robot": {"example_robot_data": "tiago_description/robots/no_such_tiago.urdf"},
        "constraints": [{"type": "rolling", "joint": "wheel_left_joint", "radius": 0.0985}],
        "inputs": [{"joint": "wheel_left_joint"}],
        "output": {"type": "base_pose"},
    }
    with pytest.raises(RobotDataMissing) as info:
        dcji_pin.load(write_model(tmp_path, data))
    err = info.value
    assert err.package == "example-robot-data"
    assert err.path == "tiago_description/robots/no_such_tiago.urdf"
    assert isinstance(err.searched, list)
    assert "pip install example-robot-data" in str(err)


def test_example_robot_data_without_the_package(tmp_path, monkeypatch):
    """No data directory at all: the error still names the package to install."""
    monkeypatch.setattr("dcji_pin.model_file._example_robot_data_dirs", lambda: [])
    data = {
        "robot": {"example_robot_data": TIAGO},
        "constraints": [{"type": "rolling", "joint": "wheel_left_joint", "radius": 0.0985}],
        "inputs": [{"joint": "wheel_left_joint"}],
        "output": {"type": "base_pose"},
    }
    with pytest.raises(RobotDataMissing) as info:
        dcji_pin.load(write_model(tmp_path, data))
    assert info.value.package == "example-robot-data" and info.value.searched == []
    assert "no data directory found" in str(info.value)


def test_tiago_loads_from_example_robot_data():
    s = dcji_pin.load("tiago")
    assert (s.nq, s.nv, s.l, s.m, s.r) == (14, 12, 3, 9, 3)
    assert s.constraints.raw.n == 4 and s.constraints.redundant
    assert "torso_lift_joint" not in s.robot.joint_names
    assert "head_1_joint" not in s.robot.joint_names
    q0 = s.q0()
    G = s.G(q0)
    sigma = np.linalg.svd(G, compute_uv=False)
    assert sigma[0] / sigma[-1] < 10.0  # well conditioned at q0
    N = np.vstack([s.A(q0), s.S(q0)])
    assert np.linalg.cond(N) < 100.0
    # the default goal is reachable-looking: a few decimetres from the tool at q0
    distance = np.linalg.norm(np.array(s.spec.problem.goal) - s.output(q0))
    assert 0.2 < distance < 1.0


def test_tiago_torso_is_locked_at_the_given_height():
    """lock_values moves the locked torso: the tool is 0.15 m higher than at neutral."""
    spec = read_model_file("tiago")
    assert spec.robot.lock_values == {"torso_lift_joint": 0.15}
    raised = load_robot(spec.robot)
    neutral = load_robot(dataclasses.replace(spec.robot, lock_values={}))
    c = raised.coordinates_from_dict(spec.problem.q0)
    heights = []
    for robot in (raised, neutral):
        fid = robot.frame_id("arm_tool_link")
        pin.framesForwardKinematics(robot.model, robot.data, robot.q_from_coordinates(c))
        heights.append(robot.data.oMf[fid].translation[2])
    assert heights[0] - heights[1] == pytest.approx(0.15, abs=1e-12)


# ------------------------------------------------------------------ numbers and pi
def test_pi_expressions_in_goal_and_q0(tmp_path):
    data = trident_joint()
    data["problem"]["goal"] = [0.5, "-pi/2", "2*pi", "3pi/4", "pi", 1]
    data["problem"]["q0"] = {"theta": "pi/3", "joint_2": "-0.25*pi"}
    spec = read_model_file(write_model(tmp_path, data))
    assert spec.problem.goal == pytest.approx(
        (0.5, -math.pi / 2, 2 * math.pi, 3 * math.pi / 4, math.pi, 1.0), abs=0, rel=1e-15)
    assert spec.problem.q0 == pytest.approx({"theta": math.pi / 3, "joint_2": -math.pi / 4})
    assert all(isinstance(g, float) for g in spec.problem.goal)


@pytest.mark.parametrize(("text", "value"), [
    ("pi", math.pi), ("-pi", -math.pi), ("+pi/2", math.pi / 2), ("2*pi", 2 * math.pi),
    ("2 * pi / 3", 2 * math.pi / 3), ("0.5", 0.5), ("-1e-3", -1e-3), ("pi/4", math.pi / 4),
    (3, 3.0), (-0.25, -0.25),
])
def test_parse_number(text, value):
    assert parse_number(text) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize("text", ["", "pie", "pi*2", "2pi pi", "tau", "1/", "--pi", True, None,
                                  [1.0]])
def test_parse_number_refuses(text):
    with pytest.raises(ValueError):
        parse_number(text, "goal[0]")


# ------------------------------------------------------------------ singular inputs
def test_singular_input_choice_at_q0(tmp_path):
    """Trident snake, joint inputs (eq. 44), with the three links parallel.

    With φ̇ = 0 the wheels' no-slip rows act on the body velocity alone; when the three
    wheel axles are parallel (link directions α_i + φ_i equal, α = (−2π/3, 0, 2π/3), e.g.
    φ = (2π/3, 0, −2π/3)) those three rows have equal (ẋ, ẏ) parts and rank 2: a(φ) = 0,
    [A; S] is singular, and the body cannot be moved by the joints there.
    """
    data = trident_joint()
    data["problem"]["q0"] = {"x": 0.1, "theta": 0.4, "joint_1": "2*pi/3", "joint_2": 0.0,
                             "joint_3": "-2*pi/3"}
    with pytest.raises(SingularInputError) as info:
        dcji_pin.load(write_model(tmp_path, data, "singular.toml"))
    err = info.value
    robot = load_robot(TRIDENT)
    c0 = robot.coordinates_from_dict({"x": 0.1, "theta": 0.4, "joint_1": 2 * math.pi / 3,
                                      "joint_3": -2 * math.pi / 3})
    np.testing.assert_allclose(err.q, robot.q_from_coordinates(c0), atol=1e-15)
    assert err.q.shape == (robot.nq,)
    assert 0.0 <= err.sigma_min < 1e-10
    assert "sigma_min" in str(err)

    # Not a constraint problem: the same q with body-velocity inputs (eq. 43) is regular,
    # and the joint inputs are regular a little away from it.
    body = copy.deepcopy(data)
    body["inputs"] = [{"frame": "base_link", "component": c} for c in ("vx", "vy", "wz")]
    dcji_pin.load(write_model(tmp_path, body, "body.toml"))
    near = copy.deepcopy(data)
    near["problem"]["q0"]["joint_1"] = 2 * math.pi / 3 + 0.3
    s = dcji_pin.load(write_model(tmp_path, near, "near.toml"))
    assert np.linalg.svd(np.vstack([s.A(s.q0()), s.S(s.q0())]), compute_uv=False)[-1] > 1e-3


def test_rank_drop_at_q_is_not_reported_as_singular_inputs(tmp_path):
    """Two no-slip rows at the vertex of link 1 (frames link_1 and motor_1) are parallel at
    φ1 = 0. Loaded at φ1 = 0.5 (rank 2, m = 4), G at φ1 = 0 raises ConstraintRankError
    carrying q; loaded at φ1 = 0 the rank is 1 there, so 4 inputs are too few (m = 5)."""
    data = trident_joint()
    data["constraints"] = [{"type": "no_slip", "frame": "link_1", "axis": "y"},
                           {"type": "no_slip", "frame": "motor_1", "axis": "y"}]
    data["inputs"] = [{"joint": "joint_1"}, {"joint": "joint_2"}, {"joint": "joint_3"},
                      {"frame": "base_link", "component": "wz"}]
    data["problem"]["q0"] = {"joint_1": 0.5}
    s = dcji_pin.load(write_model(tmp_path, data))
    assert (s.l, s.m) == (2, 4)
    q = s.robot.q_from_coordinates(s.robot.coordinates_from_dict({"y": 0.3}))
    with pytest.raises(ConstraintRankError) as info:
        s.G(q)
    err = info.value
    np.testing.assert_array_equal(err.q, q)
    assert (err.rank, err.expected) == (1, 2)
    assert err.sigma[-1] < 1e-12
    data["problem"]["q0"] = {"joint_1": 0.0}
    with pytest.raises(InputCountError) as info:
        dcji_pin.load(write_model(tmp_path, data))
    assert (info.value.count, info.value.expected, info.value.rank) == (4, 5, 1)


# ------------------------------------------------------------------ named inputs
def test_inputs_take_a_name(tmp_path):
    data = diff_drive()
    data["inputs"][0]["name"] = "w_left"
    s = dcji_pin.load(write_model(tmp_path, data))
    assert s.input_labels == ["w_left", "right_wheel_joint"]
    for bad, key in (("2fast", "inputs[0].name"), ("w left", "inputs[0].name")):
        data["inputs"][0]["name"] = bad
        assert model_file_error(tmp_path, data).key == key
    data["inputs"][0]["name"] = "right_wheel_joint"  # the other input's label
    err = model_file_error(tmp_path, data)
    assert err.key == "inputs[1]" and "two inputs" in err.reason
    data["inputs"][0]["name"] = "theta"  # a coordinate: the CSV would have two such columns
    assert model_file_error(tmp_path, data).key == "inputs[0].name"


def test_unknown_constraint_key_lists_the_keys_of_its_type(tmp_path):
    data = diff_drive()
    data["constraints"][0]["axis"] = "y"
    err = model_file_error(tmp_path, data)
    assert err.key == "constraints[0]"
    assert "allowed: joint, radius, type" in err.reason and "frame" not in err.reason


def test_the_frame_and_joint_errors_name_the_file_and_key(tmp_path):
    data = diff_drive()
    data["inputs"][1] = {"frame": "base_lnk", "component": "wz"}
    path = write_model(tmp_path, data)
    with pytest.raises(FrameNotFound) as info:
        dcji_pin.load(path)
    assert (info.value.path, info.value.key) == (str(path), "inputs[1].frame")
    assert str(info.value).startswith(f"model file {path} [inputs[1].frame]: frame 'base_lnk'")
    data = diff_drive()
    data["constraints"][1]["joint"] = "caster_joint"  # a fixed joint: not among the 1-dof ones
    with pytest.raises(JointNotFound) as info:
        dcji_pin.load(write_model(tmp_path, data))
    assert info.value.key == "constraints[1].joint" and "left_wheel_joint" in info.value.joints


# ------------------------------------------------------------------ the URDF's root joint
ROOT_URDF = """<robot name="r">
  <link name="world">{world_extra}</link>
  <joint name="base_joint" type="{kind}">
    <parent link="world"/><child link="base_link"/>
    <origin xyz="{xyz}" rpy="0 0 {yaw}"/>{axis}
  </joint>
  <link name="base_link"><inertial><mass value="2"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="arm" type="revolute"><parent link="base_link"/><child link="tip"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <link name="tip"><inertial><mass value="0.5"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"""


def root_urdf(tmp_path, kind="planar", xyz="0 0 0", yaw=0.0, axis='<axis xyz="0 0 1"/>',
              world_extra=""):
    path = tmp_path / f"root_{kind}.urdf"
    path.write_text(ROOT_URDF.format(kind=kind, xyz=xyz, yaw=yaw, axis=axis,
                                     world_extra=world_extra))
    return path


def test_a_planar_root_joint_is_the_base_exactly_as_pinocchio_places_it(tmp_path):
    """Frames at (x, y, θ, arm) agree with Pinocchio's own planar joint at (x, y, cos, sin),
    also with an origin that is not identity; nq = nv = 4 instead of Pinocchio's 5 and 4."""
    path = root_urdf(tmp_path, xyz="0.2 -0.1 0.05", yaw=0.4)
    robot = load_robot(path)
    assert robot.root_joint == "base_joint" and robot.has_planar_base
    assert robot.coordinate_names == ["x", "y", "theta", "arm"] and (robot.nq, robot.nv) == (4, 4)
    ref = pin.buildModelFromUrdf(str(path))
    assert (ref.nq, ref.nv) == (5, 4)
    ref_data = ref.createData()
    rng = np.random.default_rng(5)
    for _ in range(4):
        x, y, th, a = rng.uniform(-3, 3, 4)
        pin.framesForwardKinematics(robot.model, robot.data,
                                    robot.q_from_coordinates(np.array([x, y, th, a])))
        pin.framesForwardKinematics(ref, ref_data, np.array([x, y, np.cos(th), np.sin(th), a]))
        for frame in ("base_link", "tip"):
            np.testing.assert_allclose(robot.data.oMf[robot.frame_id(frame)].homogeneous,
                                       ref_data.oMf[ref.getFrameId(frame)].homogeneous,
                                       atol=1e-12)
    assert robot.total_mass == pytest.approx(2.5)


@pytest.mark.parametrize("case, words", [
    ("floating", "floating root joint"),
    ("tilted axis", "axis 0 0 1"),
    ("world with mass", "must be empty"),
    ("root fixed", 'robot.root = "fixed"'),
])
def test_root_joints_that_cannot_be_the_base_say_what_to_do(tmp_path, case, words):
    from dcji_pin.errors import UnsupportedJoint
    from dcji_pin.spec import RobotSpec

    if case == "floating":
        path = root_urdf(tmp_path, kind="floating", axis="")
    elif case == "tilted axis":
        path = root_urdf(tmp_path, axis='<axis xyz="1 0 0"/>')
    elif case == "world with mass":
        inertial = ('<inertial><mass value="1"/>'
                    '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>')
        path = root_urdf(tmp_path, world_extra=inertial)
    else:
        path = root_urdf(tmp_path)
    spec = RobotSpec(path, root="fixed" if case == "root fixed" else "planar")
    with pytest.raises(UnsupportedJoint) as info:
        load_robot(spec)
    assert info.value.joint == "base_joint" and words in str(info.value)
    assert "lock" in info.value.hint or case in ("tilted axis", "world with mass")


def test_a_locked_planar_root_joint_rides_on_dcji_pins_base(tmp_path):
    from dcji_pin.spec import RobotSpec

    robot = load_robot(RobotSpec(root_urdf(tmp_path), lock_joints=("base_joint",)))
    assert robot.root_joint is None and robot.coordinate_names == ["x", "y", "theta", "arm"]
