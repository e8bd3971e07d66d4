"""Inputs written in Python: ``[[inputs]] type = "python"`` names a row s(q) of S(q), u = s(q) v.

The robot is the shipped differential drive (urdf/diff_drive.urdf, its two rolling wheels),
driven by the world velocity of a point P a distance d ahead of the axle, P = (x + d cos θ,
y + d sin θ) — the look-ahead point of unicycle feedback: u = (Ṗ_x, Ṗ_y), rows s_x(q) v =
ẋ − d sin θ θ̇ and s_y(q) v = ẏ + d cos θ θ̇, written in a module beside the model file.
Checked from the geometry alone: the unicycle with v = cos θ u₁ + sin θ u₂ and
θ̇ = (cos θ u₂ − sin θ u₁)/d, integrated by scipy, ends where the plan says; and Ṗ = u, so
P(T) − P(0) = ∫ u dt.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from toml_writer import write_model

import dcji_pin
from dcji_pin.cli import main
from dcji_pin.errors import DerivativeMismatch, ModelFileError, PythonObjectError
from dcji_pin.motion.kernel import compiled_system
from dcji_pin.results.folder import load_result

D = 0.2
URDF = Path(__file__).resolve().parents[2] / "urdf" / "diff_drive.urdf"

MODULE = '''"""The look-ahead point's world velocity as an input (type = "python")."""
import numpy as np

from dcji_pin.robot.wheel_constraints import PfaffianRows


class PointVelocity(PfaffianRows):
    """u = d/dt of P's world {axis} coordinate, P = (x + d cos th, y + d sin th)."""

    n = 1
    unit = "m/s"

    def __init__(self, robot, axis, d, wrong=False):
        self.labels = [f"p{axis}_dot"]
        self.k = "xy".index(axis)
        self.d, self.wrong = d, wrong
        self.iq, self.iv = robot.base_q_indices, robot.base_v_indices
        self.nv = robot.nv

    def A(self, q):
        th = q[self.iq[2]]
        row = np.zeros((1, self.nv))
        row[0, self.iv[self.k]] = 1.0
        row[0, self.iv[2]] = -self.d * np.sin(th) if self.k == 0 else self.d * np.cos(th)
        return row

    def dAv(self, q, v):
        th, w = q[self.iq[2]], v[self.iv[2]]
        out = np.zeros((1, self.nv))
        d_row = -self.d * np.cos(th) if self.k == 0 else -self.d * np.sin(th)
        out[0, self.iv[2]] = (0.5 if self.wrong else 1.0) * d_row * w
        return out


def two_rows(robot):
    rows = PointVelocity(robot, "x", 0.2)
    rows.n, rows.labels = 2, ["a", "b"]
    return rows
'''


def model_data(inputs=None):
    return {
        "name": "lookahead",
        "robot": {"urdf": str(URDF), "root": "planar"},
        "constraints": [{"type": "rolling", "joint": "left_wheel_joint", "radius": 0.05},
                        {"type": "rolling", "joint": "right_wheel_joint", "radius": 0.05}],
        "inputs": inputs or [
            {"type": "python", "object": "lookahead:PointVelocity",
             "params": {"axis": "x", "d": D}, "name": "px_dot"},
            {"type": "python", "object": "lookahead:PointVelocity",
             "params": {"axis": "y", "d": D}, "name": "py_dot"}],
        "output": {"type": "base_pose"},
        "problem": {"goal": [0.4, 0.3, 0.5], "T": 4.0,
                    "lam0": [0.1, 0, 0, 0, 0, 0.0, 0, 0.1, 0, 0]},
    }


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("python_inputs")
    (d / "lookahead.py").write_text(MODULE)
    write_model(d, model_data(), "lookahead.toml")
    return d


@pytest.fixture(scope="module")
def system(folder):
    return dcji_pin.load(folder / "lookahead.toml")


def test_the_inputs_are_the_look_ahead_points_velocity(system):
    assert system.input_labels == ["px_dot", "py_dot"] and system.m == 2
    robot = system.robot
    rng = np.random.default_rng(0)
    iv = robot.base_v_indices
    for _ in range(4):
        c = rng.uniform(-2, 2, robot.nv)
        q = robot.q_from_coordinates(c)
        u = rng.normal(size=2)
        v = system.G(q) @ u
        th = c[iv[2]]
        P_dot = v[iv[:2]] + D * v[iv[2]] * np.array([-np.sin(th), np.cos(th)])
        np.testing.assert_allclose(P_dot, u, atol=1e-12)
        np.testing.assert_allclose(system.S(q) @ v, u, atol=1e-12)


def test_the_kernel_falls_back_with_its_reason(system):
    from dcji_pin.errors import ProblemError

    with pytest.raises(ProblemError, match="PointVelocity"):
        compiled_system(system, "compiled")


def test_a_plan_through_the_commands(folder, tmp_path, capsys):
    out = tmp_path / "plan"
    assert main(["plan", str(folder / "lookahead.toml"), "--quiet", "--no-plots",
                 "--out", str(out)]) == 0
    result = load_result(out)
    assert result.success and result.continuous_error <= 1e-6
    data = json.loads((out / "results.json").read_text())
    keys = [entry["key"] for entry in data["python_code"]]
    assert keys == ["inputs[0]", "inputs[1]"]
    basis, lam = result.problem.basis, np.asarray(result.lam)

    def u_of(t):
        return (basis.functions(np.atleast_1d(t)) @ lam.reshape(2, -1).T)[0]

    def rhs(t, z):   # the unicycle driven by its look-ahead point, from the geometry alone
        th = z[2]
        u = u_of(t)
        v = np.cos(th) * u[0] + np.sin(th) * u[1]
        return [v * np.cos(th), v * np.sin(th), (np.cos(th) * u[1] - np.sin(th) * u[0]) / D]

    sol = solve_ivp(rhs, (0.0, basis.T), [0.0, 0.0, 0.0], method="DOP853", rtol=1e-12,
                    atol=1e-13)
    end = sol.y[:, -1]
    e = end - np.array([0.4, 0.3, 0.5])
    assert np.linalg.norm(e) < 1e-6
    assert abs(result.continuous_error - np.linalg.norm(e)) \
        <= 1e-4 * result.continuous_error + 1e-12
    # Ṗ = u: the point moved by ∫ u dt (Simpson on a fine grid)
    t = np.linspace(0.0, basis.T, 4001)
    U = np.array([u_of(ti) for ti in t])
    w = np.ones(len(t))
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    moved = (w[:, None] * U).sum(axis=0) * (t[1] - t[0]) / 3.0
    P_T = end[:2] + D * np.array([np.cos(end[2]), np.sin(end[2])])
    np.testing.assert_allclose(P_T - np.array([D, 0.0]), moved, atol=1e-9)
    capsys.readouterr()
    assert main(["model", str(folder / "lookahead.toml")]) == 0
    report = capsys.readouterr().out
    assert "u1 = px_dot (python lookahead:PointVelocity)" in report
    page = tmp_path / "view.html"
    assert main(["view", str(out), "--html", str(page), "--fps", "10"]) == 0


def test_a_wrong_derivative_and_a_wrong_object(folder):
    bad = model_data()
    bad["inputs"][1]["params"] = {"axis": "y", "d": D, "wrong": True}
    with pytest.raises(DerivativeMismatch):
        dcji_pin.load(write_model(folder, bad, "wrong.toml"))
    two = model_data([{"type": "python", "object": "lookahead:two_rows"},
                      {"joint": "left_wheel_joint"}])
    with pytest.raises(PythonObjectError, match="one row") as info:
        dcji_pin.load(write_model(folder, two, "two.toml"))
    assert info.value.key == "inputs[0].object"
    for inputs, key in (([{"type": "python"}], "inputs[0]"),
                        ([{"type": "rows", "object": "a:b"}], "inputs[0].type"),
                        ([{"type": "python", "object": "a:b", "joint": "x"}], "inputs[0]")):
        with pytest.raises(ModelFileError) as info:
            dcji_pin.load(write_model(folder, model_data(inputs), "keys.toml"))
        assert info.value.key == key, str(info.value)
