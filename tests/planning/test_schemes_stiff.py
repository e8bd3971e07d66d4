"""The stiff flow: linearly implicit homotopy steps on R's stiff subspace (TIAGo with the DCJI).

The plan's end point is checked by the tests' own integration (:mod:`independent`); its
distance to the flow's limit against the adaptive DOP853 integration of the flow
(``scheme = "flow"``), which does not use the stiff scheme.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from independent import end_point_error

import dcji_pin
from dcji_pin.errors import ProblemError
from dcji_pin.motion.rollout import Rollout
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.planning.schemes.stiff import STIFF_EIGENVALUE, implicit_solve, stiff_subspace

WRIST = ("arm_5_joint", "arm_6_joint", "arm_7_joint")


@pytest.fixture(scope="module")
def tiago():
    return Problem.from_system(dcji_pin.load("tiago"))


@pytest.fixture(scope="module")
def stiff_plan(tiago):
    return plan(tiago, PlannerOptions(inverse="dc"))


def test_implicit_solve_inverts_i_minus_h_w():
    """The Woodbury form against a dense solve of (I − h B Vᵀ) k = x, for q = 0, 3, 9."""
    rng = np.random.default_rng(7)
    for q in (0, 3, 9):
        V = np.linalg.qr(rng.standard_normal((27, max(q, 1))))[0][:, :q]
        B = 50.0 * rng.standard_normal((27, q))
        x = rng.standard_normal(27)
        for h in (1e-3, 1.0 / 30.0):
            dense = np.linalg.solve(np.eye(27) - h * B @ V.T, x)
            assert implicit_solve(V, B, h, x) == pytest.approx(dense, rel=1e-10, abs=1e-12)


def test_stiff_subspace_spans_the_small_eigenvalues():
    """R = U diag(w) Uᵀ with three w below the threshold: V spans exactly those three."""
    rng = np.random.default_rng(3)
    U = np.linalg.qr(rng.standard_normal((12, 12)))[0]
    w = np.array([1e-6, 3e-6, 2e-4, *np.linspace(0.05, 2.0, 9)])
    V = stiff_subspace(U @ np.diag(w) @ U.T)
    assert V.shape == (12, 3)
    assert V @ V.T == pytest.approx(U[:, :3] @ U[:, :3].T, abs=1e-8)


def test_tiago_stiff_subspace_is_the_wrist(tiago):
    """At λ0 the eigenvalues of R below 1e-3 λ_max belong to the basis functions of arm_5,
    arm_6 and arm_7 (λ is laid out input by input, k functions each): the principal angles
    between V and those 9 coordinates are below 8° (2.9° measured)."""
    s = tiago.system
    E = Rollout(s, tiago.basis, tiago.c0, 100).evaluate(tiago.lam0, jacobian=True, metric=True)
    V = stiff_subspace(E.R)
    k = tiago.basis.s // s.m
    wrist = [i * k + j for i, name in enumerate(s.input_labels) if name in WRIST
             for j in range(k)]
    cosines = np.linalg.svd(V[wrist], compute_uv=False)  # of the principal angles
    assert V.shape[1] == 9 and cosines.min() > 0.99
    w = np.linalg.eigvalsh(E.R)
    assert w[8] < STIFF_EIGENVALUE * w[-1] < w[9]
    assert np.linalg.cond(E.R) > PlannerOptions().stiff_condition


def test_tiago_dc_plan_in_60_rollouts_certified(stiff_plan):
    """The default TIAGo DC plan: the stiff scheme (its block computed when a step failed),
    ≤ 60 rollouts (47 measured), and the returned controls reach the goal on the tests'
    own integration."""
    res = stiff_plan
    assert res.success and res.rollouts <= 60
    (event,) = [ev for ev in res.events if "linearly implicit homotopy" in ev]
    assert int(re.search(r"computed (\d+) times?", event).group(1)) >= 1  # on demand
    assert res.strategy["path"] == "straight"
    assert end_point_error(res) <= 1e-6


def test_tiago_dc_plan_is_near_the_flow_limit(tiago, stiff_plan):
    """The flow's limit by DOP853 (flow_rtol = 1e-5: within 2.4e-7 in λ of flow_rtol =
    1e-10): the stiff plan lies within 0.1 of it in λ (0.032 measured; the explicit
    homotopy's plan lies 0.48 away) and its base path length within 5e-4 relative (2.7e-4
    measured; the explicit homotopy: 1.4e-4)."""
    flow = plan(tiago, PlannerOptions(inverse="dc", scheme="flow", flow_rtol=1e-5,
                                      max_rollouts=5000, max_iterations=5000))
    assert end_point_error(flow) <= 1e-6
    assert np.linalg.norm(stiff_plan.lam - flow.lam) < 0.1
    assert stiff_plan.metrics["length"] == pytest.approx(flow.metrics["length"], rel=5e-4)


def test_the_rule_leaves_well_conditioned_metrics_explicit():
    """The paper's problems have cond R(λ0) ≤ 600: no stiff steps, no event."""
    for name in ("trident_snake_body", "trident_snake_joint"):
        system = dcji_pin.load(name)
        problem = Problem.from_system(system, goal=[0.5, 0.5, np.pi], T=2.0, harmonics=2,
                                      family="trig", normalized=False,
                                      c0=np.zeros(system.nv), lam0="zero")
        E = Rollout(system, problem.basis, problem.c0, 100).evaluate(problem.lam0)
        assert np.linalg.cond(E.R) < PlannerOptions().stiff_condition
        res = plan(problem, PlannerOptions(inverse="dc"))
        assert res.rollouts <= 40
        assert not any("linearly implicit" in ev for ev in res.events)


def test_stiff_condition_inf_is_the_explicit_homotopy(tiago):
    """stiff_condition = inf: the explicit Adams steps, which collapse on this flow
    (Δs ≈ 0.0025: well over 60 rollouts), and still certify."""
    res = plan(tiago, PlannerOptions(inverse="dc", stiff_condition=float("inf")))
    assert res.success and res.rollouts > 100
    assert not any("linearly implicit" in ev for ev in res.events)
    assert min(h.step for h in res.history[1:]) < 0.005
    assert end_point_error(res) <= 1e-6


@pytest.mark.parametrize("bad", [float("nan"), 0.5, -1.0, True, "high"])
def test_stiff_condition_is_validated(bad):
    with pytest.raises(ProblemError) as info:
        PlannerOptions(stiff_condition=bad).validate()
    assert info.value.field == "stiff_condition"
