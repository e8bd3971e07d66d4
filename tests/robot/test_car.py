"""The kinematic car (urdf/car.urdf, models/car.toml) against the bicycle model's closed form.

    ẋ = v cos θ,  ẏ = v sin θ,  θ̇ = v tan φ / L,  φ̇ = ω     (L = 0.32 m, the wheelbase)

with v the rear axle's forward speed, φ the steering angle and ω its rate. The wheelbase is
read from the URDF's text here, not from Pinocchio.
"""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dcji_pin
from dcji_pin.motion.limit_violations import limit_violations
from dcji_pin.motion.tape import stage
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.robot.limits import joint_limits

ROOT = Path(__file__).resolve().parents[2]
URDF = ET.parse(ROOT / "urdf" / "car.urdf").getroot()
STEERING = next(j for j in URDF.iter("joint") if j.get("name") == "steering")
L = float(STEERING.find("origin").get("xyz").split()[0])
LIMIT = STEERING.find("limit")


@pytest.fixture(scope="module")
def car():
    return dcji_pin.load("car")


def bicycle(c, u):
    """ċ (4,) of c = (x, y, θ, φ) under u = (v, ω), the closed form."""
    _, _, theta, phi = c
    v, w = u
    return np.array([v * np.cos(theta), v * np.sin(theta), v * np.tan(phi) / L, w])


def G_closed(c):
    """G(c) (4, 2) of the closed form."""
    _, _, theta, phi = c
    return np.array([[np.cos(theta), 0.0], [np.sin(theta), 0.0], [np.tan(phi) / L, 0.0],
                     [0.0, 1.0]])


def test_the_urdf_root_joint_is_the_base(car):
    robot = car.robot
    assert robot.root_joint == "base_joint"
    assert robot.coordinate_names == ["x", "y", "theta", "steering"]
    assert (robot.nq, robot.nv) == (4, 4)  # Pinocchio's planar joint would give nq = 5
    assert (car.l, car.m) == (2, 2)
    assert car.input_labels == ["v", "omega"]
    assert car.output_map.names == ["x", "y", "theta", "steering"]


def test_the_visual_geometry_rides_on_the_mapped_base(car):
    """The chassis box sits at its URDF origin (0.16, 0, 0.09) in base_link, at any (x, y, θ)."""
    import pinocchio as pin

    robot = car.robot
    geom = robot.geometry("visual")
    assert geom.ngeoms == 7  # chassis body and cabin, four wheels, the front axle
    c = np.array([1.0, 2.0, 0.5, 0.2])
    data, gdata = robot.model.createData(), geom.createData()
    pin.forwardKinematics(robot.model, data, robot.q_from_coordinates(c))
    pin.updateGeometryPlacements(robot.model, data, geom, gdata)
    body = [o.name for o in geom.geometryObjects].index("chassis_0")
    np.testing.assert_allclose(gdata.oMg[body].translation,
                               [1.0 + 0.16 * np.cos(0.5), 2.0 + 0.16 * np.sin(0.5), 0.09],
                               atol=1e-12)


def test_G_and_its_derivative_are_the_bicycle_model(car):
    rng = np.random.default_rng(7)
    for _ in range(8):
        c = np.r_[rng.uniform(-2, 2, 3), rng.uniform(-1.2, 1.2)]
        q = car.robot.q_from_coordinates(c)
        np.testing.assert_allclose(car.G(q), G_closed(c), atol=1e-12)
        u = rng.normal(size=2)
        ev = stage(car, q, u)
        h = 1e-6
        num = np.column_stack([(bicycle(c + h * e, u) - bicycle(c - h * e, u)) / (2 * h)
                               for e in np.eye(4)])
        np.testing.assert_allclose(ev.dGu, num, atol=1e-7)


def test_the_steering_limits_come_from_the_urdf(car):
    lims = joint_limits(car.robot)
    assert list(lims) == ["steering"]
    assert (lims["steering"].lower, lims["steering"].upper) == (
        float(LIMIT.get("lower")), float(LIMIT.get("upper")))


@pytest.mark.parametrize("inverse", ["mp", "dc"])
def test_a_parking_plan_reaches_the_goal_by_the_closed_form(car, inverse):
    problem = Problem.from_system(car)
    result = plan(problem, PlannerOptions(inverse=inverse))
    assert result.success
    basis, lam = problem.basis, np.asarray(result.lam)

    def u_of(t):
        return (basis.functions(np.atleast_1d(t)) @ lam.reshape(car.m, -1).T)[0]

    traj = result.trajectory
    np.testing.assert_allclose(u_of(traj.t[11]), traj.u[11], atol=1e-12)
    sol = solve_ivp(lambda t, c: bicycle(c, u_of(t)), (0.0, basis.T), np.zeros(4),
                    method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    np.testing.assert_allclose(sol.y[:, -1], problem.goal, atol=1e-6)
    # the plan's own samples follow the closed-form motion all along
    np.testing.assert_allclose(traj.c, sol.sol(traj.t).T, atol=1e-5)
    # the limit report against the closed-form steering angle
    phi = sol.sol(np.linspace(0, basis.T, 4001))[3]
    found = {v.side: v for v in limit_violations(car.robot, traj)}
    if inverse == "mp":
        assert np.max(np.abs(phi)) < 0.5 and not found
    else:
        assert set(found) == {"lower", "upper"}
        assert found["upper"].worst == pytest.approx(phi.max(), abs=1e-3)
        assert found["lower"].worst == pytest.approx(phi.min(), abs=1e-3)


def test_named_inputs_head_the_csv_and_read_back(car, tmp_path):
    t = np.linspace(0.0, 1.0, 5)
    c = np.column_stack([t, 0.5 * t, 0.1 * t, 0.2 * np.sin(t)])
    u = np.column_stack([np.cos(t), np.sin(t)])
    traj = dcji_pin.motion.trajectory.Trajectory(t, c, u, tuple(car.robot.coordinate_names),
                                          tuple(car.input_labels))
    path = tmp_path / "trajectory.csv"
    traj.to_csv(path)
    assert path.read_text().splitlines()[0] == "t,x,y,theta,steering,v,omega"
    for back in (dcji_pin.motion.trajectory.Trajectory.from_csv(path, input_names=("v", "omega")),
                 dcji_pin.motion.trajectory.Trajectory.from_csv(path, n_inputs=2)):
        assert back.coordinate_names == traj.coordinate_names
        assert back.input_names == ("v", "omega")
        np.testing.assert_array_equal(back.u, u)
    # without a hint, a results.json beside the CSV says how many inputs there are
    assert dcji_pin.motion.trajectory.Trajectory.from_csv(path).u.shape == (5, 0)
    (tmp_path / "results.json").write_text('{"trajectory": "trajectory.csv", '
                                           '"inputs": ["v", "omega"]}')
    np.testing.assert_array_equal(dcji_pin.motion.trajectory.Trajectory.from_csv(path).c, c)


def test_the_example_parks_and_reports_the_limits(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "example_car.py"), "--quick",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[-1] == f"wrote {tmp_path}"
    assert "mp: joint limits: none" in lines
    assert any(line.startswith("dc: joint limits: steering > upper limit 0.5 rad")
               for line in lines)
    header = (tmp_path / "plan_mp" / "trajectory.csv").read_text().splitlines()[0]
    assert header == "t,x,y,theta,steering,v,omega"
    last = np.loadtxt(tmp_path / "plan_mp" / "trajectory.csv", delimiter=",", skiprows=1)[-1]
    np.testing.assert_allclose(last[1:5], [0.6, 0.35, 0.0, 0.0], atol=1e-6)
    for name in ("xy.png", "xy.svg", "controls.png", "view.html"):
        assert (tmp_path / name).is_file()
