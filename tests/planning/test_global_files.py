"""``[problem.global]`` in model and sweep files, the route in the pictures (issue 25).

Fast: no plan runs here (the U-trap's plans are tests/test_global_route.py's).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from dcji_pin import load
from dcji_pin.display.plots_route import ROUTE_GID, route_points
from dcji_pin.display.viewer.route import dashes
from dcji_pin.errors import ModelFileError, SweepError
from dcji_pin.model_file import read_model_file
from dcji_pin.planning.global_route import GlobalOptions
from dcji_pin.planning.global_route.stage import waypoints
from dcji_pin.planning.problem import Problem
from dcji_pin.studies.sweep.spec import parse_sweep
from dcji_pin.studies.sweep.tasks import problem_of

MODEL = load("diff_drive").spec.path


def model_with(tmp_path, table: str):
    text = MODEL.read_text().replace("../urdf/", f"{MODEL.parent.parent / 'urdf'}/")
    path = tmp_path / "m.toml"
    path.write_text(text + "\n" + table)
    return path


def test_a_model_files_problem_global_is_read_and_planned_with(tmp_path):
    path = model_with(tmp_path, '[problem.global]\nplanner = "auto"\ntime = 1\nspace = '
                                '"reeds_shepp"\nturning_radius = 0.4\nseed = 3\n')
    spec = read_model_file(path)
    assert spec.problem.global_route == GlobalOptions(planner="auto", time=1.0,
                                                      space="reeds_shepp",
                                                      turning_radius=0.4, seed=3)
    problem = Problem.from_system(load(path))
    assert problem.global_route == spec.problem.global_route
    assert Problem.from_system(load(path), global_route=False).global_route is None


@pytest.mark.parametrize("table, key", [
    ('planner = "dijkstra"', "problem.global.planner"),
    ('time = "long"', "problem.global.time"),
    ("checks = -1", "problem.global.checks"),
    ('space = "r2"', "problem.global.space"),
    ("turning_radius = 0", "problem.global.turning_radius"),
    ("seed = 1.5", "problem.global.seed"),
    ("speed = 1", "problem.global"),
])
def test_a_bad_problem_global_names_the_key(tmp_path, table, key):
    path = model_with(tmp_path, f"[problem.global]\n{table}\n")
    with pytest.raises(ModelFileError) as info:
        read_model_file(path)
    assert info.value.key == key
    assert "\n" not in str(info.value)


def test_a_sweep_files_problem_global_reaches_every_task_and_only_then():
    doc = {"model": "diff_drive", "goals": {"x": 1.0, "y": [0.0, 0.5, 2], "theta": 0.0}}
    plain = parse_sweep(dict(doc))
    routed = parse_sweep({**doc, "problem": {"global": {"planner": "auto", "time": 1.5}}})
    assert all("global" not in t.params for t in plain.tasks)
    assert all(t.params["global"]["planner"] == "auto" for t in routed.tasks)
    assert {t.id for t in plain.tasks}.isdisjoint(t.id for t in routed.tasks)
    problem = problem_of(routed.tasks[0].params)
    assert problem.global_route == GlobalOptions(planner="auto", time=1.5)


@pytest.mark.parametrize("problem, key", [
    ({"global": {"space": "se3"}}, "problem.global.space"),
    ({"global": {"planner": "prm"}}, "problem.global.planner"),
    ({"goal": [1, 2]}, "problem"),
])
def test_a_bad_sweep_problem_global_names_the_key(problem, key):
    doc = {"model": "diff_drive", "goals": {"x": 1.0, "y": 0.0, "theta": 0.0},
           "problem": problem}
    with pytest.raises(SweepError) as info:
        parse_sweep(doc)
    assert info.value.key == key


def test_waypoints_take_the_routes_heading_in_se2_and_unwrap_theta():
    from dcji_pin.planning.global_route.search import Route

    problem = Problem.from_system(load("car"), goal=[2.0, 0.0, 2 * np.pi, 0.4])
    states = np.array([[0, 0, 0], [1, 1, 3.0], [2, 1, -3.0], [2, 0, 0.0]], dtype=float)
    route = Route("rrtstar", "se2", states, states, 4.0, 0.1, 10, "checks")
    ys = waypoints(problem, route)
    assert len(ys) == 2
    assert np.allclose(ys[0][:2], [1, 1]) and np.allclose(ys[1][:2], [2, 1])
    assert np.isclose(ys[0][2], np.pi / 8)  # between the headings 45° in and 0° out
    assert np.isclose(ys[1][2], -np.pi / 4)  # between 0° in and −90° out
    s = np.sqrt(2)
    assert np.allclose([y[3] for y in ys], 0.4 * np.array([s, s + 1]) / (s + 2))
    car = Route("rrtstar", "reeds_shepp", states, states, 4.0, 0.1, 10, "checks")
    ys = waypoints(problem, car)
    assert np.isclose(ys[0][2], 3.0) and np.isclose(ys[1][2], 2 * np.pi - 3.0)  # unwrapped


def straight_motion(system):
    """The base along x from 0 to 3 m, 11 samples (a trajectory for the pictures)."""
    from dcji_pin.motion.trajectory import Trajectory

    t = np.linspace(0, 1, 11)
    c = np.zeros((11, system.nv))
    c[:, 0] = 3 * t
    return Trajectory(t=t, c=c, u=np.zeros((11, system.m)),
                      coordinate_names=tuple(system.robot.coordinate_names),
                      input_names=tuple(system.input_labels))


def test_the_route_is_drawn_dashed_in_the_xy_plot():
    pytest.importorskip("matplotlib")
    from dcji_pin.display import plots

    system = load("diff_drive")
    traj = straight_motion(system)
    strategy = {"global": {"states": [[0, 0, 0], [1.5, -1.2, 0], [3, 0, 0]]}}
    fig = plots.plot_xy({"plan": traj}, None, goal=(3, 0, 0), route=route_points(strategy))
    lines = [a for a in fig.axes[0].lines if a.get_gid() == ROUTE_GID]
    assert len(lines) == 1 and lines[0].get_linestyle() == "--"
    assert np.allclose(lines[0].get_xydata(), [[0, 0], [1.5, -1.2], [3, 0]])
    assert not [a for a in fig.axes[0].lines if a.get_gid() == "segment"]


def test_route_points_read_results_json_and_dashes_cover_the_route():
    strategy = json.loads(json.dumps({"global": {"states": [[0, 0, 0], [1, 0, 0]],
                                                 "curve": [[0, 0, 0], [0.5, 0.1, 0],
                                                           [1, 0, 0]]}}))
    assert np.allclose(route_points(strategy), [[0, 0], [0.5, 0.1], [1, 0]])
    assert route_points({"path": "straight"}) is None
    seg = dashes([[0, 0], [1, 0]], 0.1, z=0.01)
    assert seg.shape == (10, 3) and np.allclose(seg[:, 2], 0.01)
    lengths = np.hypot(*(seg[1::2, :2] - seg[0::2, :2]).T)
    assert np.allclose(lengths, 0.1) and np.isclose(seg[0::2, 0][1] - seg[1::2, 0][0], 0.1)


def test_the_meshcat_page_draws_the_route_dashed_on_the_ground():
    import base64
    import re

    umsgpack = pytest.importorskip("umsgpack")
    from dcji_pin.display import viewer

    system = load("diff_drive")
    traj = straight_motion(system)
    route = [[0, 0], [1.5, -1.2], [3, 0]]
    pages = [viewer.scene_html([viewer.Motion(system.robot, traj, route=r)])
             for r in (route, None)]
    commands = [[umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(
        r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)]
        for html in pages]
    objects = [{c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}
               for cmds in commands]
    assert "/meshcat/motions/0/route" in objects[0]
    assert "/meshcat/motions/0/route" not in objects[1]
    (geometry,) = objects[0]["/meshcat/motions/0/route"]["geometries"]
    position = geometry["data"]["attributes"]["position"]
    P = np.frombuffer(position["array"].data, dtype=np.float32).reshape(-1, 3)
    # every dash end lies on the route's two segments
    a, b, d = np.array([0, 0]), np.array([1.5, -1.2]), np.array([3, 0])
    def off(p, u, v):
        s = np.clip((p - u) @ (v - u) / ((v - u) @ (v - u)), 0, 1)
        return np.linalg.norm(p - (u + s * (v - u)))
    assert max(min(off(p[:2], a, b), off(p[:2], b, d)) for p in P) < 1e-5
    assert len(P) >= 20 and len(P) % 2 == 0
