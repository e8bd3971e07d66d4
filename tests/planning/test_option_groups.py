"""PlannerOptions in groups: flat keywords and attributes as before, groups reachable from
plan(), sweep files, the CLI and results.json."""

from __future__ import annotations

import json
from dataclasses import fields, replace

import pytest
from scenarios import parking

from dcji_pin.errors import ProblemError
from dcji_pin.planning import pipeline
from dcji_pin.planning.optimize import OptimizeOptions
from dcji_pin.planning.option_groups import (
    CertificationOptions,
    ContinuationOptions,
    LimitOptions,
)
from dcji_pin.planning.options import FLAT_FIELDS, GROUPS, PlannerOptions, with_options
from dcji_pin.planning.planner import plan
from dcji_pin.planning.problem import Problem
from dcji_pin.planning.state_constraints import EnforceOptions

# the flat fields before the groups, in their order (a field lost or renamed fails here)
OLD_FIELDS = (
    "inverse scheme tol steps gamma_dtheta max_iterations damping singular_rtol on_singular "
    "divergence_factor switch_error flow_rtol ds0 ds_min ds_max corrector_tol order pece "
    "stiff_condition tol_continuous steps_max refine replan_error replan_error_mp "
    "continuous_rtol stall_window rest_perturbation restarts restart_perturbation seed "
    "max_rollouts attempt_work optimize optimize_start coarse_steps kernel memory_limit "
    "time_limit flag_speed flag_grid").split()


def test_every_old_field_is_a_flat_field_with_its_old_default():
    assert sorted(FLAT_FIELDS) == sorted(OLD_FIELDS)
    options = PlannerOptions()
    defaults = {f.name: f.default for name in ("continuation", "certification", "recovery",
                                               "optimization", "limits")
                for f in fields(GROUPS[name])}
    for name in OLD_FIELDS:
        assert getattr(options, name) == defaults[name]
        assert getattr(PlannerOptions, name) == defaults[name]   # the class reads defaults
    assert (options.tol, options.steps, options.steps_max, options.flag_speed) == \
        (1e-9, 100, 6400, 100.0)


def test_flat_keywords_land_in_their_groups():
    options = PlannerOptions(inverse="mp", tol=1e-8, steps=50, tol_continuous=1e-7,
                             restarts=2, optimize="energy", kernel="python")
    assert options.continuation == ContinuationOptions(inverse="mp", tol=1e-8, steps=50)
    assert options.certification == CertificationOptions(tol_continuous=1e-7)
    assert options.recovery.restarts == 2 and options.optimization.optimize == "energy"
    assert options.limits == LimitOptions(kernel="python")
    assert options == PlannerOptions(continuation=ContinuationOptions(inverse="mp", tol=1e-8,
                                                                      steps=50),
                                     certification=CertificationOptions(tol_continuous=1e-7),
                                     restarts=2, optimize="energy", kernel="python")
    # a flat keyword given with its group changes that group's field
    both = PlannerOptions(continuation=ContinuationOptions(steps=50), tol=1e-7)
    assert (both.steps, both.tol) == (50, 1e-7)


def test_replace_and_with_options_take_flat_fields_and_groups():
    options = PlannerOptions(inverse="mp", steps=50)
    changed = replace(options, tol=1e-7)
    assert (changed.inverse, changed.steps, changed.tol) == ("mp", 50, 1e-7)
    assert changed.minimize == options.minimize
    grouped = with_options(options, minimize=OptimizeOptions(max_iterations=5), seed=3)
    assert (grouped.minimize.max_iterations, grouped.seed, grouped.steps) == (5, 3, 50)
    with pytest.raises(ProblemError) as exc:
        with_options(options, steps_max=10)
    assert exc.value.field == "steps_max"


@pytest.mark.parametrize("changes, field", [
    ({"tol": -1.0}, "tol"), ({"scheme": "newton"}, "scheme"), ({"inverse": "x"}, "inverse"),
    ({"steps": 0}, "steps"), ({"steps": 7000}, "steps_max"), ({"refine": "x"}, "refine"),
    ({"seed": True}, "seed"), ({"attempt_work": 0.0}, "attempt_work"),
    ({"optimize": "speed"}, "optimize"), ({"coarse_steps": -1}, "coarse_steps"),
    ({"kernel": "gpu"}, "kernel"), ({"memory_limit": 0}, "memory_limit"),
    ({"flag_grid": -1.0}, "flag_grid"), ({"order": 7}, "order"),
    ({"minimize": OptimizeOptions(method="newton")}, "minimize.method"),
    ({"enforce": EnforceOptions(factor="2")}, "enforce.factor"),
    ({"enforce": EnforceOptions(max_iterations=True)}, "enforce.max_iterations"),
    ({"minimize": {"method": "sqp"}}, "minimize"),
    ({"limits": CertificationOptions()}, "limits"),
])
def test_validation_names_the_field(changes, field):
    with pytest.raises(ProblemError) as exc:
        PlannerOptions(**changes).validate()
    assert exc.value.field == field


def test_an_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="stepz"):
        PlannerOptions(stepz=10)
    with pytest.raises(AttributeError):
        PlannerOptions().stepz  # noqa: B018


def test_the_dict_round_trips_through_json_and_old_dicts_load():
    options = PlannerOptions(inverse="mp", tol=3e-10, ds0=0.1 / 3, time_limit=2.5,
                             minimize=OptimizeOptions(method="flow", mu=0.1 + 0.2),
                             enforce=EnforceOptions(method="nullspace", factor=1.5))
    text = json.dumps(options.to_dict())
    back = PlannerOptions.from_dict(json.loads(text)).validate()
    assert back == options and json.dumps(back.to_dict()) == text
    old = {k: v for k, v in options.to_dict().items() if k not in ("minimize", "enforce")}
    old["an_option_of_another_version"] = 1
    loaded = PlannerOptions.from_dict(old).validate()
    assert loaded == replace(options, minimize=OptimizeOptions(), enforce=EnforceOptions())


def _spy(monkeypatch, name: str) -> list:
    """Record the ``options`` the pipeline gives ``name`` (then run it)."""
    seen, real = [], getattr(pipeline, name)

    def spy(*args, **kwargs):
        seen.append(kwargs["options"] if "options" in kwargs else args[3])
        return real(*args, **kwargs)

    monkeypatch.setattr(pipeline, name, spy)
    return seen


@pytest.mark.parametrize("start", ["plan", "lam0"])
def test_plan_gives_the_minimize_group_to_the_optimiser(diff_drive, monkeypatch, start):
    seen = _spy(monkeypatch, "minimize")
    group = OptimizeOptions(max_iterations=150, ftol=2e-6)
    problem = Problem.from_system(diff_drive, goal=(0.5, 0.2, 0.3))
    result = plan(problem, PlannerOptions(optimize="energy", optimize_start=start,
                                          coarse_steps=0, minimize=group))
    assert result.success and seen and all(s is group for s in seen)
    assert result.options.minimize is group


def test_plan_gives_the_enforce_group_to_the_constraint_stage(diff_drive, monkeypatch):
    seen = _spy(monkeypatch, "enforce")
    group = EnforceOptions(max_iterations=90)
    result = plan(parking(diff_drive), PlannerOptions(enforce=group))
    assert result.success and seen and all(s is group for s in seen)


def test_the_defaults_go_to_the_stages_unchanged(diff_drive, monkeypatch):
    seen = _spy(monkeypatch, "enforce")
    plan(parking(diff_drive))
    assert seen and all(s == EnforceOptions() for s in seen)
