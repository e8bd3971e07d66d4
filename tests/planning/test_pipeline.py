"""plan() with state constraints and an objective: the stages after the plain plan, end to end.

Every claim is checked on the tests' own integration of the returned controls
(tests/independent.py): the end point, the clearance (by the obstacles' own closed-form
distance, not the planner's), the energy (a fine quadrature of uᵀ F u on that motion).
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from independent import end_point_error, integrate, output
from scenarios import parking

import dcji_pin
from dcji_pin.display.result_plots import save_plan
from dcji_pin.errors import ConstraintViolation, Diverged, ProblemError
from dcji_pin.motion.costs import Energy, PythonCost, SavedCost
from dcji_pin.obstacles import Circle
from dcji_pin.planning.pipeline import optimize_from_start
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.planning.schemes.base import Continuation
from dcji_pin.results.folder import RESULTS_FILE, load_result


def _own_clearance(problem, lam) -> float:
    """min over a dense accurate motion of |p_base − centre| − r − ρ, by hand."""
    sol = integrate(problem, lam, np.linspace(0.0, problem.basis.T, 2001))
    xy = sol.y[:2].T
    return min(float(np.min(np.linalg.norm(xy - np.array(o.center), axis=1) - o.radius - 0.1))
               for o in problem.obstacles)


def _own_energy(problem, lam) -> float:
    """∫ uᵀ F(q) u dt on the tests' own accurate motion (composite Simpson on 2001 nodes)."""
    system, basis = problem.system, problem.basis
    t = np.linspace(0.0, basis.T, 2001)
    sol = integrate(problem, lam, t)
    f = np.array([u @ system.F(system.robot.q_from_coordinates(c)) @ u
                  for c, u in zip(sol.y.T, (basis.u(lam, ti) for ti in t), strict=True)])
    h = t[1] - t[0]
    w = np.full(t.size, 2.0)
    w[1:-1:2], w[0], w[-1] = 4.0, 1.0, 1.0
    return float(h / 3.0 * w @ f)


@pytest.fixture(scope="module")
def parked(diff_drive):
    return plan(parking(diff_drive))


def test_plan_keeps_clear_of_the_obstacles_that_the_plain_plan_hits(diff_drive, parked):
    problem = parking(diff_drive)
    plain = plan(replace(problem, obstacles=()))
    assert _own_clearance(problem, plain.lam) < -0.05          # the plain plan drives through
    assert parked.success and "constraints" in parked.stages
    assert _own_clearance(problem, parked.lam) >= -1e-9        # clear on the real motion
    assert end_point_error(parked) < 1e-6                      # and the end point exact
    assert [c["satisfied"] for c in parked.constraints] == [True, True]
    least = min(c["min_clearance"] for c in parked.constraints)
    assert least == pytest.approx(_own_clearance(problem, parked.lam), abs=2e-4)


def test_a_constrained_plan_survives_the_round_trip(parked, tmp_path):
    folder = save_plan(parked, tmp_path / "r", plots=False)
    data = json.loads((folder / RESULTS_FILE).read_text())
    assert data["obstacles"] == [{"type": "circle", "center": [0.65, 0.4], "radius": 0.15},
                                 {"type": "circle", "center": [1.35, 0.4], "radius": 0.15}]
    loaded = load_result(folder)
    assert loaded.problem.obstacles == parked.problem.obstacles
    assert loaded.problem.clearance_frames == parked.problem.clearance_frames
    assert loaded.constraints == json.loads(json.dumps(data["constraints"]))
    assert loaded.lam.tobytes() == parked.lam.tobytes()


def test_a_goal_inside_an_obstacle_is_a_typed_error(diff_drive):
    problem = Problem.from_system(diff_drive, goal=(1.0, 0.4, 0.0),
                                  obstacles=[Circle((1.0, 0.4), 0.2)])
    with pytest.raises(ConstraintViolation) as info:
        plan(problem)
    assert info.value.worst < 0 and "circle" in info.value.constraint


def test_optimize_energy_lowers_the_real_energy_and_keeps_the_end_point():
    system = dcji_pin.load("trident_snake_body")
    problem = Problem.from_system(system)                      # the paper's goal
    plain = plan(problem)
    best = plan(problem, PlannerOptions(optimize="energy"))
    record = best.stages["objective"]
    assert record["after"] < record["before"]
    e_plain, e_best = _own_energy(problem, plain.lam), _own_energy(problem, best.lam)
    assert e_best < 0.95 * e_plain                             # measured on the real motion
    assert record["after"] == pytest.approx(e_best, rel=1e-3)
    assert best.success and end_point_error(best) < 1e-6


def test_the_xy_figure_of_a_constrained_plan_draws_its_obstacles(parked, tmp_path, monkeypatch):
    from dcji_pin.display import plots

    seen = {}
    real = plots.plot_xy

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(plots, "plot_xy", spy)
    folder = save_plan(parked, tmp_path / "r")
    assert (folder / "xy.png").is_file()
    assert tuple(seen["obstacles"]) == parked.problem.obstacles
    assert seen["margin"] == parked.problem.margin
    least = min(c["min_clearance"] for c in parked.constraints)
    assert seen["clearance"].value == pytest.approx(least)


def test_optimize_energy_among_obstacles_keeps_clear_on_the_real_motion(diff_drive):
    problem = parking(diff_drive)
    best = plan(problem, PlannerOptions(optimize="energy"))
    assert set(best.stages) == {"constraints", "objective", "constraints_after_objective"}
    assert "coarse_steps" not in best.strategy      # with state constraints: one grid
    assert best.stages["objective"]["after"] < best.stages["objective"]["before"]
    assert _own_clearance(problem, best.lam) >= -1e-9
    assert end_point_error(best) < 1e-6


WEIGHTS = np.array([1.0, 10.0])
"""The weights of the inputs in the user's cost ∫ uᵀ diag(WEIGHTS) u dt (the DCJI plan does
not know them)."""


def _own_effort(problem, lam) -> float:
    """∫ uᵀ diag(WEIGHTS) u dt of u(t) = P(t) λ by composite Simpson on 2001 nodes (no
    rollout)."""
    t = np.linspace(0.0, problem.basis.T, 2001)
    f = np.array([float(u @ (WEIGHTS * u)) for u in (problem.basis.u(lam, ti) for ti in t)])
    w = np.full(t.size, 2.0)
    w[1:-1:2], w[0], w[-1] = 4.0, 1.0, 1.0
    return float((t[1] - t[0]) / 3.0 * w @ f)


def _effort() -> PythonCost:
    return PythonCost("effort", l=lambda t, c, q, u: float(u @ (WEIGHTS * u)),
                      l_u=lambda t, c, q, u: 2 * WEIGHTS * u)


def test_a_users_cost_through_plan_lowers_it_and_keeps_the_end_point(diff_drive):
    problem = Problem.from_system(diff_drive, goal=(0.4, 0.2, 0.3))
    plain = plan(problem)
    best = plan(problem, PlannerOptions(optimize=_effort()))
    record = best.stages["objective"]
    assert record["objective"] == "effort" and record["after"] < record["before"]
    own_plain, own_best = _own_effort(problem, plain.lam), _own_effort(problem, best.lam)
    assert own_best < 0.95 * own_plain                          # by the test's own quadrature
    assert record["after"] == pytest.approx(own_best, rel=1e-4)
    assert best.success and end_point_error(best) < 1e-6       # the test's own integration


def test_a_users_cost_is_saved_by_name_and_comes_back_as_such(diff_drive, tmp_path):
    problem = Problem.from_system(diff_drive, goal=(0.4, 0.2, 0.3))
    best = plan(problem, PlannerOptions(optimize=_effort()))
    folder = save_plan(best, tmp_path / "r", plots=False)
    data = json.loads((folder / RESULTS_FILE).read_text())
    assert data["options"]["optimize"] == {"name": "effort",
                                           "class": "dcji_pin.motion.costs.PythonCost"}
    loaded = load_result(folder)
    assert loaded.options.optimize == SavedCost("effort", "dcji_pin.motion.costs.PythonCost")
    assert loaded.to_dict()["options"] == data["options"]
    assert loaded.lam.tobytes() == best.lam.tobytes()
    with pytest.raises(ProblemError, match=r"effort.*by name only"):
        plan(problem, loaded.options)                           # a saved cost has no code
    energy = plan(problem, PlannerOptions(optimize=Energy()))
    folder = save_plan(energy, tmp_path / "e", plots=False)
    assert isinstance(load_result(folder).options.optimize, Energy)   # rebuilt: built in


def _paper(name: str) -> Problem:
    system = dcji_pin.load(name)
    return Problem.from_system(system, goal=(0.5, 0.5, np.pi), T=2.0, harmonics=2,
                               family="trig", normalized=False, c0=np.zeros(system.nv),
                               lam0="zero")


@pytest.mark.parametrize("name", ["trident_snake_body", "trident_snake_joint"])
def test_optimize_from_start_finds_the_optimum_without_the_plain_plan(name):
    """The merit SQP from λ0 = 0 lands on the optimum that plan(optimize="energy") finds, by
    the test's own energy quadrature and end-point integration."""
    problem = _paper(name)
    options = PlannerOptions(optimize="energy")
    ctx = Continuation(problem, options, None)
    found, cert, records = optimize_from_start(ctx)
    lam, E = found.lam, found.E
    via_plan = plan(problem, options)
    assert _own_energy(problem, lam) == pytest.approx(_own_energy(problem, via_plan.lam),
                                                      rel=1e-4)
    assert records["objective"]["after"] < 0.9 * via_plan.stages["objective"]["before"]
    assert records["objective"]["start_error"] > 0.5               # λ0 = 0 is not a plan
    assert cert.continuous_error <= options.tol_continuous
    assert np.linalg.norm(E.K - problem.goal) <= options.tol
    y_T = output(problem.system, integrate(problem, lam).y[:, -1])
    assert np.linalg.norm(y_T - problem.goal) < 1e-6              # the test's own motion


def test_optimize_from_start_fails_typed():
    with pytest.raises(ProblemError, match="objective"):
        optimize_from_start(Continuation(_paper("trident_snake_body"), PlannerOptions(), None))
    system = dcji_pin.load("trident_snake_joint")       # a start the SQP cannot bring home
    problem = Problem.from_system(system, goal=(0.2, 0.3, -1.0), c0=np.zeros(system.nv))
    with pytest.raises(Diverged, match="SQP from lam0"):
        optimize_from_start(Continuation(problem, PlannerOptions(optimize="energy"), None))


def test_plan_optimize_start_lam0_reaches_the_same_optimum_with_fewer_rollouts():
    problem = _paper("trident_snake_body")
    via_plan = plan(problem, PlannerOptions(optimize="energy"))
    fast = plan(problem, PlannerOptions(optimize="energy", optimize_start="lam0"))
    assert fast.strategy["path"] == "optimize_from_start"
    assert via_plan.strategy["path"] == "straight"
    assert _own_energy(problem, fast.lam) == pytest.approx(_own_energy(problem, via_plan.lam),
                                                           rel=1e-4)
    assert fast.rollouts < via_plan.rollouts
    assert fast.success and end_point_error(fast) < 1e-6          # the test's own motion


def test_optimize_start_lam0_falls_back_to_the_plan_after_a_failure():
    """An attempt_work too small for the SQP from λ0: RolloutBudget there, then the plan's
    way, which reaches the same optimum (the straight path has no attempt budget)."""
    problem = _paper("trident_snake_body")
    result = plan(problem, PlannerOptions(optimize="energy", optimize_start="lam0",
                                          attempt_work=5, coarse_steps=0))
    assert result.strategy["path"] == "straight"
    assert any("optimize_start 'lam0': RolloutBudget" in e for e in result.events)
    assert _own_energy(problem, result.lam) < 0.305                # IPOPT's optimum 0.30093
    assert result.success and end_point_error(result) < 1e-6


def test_max_rollouts_bounds_the_stages_after_the_plan_too():
    from dcji_pin.errors import RolloutBudget

    problem = _paper("trident_snake_body")
    assert plan(problem).rollouts < 40                             # the plain plan fits
    with pytest.raises(RolloutBudget) as info:
        plan(problem, PlannerOptions(optimize="energy", max_rollouts=40))
    assert info.value.rollouts == 40
    with pytest.raises(ProblemError, match="optimize_start"):
        plan(problem, PlannerOptions(optimize="energy", optimize_start="zero"))


@pytest.mark.parametrize("name", ["trident_snake_body", "trident_snake_joint"])
def test_the_optimisation_from_a_coarse_grid_reaches_the_one_grid_optimum(name):
    """plan(optimize="energy") plans and optimises on the coarse grid of 26 steps first,
    then finishes on 100: the same optimum as everything on 100 steps (coarse_steps=0), by
    the test's own energy quadrature and integration, with most of the optimisation's
    rollouts on the coarse grid."""
    problem = _paper(name)
    seq = plan(problem, PlannerOptions(optimize="energy"))
    one = plan(problem, PlannerOptions(optimize="energy", coarse_steps=0))
    assert seq.strategy["coarse_steps"] == 26 and "coarse_steps" not in one.strategy
    assert "coarse" not in one.stages
    assert _own_energy(problem, seq.lam) == pytest.approx(_own_energy(problem, one.lam),
                                                          rel=1e-5)
    record = seq.stages["objective"]
    coarse, fine = record["grids"]
    assert (coarse["steps"], fine["steps"]) == (26, 100) == (record["before_steps"],
                                                             record["steps"])
    assert record["before"] == seq.stages["coarse"]["objective"]["before"]
    assert record["rollouts"] == coarse["rollouts"] + fine["rollouts"]
    assert fine["rollouts"] <= 6 < coarse["rollouts"]       # the fine grid only finishes it
    assert seq.steps == 100 and seq.success and end_point_error(seq) < 1e-6
    assert seq.final_error <= 1e-9


def test_the_coarse_grid_rule_and_its_checks():
    from dcji_pin.planning.pipeline import coarse_steps

    basis = _paper("trident_snake_body").basis                   # k = 5 functions per input
    assert coarse_steps(PlannerOptions(), basis) == 26           # ⌈100 / 4⌉, even
    assert coarse_steps(PlannerOptions(steps=30), basis) == 10   # at least 2k
    assert coarse_steps(PlannerOptions(steps=200), basis) == 50
    assert coarse_steps(PlannerOptions(coarse_steps=40), basis) == 40
    assert coarse_steps(PlannerOptions(coarse_steps=0), basis) == 0
    assert coarse_steps(PlannerOptions(coarse_steps=100), basis) == 0   # not coarser
    for bad in (-1, True, 2.5, "26"):
        with pytest.raises(ProblemError, match="coarse_steps"):
            PlannerOptions(coarse_steps=bad).validate()
    with pytest.raises(ProblemError, match="coarse_steps"):       # R(λ) would be singular
        coarse_steps(PlannerOptions(coarse_steps=4), basis)


def test_a_failure_on_the_coarse_grid_falls_back_to_one_grid(monkeypatch):
    """A scheme that diverges on the coarse grid (every path, the alternatives too): an event
    says so and everything runs on 100 steps; from λ0, the coarse attempt may use
    attempt_work rollouts of its own grid (26/100 of the work) and then the plan's way runs
    (no second attempt from λ0 on 100 steps)."""
    from dcji_pin.planning import planner
    from dcji_pin.planning.schemes import SCHEME_RUN, Homotopy

    problem = _paper("trident_snake_body")
    real = SCHEME_RUN["homotopy"]

    class FailsWhenCoarse(Homotopy):
        def run(self, state, leg):
            if state.rollout.steps < 100:
                raise Diverged(0, 1.0, "a grid too coarse for the motion", state.partial())
            return super().run(state, leg)

    monkeypatch.setitem(planner.SCHEME_RUN, "homotopy", FailsWhenCoarse())
    result = plan(problem, PlannerOptions(optimize="energy", restarts=2))
    failed = [e for e in result.events if "coarse grid of 26 steps: Diverged" in e]
    assert len(failed) == 1 and failed[0].endswith("all of it on 100 steps instead")
    monkeypatch.setitem(planner.SCHEME_RUN, "homotopy", real)
    lam0 = plan(problem, PlannerOptions(optimize="energy", attempt_work=8,
                                        optimize_start="lam0"))
    failed += [e for e in lam0.events if "coarse grid of 26 steps: RolloutBudget" in e]
    assert len(failed) == 2 and "of 2.08 allowed" in failed[1]      # 8 · 26 / 100
    assert failed[1].endswith("all of it on 100 steps from the plan instead")
    for r in (result, lam0):
        assert r.strategy["path"] == "straight"                    # no λ0 attempt after it
        assert "coarse_steps" not in r.strategy and "coarse" not in r.stages
        assert _own_energy(problem, r.lam) < 0.305                 # IPOPT's optimum 0.30093
        assert r.success and end_point_error(r) < 1e-6
