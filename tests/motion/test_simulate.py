"""The check by the full constrained dynamics: a plan's torques, open loop, on
M q̈ + N = B τ + Aᵀ λ_c with A q̇ = 0 (Pinocchio's constrained forward dynamics, DOP853)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import dcji_pin
from dcji_pin import save_plan
from dcji_pin.cli import main
from dcji_pin.motion.simulate import constraint_drift, simulate_result
from dcji_pin.planning.planner import Problem, plan

SHIPPED = ("trident_snake_joint", "trident_snake_body", "diff_drive", "diff_drive_unicycle",
           "car", "tiago", "rolling_ball")


@pytest.mark.parametrize("name", SHIPPED)
def test_constraint_drift_against_central_differences(name):
    """Ȧ_raw q̇ = d/dε A_raw(q ⊕ ε v) v, and Pinocchio's KKT solves A q̈ = −γ."""
    system = dcji_pin.load(name)
    rng = np.random.default_rng(2)
    q = system.robot.q_from_coordinates(system.c0() + rng.uniform(-0.4, 0.4, system.nv))
    v = rng.standard_normal(system.nv)
    A_raw, drift = constraint_drift(system, q, v)
    model, eps = system.robot.model, 1e-6
    num = (system.constraints.raw_matrix(pin.integrate(model, q, eps * v)) @ v
           - system.constraints.raw_matrix(pin.integrate(model, q, -eps * v)) @ v) / (2 * eps)
    assert np.abs(num - drift).max() <= 1e-7 * (1 + np.abs(drift).max())
    assert np.allclose(A_raw, system.constraints.raw_matrix(q), atol=1e-15)
    A, W = system.constraints.reduce(A_raw, q)
    gamma = drift if W is None else W @ drift
    a = pin.forwardDynamics(model, system.robot.data, q, v, np.zeros(system.nv), A, gamma)
    assert np.abs(A @ a + gamma).max() <= 1e-10 * (1 + np.abs(gamma).max())


def test_the_body_input_plan_crosses_where_the_joint_motors_cannot_drive_it():
    """The trident snake's body-input plan passes where S = G2ᵀ (eq. 43's joint rows) is
    singular: det S changes sign along it, so no finite joint torques drive it there; the
    plan says so (an event and the dynamics record) instead of reporting finite peaks."""
    system = dcji_pin.load("trident_snake_body")
    result = plan(Problem.from_system(system))
    crossing = result.dynamics["actuation"]["singular_between"]
    assert crossing is not None
    assert any("cannot drive" in e for e in result.events)
    from trident_closed_forms import G43

    t = np.linspace(crossing[0], crossing[1], 3)
    c = np.asarray(result.certificate.motion.dense(t)).T
    dets = [np.linalg.det(G43(ci)[3:]) for ci in c[[0, -1]]]  # S = G43ᵀ [0; I3] = G2ᵀ
    assert dets[0] * dets[1] < 0


@pytest.mark.parametrize("name", [n for n in SHIPPED if n != "trident_snake_body"])
def test_the_plans_torques_drive_the_robot_along_the_plan(name):
    """Open loop over the whole horizon; TIAGo's arm held up against gravity is unstable open
    loop (the error grows ~e^{14 t} from the wrist), so it restarts from the plan's state
    every 0.25 s (20 segments)."""
    system = dcji_pin.load(name)
    result = plan(Problem.from_system(system))
    assert result.success
    sim = simulate_result(result, segments=20 if name == "tiago" else 1)
    assert sim.deviation <= 1e-6 and sim.end_error <= sim.deviation
    assert sim.constraint_residual <= 1e-8
    assert np.allclose(sim.c_sim[0], result.problem.c0)


def test_the_command_reports_the_deviation(tmp_path, capsys):
    system = dcji_pin.load("trident_snake_joint")
    folder = save_plan(plan(Problem.from_system(system)), tmp_path / "r", plots=False)
    assert main(["simulate", str(folder)]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("deviation"))
    assert float(line.split("=")[-1]) <= 1e-6
    assert main(["simulate", str(tmp_path / "missing")]) == 2


def test_a_wrong_torque_shows(monkeypatch):
    """The check can fail: 1 % more torque than the plan's drives the robot off the plan."""
    from dcji_pin.motion.dynamics import ReducedDynamics

    system = dcji_pin.load("trident_snake_joint")
    result = plan(Problem.from_system(system))
    exact = ReducedDynamics.tau_function

    def wrong(self):
        tau = exact(self)
        return lambda q, u, udot: 1.01 * tau(q, u, udot)

    monkeypatch.setattr(ReducedDynamics, "tau_function", wrong)
    assert simulate_result(result).deviation > 1e-4
