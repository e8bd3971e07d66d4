"""Torques along every plan of a model with actuators: trajectory.csv's tau_ columns, the
``dynamics`` record of results.json, the summary line, torques.png and the round trip."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from trident_closed_forms import G44, tau_closed_form

import dcji_pin
from dcji_pin import save_plan
from dcji_pin.cli.plan import format_summary
from dcji_pin.motion.dynamics import ReducedDynamics
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.results.folder import load_result


@pytest.fixture(scope="module")
def trident_plan():
    system = dcji_pin.load("trident_snake_joint")
    return plan(Problem.from_system(system))


def test_tau_columns_equal_the_paper_closed_forms(trident_plan):
    result = trident_plan
    traj, basis = result.trajectory, result.problem.basis
    assert traj.tau_names == ("tau_joint_1", "tau_joint_2", "tau_joint_3")
    udot = basis.u_rate(result.lam, traj.t)
    expected = np.array([tau_closed_form(G44, c, u, ud)
                         for c, u, ud in zip(traj.c, traj.u, udot, strict=True)])
    scale = np.abs(expected).max()
    assert np.abs(traj.tau - expected).max() <= 1e-6 * scale


def test_results_json_csv_and_round_trip(trident_plan, tmp_path):
    result = trident_plan
    folder = save_plan(result, tmp_path / "r")
    data = json.loads((folder / "results.json").read_text())
    rec = data["dynamics"]
    tau = result.trajectory.tau
    for i, a in enumerate(rec["actuators"]):
        k = int(np.argmax(np.abs(tau[:, i])))
        assert a["peak"] == abs(tau[k, i]) and a["peak_t"] == result.trajectory.t[k]
        assert a["unit"] == "N·m" and 0 < a["rms"] <= a["peak"]
    assert [r["constraint"] for r in rec["traction"]] == [f"no_slip(wheel_{i})"
                                                         for i in (1, 2, 3)]
    assert rec["energy_drawn"] > 0 and rec["power_peak"] > 0
    header = (folder / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[-3:] == ["tau_joint_1", "tau_joint_2", "tau_joint_3"]
    assert header[:7] == ["t", "x", "y", "theta", "joint_1", "joint_2", "joint_3"]
    assert (folder / "torques.png").is_file() and "torques.png" in data["plots"]
    back = load_result(folder)
    assert np.array_equal(back.trajectory.tau, tau)
    assert np.array_equal(back.trajectory.u, result.trajectory.u)
    assert np.array_equal(back.trajectory.c, result.trajectory.c)
    assert back.dynamics == json.loads(json.dumps(rec))
    again = save_plan(back, tmp_path / "s", plots=False)
    assert (again / "trajectory.csv").read_bytes() == (folder / "trajectory.csv").read_bytes()
    line = next(x for x in format_summary(result, "t").splitlines() if x.startswith("dynamics"))
    assert "peak |tau|" in line and "energy drawn" in line and "traction" in line
    # the URDF's <limit effort="1.0"> of the joints, compared on the accurate motion
    limits = {a["name"]: (a["effort_limit"], a["within_limit"]) for a in rec["actuators"]}
    assert all(lim == 1.0 for lim, _ in limits.values())
    for i, a in enumerate(rec["actuators"]):
        assert limits[a["name"]][1] == bool(np.abs(tau[:, i]).max() <= 1.0)
    if not all(ok for _, ok in limits.values()):
        assert "beyond the effort limit" in line


def test_the_car_reports_its_drive_force_and_steering_torque():
    car = dcji_pin.load("car")
    result = plan(Problem.from_system(car))
    assert result.success
    assert result.trajectory.tau_names == ("tau_drive", "tau_steer")
    units = {a["name"]: a["unit"] for a in result.dynamics["actuators"]}
    assert units == {"drive": "N", "steer": "N·m"}
    assert all(a["peak"] > 0 for a in result.dynamics["actuators"])


def test_tiago_arm_torques_hold_the_arm_against_gravity():
    tiago = dcji_pin.load("tiago")
    result = plan(Problem.from_system(tiago), PlannerOptions())
    traj = result.trajectory
    assert traj.tau.shape == (traj.t.size, 9)
    robot = tiago.robot
    q = robot.q_from_coordinates(traj.c[0])
    dyn = ReducedDynamics(tiago)
    G = tiago.G(q)
    g = pin.computeGeneralizedGravity(robot.model, robot.data, q)
    gravity_tau = np.linalg.solve(dyn.S(q), G.T @ g)
    model = robot.model
    saved = model.gravity.copy()
    try:
        model.gravity.linear = np.zeros(3)
        weightless = dyn.torques(q, traj.u[0], result.problem.basis.u_rate(result.lam, 0.0))
    finally:
        model.gravity = saved
    assert np.abs(gravity_tau[2:]).max() > 5.0  # N·m: the shoulder holds the arm up
    assert np.allclose(traj.tau[0] - weightless, gravity_tau, atol=1e-8)
