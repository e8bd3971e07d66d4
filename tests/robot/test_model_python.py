"""A model file that names Python code: ``type = "python"`` constraints and outputs.

The robot is the sled of ``test_wheel_constraints.py`` (one rigid body on the planar base)
with a knife edge at the point p = (a, b) of the body, blade at angle α — its rows written in
a module beside the model file (``knife.py``), and, in a second model file, the knife's point
as a Python output. Its closed form, from the geometry alone: with the body velocity (v, v_y)
and yaw rate ω, v_y = tan α (v − ω b) − ω a, ẋ = v cos θ − v_y sin θ, ẏ = v sin θ + v_y cos θ,
θ̇ = ω. The tests go through every command (plan, model, view, sweep) and load the results
folder back.
"""

from __future__ import annotations

import inspect
import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_wheel_constraints import A_, ALPHA, B_, SLED, KnifeEdge, closed_form
from toml_writer import write_model

import dcji_pin
from dcji_pin.cli import main
from dcji_pin.errors import DerivativeMismatch, ModelFileError, PythonObjectError
from dcji_pin.results.folder import load_result
from dcji_pin.studies.sweep.store import load as sweep_table

KNIFE_TEMPLATE = '''"""The sled's knife edge and its point, for a model file (type = "python")."""
import numpy as np

from dcji_pin.robot.wheel_constraints import PfaffianRows
from dcji_pin.robot.outputs import PythonOutput


{knife_edge}

def knife_point(robot, a, b):
    iq, iv = robot.base_q_indices, robot.base_v_indices

    def k(q):
        x, y, th = q[iq]
        return [x + a * np.cos(th) - b * np.sin(th), y + a * np.sin(th) + b * np.cos(th), th]

    def C(q):
        th = q[iq[2]]
        out = np.zeros((3, robot.nv))
        out[0, iv] = (1.0, 0.0, -a * np.sin(th) - b * np.cos(th))
        out[1, iv] = (0.0, 1.0, a * np.cos(th) - b * np.sin(th))
        out[2, iv[2]] = 1.0
        return out

    return PythonOutput(robot, k, C, ["px", "py", "heading"])


NOT_ROWS = 3.0


def not_a_function_result(robot):
    return "rows"


def raises(robot):
    raise RuntimeError("no knife today")
'''
# the knife edge of test_wheel_constraints.py, as a user's module would hold it
KNIFE = KNIFE_TEMPLATE.replace("{knife_edge}", inspect.getsource(KnifeEdge))

LAM0 = [0.1, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0]
GOAL = [0.0, 0.5, 0.0]


def _model(folder, constraint: dict | None = None, output: dict | None = None,
           name: str = "sled.toml"):
    data = {
        "name": "sled",
        "robot": {"urdf": "sled.urdf"},
        "constraints": [constraint or {"type": "python", "object": "knife:KnifeEdge",
                                       "params": {"a": A_, "b": B_, "alpha": ALPHA}}],
        "inputs": [{"frame": "base_link", "component": "vx", "name": "v"},
                   {"frame": "base_link", "component": "wz", "name": "omega"}],
        "output": output or {"type": "base_pose"},
        "problem": {"goal": GOAL, "T": 5.0, "lam0": LAM0},
    }
    return write_model(folder, data, name)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("sled_model")
    (d / "sled.urdf").write_text(SLED)
    (d / "knife.py").write_text(KNIFE)
    _model(d)
    return d


def _integrate(result):
    basis, lam = result.problem.basis, np.asarray(result.lam)

    def u_of(t):
        return (basis.functions(np.atleast_1d(t)) @ lam.reshape(2, -1).T)[0]

    sol = solve_ivp(lambda t, c: closed_form(c, u_of(t)), (0.0, basis.T), np.zeros(3),
                    method="DOP853", rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


def test_the_model_file_loads_with_its_python_rows(folder):
    system = dcji_pin.load(folder / "sled.toml")
    assert system.constraints.labels == ["knife_edge"] and system.m == 2
    rng = np.random.default_rng(5)
    for _ in range(3):
        c, u = rng.uniform(-2, 2, 3), rng.normal(size=2)
        np.testing.assert_allclose(system.G(system.robot.q_from_coordinates(c)) @ u,
                                   closed_form(c, u), atol=1e-12)


def test_plan_model_view_and_load_result_from_the_command_line(folder, tmp_path, capsys):
    out = tmp_path / "plan"
    assert main(["plan", str(folder / "sled.toml"), "--quiet", "--no-plots",
                 "--out", str(out)]) == 0, capsys.readouterr().err
    data = json.loads((out / "results.json").read_text())
    assert data["success"] and data["model"] == str((folder / "sled.toml").resolve())
    [code] = data["python_code"]
    assert code["key"] == "constraints[0]" and code["object"] == "knife:KnifeEdge"
    assert code["file"] == str((folder / "knife.py").resolve())
    assert code["params"] == {"a": A_, "b": B_, "alpha": ALPHA} and len(code["sha256"]) == 64
    result = load_result(out)
    assert result.success and result.problem.system.constraints.labels == ["knife_edge"]
    # the closed form, integrated here, lands on the goal and on the CSV's last row
    end = _integrate(result)
    np.testing.assert_allclose(end, GOAL, atol=1e-6)
    np.testing.assert_allclose(result.trajectory.c[-1], end, atol=1e-6)
    assert abs(data["continuous_error"] - np.linalg.norm(end - GOAL)) < 1e-8

    capsys.readouterr()
    assert main(["model", str(folder / "sled.toml")]) == 0
    report = capsys.readouterr().out
    assert "1. knife_edge" in report and "G(q0)" in report

    page = tmp_path / "view.html"
    assert main(["view", str(out), "--html", str(page), "--fps", "10"]) == 0
    assert "MeshCat.Viewer" in page.read_text()


def test_a_python_output_from_the_model_file(folder, tmp_path):
    _model(folder, output={"type": "python", "object": "knife:knife_point",
                           "params": {"a": A_, "b": B_}}, name="sled_point.toml")
    system = dcji_pin.load(folder / "sled_point.toml")
    assert system.output_map.names == ["px", "py", "heading"]
    assert system.output_map.spec.object == "knife:knife_point"
    goal = [A_ + 0.1, B_ + 0.4, 0.0]   # the knife's point 0.1 m forward, 0.4 m sideways
    problem = dcji_pin.Problem.from_system(system, goal=goal)
    result = dcji_pin.plan(problem)
    assert result.success
    x, y, th = _integrate(result)
    p = [x + A_ * np.cos(th) - B_ * np.sin(th), y + A_ * np.sin(th) + B_ * np.cos(th), th]
    np.testing.assert_allclose(p, goal, atol=1e-6)
    folder_out = dcji_pin.save_plan(result, tmp_path / "point", plots=False)
    back = load_result(folder_out)
    assert [c["key"] for c in json.loads((folder_out / "results.json").read_text())
            ["python_code"]] == ["constraints[0]", "output"]
    np.testing.assert_array_equal(back.lam, result.lam)


def test_a_sweep_over_a_model_with_python_rows(folder, tmp_path):
    sweep = tmp_path / "sled_sweep.toml"
    sweep.write_text(f'model = "{(folder / "sled.toml").as_posix()}"\n'
                     'inverse = ["dc", "mp"]\n'
                     '[goals]\nx = [0.0, 0.2, 2]\ny = 0.5\ntheta = 0.0\n')
    out = tmp_path / "sweep_out"
    proc = subprocess.run([sys.executable, "-m", "dcji_pin", "sweep", str(sweep), "--out",
                           str(out), "--workers", "1", "--quiet", "--no-figures"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    table = sweep_table(out)
    assert len(table) == 4 and table["success"].all()


@pytest.mark.parametrize("constraint, fragments", [
    ({"type": "python", "object": "nowhere:Rows"}, ["constraints[0].object", "'nowhere:Rows'",
                                                    "module 'nowhere' not found"]),
    ({"type": "python", "object": "knife:Spoon"}, ["'knife' has no attribute 'Spoon'",
                                                   "KnifeEdge"]),
    ({"type": "python", "object": "knife:NOT_ROWS"}, ["is a float, not a class or function"]),
    ({"type": "python", "object": "knife:not_a_function_result"},
     ["returned a str without n, labels, A, dAv", "PfaffianRows"]),
    ({"type": "python", "object": "knife:raises"}, ["raised RuntimeError: no knife today"]),
    ({"type": "python", "object": "knife:KnifeEdge", "params": {"a": 1.0}},
     ["raised TypeError"]),
    ({"type": "python", "object": "broken:Rows"}, ["importing", "broken.py",
                                                   "raised ZeroDivisionError"]),
])
def test_bad_python_objects_are_one_line_errors(folder, tmp_path, capsys, constraint,
                                                fragments):
    (folder / "broken.py").write_text("x = 1 / 0\n")
    path = _model(folder, constraint=constraint, name="bad.toml")
    with pytest.raises(PythonObjectError) as info:
        dcji_pin.load(path)
    assert info.value.key == "constraints[0].object" and info.value.path == str(path)
    for fragment in fragments:
        assert fragment in str(info.value)
    assert main(["model", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dcji-pin: error: ") and fragments[0] in err[0]


def test_bad_reference_and_keys_are_model_file_errors(folder):
    for constraint, key in (({"type": "python", "object": "knife.KnifeEdge"},
                             "constraints[0].object"),
                            ({"type": "python", "object": "knife:KnifeEdge", "frame": "x"},
                             "constraints[0]"),
                            ({"type": "python"}, "constraints[0]")):
        with pytest.raises(ModelFileError) as info:
            dcji_pin.load(_model(folder, constraint=constraint, name="bad_key.toml"))
        assert info.value.key == key, str(info.value)


def test_a_wrong_derivative_in_the_module_is_refused(folder):
    path = _model(folder, constraint={"type": "python", "object": "knife:KnifeEdge",
                                      "params": {"a": A_, "b": B_, "alpha": ALPHA,
                                                 "wrong": True}}, name="wrong.toml")
    with pytest.raises(DerivativeMismatch) as info:
        dcji_pin.load(path)
    assert "knife_edge" in str(info.value)


def test_two_folders_with_modules_of_the_same_name(folder, tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    (other / "sled.urdf").write_text(SLED)
    # the same module name, other code: a knife edge at the body's origin, along x
    (other / "knife.py").write_text(KNIFE.replace("class KnifeEdge(PfaffianRows):",
                                                  "class KnifeEdge(PfaffianRows):\n"
                                                  "    other = True"))
    first = dcji_pin.load(folder / "sled.toml")
    second = dcji_pin.load(_model(other))
    assert not hasattr(first.constraints.python[0], "other")
    assert second.constraints.python[0].other
