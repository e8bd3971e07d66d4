"""The global stage for a car (issue 25): a drivable route, followed within the steering limit.

A car cannot turn in place: ``space = "auto"`` searches Reeds–Shepp paths of its own turning
radius (from the URDF's steering limit and the wheelbase), and the plan tracks the route's
(x, y) and heading within the joint limits. The plan through a field of 30 discs is checked
against the tests' own integration of the controls (:mod:`tests.independent`) and the tests'
own distance to the discs.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("ompl")

from independent import integrate
from test_global_route import run  # the CLI, its exit code and output

from dcji_pin import load, load_result, plan
from dcji_pin.obstacles import Circle
from dcji_pin.planning.global_route import GlobalOptions
from dcji_pin.planning.global_route.drive import HeadingTracking, routed_basis
from dcji_pin.planning.global_route.scene import DRIVE_SLACK, resolve_space, turning_radius
from dcji_pin.planning.global_route.search import Route
from dcji_pin.planning.global_route.track import RouteTracking
from dcji_pin.planning.problem import Problem

RADIUS, MARGIN = 0.15, 0.02
WHEELBASE, STEER_MAX = 0.32, 0.5  # urdf/car.urdf: the front axle 0.32 m ahead, |φ| ≤ 0.5 rad


def discs(n: int, seed: int) -> np.ndarray:
    """(n, 3) rows (x, y, ρ): random discs between the start (0, 0) and the goal (3, 0),
    none on the car's disc at either end."""
    rng = np.random.default_rng([25, n, seed])
    out = []
    while len(out) < n:
        c, r = rng.uniform([0.3, -1.2], [2.7, 1.2]), rng.uniform(0.1, 0.25)
        if min(np.hypot(*c), np.hypot(*(c - (3.0, 0.0)))) > r + RADIUS + 0.07:
            out.append((*c, r))
    return np.array(out)


FIELD = discs(30, 0)
FIELD_ARGS = [a for row in FIELD.tolist() for a in ("--obstacle", "circle", *map(repr, row))]
CAR = ("plan", "car", "--goal", "3", "0", "0", "0", *FIELD_ARGS,
       "--clearance-frame", "base", str(RADIUS), "--quiet", "--no-plots")


def test_the_cars_turning_radius_is_its_wheelbase_over_tan_of_the_steering_limit():
    car = load("car")
    assert turning_radius(car, car.c0()) == pytest.approx(WHEELBASE / math.tan(STEER_MAX),
                                                          rel=1e-9)
    for name in ("diff_drive", "trident_snake_body"):  # they turn in place
        system = load(name)
        assert turning_radius(system, system.c0()) == 0.0


def test_auto_searches_reeds_shepp_paths_for_the_car_and_se2_for_the_others():
    car = Problem.from_system(load("car"), goal=[3, 0, 0, 0])
    opts = resolve_space(car, GlobalOptions())
    assert opts.space == "reeds_shepp"
    assert opts.turning_radius == pytest.approx(DRIVE_SLACK * WHEELBASE / math.tan(STEER_MAX))
    dd = Problem.from_system(load("diff_drive"), goal=[3, 0, 0])
    assert resolve_space(dd, GlobalOptions()).space == "se2"
    given = GlobalOptions(space="dubins", planner="rrt", turning_radius=2.0)
    assert resolve_space(car, given) == given


def test_a_car_paths_basis_keeps_the_start_controls():
    p = Problem.from_system(load("car"), goal=[3, 0, 0, 0])
    dense = np.c_[np.linspace(0, 4.5, 50), np.zeros((50, 2))]
    route = Route("rrtstar", "reeds_shepp", dense[[0, -1]], dense, 4.5, 0.0, 0, "checks")
    q = routed_basis(p, route)
    assert q.basis.harmonics == 5 and q.basis.s == 2 * 11
    t = np.linspace(0, p.basis.T, 101)
    np.testing.assert_allclose(q.basis.u(q.lam0, t), p.basis.u(p.lam0, t), atol=1e-14)
    assert routed_basis(p, Route("rrtstar", "se2", dense[[0, -1]], dense, 4.5, 0.0, 0,
                                 "checks")) is p


def test_the_heading_trackings_derivatives_match_finite_differences():
    car = load("car")
    rng = np.random.default_rng(3)
    s = np.linspace(0, 1, 200)
    dense = np.c_[3 * s, np.sin(3 * s), np.unwrap(np.arctan2(3 * np.cos(3 * s), 3))]
    cost = HeadingTracking(RouteTracking(dense, 10.0, 0, 1), dense, 2, ([3], [-0.5], [0.5]))
    t = np.linspace(0, 10, 7)
    c = rng.normal(size=(7, 4))
    c[:, 3] = [-0.9, -0.55, -0.2, 0.0, 0.3, 0.6, 1.1]  # inside and beyond the limits
    ell, l_c, l_u = cost.terms(car, t, c, None, np.zeros((7, 2)))
    h = 1e-6
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        fd = (cost.terms(car, t, c + e, None, None)[0]
              - cost.terms(car, t, c - e, None, None)[0]) / (2 * h)
        np.testing.assert_allclose(l_c[:, j], fd, rtol=1e-6, atol=1e-8)
    assert np.all(l_u == 0) and np.all(ell >= 0)


@pytest.fixture(scope="module")
def car_plan(tmp_path_factory):
    folder = tmp_path_factory.mktemp("car") / "plan"
    return (*run(*CAR, "--global", "rrtstar", "--out", str(folder)), folder)


def test_the_car_plans_through_the_field_certified_and_clear_on_the_accurate_motion(car_plan):
    code, _, err, folder = car_plan
    assert code == 0, err
    result = load_result(folder)
    g = result.strategy["global"]
    assert result.strategy["path"] == "global" and g["space"] == "reeds_shepp"
    assert g["turning_radius"] == pytest.approx(DRIVE_SLACK * WHEELBASE / math.tan(STEER_MAX))
    # the end point, by the tests' own integration of the controls
    t = np.linspace(0.0, result.problem.basis.T, 20001)
    sol = integrate(result.problem, result.lam, t_eval=t)
    names = list(result.problem.system.robot.coordinate_names)
    y_T = sol.y[[names.index(n) for n in ("x", "y", "theta", "steering")], -1]  # the output
    assert np.linalg.norm(y_T - result.problem.goal) <= 1e-6
    # the clearance of the base's disc from every disc of the field, by the tests' own distance
    xy = sol.y[[names.index("x"), names.index("y")]].T
    gap = np.hypot(xy[:, None, 0] - FIELD[:, 0], xy[:, None, 1] - FIELD[:, 1]) - FIELD[:, 2]
    assert gap.min() - RADIUS >= MARGIN - 1e-4, gap.min() - RADIUS


def test_the_same_seed_gives_the_same_car_plan_bit_for_bit(car_plan):
    """The plan again, in Python: the same route and the same λ, to the bit."""
    saved = json.loads((car_plan[3] / "results.json").read_text())
    obstacles = [Circle((x, y), r) for x, y, r in FIELD.tolist()]
    problem = Problem.from_system(load("car"), goal=[3, 0, 0, 0], obstacles=obstacles,
                                  clearance_frames=[("base", RADIUS)],
                                  global_route=GlobalOptions(planner="rrtstar"))
    again = plan(problem)
    assert again.strategy["global"]["states"] == saved["strategy"]["global"]["states"]
    assert again.lam.tolist() == saved["lam"]


def test_the_local_planner_alone_does_not_plan_the_field(tmp_path):
    code, _, err = run(*CAR, "--out", str(tmp_path / "local"))
    assert code == 1 and ("ConstraintViolation" in err or "not met" in err)
