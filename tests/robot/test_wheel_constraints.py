"""Constraints from Python (constraints.PfaffianRows) on a System built without a model file.

A sled (one rigid body on the planar base) with a knife edge at an arbitrary point p = (a, b)
of the body, blade at angle α to the body's x axis: the point cannot move across the blade.
Its closed form, written here from the geometry alone: with the body velocity (v, v_y) and
yaw rate ω, the point moves at (v − ω b, v_y + ω a) in the body frame, so
v_y = tan α (v − ω b) − ω a, and ẋ = v cos θ − v_y sin θ, ẏ = v sin θ + v_y cos θ, θ̇ = ω.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dcji_pin
from dcji_pin.errors import DerivativeMismatch
from dcji_pin.motion.tape import stage
from dcji_pin.robot.model import load_robot
from dcji_pin.robot.system import Output, System
from dcji_pin.robot.wheel_constraints import Constraints, PfaffianRows
from dcji_pin.spec import InputSpec, OutputSpec

A_, B_, ALPHA = 0.3, 0.1, 0.4  # the knife's point (a, b) [m] in the body frame, blade angle [rad]

SLED = """<robot name="sled">
  <link name="base_link">
    <inertial><mass value="4.0"/>
      <inertia ixx="0.05" iyy="0.08" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.4 0.25 0.05"/></geometry></visual>
  </link>
</robot>
"""


class KnifeEdge(PfaffianRows):
    """n(θ)·ṗ = 0: the knife's point p = (a, b) of the body does not move across its blade.

    n = (−sin φ, cos φ), φ = θ + α; ṗ = (ẋ, ẏ) + θ̇ ẑ × R(θ)(a, b), so the row is
    (−sin φ, cos φ, a cos α + b sin α), and ∂(A v)/∂θ = −cos φ ẋ − sin φ ẏ.
    """

    n = 1
    labels = ("knife_edge",)

    def __init__(self, robot, a: float, b: float, alpha: float, wrong: bool = False):
        self.i = robot.base_v_indices
        self.iq = int(robot.base_q_indices[2])
        self.nv, self.a, self.b, self.alpha, self.wrong = robot.nv, a, b, alpha, wrong

    def A(self, q):
        phi = q[self.iq] + self.alpha
        row = np.zeros((1, self.nv))
        row[0, self.i] = (-np.sin(phi), np.cos(phi),
                          self.a * np.cos(self.alpha) + self.b * np.sin(self.alpha))
        return row

    def dAv(self, q, v):
        phi = q[self.iq] + self.alpha
        d = np.zeros((1, self.nv))
        sign = -1.0 if self.wrong else 1.0
        d[0, self.i[2]] = sign * (-np.cos(phi) * v[self.i[0]] - np.sin(phi) * v[self.i[1]])
        return d


@pytest.fixture(scope="module")
def sled(tmp_path_factory):
    path = tmp_path_factory.mktemp("sled") / "sled.urdf"
    path.write_text(SLED)
    robot = load_robot(path)
    cons = Constraints(robot, rows=[KnifeEdge(robot, A_, B_, ALPHA)])
    inputs = (InputSpec(frame="base_link", component="vx", name="v"),
              InputSpec(frame="base_link", component="wz", name="omega"))
    return System(robot, cons, inputs, Output(robot, OutputSpec("base_pose")))


def closed_form(c, u):
    """ċ = (ẋ, ẏ, θ̇) of the sled from (v, ω), from the knife's geometry (module docstring)."""
    theta = c[2]
    v, w = u
    vy = np.tan(ALPHA) * (v - w * B_) - w * A_
    return np.array([v * np.cos(theta) - vy * np.sin(theta),
                     v * np.sin(theta) + vy * np.cos(theta), w])


def test_G_and_its_derivative_match_the_closed_form(sled):
    rng = np.random.default_rng(3)
    for _ in range(5):
        c, u = rng.uniform(-2, 2, 3), rng.normal(size=2)
        q = sled.robot.q_from_coordinates(c)
        ev = stage(sled, q, u)
        np.testing.assert_allclose(ev.v, closed_form(c, u), atol=1e-12)
        h = 1e-6
        num = np.column_stack([(closed_form(c + h * e, u) - closed_form(c - h * e, u)) / (2 * h)
                               for e in np.eye(3)])
        np.testing.assert_allclose(ev.dGu, num, atol=1e-8)
        assert abs((sled.A(q) @ ev.v)[0]) < 1e-12


def test_a_wrong_derivative_is_refused_when_registered(sled):
    robot = sled.robot
    with pytest.raises(DerivativeMismatch) as info:
        Constraints(robot, rows=[KnifeEdge(robot, A_, B_, ALPHA, wrong=True)])
    assert "knife_edge" in str(info.value) and info.value.error > info.value.tol


def test_a_plan_keeps_the_knife_edge_along_its_own_integration(sled):
    lam0 = np.r_[0.1, np.zeros(4), 0.1, np.zeros(4)]
    problem = dcji_pin.Problem.from_system(sled, goal=[0.0, 0.5, 0.0], T=5.0, lam0=lam0)
    result = dcji_pin.plan(problem)
    assert result.success and result.final_error < 1e-9
    traj = result.trajectory
    assert list(traj.input_names) == ["v", "omega"]
    basis, lam = problem.basis, np.asarray(result.lam)

    def u_of(t):
        return (basis.functions(np.atleast_1d(t)) @ lam.reshape(2, -1).T)[0]

    np.testing.assert_allclose(u_of(traj.t[7]), traj.u[7], atol=1e-12)
    sol = solve_ivp(lambda t, c: closed_form(c, u_of(t)), (0.0, basis.T), np.zeros(3),
                    method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    np.testing.assert_allclose(sol.y[:, -1], [0.0, 0.5, 0.0], atol=1e-6)
    # the knife's point moves along its blade: its world velocity (by differences of the
    # dense solution) has no component across it, all along the motion
    ts = np.linspace(0.0, basis.T, 201)[1:-1]
    h = 1e-5

    def point(t):
        x, y, th = sol.sol(t)
        return np.array([x + A_ * np.cos(th) - B_ * np.sin(th),
                         y + A_ * np.sin(th) + B_ * np.cos(th)])

    across = []
    for t in ts:
        p_dot = (point(t + h) - point(t - h)) / (2 * h)
        phi = sol.sol(t)[2] + ALPHA
        across.append(-np.sin(phi) * p_dot[0] + np.cos(phi) * p_dot[1])
    assert np.max(np.abs(across)) < 1e-6
    assert np.max(np.abs(np.diff(sol.sol(ts)[0]))) > 0  # it did move
