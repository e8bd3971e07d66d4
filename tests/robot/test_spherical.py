"""Spherical joints: the ``xy_spherical`` root, the chart of its rotation vector, and the
rollout's and the accurate integration's derivatives on it.

The robot is a body on the plane with a free orientation (``root = "xy_spherical"``) and a
revolute arm on it; it rolls like a ball (two ``rolling`` rows, one ``angular`` row), its
inputs the centre's world velocity and the arm's speed. Every derivative is checked against
central differences taken through ``pin.integrate`` (the tangent space), not through the code's
own chart.
"""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest
from toml_writer import write_model

import dcji_pin
from dcji_pin.errors import JointNotFound, ModelFileError
from dcji_pin.motion.continuous import integrate
from dcji_pin.motion.rollout import Rollout
from dcji_pin.motion.tape import stage
from dcji_pin.robot.chart import Chart, jr, jr_inv, jr_inv_derivative

RHO = 0.1
URDF = f"""<robot name="ball_arm">
  <link name="body">
    <inertial><mass value="1.0"/>
      <inertia ixx="0.004" iyy="0.005" izz="0.006" ixy="0.0005" ixz="0" iyz="0"/></inertial>
    <visual><geometry><sphere radius="{RHO}"/></geometry></visual>
  </link>
  <joint name="arm" type="revolute">
    <parent link="body"/><child link="link"/><origin xyz="0.05 0.02 0.08" rpy="0.3 0.2 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="link">
    <inertial><origin xyz="0 0 0.1"/><mass value="0.2"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.0002" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link"/><child link="tip"/><origin xyz="0 0 0.2"/>
  </joint>
  <link name="tip"/>
</robot>
"""


def _model(folder, output=None, name="ball_arm.toml", **problem):
    data = {
        "robot": {"urdf": "ball_arm.urdf", "root": "xy_spherical", "root_height": RHO},
        "constraints": [{"type": "rolling", "joint": "base_rotation", "radius": RHO},
                        {"type": "angular", "frame": "body", "axis": "z", "axes": "world"}],
        "inputs": [{"frame": "body", "component": "vx", "axes": "world"},
                   {"frame": "body", "component": "vy", "axes": "world"},
                   {"joint": "arm"}],
        "output": output or {"type": "frame_placement", "frame": "tip"},
        "problem": {"T": 2.0, **problem},
    }
    return write_model(folder, data, name)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("ball_arm")
    (d / "ball_arm.urdf").write_text(URDF)
    _model(d)
    return d


@pytest.fixture(scope="module")
def system(folder):
    return dcji_pin.load(folder / "ball_arm.toml")


@pytest.mark.parametrize("theta", [0.0, 1e-5, 5e-4, 2e-3, 0.7, 3.0, 3.5, 6.0])
def test_the_chart_maps(theta):
    rng = np.random.default_rng(int(theta * 1000))
    phi = rng.normal(size=3)
    phi *= theta / np.linalg.norm(phi)
    w = rng.normal(size=3)
    np.testing.assert_allclose(jr(phi), pin.Jexp3(phi), atol=1e-13)
    np.testing.assert_allclose(jr_inv(phi) @ jr(phi), np.eye(3), atol=1e-12)
    # ω = J_r(φ) φ̇: R(φ + h d) = R(φ) exp₃(h J_r d) + O(h²), by differences of exp₃
    h, d = 1e-6, rng.normal(size=3)
    R = pin.exp3(phi)
    omega = (pin.log3(R.T @ pin.exp3(phi + h * d)) - pin.log3(R.T @ pin.exp3(phi - h * d)))
    np.testing.assert_allclose(omega / (2 * h), jr(phi) @ d, atol=1e-8)
    num = np.column_stack([(jr_inv(phi + h * e) @ w - jr_inv(phi - h * e) @ w) / (2 * h)
                           for e in np.eye(3)])
    np.testing.assert_allclose(jr_inv_derivative(phi, w), num, atol=1e-8)
    chart = Chart((1,), 5)
    c, v = rng.normal(size=5), rng.normal(size=5)
    c[1:4] = phi
    np.testing.assert_allclose(chart.rate(c, v), chart.T(c)[0] @ v, atol=1e-14)


def test_the_root_names_and_sizes(system):
    robot = system.robot
    assert robot.coordinate_names == ["x", "y", "rx", "ry", "rz", "arm"]
    assert (robot.nq, robot.nv, system.m, system.r) == (7, 6, 3, 6)
    assert not robot.abelian and robot.root == "xy_spherical"
    c = np.array([0.2, -0.1, 0.3, -0.5, 1.1, 0.4])
    q = robot.q_from_coordinates(c)
    assert abs(np.linalg.norm(q[2:6]) - 1.0) < 1e-14   # a unit quaternion
    np.testing.assert_allclose(robot.coordinates_from_q(q), c, atol=1e-12)
    pin.framesForwardKinematics(robot.model, robot.data, q)
    M = robot.data.oMf[robot.frame_id("body")]
    np.testing.assert_allclose(M.translation, [0.2, -0.1, RHO], atol=1e-14)
    np.testing.assert_allclose(M.rotation, pin.exp3(c[2:5]), atol=1e-14)


def _states(system, n=4, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        c = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-2.5, 2.5, 3), rng.uniform(-1, 1)]
        yield system.robot.q_from_coordinates(c), rng.normal(size=system.m)


def test_dGu_and_the_output_jacobian_in_the_tangent_space(system):
    robot = system.robot
    for q, u in _states(system):
        ev = stage(system, q, u)
        num = robot.central_difference(lambda q_, u=u: system.G(q_) @ u, q)
        np.testing.assert_allclose(ev.dGu, num, atol=1e-7 * (1 + np.abs(num).max()))
        C = system.output_jacobian(q)
        num = robot.central_difference(system.output, q)
        np.testing.assert_allclose(C, num, atol=1e-7 * (1 + np.abs(num).max()))
        # no slip, no spin
        twist = _body_twist(system, q, ev.v)
        np.testing.assert_allclose(twist[:2] + RHO * np.array([-twist[4], twist[3]]), 0.0,
                                   atol=1e-12)
        assert abs(twist[5]) < 1e-12


def _body_twist(system, q, v):
    model, data = system.robot.model, system.robot.data
    pin.computeJointJacobians(model, data, q)
    return pin.getFrameJacobian(model, data, system.robot.frame_id("body"),
                                pin.LOCAL_WORLD_ALIGNED) @ v


def test_the_rollout_jacobian_is_the_derivative_of_its_K(system):
    p = dcji_pin.Problem.from_system(system, goal=np.zeros(6))
    rollout = Rollout(system, p.basis, p.c0, 60)
    lam = np.random.default_rng(8).normal(size=p.basis.s) * 0.4
    E = rollout.evaluate(lam, metric=True, sensitivities=True)
    h = 1e-6
    num = np.column_stack([(rollout.K(lam + h * e) - rollout.K(lam - h * e)) / (2 * h)
                           for e in np.eye(p.basis.s)])
    np.testing.assert_allclose(E.J, num, atol=1e-6 * np.abs(num).max())
    assert np.abs(E.c_T[2:5]).max() > 0.5   # it turned
    # Ξ_N in the tangent space: C(q_T) Ξ_N is J
    np.testing.assert_allclose(system.output_jacobian(system.robot.q_from_coordinates(E.c_T))
                               @ E.Xi[-1], E.J, atol=1e-12)
    # the metric: F = Gᵀ M G at the nodes (v-based, not ċ-based), R positive definite
    assert np.linalg.eigvalsh(E.R)[0] > 0


def test_rk4_converges_to_the_accurate_integration(system):
    p = dcji_pin.Problem.from_system(system, goal=np.zeros(6))
    lam = np.random.default_rng(9).normal(size=p.basis.s) * 0.4
    motion = integrate(system, p.basis, p.c0, lam, rtol=1e-12, atol=1e-12)
    errors = [np.abs(Rollout(system, p.basis, p.c0, n).K(lam) - motion.y_T).max()
              for n in (50, 100, 200)]
    assert errors[2] < 1e-6 and errors[0] / errors[1] > 12 and errors[1] / errors[2] > 12
    # the accurate motion's own rotation: the body frame's R(T) equals exp₃ of its rx, ry, rz
    q_T = system.robot.q_from_coordinates(motion.c_T)
    np.testing.assert_allclose(pin.Quaternion(q_T[2:6]).toRotationMatrix(),
                               pin.exp3(motion.c_T[2:5]), atol=1e-12)


def test_a_plan_on_the_spherical_root(system):
    lam0 = np.zeros(15)
    lam0[[1, 7, 10]] = 0.3      # the centre on a circle (sin, cos), the arm at a constant speed
    p0 = dcji_pin.Problem.from_system(system, goal=np.zeros(6), lam0=lam0)
    y0 = Rollout(system, p0.basis, p0.c0, 100).K(lam0)
    goal = y0 + np.array([0.05, -0.04, 0.02, 0.1, -0.1, 0.2])
    problem = dcji_pin.Problem.from_system(system, goal=goal, lam0=lam0)
    result = dcji_pin.plan(problem, dcji_pin.PlannerOptions(inverse="dc"))
    assert result.success and result.continuous_error < 1e-6
    motion = integrate(system, problem.basis, problem.c0, result.lam, rtol=1e-12, atol=1e-12)
    assert np.linalg.norm(motion.y_T - goal) < 1e-6


def test_spherical_coordinates_are_not_outputs(folder):
    with pytest.raises(JointNotFound) as info:
        dcji_pin.load(_model(folder, output={"type": "coordinates", "names": ["x", "rz"]},
                             name="bad.toml"))
    assert info.value.key == "output.names[1]" and "rotation vector" in str(info.value)
    with pytest.raises(ModelFileError) as info:
        data_path = _model(folder, name="bad_height.toml")
        text = data_path.read_text().replace('"xy_spherical"', '"planar"')
        data_path.write_text(text)
        dcji_pin.load(data_path)
    assert info.value.key == "robot.root_height"


def test_a_long_roll_recentres_the_rotation_vector():
    """The ball rolled several turns: its rotation vector is re-centred (|φ| ≤ 3π/2 on every
    node) while the rotation moves on continuously; J stays the derivative of K, and RK4
    converges to the accurate integration, which re-centres too."""
    from dcji_pin.robot.chart import RECENTRE

    ball = dcji_pin.load("rolling_ball")
    p = dcji_pin.Problem.from_system(ball)
    lam = np.random.default_rng(0).normal(size=p.basis.s)
    rollout = Rollout(ball, p.basis, p.c0, 400)
    E = rollout.evaluate(lam, metric=False, trajectory=True)
    phi = E.trajectory.c[:, 2:]
    norms = np.linalg.norm(phi, axis=1)
    assert norms.max() <= RECENTRE + 0.2 and np.any(np.abs(np.diff(norms)) > 1.0)  # a jump
    R = [pin.exp3(r) for r in phi]
    steps = [np.linalg.norm(pin.log3(a.T @ b)) for a, b in itertools.pairwise(R)]
    assert max(steps) < 0.5  # the rotation has no jump (a bad re-centring would turn it)
    h = 1e-6
    num = np.column_stack([(rollout.K(lam + h * e) - rollout.K(lam - h * e)) / (2 * h)
                           for e in np.eye(p.basis.s)])
    np.testing.assert_allclose(E.J, num, atol=1e-6 * np.abs(num).max())
    motion = integrate(ball, p.basis, p.c0, lam, rtol=1e-12, atol=1e-12)
    assert np.abs(motion.y_T - E.K).max() < 1e-4
    assert np.abs(Rollout(ball, p.basis, p.c0, 800).K(lam) - motion.y_T).max() < 1e-5
    samples = motion.sample(ball, p.basis, np.linspace(0.0, p.basis.T, 51))
    assert np.linalg.norm(samples.c[:, 2:], axis=1).max() <= RECENTRE + 1e-6
