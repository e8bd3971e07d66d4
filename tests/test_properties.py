"""Property-based tests (hypothesis) of the system, the endogenous map, the inverses and the flow.

Drawn over every shipped model (``models/*.toml``, globbed), named coordinates c near the
model's q0 (q = q(c)), controls u and parameters λ near the model's λ0:

* the system: A(q) G(q) = 0 and S(q) G(q) = I_m; F(q) = Gᵀ M G symmetric positive definite;
  ∂(G(q)u)/∂q and C(q) = ∂k/∂q against central differences in the named coordinates;
* the endogenous map (a Rollout with a few RK4 steps): J(λ) against central differences of
  K(λ); J J# = I for the Moore–Penrose inverse and the DCJI; the DCJI's consistency
  condition (eq. 37) J R⁻¹ (I − Jᵀ J#ᵀ) = 0, which the Moore–Penrose inverse violates;
* random matrices: the same identities, and the singular configurations of J Jᵀ (eq. 15) and
  of D = J R⁻¹ Jᵀ (eqs. 32, 40) coincide (equal rank for every R > 0);
* the flow (eq. 20): Euler steps of size γΔθ give ‖e_i‖ = e0 e^{−γθ_i} to O(γΔθ · γθ_i),
  with the error vector staying on the line of e0.

Every test is bounded (``max_examples``, few rollout steps) and derandomised, so the file runs
in seconds and the same examples run on every machine.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import dcji_pin
from dcji_pin.errors import SingularMatrixError
from dcji_pin.motion.rollout import Rollout
from dcji_pin.motion.tape import stage
from dcji_pin.planning.inverses import Damped, DynamicallyConsistent, MoorePenrose
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.robot.system import System

ROOT = Path(__file__).resolve().parents[1]
MODELS = sorted(p.stem for p in (ROOT / "models").glob("*.toml"))
assert MODELS, f"no model files in {ROOT / 'models'}"

H = 1e-6  # central-difference step in the named coordinates / in λ
ROLLOUT_STEPS = 6  # >= the basis's functions per input of every shipped model (DC needs it)
SETTINGS = {"deadline": None, "derandomize": True,
            "suppress_health_check": [HealthCheck.too_slow]}


@functools.cache
def system(name: str) -> System:
    return dcji_pin.load(name)


@functools.cache
def problem(name: str) -> Problem:
    return Problem.from_system(system(name))


@functools.cache
def rollout(name: str) -> Rollout:
    p = problem(name)
    return Rollout(system(name), p.basis, p.c0, ROLLOUT_STEPS)


def small(n: int, bound: float):
    return arrays(np.float64, n, elements=st.floats(-bound, bound, allow_nan=False,
                                                    allow_infinity=False))


@st.composite
def states(draw, bound: float = 0.4):
    """(name, system, c (nv,), q (nq,), u (m,)): c within ±bound of the model's c0."""
    name = draw(st.sampled_from(MODELS))
    s = system(name)
    c = s.c0() + draw(small(s.nv, bound))
    u = draw(small(s.m, 1.0))
    assume(np.linalg.norm(u) > 1e-3)
    return name, s, c, s.robot.q_from_coordinates(c), u


@st.composite
def lambdas(draw, bound: float = 0.3):
    """(name, λ (s,)): λ within ±bound of the model's λ0."""
    name = draw(st.sampled_from(MODELS))
    p = problem(name)
    return name, p.lam0 + draw(small(p.basis.s, bound))


def central_difference(f, x: np.ndarray, h: float = H) -> np.ndarray:
    cols = []
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.column_stack(cols)


def relative_error(a: np.ndarray, b: np.ndarray, floor: float = 1e-3) -> float:
    return float(np.abs(a - b).max()) / max(float(np.abs(b).max()), floor)


# ---------------------------------------------------------------------------- the system
@settings(max_examples=40, **SETTINGS)
@given(states())
def test_G_spans_ker_A_and_S_G_is_identity(state):
    _, s, _, q, _ = state
    A, S, G = s.A(q), s.S(q), s.G(q)
    scale = max(1.0, float(np.abs(A).max()) * float(np.abs(G).max()))
    assert np.abs(A @ G).max() <= 1e-12 * scale
    assert np.abs(S @ G - np.eye(s.m)).max() <= 1e-12 * max(1.0, float(np.abs(S).max())
                                                            * float(np.abs(G).max()))


@settings(max_examples=40, **SETTINGS)
@given(states())
def test_reduced_inertia_is_symmetric_positive_definite(state):
    _, s, _, q, _ = state
    G, M, F = s.G(q), s.M(q), s.F(q)
    np.testing.assert_array_equal(F, F.T)
    np.testing.assert_allclose(F, G.T @ M @ G, rtol=1e-12, atol=1e-15)
    w = np.linalg.eigvalsh(F)
    assert w[0] > 1e-12 * w[-1] > 0.0


@settings(max_examples=25, **SETTINGS)
@given(states())
def test_dGu_against_central_differences(state):
    _, s, c, q, u = state
    D = stage(s, q, u).dGu
    D_fd = central_difference(lambda cc: s.G(s.robot.q_from_coordinates(cc)) @ u, c)
    assert relative_error(D, D_fd) <= 1e-6


@settings(max_examples=25, **SETTINGS)
@given(states())
def test_output_jacobian_against_central_differences(state):
    _, s, c, q, _ = state
    C = s.output_jacobian(q)
    C_fd = central_difference(lambda cc: s.output(s.robot.q_from_coordinates(cc)), c)
    assert relative_error(C, C_fd) <= 1e-6


# ------------------------------------------------------------------ the endogenous map
@settings(max_examples=10, **SETTINGS)
@given(lambdas())
def test_J_is_the_derivative_of_K(drawn):
    name, lam = drawn
    ro = rollout(name)
    J = ro.evaluate(lam, metric=False).J
    J_fd = central_difference(ro.K, lam)
    assert relative_error(J, J_fd) <= 1e-6


def _condition(A: np.ndarray) -> float:
    w = np.linalg.eigvalsh(0.5 * (A + A.T))
    return float(w[-1] / w[0]) if w[0] > 0 else float("inf")


@settings(max_examples=15, **SETTINGS)
@given(lambdas())
def test_right_inverses_and_dynamic_consistency_on_rollouts(drawn):
    name, lam = drawn
    E = rollout(name).evaluate(lam)
    J, R = E.J, E.R
    r, s = J.shape
    cond = _condition(E.mobility)
    assume(cond < 1e8)  # far enough from a singular λ for the identities to be measurable
    tol = 1e-13 * cond * max(1.0, float(np.abs(J).max()))
    mp = MoorePenrose().inverse(J).Jsharp
    dc = DynamicallyConsistent().inverse(J, R).Jsharp
    assert mp.shape == dc.shape == (s, r)
    assert np.abs(J @ mp - np.eye(r)).max() <= tol
    assert np.abs(J @ dc - np.eye(r)).max() <= tol * _condition(R)
    # eq. 37: J R⁻¹ (I − Jᵀ J#ᵀ) = 0 for the DCJI ...
    JRinv = np.linalg.solve(R, J.T).T  # (r, s)
    scale = float(np.abs(JRinv).max())
    assert np.abs(JRinv @ (np.eye(s) - J.T @ dc.T)).max() <= 1e-9 * scale
    # ... and for any other right inverse X the left side is D (J#_DC − X)ᵀ (D = J R⁻¹ Jᵀ
    # invertible): zero only for X = J#_DC. The Moore–Penrose inverse differs from the DCJI
    # in general (tests/planning/test_inverses.py), though not always: on the trident snake at rest
    # (λ = 0, m = r) both are A⁻¹ on the constant functions.
    D = J @ JRinv.T
    np.testing.assert_allclose(JRinv @ (np.eye(s) - J.T @ mp.T), D @ (dc - mp).T,
                               rtol=0, atol=1e-9 * scale * cond)


@st.composite
def matrices(draw, full_rank: bool = False):
    """(J (r, s), R (s, s) SPD with eigenvalues in [0.1, 10], rank k of J)."""
    r = draw(st.integers(1, 5))
    s = draw(st.integers(r, 12))
    k = r if full_rank else draw(st.integers(0, r))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    J = rng.standard_normal((r, k)) @ rng.standard_normal((k, s)) if k else np.zeros((r, s))
    Q, _ = np.linalg.qr(rng.standard_normal((s, s)))
    R = Q @ np.diag(10.0 ** rng.uniform(-1, 1, s)) @ Q.T
    return J, 0.5 * (R + R.T), k


def _rank(A: np.ndarray) -> int:
    w = np.linalg.eigvalsh(0.5 * (A + A.T))
    return int(np.sum(w > 1e-10 * max(w[-1], 1e-300)))


@settings(max_examples=60, **SETTINGS)
@given(matrices())
def test_singular_configurations_of_JJt_and_D_coincide(drawn):
    """rank J Jᵀ = rank J R⁻¹ Jᵀ = rank J for every R > 0 (paper, after eq. 34)."""
    J, R, k = drawn
    r = J.shape[0]
    D = J @ np.linalg.solve(R, J.T)
    assert _rank(J @ J.T) == _rank(D) == k
    # the inverses see the same: σ_min ≤ 1e-12 σ_max (the planner's default threshold) for
    # both or for neither; an exactly singular matrix may also refuse to be factored
    verdicts = []
    for inverse in (MoorePenrose(), DynamicallyConsistent()):
        try:
            res = inverse.inverse(J, R)
        except SingularMatrixError as exc:
            assert exc.sigma_min <= 1e-12 * max(exc.sigma_max, 1e-300) or exc.sigma_max == 0
            verdicts.append(True)
            continue
        verdicts.append(not res.sigma_min > 1e-12 * res.sigma_max)
        if k == r:
            assert np.abs(J @ res.Jsharp - np.eye(r)).max() <= 1e-8
    assert verdicts == [k < r, k < r]
    # the damped inverse is finite and bounded either way
    for metric in ("mp", "dc"):
        Js = Damped(1e-3, metric).inverse(J, R).Jsharp
        assert np.all(np.isfinite(Js))


@settings(max_examples=40, **SETTINGS)
@given(matrices(full_rank=True))
def test_dynamic_consistency_on_random_matrices(drawn):
    J, R, _ = drawn
    r, s = J.shape
    dc = DynamicallyConsistent().inverse(J, R).Jsharp
    assert np.abs(J @ dc - np.eye(r)).max() <= 1e-8
    JRinv = np.linalg.solve(R, J.T).T
    assert np.abs(JRinv @ (np.eye(s) - J.T @ dc.T)).max() <= 1e-8 * float(np.abs(JRinv).max())


# ---------------------------------------------------------------------------- the flow
@settings(max_examples=4, **SETTINGS)
@given(st.sampled_from(["trident_snake_body", "trident_snake_joint", "diff_drive"]),
       arrays(np.float64, 3, elements=st.floats(-1.0, 1.0)),
       st.sampled_from(["dc", "mp"]))
def test_error_decays_exponentially_along_the_flow(name, direction, inverse):
    """Euler on eq. 20 with γΔθ = a: e_i = e0 e^{−a i} + O(a · a i) (global error of Euler),
    and e_i stays parallel to e0 (the output moves on the straight segment to y_d)."""
    assume(np.linalg.norm(direction) > 0.2)
    s = system(name)
    p = problem(name)
    y0 = rollout(name).K(p.lam0)
    goal = y0 + 0.05 * direction / np.linalg.norm(direction)
    prob = Problem(s, goal, p.basis, p.c0, p.lam0, name)
    deviations = {}
    for a in (0.04, 0.02):
        n = round(0.8 / a)  # to γθ = 0.8
        opts = PlannerOptions(inverse=inverse, scheme="euler", gamma_dtheta=a,
                              steps=ROLLOUT_STEPS, max_iterations=n, tol=1e-300, restarts=0)
        with pytest.raises(dcji_pin.errors.IterationLimit) as info:
            plan(prob, opts)
        history = info.value.result["history"]
        assert len(history) == n + 1
        e0 = history[0].error
        theta = np.array([h.iteration for h in history]) * a
        errors = np.array([h.error for h in history])
        relative = np.abs(errors / (e0 * np.exp(-theta)) - 1.0)
        deviations[a] = relative.max()
        # the error vector: along e0 at the end too
        e_end = rollout(name).K(history[-1].lam) - goal
        e_start = y0 - goal
        cosine = e_end @ e_start / (np.linalg.norm(e_end) * np.linalg.norm(e_start))
        assert cosine > 1.0 - 1e-3
        # Euler's (1 − a)^i against e^{−a i}: a relative gap of a · γθ / 2 at first order
        assert deviations[a] <= 0.75 * a * 0.8 + 5e-3
    # first order: halving γΔθ halves the deviation from e0 e^{−γθ} (not a loose match)
    assert deviations[0.02] < 0.7 * deviations[0.04]
