"""The certified end point: a plan's controls reach the goal on the continuous robot.

Every check integrates the returned controls itself (:mod:`independent`: scipy DOP853 at
rtol 1e-12 on the paper's closed-form G for the trident snake, on [A; S]⁻¹ for the others)
and never trusts the planner's own numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from independent import end_point_error, integrate, output

import dcji_pin
from dcji_pin.errors import DcjiError, IntegrationError
from dcji_pin.motion.continuous import integrate as planner_integrate
from dcji_pin.planning.certify import next_steps
from dcji_pin.planning.planner import PlannerOptions, Problem, plan


@pytest.fixture(scope="module")
def systems():
    return {name: dcji_pin.load(name)
            for name in ("trident_snake_body", "trident_snake_joint", "diff_drive", "tiago")}


def random_goal(system, rng):
    """A goal in the documented region: |x|, |y| ≤ 0.6 m, |θ| ≤ π for a base pose; the tool
    within ±0.3 m of its start for a frame position."""
    if system.output_map.spec.type == "base_pose":
        return np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6),
                         rng.uniform(-math.pi, math.pi)])
    return system.output(system.q0()) + rng.uniform(-0.3, 0.3, 3)


def test_the_issue_goal_that_missed_by_3_cm_now_reaches_it(systems):
    """The joint-input goal (0.502, −0.374, 2.778) missed by 3.2e-2 at 100 fixed steps."""
    problem = Problem.from_system(systems["trident_snake_joint"], goal=[0.502, -0.374, 2.778])
    res = plan(problem)
    assert res.success and res.steps > 100
    e = end_point_error(res)
    assert e <= res.options.tol_continuous
    assert abs(e - res.continuous_error) < 1e-8  # the planner measured what we measure
    assert res.certificate.grids[0].steps == 100
    assert res.certificate.grids[0].continuous_error > 1e-2  # the 100-step plan was far off
    # the reported trajectory is the accurate motion, sampled on the final grid's nodes
    assert len(res.trajectory.t) == res.steps + 1
    sol = integrate(problem, res.lam, t_eval=res.trajectory.t)
    np.testing.assert_allclose(res.trajectory.c, sol.y.T, atol=1e-7)


def test_metrics_no_longer_move_with_the_step_count(systems):
    """The same goal from 100 and from 300 steps: one plan (the flow's limit on a certified
    grid) with the same length, where the fixed grids gave 0.7913 and 0.7767 m."""
    problem = Problem.from_system(systems["trident_snake_joint"], goal=[0.502, -0.374, 2.778])
    a = plan(problem, PlannerOptions(steps=100))
    b = plan(problem, PlannerOptions(steps=300))
    assert abs(a.metrics["length"] / b.metrics["length"] - 1) < 2e-4


@pytest.mark.parametrize("name,count", [("trident_snake_body", 20), ("trident_snake_joint", 8),
                                        ("diff_drive", 8), ("tiago", 8)])
def test_random_goals_succeed_certified_or_raise_a_typed_error(systems, name, count):
    """Seeded random goals: a success lands within tol_continuous by our own integration;
    anything else is a typed DcjiError, never a success above tolerance."""
    system = systems[name]
    rng = np.random.default_rng(20261216)
    inverse = "mp" if name == "tiago" else "dc"
    successes = 0
    for _ in range(count):
        problem = Problem.from_system(system, goal=random_goal(system, rng))
        try:
            res = plan(problem, PlannerOptions(inverse=inverse))
        except DcjiError:
            continue
        successes += 1
        assert res.success
        assert end_point_error(res) <= res.options.tol_continuous
    assert successes >= count // 2


def test_the_paper_cells_are_certified(systems):
    """The four cells of section 5, each within 1e-6 on the continuous system."""
    for name in ("trident_snake_body", "trident_snake_joint"):
        s = systems[name]
        for inverse in ("mp", "dc"):
            problem = Problem.from_system(s, goal=[0.5, 0.5, math.pi], T=2.0, harmonics=2,
                                          family="trig", normalized=False,
                                          c0=np.zeros(s.nv), lam0="zero")
            res = plan(problem, PlannerOptions(inverse=inverse))
            assert end_point_error(res) <= 1e-6, (name, inverse)


def test_the_planners_integrator_agrees_with_the_closed_form_one(systems):
    """dcji_pin.motion.continuous (the tape's G, DOP853 at 1e-11) against the closed-form G."""
    s = systems["trident_snake_joint"]
    problem = Problem.from_system(s)
    lam = np.random.default_rng(3).normal(0.0, 0.3, problem.basis.s)
    mine = planner_integrate(s, problem.basis, problem.c0, lam)
    sol = integrate(problem, lam)
    np.testing.assert_allclose(mine.c_T, sol.y[:, -1], atol=1e-8)
    np.testing.assert_allclose(mine.y_T, output(s, sol.y[:, -1]), atol=1e-8)


def test_the_accurate_motions_samples_have_the_closed_form_velocity(systems):
    """ContinuousMotion.sample: ċ at every sample is G(c) u with the closed-form G of
    tests/independent.py, and a sample at a singular configuration raises."""
    from independent import input_matrix

    from dcji_pin.errors import SingularInputError

    s = systems["trident_snake_joint"]
    problem = Problem.from_system(s)
    lam = np.random.default_rng(3).normal(0.0, 0.3, problem.basis.s)
    motion = planner_integrate(s, problem.basis, problem.c0, lam)
    t = np.linspace(0.0, problem.basis.T, 41)
    traj = motion.sample(s, problem.basis, t)
    G = input_matrix(s)
    expected = np.array([G(c) @ u for c, u in zip(traj.c, traj.u, strict=True)])
    np.testing.assert_allclose(traj.cdot, expected, rtol=0, atol=1e-10)
    parallel = s.c0()                    # links parallel: eq. 44 is singular there
    for name, value in (("joint_1", 2 * np.pi / 3), ("joint_2", 0.0), ("joint_3", -2 * np.pi / 3)):
        parallel[s.robot.coordinate_index(name)] = value
    frozen = type(motion)(motion.lam, motion.c_T, motion.y_T, motion.evaluations,
                          motion.rtol, motion.atol, lambda tt: np.tile(parallel, (len(tt), 1)).T)
    with pytest.raises(SingularInputError):
        frozen.sample(s, problem.basis, t)


def test_a_grid_limit_below_the_needed_grid_is_an_integration_error(systems):
    problem = Problem.from_system(systems["trident_snake_joint"], goal=[0.502, -0.374, 2.778])
    with pytest.raises(IntegrationError) as info:
        plan(problem, PlannerOptions(steps=100, steps_max=200, restarts=0))
    err = info.value
    assert err.steps == 200 and err.error > err.tol == 1e-6
    assert "steps_max = 200" in str(err)
    assert err.result["history"]  # the partial history is kept


def test_refine_newton_and_replan_both_certify(systems):
    problem = Problem.from_system(systems["trident_snake_joint"])
    for refine in ("newton", "replan"):
        res = plan(problem, PlannerOptions(steps=20, refine=refine))
        assert res.steps > 20
        assert end_point_error(res) <= 1e-6
        assert any(f"{refine} on" in e for e in res.events)


def test_next_steps_follows_the_fourth_order_rule():
    assert next_steps(100, 1.6e-5, 1e-6, 6400) == 284  # (1.6e-5 / 2.5e-7)^(1/4) = 2.83, even
    assert next_steps(100, 2e-6, 1e-6, 6400) == 200  # at least doubled
    assert next_steps(100, 1.0, 1e-6, 6400) == 1600  # at most 16 N
    assert next_steps(100, 1.0, 1e-6, 500) == 500  # at most steps_max
    assert next_steps(101, 2e-6, 1e-6, 6400) % 2 == 0
