"""The continuation planner: its three schemes, the flow's limit, records and failures."""

import numpy as np
import pytest

import dcji_pin
from dcji_pin.errors import IterationLimit, ProblemError
from dcji_pin.planning.planner import PlannerOptions, Problem, plan


@pytest.fixture(scope="module")
def problem():
    return Problem.from_system(dcji_pin.load("trident_snake_body"))


@pytest.fixture(scope="module")
def flow(problem):
    return plan(problem, PlannerOptions(scheme="flow", steps=40, tol=1e-10))


def test_homotopy_reaches_the_flow_limit(problem, flow):
    res = plan(problem, PlannerOptions(scheme="homotopy", steps=40, tol=1e-10))
    assert res.success and res.final_error < 1e-10
    assert abs(res.metrics["length"] / flow.metrics["length"] - 1) < 3e-4
    assert res.rollouts < flow.rollouts / 10
    # the trajectory is the continuous motion: it ends within tol_continuous of the goal
    assert np.linalg.norm(res.trajectory.c[-1, :3] - problem.goal) <= 1e-6


def test_small_euler_steps_follow_the_flow_newton_steps_do_not(problem, flow):
    fine = plan(problem, PlannerOptions(scheme="euler", gamma_dtheta=0.05, steps=40, tol=1e-8))
    newton = plan(problem, PlannerOptions(scheme="euler", gamma_dtheta=1.0, steps=40,
                                          tol=1e-10))
    L = flow.metrics["length"]
    d_fine = abs(fine.metrics["length"] - L)
    d_newton = abs(newton.metrics["length"] - L)
    assert d_fine < 3e-3 and d_newton > 3 * d_fine
    assert np.linalg.norm(newton.lam - flow.lam) > np.linalg.norm(fine.lam - flow.lam)


def test_euler_error_decays_like_the_flow(problem):
    g = 0.1
    res = plan(problem, PlannerOptions(scheme="euler", gamma_dtheta=g, steps=100, tol=1e-6))
    assert res.steps == 100  # certified on the first grid: no Newton refinement in the history
    e = res.errors
    # Euler on e' = -γ e: e_i = e0 (1 - γΔθ)^i, up to the nonlinearity of K
    predicted = e[0] * (1 - g) ** np.arange(len(e))
    assert np.all(np.abs(e / predicted - 1) < 0.05)
    assert res.iterations == len(e) - 1 == res.rollouts - 1
    assert [h.iteration for h in res.history] == list(range(len(e)))
    assert all(b.time >= a.time for a, b in zip(res.history, res.history[1:]))


def test_iteration_limit_keeps_the_history(problem):
    with pytest.raises(IterationLimit) as info:
        plan(problem, PlannerOptions(scheme="euler", max_iterations=3, steps=20, restarts=0))
    assert info.value.iterations == 3
    assert len(info.value.result["history"]) == 4
    assert info.value.error > 1e-3


def test_progress_callback_and_summary(problem):
    seen = []
    res = plan(problem, PlannerOptions(steps=30, tol=1e-8), progress=seen.append)
    assert [h.iteration for h in seen] == [h.iteration for h in res.history]
    summary = res.to_dict()
    assert summary["success"] and summary["inverse"] == "dc"
    assert len(summary["lam"]) == 15


@pytest.mark.parametrize("field,kwargs", [
    ("goal", {"goal": [0.5, 0.5]}),
    ("goal", {"goal": [0.5, float("nan"), 1.0]}),
    ("goal", {"goal": [0.5, float("inf"), 1.0]}),
    ("T", {"T": 0.0}),
    ("T", {"T": -2.0}),
    ("q0", {"c0": np.zeros(5)}),
    ("lam0", {"lam0": np.zeros(3)}),
])
def test_problem_validation(field, kwargs):
    with pytest.raises(ProblemError) as info:
        Problem.from_system(dcji_pin.load("trident_snake_body"), **kwargs)
    assert info.value.field == field


def test_options_validation():
    with pytest.raises(ProblemError) as info:
        PlannerOptions(scheme="newton").validate()
    assert info.value.field == "scheme"
    with pytest.raises(ProblemError):
        PlannerOptions(tol=float("nan")).validate()
