"""A planner that succeeds: start at rest, stalls, divergence, bent paths.

The stiff TIAGo flow is in ``test_schemes_stiff.py``.

Successes are checked by the tests' own integration of the returned controls
(:mod:`independent`), not by the planner's numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
from independent import end_point_error

import dcji_pin
from dcji_pin.errors import Diverged, SingularJacobian, Stalled
from dcji_pin.planning.planner import (
    PlannerOptions,
    Problem,
    alternatives,
    corner,
    corner_subsets,
    moving_start,
    plan,
    waypoint,
    with_options,
)

JOINT_GOAL = [0.14613, -0.15716, 0.07168]
"""A joint-input trident snake goal on which the straight homotopy path fails (Diverged)."""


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
        plan(problem, PlannerOptions(rest_perturbation=0.0, restarts=0))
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


def test_an_error_below_tol_or_on_a_new_grid_does_not_stall(diff_drive):
    """The stall window counts drops of ‖e‖ on one grid: an ‖e‖ below tol never stalls, and
    a finer grid's ‖e‖ (not comparable with the coarser grid's best) starts a new record."""
    from dcji_pin.planning.schemes.base import Continuation

    options = PlannerOptions(stall_window=5)
    run = Continuation(Problem.from_system(diff_drive), options, None)
    run._best = (1e-13, 0)
    run.check(40, 0.3 * options.tol)  # below tol: converged, not stalled
    with pytest.raises(Stalled):
        run.check(40, 3.0 * options.tol)
    run.use_grid(2 * options.steps)
    run.check(41, 3.0 * options.tol)  # the first ‖e‖ of the new grid
    with pytest.raises(Stalled):
        run.check(46, 3.0 * options.tol)


def test_a_huge_euler_step_is_diverged_not_a_rank_error():
    problem = Problem.from_system(dcji_pin.load("trident_snake_body"))
    with pytest.raises(Diverged) as info:
        plan(problem, PlannerOptions(scheme="euler", gamma_dtheta=1e300, steps=20))
    assert "step" in str(info.value)


START_GOAL = [0.03706, -0.52936, -0.49885]
"""A joint-input goal that the straight homotopy path fails with Moore–Penrose (Diverged),
and the first corners and starts too; the third moving start reaches it."""


def test_another_start_succeeds_where_the_straight_path_fails():
    system = dcji_pin.load("trident_snake_joint")
    problem = Problem.from_system(system, goal=START_GOAL)
    options = PlannerOptions(inverse="mp")
    with pytest.raises(Diverged):
        plan(problem, with_options(options, restarts=0))
    res = plan(problem, options)
    assert res.strategy["path"] == "restart" and res.strategy["alternative"] == "start 3"
    assert res.strategy["attempts"][0]["failure"] == "Diverged"
    y0 = system.output(system.q0())
    k = len(res.strategy["attempts"])  # the straight path and the alternatives that failed
    alt = alternatives(y0, problem.goal, problem.lam0, 0, 0.3, k)[k - 1]
    assert alt.label == "start 3" and not alt.bent
    np.testing.assert_array_equal(res.strategy["lam0"], alt.lam0)  # λ0 + 0.3 ξ_3
    assert end_point_error(res) <= 1e-6  # our own integration of the returned controls
    from dcji_pin.cli.plan import format_summary

    assert ("strategy     the straight path from a moving start (start 3) (the straight path "
            "failed: Diverged)") in format_summary(res, "trident_snake_joint")


def test_the_waypoint_rule():
    y0, yd = np.zeros(3), np.array([0.3, 0.4, 0.0])
    for k in range(1, 5):
        ym = waypoint(y0, yd, 7, k)
        np.testing.assert_array_equal(ym, waypoint(y0, yd, 7, k))
        assert np.all(np.abs(ym - 0.5 * yd) <= 0.5 + 1e-12)  # within ‖y_d − y0‖ = 0.5
    assert not np.allclose(waypoint(y0, yd, 7, 1), waypoint(y0, yd, 7, 2))


def test_the_corner_rule():
    """The corners of the box spanned by y0 and y_d: 2^r − 2 distinct vertices, neither end."""
    y0, yd = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.4, -1.0])
    subsets = corner_subsets(3)
    assert subsets == [(1, 2), (0, 2), (0, 1), (2,), (1,), (0,)]
    corners = [corner(y0, yd, k) for k in range(1, 7)]
    for c, sub in zip(corners, subsets, strict=True):
        moved = [i for i in range(3) if c[i] == yd[i]]
        assert moved == list(sub) and all(c[i] == y0[i] for i in range(3) if i not in sub)
    assert len({tuple(c) for c in corners}) == 6
    lam0 = np.zeros(15)
    alts = alternatives(y0, yd, lam0, 0, 0.3, 15)
    assert [a.label for a in alts] == [
        "corner (1, 2)", "start 1", "corner (0, 2)", "start 2", "corner (0, 1)", "start 3",
        "corner (2,)", "start 4", "corner (1,)", "start 5", "corner (0,)", "start 6",
        "waypoint 1", "start 7", "waypoint 2"]
    np.testing.assert_array_equal(alts[2].waypoint, corners[1])
    np.testing.assert_array_equal(alts[14].waypoint, waypoint(y0, yd, 0, 2))
    xi = np.random.default_rng([0, 103]).standard_normal(15)
    np.testing.assert_array_equal(alts[5].lam0, 0.3 * xi)  # the documented rule
    np.testing.assert_array_equal(moving_start(lam0, 0.3, 0, 3), alts[5].lam0)


CORNER_GOAL = [0.231, 0.48616, -1.62806]
"""A joint-input goal the straight homotopy path fails with Moore–Penrose (Diverged), and
the random waypoints 1–4 too; the corner path (y, θ first, then x) reaches it."""


def test_a_corner_path_succeeds_where_the_straight_one_fails():
    problem = Problem.from_system(dcji_pin.load("trident_snake_joint"), goal=CORNER_GOAL)
    options = PlannerOptions(inverse="mp")
    with pytest.raises(Diverged):
        plan(problem, with_options(options, restarts=0))
    res = plan(problem, options)
    assert res.strategy["path"] == "waypoint"
    assert res.strategy["alternative"] == "corner (1, 2)"
    assert end_point_error(res) <= 1e-6  # our own integration of the returned controls


def test_a_rollout_budget_stops_a_plan_deterministically():
    """max_rollouts bounds the work of one plan over every path and grid: RolloutBudget,
    with the history so far, at exactly the budget."""
    from dcji_pin.errors import RolloutBudget

    system = dcji_pin.load("trident_snake_joint")
    problem = Problem.from_system(system, goal=JOINT_GOAL)
    with pytest.raises(RolloutBudget) as info:
        plan(problem, PlannerOptions(max_rollouts=60))
    err = info.value
    assert err.rollouts == 60 and err.budget == 60
    assert err.result["history"] and np.isfinite(err.error)
    assert err.result["history"][-1].rollouts <= 60
    assert [a["path"] for a in err.result["attempts"]] == ["straight"]
    err = _budget_error(problem, 200)  # the straight path (65 rollouts), then alternatives
    attempts = err.result["attempts"]
    assert attempts[0]["failure"] == "Diverged" and attempts[-1]["failure"] == "RolloutBudget"
    assert err.rollouts == 200 and sum(a["rollouts"] for a in attempts[1:]) <= 200


def _budget_error(problem, budget):
    from dcji_pin.errors import RolloutBudget

    with pytest.raises(RolloutBudget) as info:
        plan(problem, PlannerOptions(max_rollouts=budget))
    return info.value


def test_moore_penrose_certifies_the_paper_joint_cell_by_newton_near_its_flow_limit():
    """The paper's joint-input MP cell misses by 1.8e-4 on 100 steps (5e-5 of ‖e0‖): Newton
    on the refined grid (replan_error_mp = 1e-4) instead of a replan, and the plan stays
    within 2e-5 in length of the flow limit replanned on the same grid."""
    system = dcji_pin.load("trident_snake_joint")
    problem = Problem.from_system(system, goal=[0.5, 0.5, np.pi], T=2.0, harmonics=2,
                                  family="trig", normalized=False, c0=np.zeros(system.nv),
                                  lam0="zero")
    res = plan(problem, PlannerOptions(inverse="mp"))
    assert res.certificate.grids[0].steps == 100 and res.steps > 100
    assert any("newton on" in e for e in res.events)
    assert not any("replan on" in e for e in res.events)
    assert end_point_error(res) <= 1e-6
    flow_limit = plan(problem, PlannerOptions(inverse="mp", steps=res.steps, refine="replan"))
    assert flow_limit.steps == res.steps
    assert abs(res.metrics["length"] / flow_limit.metrics["length"] - 1) < 2e-5


def test_an_alternative_that_needs_more_than_its_work_fails_and_the_next_is_tried():
    problem = Problem.from_system(dcji_pin.load("trident_snake_joint"), goal=CORNER_GOAL)
    with pytest.raises(Diverged) as info:  # the straight path's failure, raised at the end
        plan(problem, PlannerOptions(inverse="mp", attempt_work=20))
    attempts = info.value.result["attempts"]
    assert len(attempts) == 1 + 8 and attempts[0]["path"] == "straight"
    for a in attempts[1:]:
        assert a["failure"] == "RolloutBudget" and "of 20 allowed" in a["message"]
        assert a["rollouts"] <= 20  # all on the first grid: one rollout counts one
