"""Null-space optimisation: lower energy, the end point kept — checked by the tests' own
integration of the optimised controls and their own energy quadrature."""

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from independent import input_matrix, integrate, output
from scipy.integrate import solve_ivp

import dcji_pin
from dcji_pin.errors import DcjiError, ProblemError
from dcji_pin.motion.costs import Energy, PythonCost, evaluate
from dcji_pin.motion.rollout import Rollout
from dcji_pin.planning.optimize import METHODS, OptimizeOptions, minimize
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.planning.schemes.base import Continuation

GOAL = (0.5, 0.5, math.pi)


def paper_problem(name):
    s = dcji_pin.load(name)
    return Problem.from_system(s, goal=GOAL, T=2.0, harmonics=2, family="trig",
                               normalized=False, c0=np.zeros(s.nv), lam0="zero")


@pytest.fixture(scope="module", params=["trident_snake_body", "trident_snake_joint"])
def planned(request):
    problem = paper_problem(request.param)
    options = PlannerOptions()
    return problem, options, plan(problem, options)


def context(problem, options, result):
    ctx = Continuation(problem, options, None)
    ctx.use_grid(result.steps)
    return ctx, ctx.evaluate(result.lam, 0)


def independent_energy(problem, lam):
    """∫ uᵀ Gᵀ M G u dt along the accurate motion: DOP853 on ċ = G(c) u with the energy as an
    extra state, G from tests/independent.py, M by CRBA on the Pinocchio model directly."""
    system, basis = problem.system, problem.basis
    G = input_matrix(system)
    model = system.robot.model
    data = model.createData()

    def rhs(t, z):
        c = z[:-1]
        v = G(c) @ basis.u(lam, t)
        M = pin.crba(model, data, system.robot.q_from_coordinates(c))
        M = np.triu(M) + np.triu(M, 1).T
        return np.r_[v, v @ M @ v]

    sol = solve_ivp(rhs, (0.0, basis.T), np.r_[problem.c0, 0.0], method="DOP853",
                    rtol=1e-12, atol=1e-13)
    return float(sol.y[-1, -1])


def test_energy_drops_and_the_end_point_stays(planned):
    problem, options, result = planned
    ctx, E = context(problem, options, result)
    lam, E_opt, report = minimize(ctx, result.lam, E, Energy())
    # the energy of the plain plan and of the optimised one, by the tests' own quadrature
    e_before = independent_energy(problem, result.lam)
    e_after = independent_energy(problem, lam)
    assert report["before"] == pytest.approx(e_before, rel=1e-5)
    assert report["after"] == pytest.approx(e_after, rel=1e-5)
    assert e_after < 0.9 * e_before  # the paper's problem: at least 10 % less energy
    # on the grid: a fresh rollout of λ reaches y_d within tol
    K = Rollout(problem.system, problem.basis, problem.c0, result.steps).K(lam)
    assert np.linalg.norm(K - problem.goal) <= options.tol
    # on the continuous system: the tests' own integration of the optimised controls
    sol = integrate(problem, lam)
    y_T = output(problem.system, sol.y[:, -1])
    assert np.linalg.norm(y_T - problem.goal) <= 10 * options.tol_continuous
    assert report["objective"] == "energy" and report["method"] == "sqp"
    assert report["rollouts"] >= report["iterations"] >= 1
    assert report["stopped"] == "converged"
    np.testing.assert_array_equal(E_opt.K, Rollout(problem.system, problem.basis, problem.c0,
                                                   result.steps).K(lam))


def test_first_order_point_on_the_goal_manifold(planned):
    """At the optimum ∇E lies in the row space of J (no descent direction along K = y_d)."""
    problem, options, result = planned
    ctx, E = context(problem, options, result)
    lam, _, _ = minimize(ctx, result.lam, E, Energy(), options=OptimizeOptions(ftol=1e-10))
    cv = evaluate(ctx.rollout, lam, [Energy()], metric=True)
    J, g, R = cv.endogenous.J, cv.gradient[0], cv.endogenous.R
    # the tangential part of the gradient in the metric R, against the gradient itself
    RiJt = np.linalg.solve(R, J.T)
    tangential = np.linalg.solve(R, g) - RiJt @ np.linalg.solve(J @ RiJt, J @ np.linalg.solve(R, g))
    assert np.sqrt(tangential @ R @ tangential) <= 2e-3 * np.sqrt(g @ np.linalg.solve(R, g))


@pytest.mark.parametrize("method", [m for m in METHODS if m != "sqp"])
def test_other_methods_lower_the_energy_on_the_goal(method):
    problem = paper_problem("trident_snake_body")
    options = PlannerOptions()
    result = plan(problem, options)
    ctx, E = context(problem, options, result)
    lam, _, report = minimize(ctx, result.lam, E, Energy(),
                              options=OptimizeOptions(method=method, max_iterations=15))
    assert report["method"] == method
    assert report["after"] < report["before"]
    assert independent_energy(problem, lam) < independent_energy(problem, result.lam)
    K = Rollout(problem.system, problem.basis, problem.c0, result.steps).K(lam)
    assert np.linalg.norm(K - problem.goal) <= options.tol


def test_keep_holds_a_penalty_near_zero():
    """A penalty ∫ max(|ω| − ω_max, 0)² dt on the body's turning rate (a PythonCost) held by
    μ: the optimised controls' worst excess (sampled finely) is a small part of the free
    optimum's, and the energy lies between the free optimum's and the plain plan's.
    ω_max lies between π/2 (∫ω dt = θ(T) = π over T = 2 s: the least possible peak) and the
    free optimum's peak."""
    problem = paper_problem("trident_snake_body")
    options = PlannerOptions()
    result = plan(problem, options)
    free_ctx, E = context(problem, options, result)
    lam_free, _, free = minimize(free_ctx, result.lam, E, Energy())
    u_free = problem.basis.u(lam_free, np.linspace(0, 2, 801))[:, 2]
    w_max = math.pi / 2 + 0.5 * (np.abs(u_free).max() - math.pi / 2)  # binds, feasible

    def ell(t, c, q, u):
        x = max(abs(u[2]) - w_max, 0.0)
        return x ** 2

    def l_u(t, c, q, u):
        x = max(abs(u[2]) - w_max, 0.0)
        return [0.0, 0.0, 2 * x * np.sign(u[2])]

    penalty = PythonCost("omega_bound", ell, None, l_u)
    ctx, E = context(problem, options, result)
    lam, _, report = minimize(ctx, result.lam, E, Energy(), keep=[penalty],
                              options=OptimizeOptions(mu=1e4))
    u = problem.basis.u(lam, np.linspace(0, 2, 801))[:, 2]
    excess_free = np.abs(u_free).max() - w_max
    assert excess_free > 0.05
    assert np.abs(u).max() - w_max <= 0.05 * excess_free
    assert report["after"] > free["after"]
    assert report["after"] < report["before"]
    assert set(report["keep"]) == {"omega_bound"}
    K = Rollout(problem.system, problem.basis, problem.c0, result.steps).K(lam)
    assert np.linalg.norm(K - problem.goal) <= options.tol


def test_energy_never_above_the_plain_plan_on_the_diff_drive():
    system = dcji_pin.load("diff_drive")
    for goal in ([0.4, 0.2, 0.3], [0.2, -0.3, -0.5]):
        problem = Problem.from_system(system, goal=goal)
        options = PlannerOptions()
        result = plan(problem, options)
        ctx, E = context(problem, options, result)
        lam, _, report = minimize(ctx, result.lam, E, Energy())
        assert report["after"] <= report["before"]
        assert independent_energy(problem, lam) <= independent_energy(problem, result.lam) * (
            1 + 1e-6)
        y_T = output(system, integrate(problem, lam).y[:, -1])
        assert np.linalg.norm(y_T - problem.goal) <= 10 * options.tol_continuous


def test_options_are_checked():
    with pytest.raises(ProblemError, match="method"):
        OptimizeOptions(method="newton").validate()
    with pytest.raises(ProblemError, match="mu"):
        OptimizeOptions(mu=-1.0).validate()
    with pytest.raises(ProblemError, match="max_iterations"):
        OptimizeOptions(max_iterations=0).validate()
    with pytest.raises(ProblemError, match="stop_error"):
        OptimizeOptions(stop_error=0.0).validate()
    with pytest.raises(ProblemError, match="optimize"):
        PlannerOptions(optimize="time").validate()
    with pytest.raises(ProblemError, match="RunningCost"):
        PlannerOptions(optimize=len).validate()
    assert PlannerOptions(optimize="energy").validate().optimize == "energy"
    cost = PythonCost("c", l=lambda t, c, q, u: 0.0)
    assert PlannerOptions(optimize=cost).validate().optimize is cost


def test_sqp_from_off_the_goal_returns_a_plan_of_lower_energy():
    """The merit SQP may start off K = y_d (here ‖e‖ ~ 1e-2): it returns λ within tol on a
    fresh rollout, at the optimum of the start on the goal."""
    problem = paper_problem("trident_snake_body")
    options = PlannerOptions()
    result = plan(problem, options)
    ctx, _ = context(problem, options, result)
    off = result.lam + 0.02 * np.random.default_rng(3).standard_normal(result.lam.size)
    rollout = Rollout(problem.system, problem.basis, problem.c0, result.steps)
    assert np.linalg.norm(rollout.K(off) - problem.goal) > 1e-3
    lam, _, report = minimize(ctx, off, ctx.evaluate(off, 0), Energy())
    assert report["stopped"] == "converged"
    assert np.linalg.norm(rollout.K(lam) - problem.goal) <= options.tol
    _, _, reference = minimize(*context(problem, options, result)[:1], result.lam,
                               ctx.evaluate(result.lam, 0), Energy())
    assert report["after"] == pytest.approx(reference["after"], rel=1e-5)
    assert independent_energy(problem, lam) < independent_energy(problem, result.lam)


def test_the_docs_example_runs(tmp_path):
    import re
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    page = (root / "docs" / "optimization.md").read_text(encoding="utf-8")
    (code,) = re.findall(r"```python\n(.*?)```", page, re.S)
    (tmp_path / "example.py").write_text(code, encoding="utf-8")
    proc = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "('energy', 'x_squared')" in proc.stdout


def test_bench_energy_quick(tmp_path):
    """The benchmark's quick run (only with casadi): our E within 1 % of IPOPT's, the end
    point exact, the transcription equal to our rollout, the page block written."""
    pytest.importorskip("casadi")
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    page = tmp_path / "page.md"
    page.write_text("# x\n\n<!-- bench_energy:begin -->\nold\n<!-- bench_energy:end -->\n",
                    encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "benchmarks.bench_energy", "--quick",
                           "--page", str(page), "--json", str(tmp_path / "b.json")],
                          cwd=root, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "b.json").read_text())["studies"]["energy"]
    assert data["body_fairness"] < 1e-12
    rows = {r["solver"]: r for r in data["rows"]["body"]}
    ipopt = rows["IPOPT symbolic, exact Hessian"]
    for label in ('plan(optimize="energy")', "plan + minimize (sqp)"):
        ours = rows[label]
        assert ours["grid_error"] <= 1e-9 and ours["continuous_error"] <= 1e-6
        assert ours["E"] < ours["E_plan"]
        if ipopt["grid_error"] is not None and ipopt["grid_error"] <= 1e-8:
            assert ours["E"] <= 1.01 * ipopt["E"]
    assert rows['plan(optimize="energy")']["certified_error"] <= 1e-6
    text = page.read_text()
    assert "old" not in text and '| plan(optimize="energy") |' in text
    assert "| plan + minimize (sqp) |" in text


def test_inner_tolerance_still_returns_a_plan_within_tol():
    problem = paper_problem("trident_snake_body")
    options = PlannerOptions()
    result = plan(problem, options)
    ctx, E = context(problem, options, result)
    lam, _, report = minimize(ctx, result.lam, E, Energy(),
                              options=OptimizeOptions(inner_tol=1e-6))
    K = Rollout(problem.system, problem.basis, problem.c0, result.steps).K(lam)
    assert np.linalg.norm(K - problem.goal) <= options.tol
    assert report["after"] < 0.9 * report["before"]
    with pytest.raises(ProblemError, match="inner_tol"):
        OptimizeOptions(inner_tol=-1.0).validate()


@settings(max_examples=4, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(x=st.floats(-0.5, 0.5), y=st.floats(-0.5, 0.5), theta=st.floats(-3.0, 3.0))
def test_property_optimised_plan_is_a_plan_and_never_costs_more(x, y, theta):
    """On random body-input goals: the optimised λ reaches y_d within tol on the grid and
    within tol_continuous on the tests' own accurate motion, and costs no more energy (by
    the tests' own quadrature) than the plain DCJI plan."""
    assume(math.hypot(x, y) >= 0.2)  # a real motion, not the start itself
    system = dcji_pin.load("trident_snake_body")
    problem = Problem.from_system(system, goal=[x, y, theta], c0=np.zeros(system.nv))
    options = PlannerOptions()
    try:
        result = plan(problem, options)
    except DcjiError:
        assume(False)  # the planner's failures are another study's subject
    ctx, E = context(problem, options, result)
    lam, _, _ = minimize(ctx, result.lam, E, Energy())
    K = Rollout(problem.system, problem.basis, problem.c0, result.steps).K(lam)
    assert np.linalg.norm(K - problem.goal) <= options.tol
    y_T = output(system, integrate(problem, lam).y[:, -1])
    assert np.linalg.norm(y_T - problem.goal) <= 10 * options.tol_continuous
    assert independent_energy(problem, lam) <= independent_energy(problem, result.lam) * (
        1 + 1e-6)


def test_a_carried_curvature_finishes_on_the_fine_grid_what_the_coarse_one_began():
    """The joint-input optimum of 26 RK4 steps, polished on 100: the SQP that starts with the
    coarse run's BFGS model (Curvature) needs one or two iterations, one that starts at 2R
    several; both land on the same optimum and on K = y_d (the test's own rollout)."""
    from dcji_pin.planning.optimize import Curvature

    problem = paper_problem("trident_snake_joint")
    coarse = plan(problem, PlannerOptions(steps=26))
    ctx = Continuation(problem, PlannerOptions(), None)
    ctx.use_grid(26)
    carried = Curvature()
    lam_c, _, first = minimize(ctx, coarse.lam, ctx.evaluate(coarse.lam, 0), Energy(),
                               curvature=carried)
    assert carried.H.shape == (15, 15) and first["stopped"] == "converged"
    H_coarse = carried.H.copy()
    ctx.use_grid(100)
    runs = {}
    for label, curvature in (("carried", carried), ("fresh", None)):
        lam, _, report = minimize(ctx, lam_c, ctx.evaluate(lam_c, 0), Energy(),
                                  curvature=curvature)
        K = Rollout(problem.system, problem.basis, problem.c0, 100).K(lam)
        assert np.linalg.norm(K - problem.goal) <= 1e-9
        runs[label] = (report, independent_energy(problem, lam))
    assert runs["carried"][0]["iterations"] <= 2 < runs["fresh"][0]["iterations"]
    assert runs["carried"][1] == pytest.approx(runs["fresh"][1], rel=1e-6)
    assert not np.array_equal(carried.H, H_coarse)            # the SQP left its last model
    R = np.eye(4)
    np.testing.assert_array_equal(Curvature(H_coarse).start(R), 2 * R)   # another size: 2R
