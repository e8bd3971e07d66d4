"""The values of a plan's run: Leg, Iterate, Scheme, Alternative, Strategy, PlanBudget; the
joint limits' one home; the problem's start read from the model file's [problem]."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import tomllib

import dcji_pin
from dcji_pin.errors import PlanBudget, RolloutBudget
from dcji_pin.model_problem import start_configuration, start_coordinates
from dcji_pin.motion.limit_violations import limit_violations
from dcji_pin.motion.rollout import Rollout
from dcji_pin.motion.trajectory import Trajectory
from dcji_pin.planning.options import SCHEMES, PlannerOptions
from dcji_pin.planning.planner import plan
from dcji_pin.planning.problem import Problem
from dcji_pin.planning.recovery import Alternative, Strategy, alternatives
from dcji_pin.planning.schemes import (
    SCHEME_RUN,
    Continuation,
    Homotopy,
    Iterate,
    Leg,
    Scheme,
    Stiff,
    euler,
    flow,
    homotopy,
)
from dcji_pin.planning.state_constraints import build
from dcji_pin.planning.state_constraints.terms import JointLimitSide
from dcji_pin.robot.limits import JointLimit, joint_limits


@pytest.fixture(scope="module")
def body():
    return Problem.from_system(dcji_pin.load("trident_snake_body"), goal=(0.2, 0.1, 0.3))


# ------------------------------------------------------------------ Leg, Iterate
def test_a_leg_is_immutable_and_owns_its_arrays(body):
    goal = np.array([0.1, 0.2, 0.3])
    leg = Leg(goal, body.lam0)
    goal[0] = 9.0                                   # the caller's array, not the leg's
    assert leg.goal[0] == 0.1
    with pytest.raises(dataclasses.FrozenInstanceError):
        leg.goal = goal
    with pytest.raises(ValueError, match="read-only"):
        leg.lam0[0] = 1.0
    plan_leg = Leg.of(body)
    np.testing.assert_array_equal(plan_leg.goal, body.goal)
    np.testing.assert_array_equal(plan_leg.lam0, body.lam0)
    assert plan_leg.goal is not body.goal


def test_an_iterate_is_a_named_value():
    it = Iterate(np.zeros(2), None, 4)
    assert it.iteration == 4 and it._fields == ("lam", "E", "iteration")
    with pytest.raises(AttributeError):
        it.iteration = 5


# ------------------------------------------------------------------ Scheme
def test_scheme_is_an_abstract_contract():
    with pytest.raises(TypeError):
        Scheme()

    class Nothing(Scheme):
        name = "nothing"

    with pytest.raises(TypeError):
        Nothing()                                   # run is abstract
    assert set(SCHEME_RUN) == set(SCHEMES)
    for name, scheme in SCHEME_RUN.items():
        assert isinstance(scheme, Scheme) and scheme.name == name
    assert isinstance(Stiff(), Scheme)


@pytest.mark.parametrize("name", sorted(SCHEME_RUN))
def test_every_scheme_reaches_its_legs_goal(body, name):
    """A leg to a waypoint (not the problem's goal): the Iterate's λ is checked by a rollout
    of the test's own on the same grid, and its iteration is the history's last."""
    options = PlannerOptions(scheme=name, steps=40, gamma_dtheta=0.5)
    state = Continuation(body, options, None)
    goal = np.array([0.1, -0.05, 0.2])
    found = SCHEME_RUN[name].run(state, Leg(goal, body.lam0))
    own = Rollout(body.system, body.basis, body.c0, 40).evaluate(found.lam, jacobian=False)
    assert np.linalg.norm(own.K - goal) < options.tol
    np.testing.assert_array_equal(found.E.K, own.K)
    assert found.iteration == state.last_iteration == state.history[-1].iteration
    assert state.next_iteration == found.iteration + 1
    assert np.linalg.norm(own.K - body.goal) > 0.1   # the leg's goal, not the problem's


def test_the_module_functions_run_the_plans_leg(body):
    options = PlannerOptions(steps=40, gamma_dtheta=0.5)
    for module, scheme in ((homotopy, SCHEME_RUN["homotopy"]), (flow, SCHEME_RUN["flow"]),
                           (euler, SCHEME_RUN["euler"])):
        a = module.run(Continuation(body, options, None))
        b = scheme.run(Continuation(body, options, None), Leg.of(body))
        np.testing.assert_array_equal(a.lam, b.lam)
        assert a.iteration == b.iteration


def test_a_scheme_subclass_is_what_the_planner_runs(body, monkeypatch):
    """The planner runs the Scheme of the options' name: a subclass that counts its legs."""
    from dcji_pin.planning import planner

    legs = []

    class Counting(Homotopy):
        def run(self, state, leg):
            legs.append(leg)
            return super().run(state, leg)

    monkeypatch.setitem(planner.SCHEME_RUN, "homotopy", Counting())
    result = plan(body, PlannerOptions(steps=40))
    assert legs and all(np.array_equal(leg.goal, body.goal) for leg in legs)
    assert result.strategy["path"] == "straight"


# ------------------------------------------------------------------ PlanBudget
def test_the_plans_budget_is_its_own_type(body):
    with pytest.raises(PlanBudget) as info:
        plan(body, PlannerOptions(max_rollouts=5, steps=40))
    err = info.value
    assert isinstance(err, RolloutBudget) and err.plan_wide and err.rollouts == 5
    assert str(err).startswith("rollout budget used up: 5 rollouts (max_rollouts = 5)")
    assert err.result["attempts"][0]["failure"] == "RolloutBudget"   # results' name kept


def test_an_alternatives_share_is_a_rollout_budget_not_the_plans(body):
    state = Continuation(body, PlannerOptions(steps=40), None)
    lam = body.lam0 + 0.1
    with state.within(2), pytest.raises(RolloutBudget) as info:
        for i in range(5):
            state.evaluate(lam, i)
    assert not isinstance(info.value, PlanBudget) and not info.value.plan_wide
    assert state.rollouts == 2 and info.value.work_budget == 2


# ------------------------------------------------------------------ Alternative, Strategy
def test_alternatives_are_values():
    y0, yd = np.zeros(3), np.array([1.0, 2.0, 3.0])
    alts = alternatives(y0, yd, np.zeros(4), 0, 0.3, 4)
    assert [(a.label, a.bent) for a in alts] == [("corner (1, 2)", True), ("start 1", False),
                                                 ("corner (0, 2)", True), ("start 2", False)]
    np.testing.assert_array_equal(alts[0].waypoint, [0.0, 2.0, 3.0])   # y, θ moved first
    assert alts[0].lam0 is None and alts[1].waypoint is None
    assert alts[1].describe(0.3) == "restart from another start, lam0 + 0.3 xi_1 (start 1)"
    assert alts[0].describe(0.3) == "bent path through the corner (1, 2) [0. 2. 3.]"
    with pytest.raises(ValueError):
        Alternative("both", waypoint=yd, lam0=np.zeros(4))
    with pytest.raises(ValueError):
        Alternative("neither")


def test_a_strategy_writes_results_json_keys_in_order():
    attempts = [{"path": "straight", "failure": "Diverged", "message": "m", "rollouts": 3}]
    s = Strategy("waypoint", waypoint=np.array([0.5, 1.0]), lam_waypoint=np.array([2.0]),
                 alternative="corner (1,)", attempts=attempts)
    s = dataclasses.replace(s, coarse_steps=26, lam0=np.array([0.0, 1.0]))
    d = s.to_dict()
    assert list(d) == ["path", "waypoint", "lam_waypoint", "alternative", "attempts",
                       "coarse_steps", "lam0"]
    assert d["waypoint"] == [0.5, 1.0] and d["lam0"] == [0.0, 1.0] and d["attempts"] == attempts
    assert json.loads(json.dumps(d)) == d
    assert Strategy("straight").to_dict() == {"path": "straight"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.path = "restart"


# ------------------------------------------------------------------ joint limits, one home
def test_the_report_and_the_constraint_use_the_same_limits():
    """The joint limits of the joint-input snake, read from the Pinocchio model by the test
    itself; the constraint stage's sides and the violation report agree with them and with
    each other on a motion through both limits of joint_2."""
    system = dcji_pin.load("trident_snake_joint")
    robot = system.robot
    model = robot.model
    limits = joint_limits(robot)
    assert limits
    for name, lim in limits.items():
        joint = model.joints[model.getJointId(name)]
        assert (lim.lower, lim.upper) == (model.lowerPositionLimit[joint.idx_q],
                                          model.upperPositionLimit[joint.idx_q])
        assert lim.index == robot.coordinate_index(name) and lim.index_q == joint.idx_q
    problem = Problem.from_system(system, joint_limits=True)
    sides = [con for con in build(problem) if isinstance(con, JointLimitSide)]
    assert [(s.coordinate, s.side, s.limit, s.index) for s in sides] == [
        (name, side.side, side.bound, lim.index)
        for name, lim in limits.items() for side in lim.sides()]
    lim = limits["joint_2"]
    t = np.linspace(0.0, 2.0, 201)
    c = np.zeros((t.size, system.nv))
    c[:, lim.index] = np.where(t < 1, lim.upper + 0.1 * np.sin(np.pi * t),
                               lim.lower - 0.2 * np.sin(np.pi * (t - 1)))
    traj = Trajectory(t, c, np.zeros((t.size, system.m)), tuple(robot.coordinate_names), ())
    found = {v.side: v for v in limit_violations(robot, traj)}
    assert set(found) == {"lower", "upper"}
    for con in (s for s in sides if s.coordinate == "joint_2"):
        slack, _, _ = con.slack(system, t, c, None, None, derivatives=False)
        v = found[con.side]
        assert v.limit == con.limit
        assert -slack.min() == pytest.approx(v.excess, abs=1e-15)      # the same worst point
        assert t[np.argmin(slack)] == v.t_worst
    assert (found["upper"].excess, found["lower"].excess) == (pytest.approx(0.1),
                                                              pytest.approx(0.2))


def test_a_limit_side_is_checked():
    lim = JointLimit("j", -1.0, 2.0, "rad", 3, 4)
    lower, upper = lim.sides()
    np.testing.assert_array_equal(lower.slack(np.array([-2.0, 0.0])), [-1.0, 1.0])
    np.testing.assert_array_equal(upper.slack(np.array([3.0, 0.0])), [-1.0, 2.0])
    assert (lower.sign, upper.sign, upper.index) == (1.0, -1.0, 3)
    with pytest.raises(ValueError, match="lower"):
        lim.side("middle")


# ------------------------------------------------------------------ the problem's start
def test_the_start_is_read_from_the_model_files_problem_table():
    system = dcji_pin.load("tiago")
    with open(system.spec.path, "rb") as f:
        q0 = tomllib.load(f)["problem"]["q0"]
    expected = np.zeros(system.nv)
    for name, value in q0.items():
        if name in system.robot.coordinate_names:
            expected[system.robot.coordinate_index(name)] = value
    assert np.any(expected)
    c0 = start_coordinates(system.spec, system.robot)
    np.testing.assert_array_equal(c0, expected)
    np.testing.assert_array_equal(start_configuration(system.spec, system.robot),
                                  system.robot.q_from_coordinates(expected))
    np.testing.assert_array_equal(Problem.from_system(system).c0, expected)
    np.testing.assert_array_equal(system.c0(), c0)          # the System's delegation
    np.testing.assert_array_equal(start_coordinates(None, system.robot), np.zeros(system.nv))
