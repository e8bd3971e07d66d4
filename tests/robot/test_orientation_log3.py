"""The goal error of an orientation output is log₃(R_dᵀ R) for every goal.

A problem measures a ``frame_orientation`` / ``frame_placement`` output on the chart centred
at its goal, y = y_d + log₃(R_dᵀ R_f(q)) with R_d = R_ref exp₃(y_d), so that y − y_d is the
geodesic error. Checked here against scipy's ``Rotation`` (not Pinocchio's log), its Jacobian
against central differences through ``pin.integrate``, on a revolute chain (the Euler-angle
ball of ``test_angular_rows.py``) and on a spherical joint (the shipped rolling ball); and a
ball plan to an orientation 150° from the reference about a tilted axis, re-integrated by the
plate-ball kinematics (ẋ = ρω_y, ẏ = −ρω_x, Ṙ = [ω]×R, ω = (−ẏ/ρ, ẋ/ρ, 0)).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation
from test_angular_rows import BALL, _model

import dcji_pin
from dcji_pin.cli import main
from dcji_pin.results.folder import load_result

RHO = 0.1
AXIS = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
FAR = np.deg2rad(150.0) * AXIS          # 150° about a tilted axis
REFERENCE = [0.3, -0.2, 0.5]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("orientation_log3")
    (d / "ball.urdf").write_text(BALL)
    return d


def _frame_rotation(robot, frame, q):
    import pinocchio as pin

    pin.framesForwardKinematics(robot.model, robot.data, q)
    return np.array(robot.data.oMf[robot.frame_id(frame)].rotation)


def _check_centred(system, frame, n_pos, reference, goal, rng, sample):
    problem = dcji_pin.Problem.from_system(system, goal=goal, T=1.0)
    centred = problem.system
    assert centred is not system and centred.robot is system.robot
    R_d = (Rotation.from_rotvec(reference) * Rotation.from_rotvec(goal[n_pos:])).as_matrix()
    robot = system.robot
    for _ in range(4):
        q = robot.q_from_coordinates(sample(rng))
        R = _frame_rotation(robot, frame, q)
        e = centred.output(q) - np.asarray(goal)
        # the error is the rotation vector of R_dᵀ R (scipy's), and the position difference
        np.testing.assert_allclose(e[n_pos:], Rotation.from_matrix(R_d.T @ R).as_rotvec(),
                                   atol=1e-10)
        np.testing.assert_allclose(e[:n_pos], system.output(q)[:n_pos] - goal[:n_pos],
                                   atol=1e-15)
        C = centred.output_jacobian(q)
        num = robot.central_difference(centred.output, q)
        np.testing.assert_allclose(C, num, atol=1e-7 * (1 + np.abs(num).max()))
    # at the goal's rotation both charts agree: y = y_d
    return centred


@pytest.mark.parametrize("output", [
    {"type": "frame_orientation", "frame": "ball"},
    {"type": "frame_orientation", "frame": "ball", "reference": REFERENCE},
    {"type": "frame_placement", "frame": "ball", "position": ["x", "y"]},
])
def test_revolute_chain(folder, output):
    system = dcji_pin.load(_model(folder, output=output, name="log3.toml"))
    n_pos = len(output.get("position", [])) if output["type"] == "frame_placement" else 0
    goal = np.r_[[0.2, -0.1][:n_pos], FAR]

    def sample(rng):
        return np.r_[rng.uniform(-1, 1, 2), rng.uniform(-3, 3), rng.uniform(-1.2, 1.2),
                     rng.uniform(-3, 3)]

    _check_centred(system, "ball", n_pos, output.get("reference", [0.0, 0.0, 0.0]), goal,
                   np.random.default_rng(3), sample)


def test_spherical_joint(folder):
    system = dcji_pin.load("rolling_ball")
    goal = np.r_[0.2, -0.1, FAR]

    def sample(rng):
        return np.r_[rng.uniform(-1, 1, 2), rng.uniform(-2.5, 2.5, 3)]

    centred = _check_centred(system, "ball", 2, [0.0, 0.0, 0.0], goal,
                             np.random.default_rng(5), sample)
    # R = R_d exactly: y = y_d (the same point on both charts)
    q = system.robot.q_from_coordinates(np.r_[0.2, -0.1, FAR])
    np.testing.assert_allclose(centred.output(q), goal, atol=1e-12)
    np.testing.assert_allclose(system.output(q), goal, atol=1e-12)


def test_a_goal_at_the_reference_keeps_the_output(folder):
    ball = dcji_pin.load("rolling_ball")
    for goal in ([0.3, 0.2, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]):
        assert dcji_pin.Problem.from_system(ball, goal=goal).system is ball
    system = dcji_pin.load(_model(folder, name="ref.toml", output={
        "type": "frame_orientation", "frame": "ball", "reference": REFERENCE}))
    assert dcji_pin.Problem.from_system(system, goal=[0.0, 0.0, 0.0], T=1.0).system is system
    # a centred problem's system, re-centred at the reference goal, is the uncentred output
    p = dcji_pin.Problem.from_system(system, goal=FAR, T=1.0)
    q = system.robot.q_from_coordinates(np.r_[0.1, 0.2, 0.3, 0.4, 0.5])
    back = p.system.centred_on(np.zeros(3))
    assert back.output_map.centre is None
    np.testing.assert_array_equal(back.output(q), system.output(q))
    # the same goal again: the same centred system (the kernel's cache keeps one)
    assert dcji_pin.Problem.from_system(system, goal=FAR, T=1.0).system is p.system


def _plate_ball(result):
    """(x, y, R) at T and the dense solution, from the saved λ by the plate-ball kinematics."""
    basis, lam = result.problem.basis, np.asarray(result.lam)

    def rhs(t, z):
        u = (basis.functions(np.atleast_1d(t)) @ lam.reshape(2, -1).T)[0]
        omega = np.array([-u[1] / RHO, u[0] / RHO, 0.0])
        W = np.array([[0.0, -omega[2], omega[1]], [omega[2], 0.0, -omega[0]],
                      [-omega[1], omega[0], 0.0]])
        return np.r_[u, (W @ z[2:].reshape(3, 3)).ravel()]

    return solve_ivp(rhs, (0.0, basis.T), np.r_[0.0, 0.0, np.eye(3).ravel()],
                     method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True)


@pytest.mark.parametrize("inverse", ["dc", "mp"])
def test_a_ball_plan_to_a_far_orientation(tmp_path, inverse):
    goal = np.r_[0.2, -0.1, FAR]
    out = tmp_path / "plan"
    args = ["plan", "rolling_ball", "--quiet", "--no-plots", "--inverse", inverse, "--out",
            str(out), "--goal", *[repr(float(g)) for g in goal]]
    assert main(args) == 0
    result = load_result(out)
    assert result.success
    sol = _plate_ball(result)
    end = sol.y[:, -1]
    R_T = end[2:].reshape(3, 3)
    R_d = Rotation.from_rotvec(FAR).as_matrix()
    e_rot = Rotation.from_matrix(R_d.T @ R_T).as_rotvec()
    e = np.r_[end[:2] - goal[:2], e_rot]
    assert np.linalg.norm(e) < 1e-6
    # the reported continuous error is ‖(x − x_d, y − y_d, log₃(R_dᵀ R))‖, to four digits
    assert abs(result.continuous_error - np.linalg.norm(e)) \
        <= 1e-4 * result.continuous_error + 1e-12
    assert Rotation.from_matrix(R_T).magnitude() > np.deg2rad(149.9)   # it did turn
    # the CSV path against the closed form
    traj = result.trajectory
    ref = sol.sol(traj.t)
    np.testing.assert_allclose(traj.c[:, :2], ref[:2].T, rtol=0, atol=1e-9)
    for row, z in zip(traj.c[::10], ref.T[::10], strict=True):
        np.testing.assert_allclose(Rotation.from_rotvec(row[2:]).as_matrix(),
                                   z[2:].reshape(3, 3), atol=1e-8)
