"""Angular-velocity constraint rows (``type = "angular"``) and inputs in world axes.

The robot is a ball of radius ρ on the plane, its orientation an Euler chain (slides x, y,
then continuous joints about z, y, x at the centre), with a ``root = "fixed"`` URDF. Rolling
without slipping (the two ``rolling`` rows) and without spinning about the vertical (one
``angular`` row, ω_z = 0 in world axes) leave m = 5 − 3 = 2 inputs, the centre's velocity
(ẋ, ẏ) in world axes (``axes = "world"``). The plate-ball kinematics, from the geometry
alone: the contact point is at rest, v + ω × (−ρ ẑ) = 0, and ω_z = 0, so

    ω = (−ẏ/ρ, ẋ/ρ, 0)   (world axes),   Ṙ = [ω]× R.

The tests check G(q)u against it, ∂(G u)/∂q against central differences, and a plan's
controls by integrating Ṙ = [ω]×R themselves.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from toml_writer import write_model

import dcji_pin
from dcji_pin.cli import main
from dcji_pin.errors import ModelFileError
from dcji_pin.motion.tape import stage
from dcji_pin.results.folder import load_result

RHO = 0.1

BALL = f"""<robot name="euler_ball">
  <link name="ground"/>
  <joint name="slide_x" type="prismatic">
    <parent link="ground"/><child link="cx"/><origin xyz="0 0 {RHO}"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="1" velocity="1"/>
  </joint>
  <link name="cx"/>
  <joint name="slide_y" type="prismatic">
    <parent link="cx"/><child link="cy"/><axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="1" velocity="1"/>
  </joint>
  <link name="cy"/>
  <joint name="rot_z" type="continuous"><parent link="cy"/><child link="rz"/>
    <axis xyz="0 0 1"/></joint>
  <link name="rz"/>
  <joint name="rot_y" type="continuous"><parent link="rz"/><child link="ry"/>
    <axis xyz="0 1 0"/></joint>
  <link name="ry"/>
  <joint name="rot_x" type="continuous"><parent link="ry"/><child link="ball"/>
    <axis xyz="1 0 0"/></joint>
  <link name="ball">
    <inertial><mass value="1.0"/>
      <inertia ixx="0.004" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><sphere radius="{RHO}"/></geometry></visual>
  </link>
</robot>
"""


def _model(folder, inputs=None, angular=None, name="ball.toml", output=None):
    data = {
        "name": "euler_ball",
        "robot": {"urdf": "ball.urdf", "root": "fixed"},
        "constraints": [{"type": "rolling", "joint": "rot_x", "radius": RHO},
                        angular or {"type": "angular", "frame": "ball", "axis": "z",
                                    "axes": "world"}],
        "inputs": inputs or [{"frame": "ball", "component": "vx", "axes": "world",
                              "name": "xdot"},
                             {"frame": "ball", "component": "vy", "axes": "world",
                              "name": "ydot"}],
        "output": output or {"type": "coordinates", "names": ["slide_x", "slide_y"]},
        "problem": {"goal": [0.3, 0.2], "T": 5.0},
    }
    return write_model(folder, data, name)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("euler_ball")
    (d / "ball.urdf").write_text(BALL)
    _model(d)
    return d


@pytest.fixture(scope="module")
def ball(folder):
    return dcji_pin.load(folder / "ball.toml")


def _configurations(system, n=5, seed=4):
    rng = np.random.default_rng(seed)
    # Euler angles away from the chain's gimbal lock (rot_y = ±π/2)
    for _ in range(n):
        c = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-3, 3), rng.uniform(-1.2, 1.2),
                  rng.uniform(-3, 3)]
        yield system.robot.q_from_coordinates(c)


def _ball_velocity(system, q, v):
    """The ball frame's (v, ω) in world axes at q for the velocity v, (6,)."""
    model, data = system.robot.model, system.robot.data
    pin.computeJointJacobians(model, data, q)
    fid = system.robot.frame_id("ball")
    return pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED) @ v


def test_the_rows_and_inputs_give_the_plate_ball_kinematics(ball):
    assert ball.constraints.labels == ["rolling(rot_x)", "rolling(rot_x)",
                                       "angular(ball.wz, world)"]
    assert ball.m == 2
    rng = np.random.default_rng(0)
    for q in _configurations(ball):
        u = rng.normal(size=2)
        twist = _ball_velocity(ball, q, ball.G(q) @ u)
        np.testing.assert_allclose(twist, [u[0], u[1], 0.0, -u[1] / RHO, u[0] / RHO, 0.0],
                                   atol=1e-12)


@pytest.mark.parametrize("variant", ["world", "local", "angular-inputs"])
def test_the_derivative_of_G_u_is_exact(folder, variant):
    if variant == "world":
        system = dcji_pin.load(folder / "ball.toml")
    elif variant == "local":  # no spin about the ball's own z axis, inputs in its own axes
        system = dcji_pin.load(_model(folder, angular={"type": "angular", "frame": "ball",
                                                       "axis": "z"},
                                      inputs=[{"frame": "ball", "component": "vx"},
                                              {"frame": "ball", "component": "vy"}],
                                      name="local.toml"))
        assert system.constraints.labels[-1] == "angular(ball.wz, local)"
    else:  # the inputs are the world ω_x, ω_y; the row is ω_z of the rot_y joint's frame
        system = dcji_pin.load(_model(folder, angular={"type": "angular", "frame": "rot_y",
                                                       "axis": "z", "axes": "world"},
                                      inputs=[{"frame": "ball", "component": "wx",
                                               "axes": "world"},
                                              {"frame": "ball", "component": "wy",
                                               "axes": "world"}],
                                      name="angular_inputs.toml"))
    robot = system.robot
    rng = np.random.default_rng(1)
    for q in _configurations(system, seed=7):
        u = rng.normal(size=2)
        ev = stage(system, q, u)
        num = robot.central_difference(lambda q_, u=u: system.G(q_) @ u, q)
        np.testing.assert_allclose(ev.dGu, num, atol=1e-7 * (1 + np.abs(num).max()))
        np.testing.assert_allclose(system.A(q) @ ev.v, 0.0, atol=1e-12)
        np.testing.assert_allclose(system.S(q) @ ev.v, u, atol=1e-12)


def _rotation_of(system, q):
    robot = system.robot
    pin.framesForwardKinematics(robot.model, robot.data, q)
    return robot.data.oMf[robot.frame_id("ball")].rotation.copy()


def test_a_plan_agrees_with_the_plate_ball_closed_form(folder, tmp_path, capsys):
    out = tmp_path / "plan"
    assert main(["plan", str(folder / "ball.toml"), "--quiet", "--no-plots", "--out",
                 str(out)]) == 0, capsys.readouterr().err
    result = load_result(out)
    assert result.success
    system, basis, lam = result.problem.system, result.problem.basis, np.asarray(result.lam)

    def u_of(t):
        return (basis.functions(np.atleast_1d(t)) @ lam.reshape(2, -1).T)[0]

    def rhs(t, z):   # (x, y, R) with ẋ = u1, ẏ = u2, Ṙ = [ω]× R, ω = (−ẏ/ρ, ẋ/ρ, 0)
        u = u_of(t)
        R = z[2:].reshape(3, 3)
        return np.r_[u, (pin.skew(np.array([-u[1] / RHO, u[0] / RHO, 0.0])) @ R).ravel()]

    sol = solve_ivp(rhs, (0.0, basis.T), np.r_[0.0, 0.0, np.eye(3).ravel()],
                    method="DOP853", rtol=1e-12, atol=1e-12)
    end = sol.y[:, -1]
    np.testing.assert_allclose(end[:2], [0.3, 0.2], atol=1e-6)
    assert abs(result.continuous_error - np.linalg.norm(end[:2] - [0.3, 0.2])) < 1e-8
    # the CSV's last configuration has the orientation the closed form reached
    q_T = system.robot.q_from_coordinates(result.trajectory.c[-1])
    np.testing.assert_allclose(_rotation_of(system, q_T), end[2:].reshape(3, 3), atol=1e-5)
    capsys.readouterr()
    assert main(["model", str(folder / "ball.toml")]) == 0
    report = capsys.readouterr().out
    assert "angular(ball.wz, world)" in report and "(ball.vx in world axes)" in report


@pytest.mark.parametrize("angular, key", [
    ({"type": "angular", "frame": "ball"}, "constraints[1]"),
    ({"type": "angular", "frame": "ball", "axis": "w"}, "constraints[1].axis"),
    ({"type": "angular", "frame": "ball", "axis": "z", "axes": "body"}, "constraints[1].axes"),
    ({"type": "angular", "frame": "ball", "axis": "z", "radius": 1.0}, "constraints[1]"),
])
def test_bad_angular_rows_name_the_key(folder, angular, key):
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(_model(folder, angular=angular, name="bad.toml"))
    assert info.value.key == key, str(info.value)


def test_an_unknown_frame_and_bad_axes_of_an_input(folder):
    with pytest.raises(dcji_pin.errors.FrameNotFound) as info:
        dcji_pin.load(_model(folder, angular={"type": "angular", "frame": "nowhere",
                                              "axis": "z"}, name="bad.toml"))
    assert info.value.key == "constraints[1].frame"
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(_model(folder, inputs=[{"frame": "ball", "component": "vx",
                                              "axes": "up"},
                                             {"frame": "ball", "component": "vy"}],
                             name="bad.toml"))
    assert info.value.key == "inputs[0].axes"
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(_model(folder, inputs=[{"joint": "rot_x", "axes": "world"},
                                             {"frame": "ball", "component": "vy"}],
                             name="bad.toml"))
    assert info.value.key == "inputs[0]"
