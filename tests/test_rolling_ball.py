"""The shipped rolling ball (models/rolling_ball.toml) against the plate-ball kinematics.

A ball of radius ρ rolling on the plane without slipping or spinning about the vertical,
written here from the geometry alone: the contact point is at rest and ω_z = 0, so with the
centre's velocity u = (ẋ, ẏ)

    ω = (−ẏ/ρ, ẋ/ρ, 0) (world axes),   ẋ = ρ ω_y,  ẏ = −ρ ω_x,   Ṙ = [ω]× R.

The tests integrate that with scipy's DOP853 (rotation matrices, not the code's rotation
vectors) and compare with what the planner reports and writes. The reduced inertia is
F = Gᵀ M G = (m + I/ρ²) I₂ = 7/5 m I₂ for a solid sphere, constant: the DCJI is the
Moore–Penrose inverse here, and the two plan alike.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import dcji_pin
from dcji_pin.cli import main
from dcji_pin.results.folder import load_result

RHO, MASS = 0.1, 1.0
GOALS = {"move": [0.3, 0.2, 0.0, 0.0, 0.0], "turn": [0.0, 0.0, 0.0, 0.0, np.pi / 2]}


@pytest.fixture(scope="module")
def ball():
    return dcji_pin.load("rolling_ball")


def test_the_model_is_the_plate_ball_system(ball):
    assert ball.robot.coordinate_names == ["x", "y", "rx", "ry", "rz"]
    assert (ball.nq, ball.nv, ball.l, ball.m, ball.r) == (6, 5, 3, 2, 5)
    assert abs(ball.robot.total_mass - MASS) < 1e-15
    rng = np.random.default_rng(1)
    model, data = ball.robot.model, ball.robot.data
    fid = ball.robot.frame_id("ball")
    for _ in range(5):
        c = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-3, 3, 3)]
        q, u = ball.robot.q_from_coordinates(c), rng.normal(size=2)
        pin.computeJointJacobians(model, data, q)
        twist = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED) @ (ball.G(q) @ u)
        np.testing.assert_allclose(twist, [u[0], u[1], 0.0, -u[1] / RHO, u[0] / RHO, 0.0],
                                   atol=1e-12)
        pin.framesForwardKinematics(model, data, q)
        assert abs(data.oMf[fid].translation[2] - RHO) < 1e-15   # the centre rides ρ high
        np.testing.assert_allclose(ball.F(q), 1.4 * MASS * np.eye(2), atol=1e-12)


def _closed_form(result):
    """(x, y, R) at T and the dense solution, from the saved λ by the plate-ball kinematics."""
    basis, lam = result.problem.basis, np.asarray(result.lam)

    def rhs(t, z):
        u = (basis.functions(np.atleast_1d(t)) @ lam.reshape(2, -1).T)[0]
        R = z[2:].reshape(3, 3)
        omega = np.array([-u[1] / RHO, u[0] / RHO, 0.0])
        return np.r_[u, (pin.skew(omega) @ R).ravel()]

    sol = solve_ivp(rhs, (0.0, basis.T), np.r_[0.0, 0.0, np.eye(3).ravel()],
                    method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True)
    return sol


CASES = [(g, inv) for g in GOALS for inv in ("dc", "mp")]


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """Each classic goal planned with DC and MP by ``dcji-pin plan``: (goal, inverse) → folder."""
    out = {}
    for goal, inverse in CASES:
        folder = tmp_path_factory.mktemp(f"ball_{goal}_{inverse}") / "plan"
        args = ["plan", "rolling_ball", "--quiet", "--no-plots", "--inverse", inverse,
                "--out", str(folder)]
        if goal == "turn":
            args[2:2] = ["--goal", "0", "0", "0", "0", "pi/2"]
        assert main(args) == 0
        out[goal, inverse] = folder
    return out


@pytest.mark.parametrize("goal, inverse", CASES)
def test_the_plans_agree_with_the_closed_form(plans, goal, inverse):
    out = plans[goal, inverse]
    data = json.loads((out / "results.json").read_text())
    assert data["success"] and data["inverse"] == inverse and data["model"] == "rolling_ball"
    result = load_result(out)
    sol = _closed_form(result)
    end = sol.y[:, -1]
    R_T = end[2:].reshape(3, 3)
    y_d = np.asarray(GOALS[goal])
    # the goal's rotation R_d = exp₃(y_d[2:]); the error the planner reports is
    # ‖(x − x_d, y − y_d, log₃(R_dᵀ R))‖ at the accurate end point
    e = np.r_[end[:2] - y_d[:2], pin.log3(pin.exp3(y_d[2:]).T @ R_T)]
    assert np.linalg.norm(e) < 1e-6
    assert np.linalg.norm(pin.log3(pin.exp3(y_d[2:]).T @ R_T)) < 1e-6   # the goal's rotation
    assert abs(result.continuous_error - np.linalg.norm(e)) <= 1e-4 * result.continuous_error \
        + 1e-12
    # the CSV path (the certified, accurate motion's samples): the centre and the orientation
    # at every row, against the closed form
    traj = result.trajectory
    ref = sol.sol(traj.t)
    np.testing.assert_allclose(traj.c[:, :2], ref[:2].T, rtol=0, atol=1e-9)
    for row, z in zip(traj.c, ref.T, strict=True):
        np.testing.assert_allclose(pin.exp3(row[2:]), z[2:].reshape(3, 3), rtol=0, atol=1e-8)
    if goal == "turn":   # it came back to the start, turned by 90° about the vertical
        np.testing.assert_allclose(R_T, pin.exp3(np.array([0.0, 0.0, np.pi / 2])), atol=1e-6)
        assert np.abs(traj.c[:, :2]).max() > 0.05   # by rolling around, not in place


def test_dc_and_mp_plan_alike(ball):
    """F = 7/5 m I₂ is constant, so R(λ) = 7/5 m ∫PᵀP dt and the DCJI is Moore–Penrose's."""
    p = dcji_pin.Problem.from_system(ball)
    dc = dcji_pin.plan(p, dcji_pin.PlannerOptions(inverse="dc"))
    mp = dcji_pin.plan(p, dcji_pin.PlannerOptions(inverse="mp"))
    np.testing.assert_allclose(dc.lam, mp.lam, atol=1e-9)


def test_view_and_model(plans, tmp_path, capsys):
    out = plans["move", "dc"]
    page = tmp_path / "ball.html"
    assert main(["view", str(out), "--html", str(page), "--fps", "10"]) == 0
    html = page.read_text()
    assert "MeshCat.Viewer" in html
    capsys.readouterr()
    assert main(["model", "rolling_ball"]) == 0
    report = capsys.readouterr().out
    assert "angular(ball.wz, world)" in report and "F(q0)" in report


def test_the_shipped_sweep_of_20_ball_goals(tmp_path):
    """sweeps/rolling_ball.toml: 20 seeded random goals, every one planned and certified."""
    import subprocess
    import sys
    from pathlib import Path

    from dcji_pin.studies.sweep.store import load as sweep_table

    sweep = Path(__file__).resolve().parents[1] / "sweeps" / "rolling_ball.toml"
    out = tmp_path / "sweep"
    proc = subprocess.run([sys.executable, "-m", "dcji_pin", "sweep", str(sweep), "--out",
                           str(out), "--workers", "1", "--quiet", "--no-figures"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    table = sweep_table(out)
    assert len(table) == 20 and table["success"].all()
    assert (table["continuous_error"] <= 1e-6).all()


@pytest.mark.parametrize("goal", list(GOALS))
def test_from_rest_on_five_seeds(ball, goal):
    """λ0 = 0 and the start-at-rest rule, seeds 0-4, within 300 rollouts each: at least 4 of
    5 certified (the docs' numbers: both goals plan on all five)."""
    from dcji_pin.errors import DcjiError

    p = dcji_pin.Problem.from_system(ball, goal=GOALS[goal], lam0=np.zeros(10))
    planned = []
    for seed in range(5):
        try:
            r = dcji_pin.plan(p, dcji_pin.PlannerOptions(inverse="dc", seed=seed,
                                                         max_rollouts=300))
            planned.append(seed if r.success and r.continuous_error <= 1e-6 else None)
        except DcjiError:
            planned.append(None)
    ok = [s for s in planned if s is not None]
    assert len(ok) >= 4, planned
    assert ok == [0, 1, 2, 3, 4]


def test_every_seed_plans_both_goals_from_the_model_files_lam0(ball):
    for goal in GOALS.values():
        p = dcji_pin.Problem.from_system(ball, goal=goal)
        for seed in range(5):
            r = dcji_pin.plan(p, dcji_pin.PlannerOptions(inverse="dc", seed=seed))
            assert r.success and r.strategy.get("path") == "straight"


def test_the_centre_forces_are_seven_fifths_m_times_the_acceleration(tmp_path):
    """A solid sphere (I = 2/5 m ρ²) rolling without slipping, pushed at its centre, obeys
    f = (7/5) m a (m = 1 kg): the plan's tau_force_x, tau_force_y columns against the
    controls' own rate by central differences of u(t) = P(t)λ."""
    out = tmp_path / "plan"
    assert main(["plan", "rolling_ball", "--out", str(out), "--quiet", "--no-plots"]) == 0
    data = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    result = load_result(out)
    basis, lam, h = result.problem.basis, result.lam, 1e-5
    # (the trig basis is smooth through 0 and T: the central difference holds at the ends)
    a = np.array([(basis.u(lam, ti + h) - basis.u(lam, ti - h)) / (2 * h) for ti in data["t"]])
    f = np.column_stack([data["tau_force_x"], data["tau_force_y"]])
    assert np.abs(f - 1.4 * 1.0 * a).max() <= 1e-6 * (1 + np.abs(f).max())
    assert np.abs(f).max() > 0.1   # the plan accelerates the ball: the check is not 0 = 0
