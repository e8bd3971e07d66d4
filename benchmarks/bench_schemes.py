"""The continuation schemes on the paper's four cells: rollouts, length against the flow limit.

Each cell (inputs body / joint × inverse MP / DC; the problem of ``dcji-pin paper``) is planned
by the paper's Euler scheme (γΔθ = 0.1), the adaptive flow in θ (scheme ``flow``, DOP853)
and the default ``homotopy``, each certified on the continuous system as every plan is, and
compared with the flow limit: scheme ``flow`` with ``flow_rtol`` = 1e-11 and
``refine = "replan"`` (the flow's limit on its certified grid). Lengths and areas are those
of the accurate motion. Targets of the homotopy: ≤ 40 rollouts, |length / flow limit − 1| ≤
1e-4, continuous error ≤ 1e-6, in every cell. A second table runs the homotopy with other
values of its options (where its defaults come from).

    python -m benchmarks.bench_schemes [--quick] [--markdown out.md] [--json out.json]
"""

from __future__ import annotations

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_schemes.py
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import json

from benchmarks._runner import (
    CELLS,
    Study,
    Table,
    best_of,
    e,
    main_for,
    paper_problem,
    progress,
    signed,
)
from dcji_pin.motion.rollout import DEFAULT_STEPS
from dcji_pin.planning.planner import PlannerOptions, PlanResult, plan

FLOW_LIMIT = {"scheme": "flow", "flow_rtol": 1e-11, "refine": "replan", "max_rollouts": 20000}
"""The reference: the flow's limit on the certified grid, with a budget above the default
``max_rollouts`` (which the joint-MP cell's limit exceeds)."""
SCHEMES = (("euler", {"scheme": "euler", "gamma_dtheta": 0.1}),
           ("flow", {"scheme": "flow"}),
           ("homotopy", {"scheme": "homotopy"}))
HOMOTOPY_SETTINGS = ({}, {"corrector_tol": 3e-4}, {"corrector_tol": 3e-3}, {"order": 2},
                     {"order": 4}, {"pece": True})
"""Settings of the homotopy tried besides its defaults."""
TARGET_ROLLOUTS = 40
TARGET_LENGTH_RTOL = 1e-4
TARGET_CONTINUOUS_ERROR = 1e-6


def record(inputs: str, inverse: str, scheme: str, options: dict, res: PlanResult,
           seconds: float) -> dict:
    """A record of one plan."""
    return {"inputs": inputs, "inverse": inverse, "scheme": scheme, "options": options,
            "rollouts": res.rollouts, "seconds": seconds, "final_error": res.final_error,
            "continuous_error": res.continuous_error, "steps": res.steps,
            "success": res.success, "length": res.metrics["length"],
            "area": res.metrics["area_lobes"]}


def cell_records(inputs: str, inverse: str, repeats: int, flow_limit: dict,
                 steps: int) -> list[dict]:
    """The flow limit (first) and every scheme in one cell, with their differences to it."""
    problem = paper_problem(inputs)

    def planned(opts: dict) -> PlanResult:
        return plan(problem, PlannerOptions(inverse=inverse.lower(), steps=steps, **opts))

    progress(f"schemes: {inputs} {inverse}")
    out = [record(inputs, inverse, "flow_limit", flow_limit,
                  *reversed(best_of(lambda: planned(flow_limit), 1)))]
    for name, opts in SCHEMES:
        out.append(record(inputs, inverse, name, opts,
                          *reversed(best_of(lambda opts=opts: planned(opts), repeats))))
    ref = out[0]
    for r in out:
        r.update(length_flow_limit=ref["length"], area_flow_limit=ref["area"],
                 length_rel_diff=r["length"] / ref["length"] - 1.0,
                 area_rel_diff=r["area"] / ref["area"] - 1.0)
    return out


def targets(records: list[dict]) -> list[dict]:
    """The homotopy's targets, cell by cell."""
    out = []
    for r in records:
        if r["scheme"] != "homotopy":
            continue
        t = {"cell": f"{r['inputs']} {r['inverse']}", "rollouts": r["rollouts"],
             "rollouts_ok": r["rollouts"] <= TARGET_ROLLOUTS,
             "length_rel_diff": r["length_rel_diff"],
             "length_ok": abs(r["length_rel_diff"]) <= TARGET_LENGTH_RTOL,
             "continuous_error": r["continuous_error"],
             "error_ok": r["continuous_error"] <= TARGET_CONTINUOUS_ERROR}
        t["met"] = t["rollouts_ok"] and t["length_ok"] and t["error_ok"]
        out.append(t)
    return out


def settings_records(cells, settings, limits: dict, steps: int) -> list[dict]:
    """The homotopy with other values of its options, against the flow limits ``limits``."""
    out = []
    for opts in settings:
        progress(f"schemes: homotopy {opts or 'defaults'}")
        for inputs, inverse in cells:
            res = plan(paper_problem(inputs), PlannerOptions(
                inverse=inverse.lower(), scheme="homotopy", steps=steps, **opts))
            ref = limits[(inputs, inverse)]
            out.append({"inputs": inputs, "inverse": inverse, "options": opts,
                        "rollouts": res.rollouts, "steps": res.steps,
                        "continuous_error": res.continuous_error,
                        "length": res.metrics["length"], "length_flow_limit": ref,
                        "length_rel_diff": res.metrics["length"] / ref - 1.0})
    return out


def ok(flag: bool) -> str:
    return "ok" if flag else "over"


def run(quick: bool) -> Study:
    """The study (quick: the body-MP cell on 24 RK4 steps, flow limit at flow_rtol 1e-8, one
    repetition)."""
    cells = CELLS[:1] if quick else CELLS
    steps = 24 if quick else DEFAULT_STEPS
    repeats = 1 if quick else 2
    flow_limit = {**FLOW_LIMIT, "flow_rtol": 1e-8} if quick else FLOW_LIMIT
    study = Study("schemes", "Schemes: rollouts per plan and distance to the flow limit")
    recs = [r for inputs, inverse in cells
            for r in cell_records(inputs, inverse, repeats, flow_limit, steps)]
    tg = targets(recs)
    limits = {(r["inputs"], r["inverse"]): r["length"] for r in recs
              if r["scheme"] == "flow_limit"}
    settings = settings_records(cells, HOMOTOPY_SETTINGS[:2] if quick else HOMOTOPY_SETTINGS,
                                limits, steps)
    study.add(f"The paper's four cells (as `dcji-pin paper` builds them; {steps} RK4 steps at "
              "first, tol 1e-9 on the grid, tol_continuous 1e-6) by the paper's Euler scheme "
              "(γΔθ = 0.1), the adaptive flow in θ (`flow`, DOP853) and the default "
              f"`homotopy`, each against the flow limit (`flow`, flow_rtol = "
              f"{flow_limit['flow_rtol']:g}, "
              f"`refine = \"replan\"`: the flow's limit on the certified grid). Lengths are "
              f"those of the accurate motion; seconds are the best of {repeats}; rollouts "
              f"include the certification's.",
              Table(["cell", "scheme", "rollouts", "seconds", "final steps", "‖e‖ continuous",
                     "length [m]", "rel. diff", "area rel. diff"],
                    [[f"{r['inputs']} {r['inverse']}", r["scheme"], r["rollouts"],
                      f"{r['seconds']:.2f}", r["steps"], e(r["continuous_error"]),
                      f"{r['length']:.7f}", signed(r["length_rel_diff"]),
                      signed(r["area_rel_diff"])] for r in recs]),
              f"Homotopy targets (≤ {TARGET_ROLLOUTS} rollouts, |length rel. diff| ≤ 1e-4, "
              f"continuous ‖e‖ ≤ 1e-6):",
              Table(["cell", "rollouts", "length rel. diff", "‖e‖ continuous", "met"],
                    [[t["cell"], f"{t['rollouts']} ({ok(t['rollouts_ok'])})",
                      f"{signed(t['length_rel_diff'])} ({ok(t['length_ok'])})",
                      f"{e(t['continuous_error'])} ({ok(t['error_ok'])})",
                      "yes" if t["met"] else "**no**"] for t in tg]),
              study.target("homotopy ≤ 40 rollouts, length within 1e-4 of the flow limit, "
                           "continuous ‖e‖ ≤ 1e-6, every cell", all(t["met"] for t in tg),
                           "rollouts " + ", ".join(str(t["rollouts"]) for t in tg)
                           + "; largest |length rel. diff| "
                           + e(max(abs(t["length_rel_diff"]) for t in tg))))
    keys = list(dict.fromkeys(json.dumps(r["options"], sort_keys=True) for r in settings))
    rows = []
    for key in keys:
        mine = {(r["inputs"], r["inverse"]): r for r in settings
                if json.dumps(r["options"], sort_keys=True) == key}
        rows.append([", ".join(f"{k} = {v}" for k, v in json.loads(key).items()) or "defaults"]
                    + [f"{mine[c]['rollouts']} / {signed(mine[c]['length_rel_diff'])}"
                       for c in cells])
    study.add("Other settings of the homotopy (rollouts / length rel. diff to the flow limit; "
              "the defaults are order 3, Δs ≤ 1/30, corrector_tol 1e-2, no PECE):",
              Table(["options", *(f"{i} {v}" for i, v in cells)], rows))
    study.records.update(records=recs, homotopy_targets=tg, settings=settings,
                         flow_limit=flow_limit, repeats=repeats, steps=steps,
                         cells=[list(c) for c in cells])
    return study


if __name__ == "__main__":
    main_for(run, "bench_schemes")
