"""``dcji-pin model``: the report of a URDF / model file, and its one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dcji_pin
from dcji_pin.cli import EXIT_USER_ERROR, main
from dcji_pin.cli.model import frame_report
from dcji_pin.errors import FrameNotFound, ModelFileError, URDFError
from dcji_pin.robot.model import load_robot
from dcji_pin.studies.reference import trident_snake as ts

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "urdf" / "trident_snake.urdf"
JOINT_ROWS = {  # name: (type, idx_q, nq, idx_v, nv)
    "base_x": ("PX", 0, 1, 0, 1), "base_y": ("PY", 1, 1, 1, 1), "base_theta": ("RZ", 2, 1, 2, 1),
    "joint_1": ("RZ", 3, 1, 3, 1), "joint_2": ("RZ", 4, 1, 4, 1), "joint_3": ("RZ", 5, 1, 5, 1),
}


def check_common_report(out: str) -> None:
    lines = out.splitlines()
    for name, (kind, iq, nq, iv, nv) in JOINT_ROWS.items():
        row = next(line.split() for line in lines if line.split()[:1] == [name])
        assert row[1] == kind
        numbers = [w for w in row[2:] if w.isdigit()]
        assert numbers[:4] == [str(iq), str(nq), str(iv), str(nv)]
    assert "Total mass  0.985 kg" in out
    for frame in ("wheel_1", "wheel_2", "wheel_3", "base_link", "body", "motor_1"):
        assert any(line.split()[:1] == [frame] for line in lines)
    # M at neutral: the rows of the printed matrix are the corrected closed form at q = 0
    M = ts.M_corrected(np.zeros(6))
    start = next(i for i, line in enumerate(lines) if line.startswith("M(q) at the neutral"))
    rows = {line.split()[0]: line.split()[1:] for line in lines[start + 3:start + 9]}
    for i, name in enumerate(ts.PAPER_COORDINATES):
        printed = np.array([float(x) for x in rows[name]])
        np.testing.assert_allclose(printed, M[i], rtol=1e-5, atol=1e-12)


def test_report_of_the_urdf(capsys):
    assert main(["model", str(URDF)]) == 0
    out = capsys.readouterr().out
    check_common_report(out)
    assert "G(q0)" not in out and "Constraints" not in out


@pytest.mark.parametrize("model, inputs", [
    ("trident_snake_body", ["base_link.vx", "base_link.vy", "base_link.wz"]),
    (str(ROOT / "models" / "trident_snake_joint.toml"), ["joint_1", "joint_2", "joint_3"]),
])
def test_report_of_the_model_files(capsys, model, inputs):
    assert main(["model", model]) == 0
    out = capsys.readouterr().out
    check_common_report(out)
    for k in (1, 2, 3):
        assert f"{k}. no_slip(wheel_{k})" in out
    assert "rank l = 3" in out and "m = nv - l = 6 - 3 = 3" in out
    for k, label in enumerate(inputs, start=1):
        assert f"u{k} = {label}" in out
    assert "Output y = k(q): base_pose, r = 3: x, y, theta" in out
    assert "G(q0), (nv × m) = (6 × 3)" in out and "F(q0) = Gᵀ M G, (m × m) = (3 × 3)" in out


def test_frame_placement(capsys):
    assert main(["model", "trident_snake_body", "--frame", "wheel_1"]) == 0
    out = capsys.readouterr().out
    # vertex 1 at r e(−2π/3), the link (length l) radially outward, the body 0.02 m up
    assert "translation [m]   (-0.12, -0.207846, 0.02)" in out
    assert "yaw -120°" in out


def one_error_line(capfd) -> str:
    """The whole stderr, at file-descriptor level (urdfdom writes there, not via Python)."""
    captured = capfd.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    assert lines[0].startswith("dcji-pin: error: ")
    return lines[0]


def test_missing_urdf_is_one_line(capfd, tmp_path):
    missing = tmp_path / "missing.urdf"
    assert main(["model", str(missing)]) == EXIT_USER_ERROR
    line = one_error_line(capfd)
    assert str(missing) in line and "no such file" in line


@pytest.mark.parametrize("text", [
    '<robot name="broken"><link name="a"></robot',  # XML not well formed
    '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
    '<parent link="a"/><child link="b"/></joint></robot>',  # revolute without limits
    '<robot name="x"><link name="a"><inertial><mass value="abc"/>'
    '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>',
])
def test_malformed_urdf_is_one_line(capfd, tmp_path, text):
    bad = tmp_path / "broken.urdf"
    bad.write_text(text)
    assert main(["model", str(bad)]) == EXIT_USER_ERROR
    line = one_error_line(capfd)
    assert str(bad) in line and "cannot be parsed" in line


def test_unknown_frame_is_one_line(capfd):
    assert main(["model", str(URDF), "--frame", "wheel_9"]) == EXIT_USER_ERROR
    line = one_error_line(capfd)
    assert "'wheel_9'" in line and "valid frames:" in line and "wheel_1" in line


def test_unknown_model_is_one_line(capfd):
    assert main(["model", "no_such_model"]) == EXIT_USER_ERROR
    line = one_error_line(capfd)
    assert "no_such_model" in line and "trident_snake_body" in line


def test_api_errors_carry_their_data(tmp_path):
    missing = tmp_path / "missing.urdf"
    with pytest.raises(URDFError) as info:
        load_robot(missing)
    assert info.value.path == str(missing) and info.value.reason == "no such file"
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot")
    with pytest.raises(URDFError) as info:
        load_robot(bad)
    assert info.value.path == str(bad) and info.value.reason.startswith("cannot be parsed")
    robot = load_robot(URDF)
    with pytest.raises(FrameNotFound) as info:
        frame_report(robot, "wheel_9")
    assert info.value.name == "wheel_9"
    assert info.value.frames == robot.frame_names and "wheel_3" in info.value.frames
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load("no_such")
    assert info.value.path == "no_such"


def test_report_prints_A_S_G_F_with_row_and_column_names(capsys):
    assert main(["model", "car"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    system = dcji_pin.load("car")
    q0 = system.q0()
    names = ["x", "y", "theta", "steering"]
    cols = ["u1 (v)", "u2 (omega)"]

    def block(title: str, rows: list[str], header: list[str]) -> np.ndarray:
        start = next(i for i, line in enumerate(lines) if line.startswith(title))
        assert lines[start + 1].split() == " ".join(header).split()
        values = []
        for k, row in enumerate(rows):
            line = lines[start + 2 + k].strip()
            assert line.startswith(row)
            values.append([float(x) for x in line[len(row):].split()])
        return np.array(values)

    A = block("A(q0)", ["1. no_slip(base_link)", "2. no_slip(front_axle)"], names)
    np.testing.assert_allclose(A, system.A(q0), atol=1e-6)
    S = block("S(q0)", cols, names)
    np.testing.assert_allclose(S, system.S(q0), atol=1e-6)
    G = block("G(q0)", names, cols)
    np.testing.assert_allclose(G, system.G(q0), atol=1e-6)
    F = block("F(q0)", cols, cols)
    np.testing.assert_allclose(F, system.F(q0), rtol=1e-5, atol=1e-12)
    assert "steering: [-0.5, 0.5] rad" in out
    assert "the URDF's root joint 'base_joint'" in out
    assert "u1 = v (base_link.vx)" in out and "u2 = omega (steering)" in out
