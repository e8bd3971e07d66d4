"""The global stage (issue 25): OMPL's route through the U-trap, the end point certified.

The U-trap of the issue (a U open towards the start) defeats the local planner; with
``--global rrtstar`` and ``--global auto`` it plans. Its claims are checked here against the
tests' own integration of the controls (:mod:`tests.independent`) and the tests' own
distance to the trap's boxes, not against the numbers the plan reports.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import time

import numpy as np
import pytest

pytest.importorskip("ompl")

from independent import integrate, output

from dcji_pin import load, load_result
from dcji_pin.cli import main
from dcji_pin.errors import NoRoute, ProblemError
from dcji_pin.obstacles import Polygon
from dcji_pin.planning.global_route import BaseScene, GlobalOptions, search_route
from dcji_pin.planning.problem import Problem

# x0, y0, x1, y1 of the trap's three boxes [m]: back wall, upper arm, lower arm
BOXES = ((1.2, -0.8, 1.4, 0.8), (0.4, 0.8, 1.4, 1.0), (0.4, -1.0, 1.4, -0.8))
RADIUS, MARGIN = 0.15, 0.02
TRAP = [a for x0, y0, x1, y1 in BOXES
        for a in ("--obstacle", "polygon", *map(str, (x0, y0, x1, y0, x1, y1, x0, y1)))]
U_TRAP = ("plan", "diff_drive", "--goal", "3", "0", "0", *TRAP,
          "--clearance-frame", "base", str(RADIUS), "--quiet", "--no-plots")


def run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def box_distance(p: np.ndarray) -> np.ndarray:
    """The distance of points p (n, 2) from the nearest of the trap's boxes (0 inside)."""
    d = np.full(len(p), np.inf)
    for x0, y0, x1, y1 in BOXES:
        dx = np.maximum.reduce([x0 - p[:, 0], np.zeros(len(p)), p[:, 0] - x1])
        dy = np.maximum.reduce([y0 - p[:, 1], np.zeros(len(p)), p[:, 1] - y1])
        d = np.minimum(d, np.hypot(dx, dy))
    return d


def trap_problem(**kw) -> Problem:
    obstacles = [Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1))) for x0, y0, x1, y1 in BOXES]
    return Problem.from_system(load("diff_drive"), goal=[3, 0, 0], obstacles=obstacles,
                               clearance_frames=[("base", RADIUS)], **kw)


@pytest.fixture(scope="module")
def trap_plans(tmp_path_factory):
    """The U-trap planned by the CLI: the local planner alone, --global rrtstar, auto."""
    root = tmp_path_factory.mktemp("global")
    out = {}
    for name, extra in (("local", ()), ("rrtstar", ("--global", "rrtstar")),
                        ("auto", ("--global", "auto"))):
        folder = root / name
        out[name] = (*run(*U_TRAP, *extra, "--out", str(folder)), folder)
    return out


def test_the_local_planner_alone_fails_in_the_trap(trap_plans):
    code, _, err, folder = trap_plans["local"]
    assert code == 1
    assert "ConstraintViolation" in err or "not met" in err
    assert not folder.exists()


@pytest.mark.parametrize("name", ["rrtstar", "auto"])
def test_the_trap_plans_certified_and_clear_on_the_accurate_motion(trap_plans, name):
    code, out, err, folder = trap_plans[name]
    assert code == 0, err
    result = load_result(folder)
    assert result.strategy["path"] == "global"
    g = result.strategy["global"]
    assert g["planner"] == "rrtstar" and g["requested"] == name and g["length"] > 3.0
    assert "global       OMPL's rrtstar route" in out
    # the end point, by the tests' own integration of the controls
    t = np.linspace(0.0, result.problem.basis.T, 20001)
    sol = integrate(result.problem, result.lam, t_eval=t)
    y_T = output(result.problem.system, sol.y[:, -1])
    assert np.linalg.norm(y_T - result.problem.goal) <= 1e-6
    # the clearance of the base's disc, by the tests' own distance to the boxes
    names = list(result.problem.system.robot.coordinate_names)
    xy = sol.y[[names.index("x"), names.index("y")]].T
    clearance = box_distance(xy) - RADIUS
    assert clearance.min() >= MARGIN - 1e-4, clearance.min()


def test_the_same_seed_gives_the_same_plan_bit_for_bit(trap_plans):
    """rrtstar and auto (after its local attempt) plan along the same seeded route: the
    two folders hold the same route and the same λ, to the bit."""
    a, b = (json.loads((trap_plans[n][3] / "results.json").read_text())
            for n in ("rrtstar", "auto"))
    assert a["strategy"]["global"]["states"] == b["strategy"]["global"]["states"]
    assert a["lam"] == b["lam"]
    assert a["strategy"]["global"]["ended"] == "checks"


def test_another_seed_gives_another_route():
    p = trap_problem()
    routes = [search_route(p, GlobalOptions(seed=s, checks=5000)).states for s in (0, 0, 1)]
    assert np.array_equal(routes[0], routes[1])
    assert not (routes[0].shape == routes[2].shape and np.array_equal(routes[0], routes[2]))


def test_the_route_is_clear_for_the_discs():
    p = trap_problem()
    for space in ("se2", "reeds_shepp", "dubins"):  # auto: rrtstar, or bitstar in Dubins
        route = search_route(p, GlobalOptions(planner="auto", space=space,
                                              turning_radius=0.3, checks=5000))
        xy = route.dense[:, :2]
        assert box_distance(xy).min() - RADIUS >= MARGIN - 1e-9, space
        assert np.allclose(route.states[0], [0, 0, 0]) and np.allclose(route.states[-1, :2],
                                                                       [3, 0])
        assert ("curve" in route.to_dict()) == (space != "se2")


def test_a_scene_without_route_is_no_route_within_its_time(tmp_path):
    walls = [("polygon", 2.0, -1.0, 2.2, -1.0, 2.2, 1.0, 2.0, 1.0),
             ("polygon", 3.8, -1.0, 4.0, -1.0, 4.0, 1.0, 3.8, 1.0),
             ("polygon", 2.0, 0.8, 4.0, 0.8, 4.0, 1.0, 2.0, 1.0),
             ("polygon", 2.0, -1.0, 4.0, -1.0, 4.0, -0.8, 2.0, -0.8)]
    args = [a for w in walls for a in ("--obstacle", *map(str, w))]
    folder = tmp_path / "none"
    t0 = time.perf_counter()
    code, _, err = run("plan", "diff_drive", "--goal", "3", "0", "0", *args, "--global",
                       "rrtconnect", "--global-time", "0.5", "--quiet", "--out", str(folder))
    assert time.perf_counter() - t0 < 30  # the search stops at its time; nothing else runs
    assert code == 1
    assert err.count("\n") == 1 and "no route" in err and "no result written" in err
    assert not folder.exists()
    p = Problem.from_system(load("diff_drive"), goal=[3, 0, 0], obstacles=[
        Polygon(tuple(zip(w[1::2], w[2::2], strict=True))) for w in walls])
    t0 = time.perf_counter()
    with pytest.raises(NoRoute) as info:
        search_route(p, GlobalOptions(planner="rrtconnect", time=0.5))
    assert info.value.time == 0.5 and time.perf_counter() - t0 < 0.5 + 1.0


def test_without_ompl_global_is_one_line_naming_the_extra(monkeypatch, tmp_path):
    for name in [m for m in sys.modules if m == "ompl" or m.startswith("ompl.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "ompl", None)  # `import ompl...` raises ImportError
    folder = tmp_path / "x"
    code, _, err = run(*U_TRAP, "--global", "rrtstar", "--out", str(folder))
    assert code == 2
    assert err.count("\n") == 1 and 'pip install "dcji-pin[global]"' in err
    assert "--global rrtstar" in err and not folder.exists()


@pytest.mark.parametrize("argv, key", [
    (("--global", "astar"), "global.planner"),
    (("--global", "rrt", "--global-time", "0"), "global.time"),
    (("--global", "rrt", "--global-space", "se3"), "global.space"),
    (("--global", "rrt", "--turning-radius", "-1"), "global.turning_radius"),
    (("--global", "rrt", "--global-seed", "x"), "global.seed"),
    (("--global-time", "1"), "global"),
])
def test_bad_global_flags_are_one_line_exit_2(argv, key, tmp_path):
    code, _, err = run(*U_TRAP, *argv, "--out", str(tmp_path / "x"))
    assert code == 2 and err.count("\n") == 1 and key in err


@pytest.mark.parametrize("changes", [{"planner": "x"}, {"planner": "prmstar"},
                                     {"planner": "rrtstar", "space": "dubins"},
                                     {"time": -1.0}, {"checks": 1.5},
                                     {"space": "r2"}, {"range": 0.0}, {"seed": -1},
                                     {"turning_radius": float("nan")}])
def test_global_options_are_validated(changes):
    with pytest.raises(ProblemError) as info:
        GlobalOptions(**changes)
    assert info.value.field == f"global.{next(iter(changes))}"


def test_the_scene_free_check_agrees_with_the_obstacles_own_distance():
    p = trap_problem()
    scene = BaseScene(p)
    poses = np.random.default_rng(3).uniform([-0.5, -1.5, -np.pi], [3.5, 1.5, np.pi], (2000, 3))
    free = np.array([scene.free(*b) for b in poses])
    d = np.min([o.signed_distance(poses[:, :2]) for o in p.obstacles], axis=0) - RADIUS
    assert np.array_equal(free, d >= MARGIN)
    assert np.allclose(scene.slack(poses), d - MARGIN)
