"""The rollout: K, the exact discrete Jacobian J, the metric R, mobility matrices."""

import numpy as np
import pytest

import dcji_pin
from dcji_pin.motion.basis import LegendreBasis, TrigBasis
from dcji_pin.motion.rollout import Rollout


@pytest.fixture(scope="module", params=["trident_snake_body", "trident_snake_joint",
                                        "diff_drive"])
def rollout(request):
    system = dcji_pin.load(request.param)
    basis = TrigBasis(2.0, system.m, 2)
    return Rollout(system, basis, system.c0(), steps=40)


def test_J_is_the_exact_derivative_of_the_discrete_K(rollout):
    rng = np.random.default_rng(3)
    lam = 0.3 * rng.normal(size=rollout.s)
    E = rollout.evaluate(lam)
    h = 1e-6
    J_fd = np.column_stack([(rollout.K(lam + h * e) - rollout.K(lam - h * e)) / (2 * h)
                            for e in np.eye(rollout.s)])
    assert np.abs(J_fd - E.J).max() <= 1e-7 * np.abs(E.J).max()


def test_R_is_the_integral_of_PtFP(rollout):
    rng = np.random.default_rng(4)
    lam = 0.3 * rng.normal(size=rollout.s)
    E = rollout.evaluate(lam, trajectory=True)
    sysm, basis, traj = rollout.system, rollout.basis, E.trajectory
    # independent trapezoid on the same nodes, from F(q(t)) of the public API
    vals = np.array([basis.P(t).T @ sysm.F(sysm.robot.q_from_coordinates(c)) @ basis.P(t)
                     for t, c in zip(traj.t, traj.c)])
    R_trap = np.trapezoid(vals, traj.t, axis=0)
    assert np.abs(E.R - R_trap).max() <= 2e-3 * np.abs(E.R).max()  # Simpson vs trapezoid
    assert np.all(np.linalg.eigvalsh(E.R) > 0)
    np.testing.assert_allclose(E.R, E.R.T)


def test_trajectory_matches_K(rollout):
    lam = np.linspace(-0.2, 0.3, rollout.s)
    E = rollout.evaluate(lam, trajectory=True)
    q_T = rollout.system.robot.q_from_coordinates(E.trajectory.c[-1])
    np.testing.assert_allclose(rollout.system.output(q_T), E.K, atol=1e-14)
    np.testing.assert_allclose(E.trajectory.u, rollout.basis.u(lam, E.trajectory.t))


def test_rk4_converges_at_fourth_order():
    system = dcji_pin.load("trident_snake_body")
    basis = TrigBasis(2.0, 3, 2)
    lam = np.linspace(-1, 1, 15)
    K = {n: Rollout(system, basis, np.zeros(6), n).K(lam) for n in (25, 50, 800)}
    e25, e50 = np.abs(K[25] - K[800]).max(), np.abs(K[50] - K[800]).max()
    assert 10 < e25 / e50 < 24  # 2^4 = 16


def test_mobility_matrices_and_legendre_basis():
    system = dcji_pin.load("trident_snake_body")
    ro = Rollout(system, LegendreBasis(2.0, 3, 3), np.zeros(6), 30)
    E = ro.evaluate(np.full(ro.s, 0.1))
    np.testing.assert_allclose(E.mobility, E.J @ E.J.T)
    np.testing.assert_allclose(E.mobility_dc, E.J @ np.linalg.inv(E.R) @ E.J.T, rtol=1e-10)
