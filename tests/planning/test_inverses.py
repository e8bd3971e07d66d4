"""Jacobian inverses: right inverses, eq. 37, singularities, damping."""

import numpy as np
import pytest

from dcji_pin.errors import ProblemError, SingularMatrixError
from dcji_pin.planning.inverses import Damped, DynamicallyConsistent, MoorePenrose, make_inverse


def random_case(seed, r=3, s=15):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(r, s))
    A = rng.normal(size=(s, s))
    R = A @ A.T + 0.1 * np.eye(s)
    return J, R


@pytest.mark.parametrize("seed", range(5))
def test_right_inverses(seed):
    J, R = random_case(seed)
    for inv in (MoorePenrose(), DynamicallyConsistent()):
        np.testing.assert_allclose(J @ inv(J, R), np.eye(3), atol=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_dc_consistency_condition_eq37(seed):
    J, R = random_case(seed)
    Js = DynamicallyConsistent()(J, R)
    s = J.shape[1]
    lhs = J @ np.linalg.solve(R, np.eye(s) - J.T @ Js.T)
    assert np.abs(lhs).max() < 1e-10
    # the Moore–Penrose inverse is not dynamically consistent for a non-identity metric
    Jmp = MoorePenrose()(J, R)
    assert np.abs(J @ np.linalg.solve(R, np.eye(s) - J.T @ Jmp.T)).max() > 1e-3


def test_dc_minimises_the_R_norm():
    J, R = random_case(7)
    w = np.array([0.3, -0.2, 0.5])
    x = DynamicallyConsistent()(J, R) @ w
    rng = np.random.default_rng(0)
    N = np.linalg.svd(J)[2][3:].T  # null space of J, (s, s - r)
    for _ in range(20):
        y = x + N @ rng.normal(size=N.shape[1]) * 0.1
        assert y @ R @ y >= x @ R @ x - 1e-12


def test_singular_jacobian_reported_by_both_mobility_matrices():
    J, R = random_case(1)
    J[2] = J[0] + J[1]  # rank 2 by construction
    for inv in (MoorePenrose(), DynamicallyConsistent()):
        # rounding decides whether LU still factors the singular mobility matrix (it does
        # on some CPUs' BLAS, not on others): either way σ_min says it is singular
        try:
            res = inv.inverse(J, R)
        except SingularMatrixError as exc:
            res = exc
        assert res.sigma_min <= 1e-10 * res.sigma_max


def test_damped_inverse_is_bounded_and_tends_to_dc():
    J, R = random_case(2)
    J[2] = J[0]
    res = Damped(1e-2).inverse(J, R)
    assert np.all(np.isfinite(res.Jsharp)) and np.abs(res.Jsharp).max() < 1e4
    J2, R2 = random_case(3)
    np.testing.assert_allclose(Damped(1e-7)(J2, R2), DynamicallyConsistent()(J2, R2), atol=1e-8)


def test_make_inverse():
    assert isinstance(make_inverse("DC"), DynamicallyConsistent)
    assert isinstance(make_inverse("mp"), MoorePenrose)
    assert isinstance(make_inverse("damped"), Damped)
    with pytest.raises(ProblemError):
        make_inverse("pinv")
