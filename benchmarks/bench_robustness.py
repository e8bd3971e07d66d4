"""Robustness (issue #12): how often the planner succeeds, and how it fails, on random goals.

A study, not a pass/fail test: it measures what the planner does today, against the issue's
targets (≥ 29 of 30 certified successes per model and inverse; TIAGo with the DC inverse in
≤ 60 rollouts; the paper's four cells ≤ 40 rollouts each).

* 30 seeded random goals per shipped model (:func:`benchmarks._runner.random_goals`), DC and
  MP, default options otherwise (the model file's problem: q0, T, basis, λ0):
  ``trident_snake_body`` and ``trident_snake_joint`` |x|, |y| ≤ 0.6 m, |θ| ≤ π;
  ``diff_drive`` the base pose in the same box (with the model file's λ0: moving forward);
  ``tiago`` the tool position within ±0.3 m per axis of its start;
* which path produced each plan: the straight output segment or an alternative after it
  failed (a corner path, a moving start, a random waypoint: :func:`dcji_pin.planning.planner.alternatives`),
  with its rollouts; every failure by its type, and the list of failures (each bounded by the
  budgets ``max_rollouts`` and ``attempt_work``);
* TIAGo's default problem with DC and MP: rollouts, seconds, and whether the homotopy took
  the stiff steps (:mod:`dcji_pin.planning.schemes.stiff`, cond R(λ0) > ``stiff_condition``).

    python -m benchmarks.bench_robustness [--quick] [--markdown out.md] [--json out.json]
"""

from __future__ import annotations

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_robustness.py
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import time

from benchmarks import _runner
from benchmarks._runner import (
    GOAL_SEED,
    GoalRun,
    Study,
    Table,
    e,
    main_for,
    num,
    paper_runs,
    progress,
    random_goals,
    run_goal,
    system,
    verdict,
)
from benchmarks.bench_certified import failures_text, goal_summary
from dcji_pin.errors import DcjiError
from dcji_pin.planning.planner import PlannerOptions, Problem, plan

MODELS = ("trident_snake_body", "trident_snake_joint", "diff_drive", "diff_drive_unicycle",
          "tiago", "car")
REGIONS = {"trident_snake_body": "|x|, |y| ≤ 0.6 m, |θ| ≤ π (base pose)",
           "trident_snake_joint": "|x|, |y| ≤ 0.6 m, |θ| ≤ π (base pose)",
           "diff_drive": "|x|, |y| ≤ 0.6 m, |θ| ≤ π (base pose), the model file's λ0",
           "diff_drive_unicycle": "|x|, |y| ≤ 0.6 m, |θ| ≤ π (base pose), the model file's λ0",
           "tiago": "tool position: its start ± 0.3 m per axis",
           "car": "x, y, θ, steering: the start ± 0.3 (m, rad) per output"}
TARGET_SUCCESS = 29
"""Of 30 goals."""
TARGET_TIAGO_DC_ROLLOUTS = 60
TARGET_PAPER_ROLLOUTS = 40


def _plans(name: str, inverse: str, n: int) -> list[tuple[GoalRun, dict]]:
    """The first ``n`` random goals of ``name`` planned with ``inverse`` (default options):
    (the :class:`GoalRun`, the plan's ``strategy`` or {} on failure), computed once per process
    and shared with the other studies (:func:`benchmarks._runner.goal_runs`)."""
    key = (name, inverse, n)
    if key not in _PLANS:
        options = PlannerOptions(inverse=inverse)
        out = []
        for i, goal in enumerate(random_goals(name, n)):
            run, res = run_goal(name, inverse, i, goal, options)
            out.append((run, dict(res.strategy) if res is not None else {}))
        _PLANS[key] = out
        _runner._GOAL_RUNS.setdefault((name, inverse, n, repr(options)), [r for r, _ in out])
    return _PLANS[key]


_PLANS: dict[tuple, list] = {}


def _how(strategy: dict) -> str:
    """"straight", or the alternative that produced the plan ("corner (1, 2)", "start 3")."""
    return strategy.get("alternative", strategy.get("path", "")) if strategy else ""


def success_section(study: Study, n: int) -> list:
    """Successes and failures by type, per model and inverse; what produced each plan."""
    summaries, failures, bent = [], [], []
    for name in MODELS:
        for inverse in ("dc", "mp"):
            progress(f"robustness: {n} goals, {name} {inverse}")
            plans = _plans(name, inverse, n)
            runs = [r for r, _ in plans]
            s = goal_summary(runs)
            target = n - (30 - TARGET_SUCCESS) * n // 30
            hows = [_how(st) for r, st in plans if r.success]
            s.update(region=REGIONS[name], target=target, met=s["successes"] >= target,
                     straight=hows.count("straight"), bent=len(hows) - hows.count("straight"),
                     max_failure_seconds=max((r.seconds for r in runs if not r.success),
                                             default=float("nan")))
            summaries.append(s)
            failures += [r for r in runs if not r.success]
            bent += [(r, _how(st)) for r, st in plans if r.success and _how(st) != "straight"]
    met = all(s["met"] for s in summaries)
    study.add("### Success on random goals",
              f"{n} seeded random goals per model (seed {GOAL_SEED}; one generator per model, "
              f"the same goals for DC and MP), default options, each model file's default "
              f"problem otherwise (q0, T, basis, λ0). A success is a certified one (continuous "
              f"error ≤ 1e-6). 'straight / other': the successes planned on the straight output "
              f"segment and by an alternative after it failed (a corner path, a moving start, "
              f"a random waypoint: dcji_pin.planning.planner.alternatives). Seconds and rollouts "
              f"are medians over the successes (max: the largest); 'failure s' is the longest "
              f"failure.",
              Table(["model", "goal region", "inverse", "successes", "straight / other",
                     "failures", "median s", "median rollouts", "max rollouts", "failure s",
                     "target"],
                    [[s["model"], s["region"], s["inverse"].upper(),
                      f"{s['successes']}/{s['total']}", f"{s['straight']} / {s['bent']}",
                      failures_text(s["failures"]), num(s["median_seconds"]),
                      num(s["median_rollouts"], "g"), s["max_rollouts"],
                      num(s["max_failure_seconds"]),
                      f"≥ {s['target']}: {verdict(s['met'])}"] for s in summaries]),
              study.target(f"≥ {TARGET_SUCCESS} of 30 random goals for every model and "
                           f"inverse", met,
                           f"{sum(s['successes'] for s in summaries)} of "
                           f"{sum(s['total'] for s in summaries)} goals in all; fewest "
                           f"{min(s['successes'] for s in summaries)}/{n}"))
    if bent:
        study.add("The plans made by an alternative (the straight path failed first):",
                  Table(["model", "inverse", "goal", "y_d", "path", "rollouts", "seconds",
                         "final steps"],
                        [[r.model, r.inverse.upper(), r.index,
                          "(" + ", ".join(f"{x:.3f}" for x in r.goal) + ")", how, r.rollouts,
                          num(r.seconds), r.steps] for r, how in bent]))
    if failures:
        study.add("The failures (goal in output units; the error's message, shortened):",
                  Table(["model", "inverse", "goal", "y_d", "type", "seconds", "message"],
                        [[r.model, r.inverse.upper(), r.index,
                          "(" + ", ".join(f"{x:.3f}" for x in r.goal) + ")", r.failure,
                          num(r.seconds), r.message.replace("|", "/").replace("\n", " ")]
                         for r in failures]))
    study.records["success"] = {"n": n, "summaries": summaries, "failures": failures,
                                "alternatives": [{"run": r, "path": how} for r, how in bent],
                                "target": TARGET_SUCCESS, "met": met}
    return summaries


HOLDOUT_SEED = 7
"""The seed of the held-out joint-input goals: the order of the alternatives was chosen on the
failures of the main seed's goals, so their success is checked on goals not used for it."""


def holdout_section(study: Study, n: int) -> None:
    """``trident_snake_joint``, DC and MP, on ``n`` random goals of :data:`HOLDOUT_SEED`."""
    rows = []
    for inverse in ("dc", "mp"):
        progress(f"robustness: {n} held-out goals, trident_snake_joint {inverse}")
        options = PlannerOptions(inverse=inverse)
        plans = []
        for i, goal in enumerate(random_goals("trident_snake_joint", n, seed=HOLDOUT_SEED)):
            run, res = run_goal("trident_snake_joint", inverse, i, goal, options)
            plans.append((run, _how(dict(res.strategy)) if res is not None else ""))
        ok = [(r, how) for r, how in plans if r.success]
        fails: dict[str, int] = {}
        for r, _ in plans:
            if not r.success:
                fails[r.failure] = fails.get(r.failure, 0) + 1
        rows.append({"inverse": inverse, "total": n, "successes": len(ok),
                     "straight": sum(how == "straight" for _, how in ok),
                     "failures": fails, "runs": [r for r, _ in plans]})
    study.add("### Held-out goals",
              f"`trident_snake_joint`, {n} random goals of another seed ({HOLDOUT_SEED}), "
              f"default options: the alternatives' order was chosen on the failures above, so "
              f"this is their success on goals not used to choose it.",
              Table(["inverse", "successes", "straight / other", "failures"],
                    [[r["inverse"].upper(), f"{r['successes']}/{r['total']}",
                      f"{r['straight']} / {r['successes'] - r['straight']}",
                      failures_text(r["failures"])] for r in rows]))
    study.records["holdout"] = {"seed": HOLDOUT_SEED, "rows": rows}


def tiago_section(study: Study, steps: int | None) -> None:
    """TIAGo's default problem with the DC and the MP inverse."""
    rows = []
    problem = Problem.from_system(system("tiago"))
    for inverse in ("dc", "mp"):
        progress(f"robustness: tiago default problem, {inverse}")
        options = PlannerOptions(inverse=inverse) if steps is None else \
            PlannerOptions(inverse=inverse, steps=steps)
        t0 = time.perf_counter()
        try:
            res = plan(problem, options)
        except DcjiError as exc:
            rows.append({"inverse": inverse, "success": False, "failure": type(exc).__name__,
                         "rollouts": 0, "seconds": time.perf_counter() - t0,
                         "steps": 0, "continuous_error": float("nan"),
                         "mobility_sigma_min": float("nan"), "scheme": ""})
            continue
        stiff = [ev for ev in res.events if "linearly implicit homotopy" in ev]
        rows.append({"inverse": inverse, "success": res.success, "failure": "",
                     "rollouts": res.rollouts, "seconds": time.perf_counter() - t0,
                     "steps": res.steps, "continuous_error": res.continuous_error,
                     "mobility_sigma_min": res.conditioning["mobility_sigma_min"],
                     "scheme": ("stiff steps: " + stiff[0].split(": ", 1)[1]) if stiff
                     else "explicit homotopy"})
    dc = rows[0]
    met = dc["success"] and dc["rollouts"] <= TARGET_TIAGO_DC_ROLLOUTS
    study.add("### TIAGo, the model file's problem",
              f"`tiago`'s default problem (tool to ("
              f"{', '.join(f'{x:.3f}' for x in problem.goal)}) m, T = "
              f"{problem.basis.T:g} s, s = {problem.basis.s}"
              + ("" if steps is None else f", {steps} RK4 steps") + "):",
              Table(["inverse", "success", "rollouts", "seconds", "final steps",
                     "‖e‖ continuous", "min σ_min of the mobility matrix", "scheme"],
                    [[r["inverse"].upper(), "yes" if r["success"] else r["failure"],
                      r["rollouts"], num(r["seconds"]), r["steps"], e(r["continuous_error"]),
                      e(r["mobility_sigma_min"]), r["scheme"]] for r in rows]),
              study.target(f"TIAGo DC ≤ {TARGET_TIAGO_DC_ROLLOUTS} rollouts", met,
                           f"{dc['rollouts']} rollouts"))
    study.records["tiago"] = {"rows": rows, "target_rollouts": TARGET_TIAGO_DC_ROLLOUTS,
                              "met": met}


def paper_rollouts_section(study: Study, repeats: int) -> None:
    """The paper's four cells' rollouts (the runs of the certified study)."""
    report = paper_runs(repeats)[-1]
    cells = {f"{c.inputs} {c.inverse}": c.result.rollouts for c in report.cases}
    met = all(v <= TARGET_PAPER_ROLLOUTS for v in cells.values())
    study.add(study.target(f"the paper's four cells ≤ {TARGET_PAPER_ROLLOUTS} rollouts each",
                           met, ", ".join(f"{k} {v}" for k, v in cells.items())))
    study.records["paper_rollouts"] = {"cells": cells, "target": TARGET_PAPER_ROLLOUTS,
                                       "met": met}


def run(quick: bool) -> Study:
    """The study (quick: one goal per model and inverse, TIAGo at 24 RK4 steps)."""
    study = Study("robustness", "Robustness: success on random goals")
    success_section(study, 1 if quick else 30)
    holdout_section(study, 1 if quick else 30)
    tiago_section(study, 24 if quick else None)
    paper_rollouts_section(study, 1 if quick else 3)
    return study


if __name__ == "__main__":
    main_for(run, "bench_robustness")
