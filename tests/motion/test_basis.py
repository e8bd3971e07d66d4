"""Control bases P(t): orthonormality, layout, and the invariance of the DCJI to scaling."""

import numpy as np
import pytest
from scipy.integrate import quad

from dcji_pin.errors import ProblemError
from dcji_pin.motion.basis import LegendreBasis, TrigBasis


def gram(basis):
    """∫ f fᵀ dt on [0, T] by adaptive quadrature, (k, k)."""
    k = basis.k
    G = np.zeros((k, k))
    for i in range(k):
        for j in range(k):
            G[i, j] = quad(lambda t: basis.functions(t)[i] * basis.functions(t)[j], 0, basis.T,
                           limit=200)[0]
    return G


@pytest.mark.parametrize("basis", [TrigBasis(2.0, 3, 2), TrigBasis(0.7, 1, 4),
                                   LegendreBasis(2.0, 2, 5), LegendreBasis(3.0, 1, 0)])
def test_normalized_bases_are_orthonormal(basis):
    np.testing.assert_allclose(gram(basis), np.eye(basis.k), atol=1e-10)


def test_raw_trig_basis_is_orthogonal_but_not_normal():
    b = TrigBasis(2.0, 1, 2, normalized=False)
    G = gram(b)
    np.testing.assert_allclose(G, np.diag([2.0, 1.0, 1.0, 1.0, 1.0]), atol=1e-10)
    np.testing.assert_allclose(b.functions(0.3), [1, np.sin(np.pi * 0.3), np.cos(np.pi * 0.3),
                                                  np.sin(2 * np.pi * 0.3),
                                                  np.cos(2 * np.pi * 0.3)])


def test_paper_dimension_and_block_layout():
    b = TrigBasis(2.0, 3, 2)
    assert b.s == 15
    P = b.P(0.37)
    assert P.shape == (3, 15)
    lam = np.arange(15.0)
    np.testing.assert_allclose(P @ lam, b.u(lam, 0.37))
    # block diagonal: input i only sees λ_i
    for i in range(3):
        mask = np.zeros(15, bool)
        mask[5 * i:5 * i + 5] = True
        assert np.all(P[i, ~mask] == 0)
    ts = np.linspace(0, 2, 7)
    np.testing.assert_allclose(b.u(lam, ts), np.array([b.P(t) @ lam for t in ts]))


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_horizon(bad):
    with pytest.raises(ProblemError) as info:
        TrigBasis(bad, 3, 2)
    assert info.value.field == "T"


def test_negative_harmonics():
    with pytest.raises(ProblemError):
        TrigBasis(2.0, 3, -1)


@pytest.mark.parametrize("harmonics", [0, 1, 3])
def test_trig_functions_of_one_time_equal_those_of_many(harmonics):
    """The one-time path (a float: every call of the continuous integration) gives the
    values of the vectorised one, and the same shape (k,)."""
    b = TrigBasis(1.7, 2, harmonics, normalized=False)
    t = np.linspace(0.0, 1.7, 57)
    many = b.functions(t)
    for ti, row in zip(t, many, strict=True):
        one = b.functions(float(ti))
        assert one.shape == (b.k,)
        np.testing.assert_allclose(one, row, rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.functions(np.float64(0.3)), b.functions(np.array([0.3]))[0],
                               rtol=0, atol=1e-15)
