"""Rest-to-rest plans: u(0) = 0 and/or u(T) = 0 exactly, planned in the subspace λ = Z μ."""

from __future__ import annotations

import json

import numpy as np
import pytest
from toml_writer import write_model
from trident_closed_forms import G44, tau_closed_form

import dcji_pin
from dcji_pin.cli import main
from dcji_pin.errors import ModelFileError, ProblemError
from dcji_pin.motion.basis import LegendreBasis, TrigBasis
from dcji_pin.motion.rest import RestBasis
from dcji_pin.motion.simulate import simulate_result
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.results.folder import load_result


@pytest.mark.parametrize("base", [TrigBasis(2.0, 3, 2, False), TrigBasis(5.0, 2, 1, True),
                                  LegendreBasis(3.0, 2, 4, True)])
@pytest.mark.parametrize("rest", ["start", "end", "both"])
def test_the_subspace_is_at_rest_and_a_basis_of_it(base, rest):
    rb = RestBasis(base, rest)
    Z = rb.Z
    assert np.allclose(Z.T @ Z, np.eye(rb.s), atol=1e-14)  # orthonormal columns
    mu = np.random.default_rng(0).standard_normal(rb.s)
    t = np.linspace(0.0, base.T, 9)
    assert np.allclose(rb.u(mu, t), base.u(Z @ mu, t), atol=1e-14)  # P(t) Z μ
    assert np.allclose(rb.u_rate(mu, t), base.u_rate(Z @ mu, t), atol=1e-13)
    if rest in ("start", "both") or base.family == "trig":
        assert np.abs(base.P(0.0) @ Z).max() <= 1e-15
    if rest in ("end", "both") or base.family == "trig":
        assert np.abs(base.P(base.T) @ Z).max() <= 1e-15
    # with the trig basis f(T) = f(0): one condition per input in every case
    conditions = 2 if (rest == "both" and base.family == "legendre") else 1
    assert rb.k == base.k - conditions


def test_trig_start_end_and_both_are_one_subspace():
    base = TrigBasis(2.0, 3, 2, False)
    Zs = [RestBasis(base, r).Z for r in ("start", "end", "both")]
    assert all(np.array_equal(Zs[0], Z) for Z in Zs)


def test_too_small_a_basis_and_a_bad_value_are_typed_errors(tmp_path):
    with pytest.raises(ProblemError) as info:
        RestBasis(TrigBasis(1.0, 1, 0), "start")
    assert info.value.field == "rest"
    system = dcji_pin.load("trident_snake_joint")
    with pytest.raises(ProblemError):
        Problem.from_system(system, rest="middle")
    data = {"robot": {"urdf": str(system.spec.robot.urdf)},
            "constraints": [{"type": "no_slip", "frame": f"wheel_{i}", "axis": "y"}
                            for i in (1, 2, 3)],
            "inputs": [{"joint": f"joint_{i}"} for i in (1, 2, 3)],
            "output": {"type": "base_pose"},
            "problem": {"goal": [0.5, 0.5, 3.0], "T": 2.0, "rest": "sometimes"}}
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(write_model(tmp_path, data))
    assert info.value.key == "problem.rest" and "none, start, end, both" in str(info.value)


def test_the_default_is_not_at_rest():
    problem = Problem.from_system(dcji_pin.load("trident_snake_joint"))
    assert not isinstance(problem.basis, RestBasis) and problem.basis.s == 15


def test_the_paper_problem_rest_to_rest(tmp_path, capsys):
    """The done-when of the issue: joint inputs, the paper's problem, --rest both."""
    out = tmp_path / "rest"
    assert main(["plan", "trident_snake_joint", "--rest", "both", "--out", str(out),
                 "--quiet", "--no-plots"]) == 0
    capsys.readouterr()
    data = json.loads((out / "results.json").read_text())
    assert data["success"] and data["continuous_error"] <= 1e-6
    assert data["basis"]["rest"] == "both" and data["basis"]["s"] == 12
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    u = table[:, [header.index(f"u{i}") for i in (1, 2, 3)]]
    assert np.abs(u[0]).max() <= 1e-12 and np.abs(u[-1]).max() <= 1e-12
    tau = table[:, [header.index(f"tau_joint_{i}") for i in (1, 2, 3)]]
    c = table[:, 1:7]
    result = load_result(out)
    udot = result.problem.basis.u_rate(result.lam, table[:, 0])
    expected = np.array([tau_closed_form(G44, ci, ui, udi)
                         for ci, ui, udi in zip(c, u, udot, strict=True)])
    assert np.abs(tau - expected).max() <= 1e-6 * np.abs(expected).max()
    assert np.isfinite(tau[0]).all() and np.abs(tau[0]).max() < 1.0  # no jump: finite at t = 0
    assert simulate_result(result).deviation <= 1e-6
    assert main(["simulate", str(out)]) == 0


def test_the_optimisation_keeps_the_rest():
    system = dcji_pin.load("trident_snake_body")
    problem = Problem.from_system(system, rest="both")
    result = plan(problem, PlannerOptions(optimize="energy"))
    assert result.success
    objective = result.stages["objective"]
    assert objective["after"] <= objective["before"]
    assert np.abs(result.trajectory.u[[0, -1]]).max() <= 1e-12
