"""The reduced dynamics (eq. 23): actuators in model files, B, F, P, S, τ and λ_c.

τ is checked against the tests' own closed forms of the trident snake (the paper's eqs. 43
and 44 and the inertia matrix of the corrected table, written out here, with the Coriolis
terms from central differences of that M), P against central differences of G, and the
whole against the energy balance uᵀ S τ = d(½ uᵀ F u)/dt + (gravity power) along a motion
integrated by scipy, independently of the planner.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from toml_writer import write_model
from trident_closed_forms import G43, G44, M_table, tau_closed_form

import dcji_pin
from dcji_pin.errors import FrameNotFound, JointNotFound, ModelFileError, SingularActuation
from dcji_pin.motion.basis import TrigBasis
from dcji_pin.motion.continuous import integrate
from dcji_pin.motion.dynamics import ReducedDynamics
from dcji_pin.robot.actuators import actuators_of

ROOT = Path(__file__).resolve().parents[2]
DIFF_DRIVE = ROOT / "urdf" / "diff_drive.urdf"
SHIPPED = ("trident_snake_joint", "trident_snake_body", "diff_drive", "diff_drive_unicycle",
           "car", "tiago")

# ------------------------------------------------------------------ model files
def _diff_drive(**extra) -> dict:
    data = {
        "robot": {"urdf": str(DIFF_DRIVE)},
        "constraints": [{"type": "rolling", "joint": j, "radius": 0.05}
                        for j in ("left_wheel_joint", "right_wheel_joint")],
        "inputs": [{"joint": "left_wheel_joint"}, {"joint": "right_wheel_joint"}],
        "output": {"type": "base_pose"},
        "problem": {"goal": [0.0, 0.3, 0.0], "T": 10.0},
    }
    data.update(extra)
    return data


@pytest.mark.parametrize("actuators, key, needle", [
    ([{"joint": "left_wheel_joint", "component": "fx"}], "actuators[0]", "unknown key"),
    ([{"frame": "base_link", "component": "vx"}], "actuators[0].component", "fx, fy, fz"),
    ([{"frame": "base_link"}], "actuators[0]", "missing required key(s) component"),
    ([{"joint": "left_wheel_joint", "frame": "base_link"}], "actuators[0]", "exactly one"),
    ([{"name": "a b", "joint": "left_wheel_joint"}], "actuators[0].name", "letters"),
    ([{"joint": 3}], "actuators[0].joint", "expected"),
    ([{"joint": "left_wheel_joint"}, {"joint": "left_wheel_joint"}], "actuators[1]",
     "two actuators"),
    ({"joint": "left_wheel_joint"}, "actuators", "array of tables"),
])
def test_bad_actuators_name_the_file_the_key_and_the_valid_values(tmp_path, actuators, key,
                                                                    needle):
    path = write_model(tmp_path, _diff_drive(actuators=actuators))
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(path)
    assert info.value.key == key and str(path) in str(info.value)
    assert needle in str(info.value)


def test_actuators_naming_no_joint_or_frame(tmp_path):
    path = write_model(tmp_path, _diff_drive(actuators=[{"joint": "nowhere"}]))
    with pytest.raises(JointNotFound) as info:
        dcji_pin.load(path)
    assert info.value.key == "actuators[0].joint" and "left_wheel_joint" in info.value.joints
    path = write_model(tmp_path, _diff_drive(actuators=[{"frame": "nowhere",
                                                          "component": "tz"}]))
    with pytest.raises(FrameNotFound) as info:
        dcji_pin.load(path)
    assert info.value.key == "actuators[0].frame" and "base_link" in info.value.frames


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_model_has_actuators_that_drive_its_inputs(name):
    system = dcji_pin.load(name)
    act = actuators_of(system)
    assert act.n >= system.m
    dyn = ReducedDynamics(system)
    S = dyn.S(system.q0())
    assert np.linalg.matrix_rank(S) == system.m


def test_frame_actuator_column_is_the_local_jacobian_row():
    car = dcji_pin.load("car")
    act = actuators_of(car)
    rng = np.random.default_rng(1)
    c = rng.uniform(-1, 1, car.nv)
    q = car.robot.q_from_coordinates(c)
    model, data = car.robot.model, car.robot.data
    pin.computeJointJacobians(model, data, q)
    J = pin.getFrameJacobian(model, data, model.getFrameId("base_link"), pin.LOCAL)
    B = act.B(q)
    assert np.allclose(B[:, 0], J[0], atol=1e-14)  # drive: fx along base_link's x
    e = np.zeros(car.nv)
    e[car.robot.coordinate_index("steering")] = 1.0
    assert np.array_equal(B[:, 1], e)
    assert act.names == ["drive", "steer"] and act.units == ["N", "N·m"]
    assert act.columns == ["tau_drive", "tau_steer"]
    assert act.effort_limits[0] == math.inf and act.effort_limits[1] == 1.0  # car.urdf


# ------------------------------------------------------------------ F, P, S, τ
def _random_state(system, seed):
    rng = np.random.default_rng(seed)
    c = system.c0() + rng.uniform(-0.5, 0.5, system.nv)
    return (system.robot.q_from_coordinates(c), rng.standard_normal(system.m),
            rng.standard_normal(system.m))


@pytest.mark.parametrize("name", SHIPPED)
def test_P_against_central_differences_of_G(name):
    """P = Gᵀ(M (d/dε G(q + ε G u) u) + N(q, G u)), the derivative by central differences."""
    system = dcji_pin.load(name)
    dyn = ReducedDynamics(system)
    q, u, _ = _random_state(system, 3)
    robot = system.robot
    G = system.G(q)
    v = G @ u
    eps = 1e-6
    dGu = (system.G(pin.integrate(robot.model, q, eps * v)) @ u
           - system.G(pin.integrate(robot.model, q, -eps * v)) @ u) / (2 * eps)
    N = pin.rnea(robot.model, robot.data, q, v, np.zeros(system.nv))
    expected = G.T @ (robot.M(q) @ dGu + N)
    assert np.allclose(dyn.P(q, u), expected, rtol=1e-6, atol=1e-7 * (1 + abs(expected).max()))
    assert np.allclose(dyn.F(q), G.T @ robot.M(q) @ G, atol=1e-12)


@pytest.mark.parametrize("name, G_of", [("trident_snake_joint", G44),
                                        ("trident_snake_body", G43)])
def test_tau_equals_the_paper_closed_forms(name, G_of):
    system = dcji_pin.load(name)
    dyn = ReducedDynamics(system)
    for seed in range(4):
        q, u, udot = _random_state(system, seed)
        qp = system.robot.coordinates_from_q(q)  # the paper's q: x, y, θ, φ1..3
        assert np.allclose(system.G(q), G_of(qp), atol=1e-12)
        assert np.allclose(dyn.M(q), M_table(qp), atol=1e-14)
        expected = tau_closed_form(G_of, qp, u, udot)
        tau = dyn.torques(q, u, udot)
        assert np.allclose(tau, expected, rtol=1e-7, atol=1e-9 * abs(expected).max())
        F = G_of(qp).T @ M_table(qp) @ G_of(qp)
        assert np.allclose(dyn.F(q), F, atol=1e-12)


@pytest.mark.parametrize("name", SHIPPED)
def test_traction_forces_close_the_equations_of_motion(name):
    """M q̈ + N = B τ + A_rawᵀ λ_c, and A_raw(q) q̇ = 0."""
    system = dcji_pin.load(name)
    dyn = ReducedDynamics(system)
    q, u, udot = _random_state(system, 5)
    h, _ = dyn.generalized(q, u, udot)
    d = dyn.along(np.zeros(1), q[None], u[None], udot[None])
    A_raw = system.constraints.raw_matrix(q)
    residual = h - dyn.B(q) @ d.tau[0] - A_raw.T @ d.traction[0]
    assert abs(residual).max() <= 1e-10 * (1 + abs(h).max())
    assert d.traction.shape == (1, system.constraints.raw.n)


def test_singular_S_is_a_typed_error_naming_the_configuration(tmp_path):
    path = write_model(tmp_path, _diff_drive(actuators=[{"joint": "left_wheel_joint"}]))
    system = dcji_pin.load(path)
    q = system.q0()
    with pytest.raises(SingularActuation) as info:
        ReducedDynamics(system).torques(q, np.ones(2), np.zeros(2))
    assert np.array_equal(info.value.q, q) and info.value.actuators == ["left_wheel_joint"]
    assert "q = " in str(info.value)


def test_more_actuators_than_inputs_give_the_least_norm_tau(tmp_path):
    acts = [{"joint": "left_wheel_joint"}, {"joint": "right_wheel_joint"},
            {"name": "push", "frame": "base_link", "component": "fx"}]
    system = dcji_pin.load(write_model(tmp_path, _diff_drive(actuators=acts)))
    dyn = ReducedDynamics(system)
    q, u, udot = _random_state(system, 7)
    tau = dyn.torques(q, u, udot)
    S = dyn.S(q)
    _, Gh = dyn.generalized(q, u, udot)
    assert np.allclose(S @ tau, Gh, atol=1e-12)
    assert np.allclose(tau, np.linalg.pinv(S) @ Gh, atol=1e-12)  # in the row space of S


# ------------------------------------------------------------------ the energy balance
@pytest.mark.parametrize("name", ["tiago", "trident_snake_body", "car"])
def test_energy_balance_along_a_motion(name):
    """∫ Σ τ_i ω_i dt = Δ(½ vᵀ M v) + Δ(potential) on the accurate motion of a λ: the power
    at Gauss–Legendre nodes (scipy's DOP853 dense output), the energies by Pinocchio."""
    system = dcji_pin.load(name)
    dyn = ReducedDynamics(system)
    T = 2.0
    basis = TrigBasis(T, system.m, 2)
    lam = 0.3 * np.random.default_rng(11).standard_normal(basis.s)
    motion = integrate(system, basis, system.c0(), lam)
    x, w = np.polynomial.legendre.leggauss(200)
    t = 0.5 * T * (x + 1)
    c = np.asarray(motion.dense(t)).T
    Q = np.array([system.robot.q_from_coordinates(ci) for ci in c])
    d = dyn.along(t, Q, basis.u(lam, t), basis.u_rate(lam, t))
    work = 0.5 * T * w @ d.power
    ends = [system.robot.q_from_coordinates(ci) for ci in (system.c0(), motion.c_T)]
    model, data = system.robot.model, system.robot.data
    energy = []
    for q, u in zip(ends, (basis.u(lam, 0.0), basis.u(lam, T)), strict=True):
        v = system.G(q) @ u
        energy.append(0.5 * v @ system.robot.M(q) @ v + pin.computePotentialEnergy(model, data, q))
    scale = 0.5 * T * w @ np.abs(d.power)  # the work of the motors, forward and back
    assert abs(work - (energy[1] - energy[0])) <= 1e-8 * scale


@pytest.mark.parametrize("name", SHIPPED)
def test_torque_derivatives_against_central_differences(name):
    """∂τ/∂c, ∂τ/∂u, ∂τ/∂u̇ of dcji_pin.dynamics_derivatives (exact, no second derivatives
    of G) against central differences of ReducedDynamics.torques."""
    from dcji_pin.motion.dynamics_derivatives import TorqueDerivatives

    system = dcji_pin.load(name)
    dyn, exact = ReducedDynamics(system), TorqueDerivatives(system)
    q, u, udot = _random_state(system, 9)
    c = system.robot.coordinates_from_q(q)
    tau, tau_c, tau_u, tau_ud = exact.at(q, u, udot)
    assert np.allclose(tau, dyn.torques(q, u, udot), rtol=1e-12, atol=1e-14)
    eps = 1e-6

    def central(f, x, n):
        return np.array([(f(x + eps * e) - f(x - eps * e)) / (2 * eps) for e in np.eye(n)]).T

    robot = system.robot
    for got, num in (
            (tau_c, central(lambda x: dyn.torques(robot.q_from_coordinates(x), u, udot), c,
                            system.nv)),
            (tau_u, central(lambda x: dyn.torques(q, x, udot), u, system.m)),
            (tau_ud, central(lambda x: dyn.torques(q, u, x), udot, system.m))):
        assert np.abs(got - num).max() <= 1e-7 * (1 + np.abs(num).max())
