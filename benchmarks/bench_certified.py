"""The certified end point (issue #11): what the guarantee costs on the paper and on random goals.

Three tables:

* the four cells of ``dcji-pin paper`` (:func:`dcji_pin.studies.paper.run_paper`): each cell's
  continuous error (the returned controls integrated by DOP853 on the continuous system),
  the RK4 grids tried, rollouts and seconds; the four cells' planning time (median of the
  runs) against the target ≤ 2 s with every cell ≤ 1e-6 on the continuous system;
* seeded random goals (:func:`benchmarks._runner.random_goals`) of both trident snake
  models, DC and MP, default options: successes, median / max seconds, the part of it on the
  first RK4 grid, rollouts, final step counts;
* for the goals the default (``refine = "auto"``) had to refine: the same goal with
  ``refine = "replan"`` (the flow's limit on the certified grid), and the path-length
  difference, i.e. how far the default plan is from the flow limit.

    python -m benchmarks.bench_certified [--quick] [--markdown out.md] [--json out.json]
"""

from __future__ import annotations

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_certified.py
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._runner import (
    GoalRun,
    Study,
    Table,
    e,
    goal_runs,
    main_for,
    median,
    num,
    paper_runs,
    progress,
    run_goal,
    signed,
)
from dcji_pin.planning.planner import PlannerOptions

TARGET_PLANNING_SECONDS = 2.0
TARGET_CONTINUOUS_ERROR = 1e-6
MODELS = ("trident_snake_body", "trident_snake_joint")
INVERSES = ("dc", "mp")


def paper_section(study: Study, repeats: int) -> None:
    """The four cells of ``dcji-pin paper``, certified."""
    reports = paper_runs(repeats)
    totals = [sum(c.result.seconds for c in r.cases) for r in reports]
    last = reports[-1]
    cells = []
    for c in last.cases:
        r = c.result
        cells.append({"cell": f"{c.inputs} {c.inverse}", "final_error": r.final_error,
                      "continuous_error": r.continuous_error, "steps": r.steps,
                      "grids": [g.steps for g in r.certificate.grids],
                      "rollouts": r.rollouts, "seconds": r.seconds,
                      "seconds_min": min(rep.cell(c.inputs, c.inverse).result.seconds
                                         for rep in reports),
                      "length": c.length})
    total = median(totals)
    worst = max(c["continuous_error"] for c in cells)
    met = total <= TARGET_PLANNING_SECONDS and worst <= TARGET_CONTINUOUS_ERROR
    study.add("### The paper's four cells",
              f"`dcji-pin paper`'s cells (trident snake, y_d = (0.5, 0.5, π), T = 2 s, s = 15, "
              f"default options: homotopy, 100 RK4 steps, tol_continuous = 1e-6), {repeats} "
              f"run(s); the table is the last run, 'min s' the best of the runs. 'grids' are "
              f"the RK4 step counts the certification tried.",
              Table(["cell", "‖e‖ on the grid", "‖e‖ continuous", "grids", "final steps",
                     "rollouts", "seconds", "min s", "length [m]"],
                    [[c["cell"], e(c["final_error"]), e(c["continuous_error"]),
                      " → ".join(str(n) for n in c["grids"]), c["steps"], c["rollouts"],
                      f"{c['seconds']:.2f}", f"{c['seconds_min']:.2f}", f"{c['length']:.6f}"]
                     for c in cells]),
              study.target(f"`dcji-pin paper`'s four cells ≤ {TARGET_PLANNING_SECONDS:g} s of "
                           f"planning, every cell ≤ 1e-6 on the continuous system", met,
                           f"{total:.2f} s, median of {len(totals)} (min {min(totals):.2f} "
                           f"s); largest continuous error {e(worst)}"))
    study.records["paper"] = {"cells": cells, "planning_seconds": totals,
                              "planning_seconds_median": total, "worst_continuous_error": worst,
                              "target_seconds": TARGET_PLANNING_SECONDS,
                              "target_continuous_error": TARGET_CONTINUOUS_ERROR, "met": met}


def goal_summary(runs: list[GoalRun]) -> dict:
    """Success count, times, rollouts and step counts of a list of goal plans."""
    ok = [r for r in runs if r.success]
    fails: dict[str, int] = {}
    for r in runs:
        if not r.success:
            fails[r.failure] = fails.get(r.failure, 0) + 1
    return {"model": runs[0].model, "inverse": runs[0].inverse, "total": len(runs),
            "successes": len(ok), "failures": fails,
            "median_seconds": median([r.seconds for r in ok]),
            "max_seconds": max((r.seconds for r in ok), default=float("nan")),
            "median_first_grid_seconds": median([r.first_grid_seconds for r in ok]),
            "median_certification_share": median([1.0 - r.first_grid_seconds / r.seconds
                                                  for r in ok]),
            "median_rollouts": median([r.rollouts for r in ok]),
            "max_rollouts": max((r.rollouts for r in ok), default=0),
            "refined": sum(r.refined for r in ok),
            "median_steps": median([r.steps for r in ok]),
            "max_steps": max((r.steps for r in ok), default=0),
            "max_continuous_error": max((r.continuous_error for r in ok),
                                        default=float("nan"))}


def failures_text(fails: dict[str, int]) -> str:
    """"Diverged 3, SingularJacobian 1" (or "—")."""
    return ", ".join(f"{k} {v}" for k, v in sorted(fails.items())) or "—"


def goals_section(study: Study, n: int) -> list[GoalRun]:
    """The random goals of both trident snake models, DC and MP."""
    summaries, every = [], []
    for name in MODELS:
        for inverse in INVERSES:
            progress(f"certified: {n} goals, {name} {inverse}")
            runs = goal_runs(name, inverse, n)
            every += runs
            summaries.append(goal_summary(runs))
    worst = max((r.continuous_error for r in every if r.success), default=float("nan"))
    study.add("### Random goals",
              f"{n} seeded random goals per model (|x|, |y| ≤ 0.6 m, |θ| ≤ π, the same goals "
              f"for DC and MP), default options. Times and counts are over the successes; "
              f"'first grid' is the part of a plan spent on the first (100-step) grid, the "
              f"rest is the certification (the DOP853 check and, where needed, the "
              f"refinement), whose share of each plan's time is a ratio within one plan (less "
              f"sensitive to the machine's load); 'refined' counts the plans whose final grid "
              f"is finer.",
              Table(["model", "inverse", "successes", "failures", "median s", "max s",
                     "median s, first grid", "certification's share, median",
                     "rollouts median / max", "refined",
                     "final steps median / max", "max ‖e‖ continuous"],
                    [[s["model"], s["inverse"].upper(), f"{s['successes']}/{s['total']}",
                      failures_text(s["failures"]), num(s["median_seconds"]),
                      num(s["max_seconds"]), num(s["median_first_grid_seconds"]),
                      num(100 * s["median_certification_share"], ".0f") + " %",
                      f"{num(s['median_rollouts'], 'g')} / {s['max_rollouts']}", s["refined"],
                      f"{num(s['median_steps'], 'g')} / {s['max_steps']}",
                      e(s["max_continuous_error"])] for s in summaries]),
              study.target("every success of a random goal within 1e-6 on the continuous "
                           "system", not worst > TARGET_CONTINUOUS_ERROR,
                           f"largest continuous error of a success {e(worst)}"),
              "Every failure is a typed error (its class in 'failures').")
    study.records["goals"] = {"n": n, "summaries": summaries, "runs": every}
    return every


def replan_section(study: Study, runs: list[GoalRun], limit: int | None) -> None:
    """refine = "auto" against refine = "replan" on the goals that needed refinement (the
    first ``limit`` of them, all for None)."""
    rows = []
    for r in runs:
        if not (r.success and r.refined) or (limit is not None and len(rows) >= limit):
            continue
        progress(f"certified: replan {r.model} {r.inverse} goal {r.index}")
        rep, _ = run_goal(r.model, r.inverse, r.index, r.goal,
                          PlannerOptions(inverse=r.inverse, refine="replan"))
        rows.append({"model": r.model, "inverse": r.inverse, "index": r.index,
                     "auto": r, "replan": rep,
                     "length_rel_diff": (r.length / rep.length - 1.0) if rep.success
                     else float("nan")})
    ok = [x for x in rows if x["replan"].success]
    worst = max((abs(x["length_rel_diff"]) for x in ok), default=float("nan"))
    study.add("### The default against the flow limit on the certified grid",
              f"The {len(rows)} successful goals above whose grid was refined, planned again "
              f"with `refine = \"replan\"` (the whole homotopy again on the refined grid: the "
              f"flow's limit there); 'rel. diff' = length(auto) / length(replan) − 1.",
              Table(["model", "inverse", "goal", "steps auto / replan", "length auto [m]",
                     "length replan [m]", "rel. diff", "rollouts auto / replan",
                     "seconds auto / replan"],
                    [[x["model"], x["inverse"].upper(), x["index"],
                      f"{x['auto'].steps} / {x['replan'].steps or x['replan'].failure}",
                      num(x["auto"].length, ".6f"), num(x["replan"].length, ".6f"),
                      signed(x["length_rel_diff"]),
                      f"{x['auto'].rollouts} / {x['replan'].rollouts}",
                      f"{x['auto'].seconds:.2f} / {x['replan'].seconds:.2f}"] for x in rows])
              if rows else "(No goal needed refinement.)",
              f"Largest |rel. diff| over the {len(ok)} goals both ways succeeded on: "
              f"{e(worst)}.")
    study.records["replan"] = {"rows": [{"model": x["model"], "inverse": x["inverse"],
                                         "index": x["index"], "auto": x["auto"],
                                         "replan": x["replan"],
                                         "length_rel_diff": x["length_rel_diff"]}
                                        for x in rows], "worst_abs_length_rel_diff": worst}


def run(quick: bool) -> Study:
    """The study (quick: one paper run, one goal per model and inverse, one replan)."""
    study = Study("certified", "Certified end point: what the guarantee costs")
    study.add("Every plan's controls are integrated on the continuous system q̇ = G(q) P(t) λ "
              "by DOP853 (rtol 1e-11); while they miss y_d by more than tol_continuous = 1e-6 "
              "the RK4 grid is refined and λ corrected on it (`refine = \"auto\"`: Newton from "
              "the current λ, or the whole plan again when the grid was far off).")
    paper_section(study, 1 if quick else 3)
    runs = goals_section(study, 1 if quick else 30)
    replan_section(study, runs, 1 if quick else None)
    return study


if __name__ == "__main__":
    main_for(run, "bench_certified")
