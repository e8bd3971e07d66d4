"""The torques as planning terms: effort bounds and the torque objective, their exact
gradients in λ against finite differences, and the plans that use them."""

from __future__ import annotations

import numpy as np
import pytest

import dcji_pin
from dcji_pin.errors import ConstraintViolation
from dcji_pin.motion import costs as fn
from dcji_pin.motion.basis import TrigBasis
from dcji_pin.motion.rest import RestBasis
from dcji_pin.motion.rollout import Rollout
from dcji_pin.motion.torque_cost import TorqueCost
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.planning.state_constraints import Penalty
from dcji_pin.planning.state_constraints.terms import EffortBound


def _gradient_check(system, basis, costs, seed=0, scale=0.3):
    rollout = Rollout(system, basis, system.c0(), steps=40)
    lam = scale * np.random.default_rng(seed).standard_normal(basis.s)
    cv = fn.evaluate(rollout, lam, costs)
    h = 1e-6
    num = np.array([(fn.evaluate(rollout, lam + h * e, costs, gradient=False).values
                     - fn.evaluate(rollout, lam - h * e, costs, gradient=False).values) / (2 * h)
                    for e in np.eye(basis.s)]).T
    assert np.all(cv.values > 0)
    assert np.abs(cv.gradient - num).max() <= 1e-6 * (1 + np.abs(num).max())


@pytest.mark.parametrize("name", ["trident_snake_joint", "diff_drive", "car", "tiago"])
def test_torque_cost_gradient_against_finite_differences(name):
    system = dcji_pin.load(name)
    _gradient_check(system, TrigBasis(2.0, system.m, 1), [TorqueCost()])


def test_effort_penalty_gradient_against_finite_differences():
    system = dcji_pin.load("trident_snake_joint")
    basis = RestBasis(TrigBasis(2.0, system.m, 2, False), "both")
    bound = EffortBound(system, basis, 1, 0.05, 0.02)  # violated by the random λ
    _gradient_check(system, basis, [Penalty(bound), TorqueCost(weights=[1.0, 2.0, 0.5])],
                    scale=1.0)


def test_effort_slack_without_rates_recovers_them():
    system = dcji_pin.load("trident_snake_joint")
    basis = TrigBasis(2.0, system.m, 2)
    bound = EffortBound(system, basis, 0, 1.0, 0.02)
    lam = np.random.default_rng(3).standard_normal(basis.s)
    t = np.linspace(0.0, 2.0, 21)
    c = np.zeros((t.size, system.nv)) + 0.1 * t[:, None]
    q = np.array([system.robot.q_from_coordinates(ci) for ci in c])
    u = basis.u(lam, t)
    s = bound.slack(system, t, c, q, u, derivatives=False)[0]
    s_rates = bound.slack_rates(system, t, c, q, u, basis.u_rate(lam, t), False)[0]
    assert np.allclose(s, s_rates, atol=1e-10)


# ------------------------------------------------------------------ plans
@pytest.fixture(scope="module")
def paper_plan():
    return plan(Problem.from_system(dcji_pin.load("trident_snake_joint")))


def test_effort_limits_give_a_plan_within_them(paper_plan):
    """The paper's plan needs 8 N·m; within the model file's 5 N·m the plan keeps |τ| ≤ 5 on
    the accurate motion (the tests' own torques from the paper's closed forms)."""
    from trident_closed_forms import G44, tau_closed_form

    assert max(a["peak"] for a in paper_plan.dynamics["actuators"]) > 5.0
    system = dcji_pin.load("trident_snake_joint")
    result = plan(Problem.from_system(system, effort_limits=True, effort_max=[5.0, 5.0, 5.0]))
    assert result.success
    entries = [e for e in result.constraints if e["kind"] == "effort"]
    assert len(entries) == 3 and all(e["satisfied"] for e in entries)
    motion, basis = result.certificate.motion, result.problem.basis
    t = np.linspace(0.0, basis.T, 801)
    c = np.asarray(motion.dense(t)).T
    tau = np.array([tau_closed_form(G44, ci, ui, udi) for ci, ui, udi in
                    zip(c, basis.u(result.lam, t), basis.u_rate(result.lam, t), strict=True)])
    assert np.abs(tau).max() <= 5.0
    assert all(a["within_limit"] and a["effort_limit"] == 5.0
               for a in result.dynamics["actuators"])


def test_an_effort_bound_that_cannot_be_met_is_a_violation(paper_plan):
    from dcji_pin.planning.schemes import Continuation
    from dcji_pin.planning.state_constraints import EnforceOptions, enforce

    system = dcji_pin.load("trident_snake_joint")
    problem = Problem.from_system(system, effort_limits=True, effort_max=[0.01] * 3)
    ctx = Continuation(problem, paper_plan.options, None)
    ctx.use_grid(paper_plan.steps)
    with pytest.raises(ConstraintViolation) as info:
        enforce(ctx, paper_plan.lam, None, EnforceOptions(max_iterations=3))
    assert "tau_joint" in info.value.constraint and info.value.worst < 0


def test_the_torque_objective_lowers_the_torques_and_keeps_the_end_point(paper_plan):
    """minimize with TorqueCost from the paper's plan (10 SQP steps, the optimiser of
    --optimize): ∫ τᵀ τ dt drops on the tests' own evaluation of the accurate motions, and
    the end point stays certified on the continuous system."""
    from dcji_pin.motion.continuous import continuous_error, integrate
    from dcji_pin.motion.dynamics import ReducedDynamics
    from dcji_pin.planning.optimize import OptimizeOptions, minimize
    from dcji_pin.planning.schemes import Continuation

    system = dcji_pin.load("trident_snake_joint")
    problem = paper_plan.problem
    ctx = Continuation(problem, paper_plan.options, None)
    ctx.use_grid(paper_plan.steps)
    E = ctx.rollout.evaluate(paper_plan.lam, jacobian=True, metric=True)
    lam, _, record = minimize(ctx, paper_plan.lam, E, TorqueCost(),
                              options=OptimizeOptions(max_iterations=10))
    assert record["after"] < 0.1 * record["before"]
    basis = problem.basis
    t = np.linspace(0.0, basis.T, 2001)

    def integral(x):
        motion = integrate(system, basis, problem.c0, x)
        c = np.asarray(motion.dense(t)).T
        q = np.array([system.robot.q_from_coordinates(ci) for ci in c])
        tau = ReducedDynamics(system).along(t, q, basis.u(x, t), basis.u_rate(x, t)).tau
        return float(np.trapezoid((tau * tau).sum(axis=1), t)), motion

    before, _ = integral(paper_plan.lam)
    after, motion = integral(lam)
    assert after < 0.1 * before
    assert continuous_error(motion, problem.goal) <= 1e-6


def test_torque_is_an_objective_name():
    from dcji_pin.planning.options import OBJECTIVES
    from dcji_pin.planning.pipeline import objective

    assert "torque" in OBJECTIVES and isinstance(objective("torque"), TorqueCost)
    assert PlannerOptions(optimize="torque").validate().optimize == "torque"
