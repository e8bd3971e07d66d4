"""``optimize = "torque"`` through the planner on the paper's joint-input problem: the plan
lowers ∫ τᵀ τ dt against the plain plan and keeps its end point certified, both checked by
the tests' own integration (scipy's DOP853 of eq. 44) and closed-form torques."""

from __future__ import annotations

import numpy as np
import pytest

import dcji_pin
from dcji_pin.planning.optimize import OptimizeOptions, _stalled
from dcji_pin.planning.planner import PlannerOptions, Problem, plan


def _torque_integral(result) -> float:
    """∫ τᵀ τ dt of a plan on the tests' own accurate motion (trapezoids, 801 instants)."""
    from independent import integrate
    from trident_closed_forms import G44, tau_closed_form

    basis = result.problem.basis
    t = np.linspace(0.0, basis.T, 801)
    c = integrate(result.problem, result.lam, t_eval=t).y.T
    tau = np.array([tau_closed_form(G44, ci, ui, udi) for ci, ui, udi in
                    zip(c, basis.u(result.lam, t), basis.u_rate(result.lam, t), strict=True)])
    return float(np.trapezoid((tau * tau).sum(axis=1), t))


@pytest.fixture(scope="module")
def plans():
    problem = Problem.from_system(dcji_pin.load("trident_snake_joint"))
    return plan(problem), plan(problem, PlannerOptions(optimize="torque"))


def test_optimize_torque_lowers_the_torques_and_keeps_the_end_point(plans):
    from independent import end_point_error

    plain, optimised = plans
    assert optimised.success and optimised.rollouts <= optimised.options.max_rollouts
    record = optimised.stages["objective"]
    assert record["objective"] == "torque" and record["after"] < record["before"]
    assert record["grids"][-1]["stopped"] in ("converged", "stalled")
    before, after = _torque_integral(plain), _torque_integral(optimised)
    assert after < 0.01 * before
    assert after == pytest.approx(record["after"], rel=0.05)
    assert end_point_error(optimised) <= 1e-6


def test_the_stall_rule():
    def stalled(opts, phis):
        return _stalled(opts, list(phis[:-1]), phis[-1])

    opts = OptimizeOptions(stall=1e-3, stall_window=2)
    assert not stalled(opts, [1.0, 0.5])  # fewer steps than the window
    assert not stalled(opts, [1.0, 0.9, 0.8])  # 20 % in two steps
    assert stalled(opts, [1.0, 0.9995, 0.999])  # 0.1 % in two steps
    assert not stalled(OptimizeOptions(), [1.0, 1.0, 1.0, 1.0] * 4)  # off by default
