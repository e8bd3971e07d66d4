"""A planner that succeeds: start at rest, stalls, divergence, bent paths, the stiff flow.

Successes are checked by the tests' own integration of the returned controls
(:mod:`independent`), not by the planner's numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
from independent import end_point_error

import dcji_pin
from dcji_pin.errors import Diverged, SingularJacobian, Stalled
from dcji_pin.planner import PlannerOptions, Problem, plan, waypoint

JOINT_GOAL = [0.14613, -0.15716, 0.07168]
"""A joint-input trident snake goal on which the straight homotopy path fails (Diverged)."""


@pytest.fixture(scope="module")
def diff_drive():
    return dcji_pin.load("diff_drive")


def test_start_at_rest_picks_a_regular_lam0(diff_drive):
    """λ0 = 0: the robot at rest, J(λ0) singular; the start-at-rest rule moves λ0."""
    problem = Problem.from_system(diff_drive, lam0="zero", goal=[0.0, 0.3, 0.0])
    res = plan(problem)
    assert res.success and end_point_error(res) <= 1e-6
    assert any("start-at-rest rule" in e for e in res.events)
    lam0 = np.array(res.strategy["lam0"])
    xi = np.random.default_rng([0, 1]).standard_normal(lam0.size)
    np.testing.assert_allclose(lam0, 0.1 * xi)  # the documented rule, first draw
    again = plan(problem)  # reproducible
    np.testing.assert_array_equal(again.lam, res.lam)


def test_start_at_rest_without_the_rule_names_the_fix(diff_drive):
    problem = Problem.from_system(diff_drive, lam0="zero", goal=[0.0, 0.3, 0.0])
    with pytest.raises(SingularJacobian) as info:
        plan(problem, PlannerOptions(rest_perturbation=0.0))
    message = str(info.value)
    assert info.value.iteration == 0
    assert "lam0" in message and "on_singular='damp'" in message
    assert "rest_perturbation" in message


def test_a_stall_stops_early_with_its_history(diff_drive):
    """Euler steps of γΔθ = 1e-5 cannot lower ‖e‖ by 1 % in 50 iterations: Stalled."""
    problem = Problem.from_system(diff_drive)
    with pytest.raises(Stalled) as info:
        plan(problem, PlannerOptions(scheme="euler", gamma_dtheta=1e-5, steps=20, restarts=0))
    err = info.value
    assert err.iteration == 50 and err.window == 50 and err.best_iteration == 0
    errors = [h.error for h in err.result["history"]]
    assert len(errors) == 50 and min(errors) > 0.99 * errors[0]  # iterations 0..49


def test_a_huge_euler_step_is_diverged_not_a_rank_error():
    problem = Problem.from_system(dcji_pin.load("trident_snake_body"))
    with pytest.raises(Diverged) as info:
        plan(problem, PlannerOptions(scheme="euler", gamma_dtheta=1e300, steps=20))
    assert "step" in str(info.value)


def test_a_bent_path_succeeds_where_the_straight_one_fails():
    system = dcji_pin.load("trident_snake_joint")
    problem = Problem.from_system(system, goal=JOINT_GOAL)
    with pytest.raises(Diverged):
        plan(problem, PlannerOptions(restarts=0))
    res = plan(problem)
    assert res.strategy["path"] == "waypoint"
    assert res.strategy["attempts"][0]["failure"] == "Diverged"
    y0 = system.output(system.q0())
    k = len(res.strategy["attempts"])
    np.testing.assert_allclose(res.strategy["waypoint"], waypoint(y0, problem.goal, 0, k))
    assert end_point_error(res) <= 1e-6


def test_the_waypoint_rule():
    y0, yd = np.zeros(3), np.array([0.3, 0.4, 0.0])
    for k in range(1, 5):
        ym = waypoint(y0, yd, 7, k)
        np.testing.assert_array_equal(ym, waypoint(y0, yd, 7, k))
        assert np.all(np.abs(ym - 0.5 * yd) <= 0.5 + 1e-12)  # within ‖y_d − y0‖ = 0.5
    assert not np.allclose(waypoint(y0, yd, 7, 1), waypoint(y0, yd, 7, 2))


def test_the_stiff_tiago_flow_reaches_its_goal_with_the_dc_inverse():
    """TIAGo with the DCJI: R(λ) has cond ≈ 4e5 (arm_7 weighs almost nothing and does not
    move the tool), so the homotopy takes small steps; it still lands certified."""
    problem = Problem.from_system(dcji_pin.load("tiago"))
    res = plan(problem, PlannerOptions(inverse="dc"))
    assert res.success and end_point_error(res) <= 1e-6
    assert res.rollouts > 60  # the stiffness is still there (see the robustness docs)
