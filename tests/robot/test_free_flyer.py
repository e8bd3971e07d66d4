"""A free-flyer root (``robot.root = "free_flyer"``): a body moving in space under wheel-like rows.

Two robots on Pinocchio's free flyer (nq = 7: position and unit quaternion; nv = 6: the body
twist (v, ω) in the body's axes), with the named coordinates c = (x, y, z, rx, ry, rz):

* a *glider* — a unicycle in space: it cannot slide sideways or up in its own axes and does
  not roll (v_y = v_z = 0, ω_x = 0), inputs its forward speed and its pitch and yaw rates, so
  ṗ = R (u₁, 0, 0), Ṙ = R [(0, u₂, u₃)]×;
* a ball of radius ρ whose centre is free: the contact point at rest in 3D (three rows) and
  no spin about the vertical, inputs the centre's (ẋ, ẏ) in world axes — the plate-ball
  system, ẋ = ρω_y, ẏ = −ρω_x, ż = 0, Ṙ = [ω]×R.

The plans are re-integrated here on SE(3) with rotation matrices (scipy), not through the
code's chart, and their end poses compared with the goal by scipy's ``Rotation``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation
from toml_writer import write_model

import dcji_pin
from dcji_pin.cli import main
from dcji_pin.errors import ProblemError, UnsupportedJoint
from dcji_pin.motion.kernel import compiled_system
from dcji_pin.motion.rollout import Rollout
from dcji_pin.motion.tape import stage
from dcji_pin.results.folder import load_result

RHO = 0.1


def _one_link(robot: str, link: str, mass: float, inertia, geometry: str) -> str:
    """A URDF of one link (its inertia diagonal, its visual ``geometry``)."""
    ixx, iyy, izz = inertia
    return (f'<robot name="{robot}">\n  <link name="{link}">\n'
            f'    <inertial><mass value="{mass}"/>\n'
            f'      <inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/>'
            f'</inertial>\n    <visual><geometry>{geometry}</geometry></visual>\n'
            f'  </link>\n</robot>\n')


BODY = _one_link("glider", "body", 2.0, (0.02, 0.05, 0.06), '<box size="0.3 0.1 0.05"/>')
BALL = _one_link("ball", "ball", 1.0, (0.004,) * 3, f'<sphere radius="{RHO}"/>')

FLOATING = """<robot name="floating">
  <link name="world"/>
  <joint name="float" type="floating"><parent link="world"/><child link="body"/></joint>
""" + BODY.split("\n", 1)[1]

GLIDER_GOAL = [1.0, 0.5, 0.3, 0.2, -0.3, 0.8]
BALL_GOAL = [0.3, 0.2, 0.0, 0.0, 0.0]


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def glider_data(urdf="body.urdf"):
    frame = {"frame": "body"}
    return {
        "name": "glider",
        "robot": {"urdf": urdf, "root": "free_flyer"},
        "constraints": [{"type": "no_slip", **frame, "axis": "y"},
                        {"type": "no_slip", **frame, "axis": "z"},
                        {"type": "angular", **frame, "axis": "x"}],
        "inputs": [{**frame, "component": "vx", "name": "speed"},
                   {**frame, "component": "wy", "name": "pitch_rate"},
                   {**frame, "component": "wz", "name": "yaw_rate"}],
        "output": {"type": "frame_placement", "frame": "body"},
        "problem": {"goal": GLIDER_GOAL, "T": 4.0,
                    "basis": {"family": "trig", "harmonics": 2, "normalized": True},
                    "lam0": [0.5, 0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0.1, 0, 0]},
    }


def ball_data():
    return {
        "name": "free_ball",
        "robot": {"urdf": "ball.urdf", "root": "free_flyer"},
        "constraints": [{"type": "rolling", "joint": "base_free_flyer", "radius": RHO},
                        {"type": "angular", "frame": "ball", "axis": "z", "axes": "world"}],
        "inputs": [{"frame": "ball", "component": "vx", "axes": "world", "name": "xdot"},
                   {"frame": "ball", "component": "vy", "axes": "world", "name": "ydot"}],
        "output": {"type": "frame_placement", "frame": "ball", "position": ["x", "y"]},
        "problem": {"goal": BALL_GOAL, "T": 5.0, "q0": {"z": RHO},
                    "lam0": [0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0]},
    }


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("free_flyer")
    for name, text in (("body.urdf", BODY), ("ball.urdf", BALL), ("floating.urdf", FLOATING)):
        (d / name).write_text(text)
    write_model(d, glider_data(), "glider.toml")
    write_model(d, ball_data(), "ball.toml")
    return d


@pytest.fixture(scope="module")
def glider(folder):
    return dcji_pin.load(folder / "glider.toml")


def test_the_coordinates_and_q(glider):
    robot = glider.robot
    assert robot.coordinate_names == ["x", "y", "z", "rx", "ry", "rz"]
    assert (glider.nq, glider.nv, glider.l, glider.m, glider.r) == (7, 6, 3, 3, 6)
    assert robot.model.joints[1].shortname() == "JointModelFreeFlyer"
    rng = np.random.default_rng(0)
    for _ in range(5):
        c = np.r_[rng.uniform(-2, 2, 3), rng.uniform(-2.5, 2.5, 3)]
        q = robot.q_from_coordinates(c)
        # q = (position, quaternion (x, y, z, w)): the position is (x, y, z) itself
        np.testing.assert_array_equal(q[:3], c[:3])
        quat = Rotation.from_rotvec(c[3:]).as_quat()
        assert min(np.abs(q[3:] - quat).max(), np.abs(q[3:] + quat).max()) < 1e-14
        # back: the position, and the principal rotation vector (|φ| ≤ π) of the same R
        back = robot.coordinates_from_q(q)
        np.testing.assert_allclose(back[:3], c[:3], atol=1e-15)
        np.testing.assert_allclose(Rotation.from_rotvec(back[3:]).as_matrix(),
                                   Rotation.from_rotvec(c[3:]).as_matrix(), atol=1e-12)
        if np.linalg.norm(c[3:]) < np.pi:
            np.testing.assert_allclose(back, c, atol=1e-12)
        pin.framesForwardKinematics(robot.model, robot.data, q)
        M = robot.data.oMf[robot.frame_id("body")]
        np.testing.assert_allclose(M.translation, c[:3], atol=1e-14)
        np.testing.assert_allclose(M.rotation, Rotation.from_rotvec(c[3:]).as_matrix(),
                                   atol=1e-14)


def test_the_input_matrix_and_its_derivative(glider):
    robot = glider.robot
    rng = np.random.default_rng(1)
    fid = robot.frame_id("body")
    for _ in range(4):
        q = robot.q_from_coordinates(np.r_[rng.uniform(-1, 1, 3), rng.uniform(-2.5, 2.5, 3)])
        u = rng.normal(size=3)
        pin.computeJointJacobians(robot.model, robot.data, q)
        twist = pin.getFrameJacobian(robot.model, robot.data, fid, pin.LOCAL) @ glider.G(q) @ u
        np.testing.assert_allclose(twist, [u[0], 0, 0, 0, u[1], u[2]], atol=1e-12)
        ev = stage(glider, q, u)
        num = robot.central_difference(lambda q_, u=u: glider.G(q_) @ u, q)
        np.testing.assert_allclose(ev.dGu, num, atol=1e-7 * (1 + np.abs(num).max()))


def test_the_chart(glider):
    chart = glider.robot.chart
    assert chart.blocks == (3,) and chart.free == ((0, 0),)
    rng = np.random.default_rng(2)
    C, V = rng.uniform(-2, 2, (3, 6)), rng.normal(size=(3, 6))
    np.testing.assert_allclose(chart.T(C) @ chart.Jr(C), np.broadcast_to(np.eye(6), (3, 6, 6)),
                               atol=1e-12)
    D = chart.rate_derivative(C, V)
    h = 1e-6
    for i in range(3):
        num = np.column_stack([(chart.rate(C[i] + h * e, V[i]) - chart.rate(C[i] - h * e, V[i]))
                               / (2 * h) for e in np.eye(6)])
        np.testing.assert_allclose(D[i], num, atol=1e-8)
        # T(c) v = ċ: a step along ċ moves q as integrate(q, v) does, to first order
        q = glider.robot.q_from_coordinates(C[i])
        q_step = glider.robot.q_from_coordinates(C[i] + h * chart.rate(C[i], V[i]))
        np.testing.assert_allclose(pin.difference(glider.robot.model, q, q_step) / h, V[i],
                                   atol=1e-5)


def test_the_rollout_jacobian(glider):
    p = dcji_pin.Problem.from_system(glider)
    ro = Rollout(glider, p.basis, p.c0, steps=60)
    lam = p.lam0 + 0.05 * np.random.default_rng(3).normal(size=p.basis.s)
    E = ro.evaluate(lam)
    h = 1e-6
    num = np.column_stack([(ro.K(lam + h * e) - ro.K(lam - h * e)) / (2 * h)
                           for e in np.eye(p.basis.s)])
    np.testing.assert_allclose(E.J, num, atol=1e-6 * (1 + np.abs(num).max()))


def test_the_kernel_falls_back_with_its_reason(glider):
    with pytest.raises(ProblemError, match="JointModelFreeFlyer"):
        compiled_system(glider, "compiled")


def _se3_end(result, body_twist):
    """(p, R) at T and the dense solution of ṗ = R v, Ṙ = R [ω]× with (v, ω) = body_twist(u)."""
    basis, lam = result.problem.basis, np.asarray(result.lam)
    m = result.problem.system.m
    c0 = result.problem.c0

    def rhs(t, z):
        u = (basis.functions(np.atleast_1d(t)) @ lam.reshape(m, -1).T)[0]
        v, w = body_twist(u)
        R = z[3:].reshape(3, 3)
        return np.r_[R @ v, (R @ _skew(w)).ravel()]

    z0 = np.r_[c0[:3], Rotation.from_rotvec(c0[3:]).as_matrix().ravel()]
    return solve_ivp(rhs, (0.0, basis.T), z0, method="DOP853", rtol=1e-12, atol=1e-13,
                     dense_output=True)


@pytest.mark.parametrize("inverse", ["dc", "mp"])
def test_the_glider_plans_and_ends_at_its_goal(folder, tmp_path, inverse):
    out = tmp_path / "plan"
    assert main(["plan", str(folder / "glider.toml"), "--quiet", "--no-plots", "--inverse",
                 inverse, "--out", str(out)]) == 0
    result = load_result(out)
    assert result.success and result.continuous_error <= 1e-6
    sol = _se3_end(result, lambda u: (np.array([u[0], 0.0, 0.0]), np.array([0.0, u[1], u[2]])))
    p_T, R_T = sol.y[:3, -1], sol.y[3:, -1].reshape(3, 3)
    goal = np.asarray(GLIDER_GOAL)
    R_d = Rotation.from_rotvec(goal[3:]).as_matrix()
    e = np.r_[p_T - goal[:3], Rotation.from_matrix(R_d.T @ R_T).as_rotvec()]
    assert np.linalg.norm(e) < 1e-6
    assert abs(result.continuous_error - np.linalg.norm(e)) \
        <= 1e-4 * result.continuous_error + 1e-12
    traj = result.trajectory   # the CSV path on SE(3), against the re-integration
    ref = sol.sol(traj.t)
    np.testing.assert_allclose(traj.c[:, :3], ref[:3].T, atol=1e-8)
    for row, z in zip(traj.c[::10], ref.T[::10], strict=True):
        np.testing.assert_allclose(Rotation.from_rotvec(row[3:]).as_matrix(),
                                   z[3:].reshape(3, 3), atol=1e-8)


def test_the_free_ball_is_the_plate_ball_system(folder):
    ball = dcji_pin.load(folder / "ball.toml")
    assert (ball.nq, ball.nv, ball.l, ball.m, ball.r) == (7, 6, 4, 2, 5)
    assert ball.constraints.labels[:3] == ["rolling(base_free_flyer)"] * 3
    result = dcji_pin.plan(dcji_pin.Problem.from_system(ball),
                           dcji_pin.PlannerOptions(inverse="dc"))
    assert result.success and result.continuous_error <= 1e-6

    basis, lam = result.problem.basis, np.asarray(result.lam)

    def rhs(t, z):
        u = (basis.functions(np.atleast_1d(t)) @ lam.reshape(2, -1).T)[0]
        omega = np.array([-u[1] / RHO, u[0] / RHO, 0.0])
        return np.r_[u, 0.0, (_skew(omega) @ z[3:].reshape(3, 3)).ravel()]

    sol = solve_ivp(rhs, (0.0, basis.T), np.r_[0.0, 0.0, RHO, np.eye(3).ravel()],
                    method="DOP853", rtol=1e-12, atol=1e-13)
    end = sol.y[:, -1]
    R_T = end[3:].reshape(3, 3)
    e = np.r_[end[:2] - BALL_GOAL[:2], Rotation.from_matrix(R_T).as_rotvec()]
    assert np.linalg.norm(e) < 1e-6
    np.testing.assert_allclose(result.trajectory.c[:, 2], RHO, atol=1e-12)   # z stays ρ
    assert abs(result.continuous_error - np.linalg.norm(e)) \
        <= 1e-4 * result.continuous_error + 1e-12


def test_a_urdf_floating_root_joint(folder):
    data = glider_data("floating.urdf")
    system = dcji_pin.load(write_model(folder, data, "floating.toml"))
    assert system.robot.coordinate_names == ["x", "y", "z", "rx", "ry", "rz"]
    assert system.robot.model.names[1] == "float" and system.robot.root_joint == "float"
    data["robot"]["root"] = "planar"
    with pytest.raises(UnsupportedJoint, match="free_flyer"):
        dcji_pin.load(write_model(folder, data, "floating_planar.toml"))


def test_model_and_view(folder, tmp_path, capsys):
    assert main(["model", str(folder / "glider.toml")]) == 0
    report = capsys.readouterr().out
    assert "base        free_flyer (joint base_free_flyer added" in report
    assert "x, y, z, rx, ry, rz" in report
    out = tmp_path / "plan"
    assert main(["plan", str(folder / "glider.toml"), "--quiet", "--no-plots",
                 "--out", str(out)]) == 0
    page = tmp_path / "glider.html"
    assert main(["view", str(out), "--html", str(page), "--fps", "10"]) == 0
    assert "MeshCat.Viewer" in page.read_text()
