"""The RK4 step count: how the flow limit of the paper's four cells moves with the grid.

For each cell and each step count N, the flow's limit on the N-step grid (scheme ``flow``,
``flow_rtol`` = 1e-10) *without* the certification's refinement (``tol_continuous`` set
out of reach), so that the grid itself is measured: the continuous error of its λ (the
controls integrated by DOP853 on the continuous system), the length and area of the
accurate motion, and their deviations from the finest grid. The smallest N whose deviations
are all ≤ 1e-4 is the recommended default; the certification (``tol_continuous`` = 1e-6)
refines beyond it where the end point needs it.

    python -m benchmarks.bench_steps [--quick] [--markdown out.md] [--json out.json]
"""

from __future__ import annotations

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_steps.py
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._runner import CELLS, Study, Table, e, main_for, paper_problem, progress, signed
from dcji_pin.motion.rollout import DEFAULT_STEPS
from dcji_pin.planning.planner import PlannerOptions, plan

RTOL = 1e-4
"""A step count is accurate enough when length and area are within this of the finest."""
NO_REFINEMENT = 1e3
"""``tol_continuous`` that no plan of the paper's problem misses: the grid is kept as is."""


def run(quick: bool) -> Study:
    """The study (quick: one cell, 12, 24, 48 steps, flow_rtol 1e-7)."""
    cells = CELLS[:1] if quick else CELLS
    step_counts = (12, 24, 48) if quick else (50, 100, 150, 200, 400)
    flow_rtol = 1e-7 if quick else 1e-10
    study = Study("steps", "The step count")
    recs = []
    for inputs, inverse in cells:
        progress(f"steps: {inputs} {inverse}")
        rows = []
        for n in step_counts:
            res = plan(paper_problem(inputs), PlannerOptions(
                scheme="flow", flow_rtol=flow_rtol, inverse=inverse.lower(), steps=n,
                tol_continuous=NO_REFINEMENT))
            rows.append({"inputs": inputs, "inverse": inverse, "steps": n,
                         "final_steps": res.steps, "final_error": res.final_error,
                         "continuous_error": res.continuous_error, "rollouts": res.rollouts,
                         "length": res.metrics["length"], "area": res.metrics["area_lobes"]})
        finest = rows[-1]
        for r in rows:
            r["length_rel_diff"] = r["length"] / finest["length"] - 1.0
            r["area_rel_diff"] = r["area"] / finest["area"] - 1.0
        recs += rows
    worst = {n: max(max(abs(r["length_rel_diff"]), abs(r["area_rel_diff"]))
                    for r in recs if r["steps"] == n) for n in step_counts}
    ok = [n for n in step_counts[:-1] if worst[n] <= RTOL]
    recommended = min(ok) if ok else step_counts[-1]
    study.add(f"The flow limit of each cell on an N-step RK4 grid (scheme `flow`, flow_rtol = "
              f"{flow_rtol:g}), kept on that grid (no refinement), against N: the continuous "
              f"error of its controls, and the length and area of the accurate motion relative "
              f"to {step_counts[-1]} steps.",
              Table(["cell", "steps", "‖e‖ continuous", "length [m]", "rel. diff",
                     "area [m²]", "rel. diff"],
                    [[f"{r['inputs']} {r['inverse']}", r["steps"], e(r["continuous_error"]),
                      f"{r['length']:.8f}", signed(r["length_rel_diff"]), f"{r['area']:.8f}",
                      signed(r["area_rel_diff"])] for r in recs]),
              f"Smallest step count with every deviation ≤ 1e-4: **{recommended}** "
              f"(default: {DEFAULT_STEPS}). Where the continuous error above exceeds 1e-6, "
              f"the certification refines the grid of a default plan.")
    study.records.update(records=recs, steps=list(step_counts), flow_rtol=flow_rtol,
                         rtol=RTOL, worst=worst, recommended=recommended,
                         default=DEFAULT_STEPS, cells=[list(c) for c in cells])
    return study


if __name__ == "__main__":
    main_for(run, "bench_steps")
