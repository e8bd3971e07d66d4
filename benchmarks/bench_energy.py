"""Minimum energy on the paper's problem (issue #13): null-space SQP against IPOPT.

The problem: the paper's four-cell setting (:mod:`dcji_pin.studies.paper`): trident snake, body (eq. 43)
or joint (eq. 44) inputs, physical M (CRBA), raw trig basis with 2 harmonics (s = 15),
q0 = 0, y_d = (0.5, 0.5, π), T = 2 s, 100 RK4 steps; minimise E = ∫ uᵀ F(q) u dt (Simpson on
the RK4 nodes) subject to K(λ) = y_d.

* ours, as a user runs it: ``plan(problem, PlannerOptions(optimize="energy"))`` (``dcji-pin
  plan --optimize energy``): the DCJI plan and :func:`dcji_pin.planning.optimize.minimize` with
  :class:`~dcji_pin.motion.costs.Energy` on the coarse grid of 26 steps, ``minimize`` again on
  100 steps, the certification of the optimised controls on the continuous system
  (:func:`dcji_pin.planning.pipeline.optimize_on_grids`) — the whole call timed; the same from λ0
  (``optimize_start="lam0"``) and on one grid (``coarse_steps=0``: the plan and the whole
  optimisation on 100 steps);
* ours, each method of :data:`dcji_pin.planning.optimize.METHODS`: ``plan``, then ``minimize`` with
  that method, then one accurate integration of the result
  (:func:`dcji_pin.motion.continuous.integrate`), timed together;
* IPOPT (CasADi, :mod:`benchmarks.ipopt_peer`), from λ = 0: on the hand transcription with
  the exact Hessian or L-BFGS, and on our K, J, E, ∇E (callbacks) with L-BFGS;
  IPOPT runs with tol = constr_viol_tol = 1e-10;
* IPOPT warm-started at the DCJI plan (symbolic, exact Hessian): the reference optimum when
  IPOPT from λ = 0 does not converge.

Every λ is graded the same way: its E and grid error by our rollout, its continuous error by
our accurate integration. Times: the user's call and IPOPT's symbolic forms are timed side
by side, in turn, the least of 3 rounds (1 with ``--quick``); the other rows once. IPOPT's
time is its solve alone, its set-up (building the expression graph and ``nlpsol``) in a
column of its own, so that the comparison is the one least favourable to us.

    python -m benchmarks.bench_energy [--quick] [--page docs/optimization.md] [--json out.json]

``--page`` rewrites the block between the markers ``<!-- bench_energy:begin -->`` and
``<!-- bench_energy:end -->`` of that page. Without casadi (``pip install "dcji-pin[bench]"``)
only our rows are measured.
"""

from __future__ import annotations

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_energy.py
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import json
import math
import os
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from benchmarks import ipopt_peer as peer
from benchmarks._runner import (
    Study,
    Table,
    e,
    machine,
    machine_line,
    paper_problem,
    random_goals,
    records,
    system,
)
from benchmarks._runner import timed as timed_study
from dcji_pin.errors import DcjiError
from dcji_pin.motion.continuous import integrate
from dcji_pin.motion.costs import Energy, evaluate
from dcji_pin.motion.rollout import Rollout
from dcji_pin.planning.optimize import METHODS, OptimizeOptions, minimize
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.planning.schemes.base import Continuation

STEPS = peer.STEPS
BEGIN, END = "<!-- bench_energy:begin -->", "<!-- bench_energy:end -->"
USER = "plan(optimize=\"energy\")"
"""The label of the user's call (the first row of each table)."""


def _check(problem, lam, steps: int = STEPS):
    """(E, grid ‖e‖, continuous ‖e‖) of λ by our rollout and our accurate integration."""
    if not np.all(np.isfinite(lam)) or np.abs(lam).max() > 1e3:
        return math.nan, math.nan, math.nan
    try:
        r = Rollout(problem.system, problem.basis, problem.c0, steps)
        cv = evaluate(r, lam, [Energy()], gradient=False)
        grid = float(np.linalg.norm(cv.endogenous.K - problem.goal))
        motion = integrate(problem.system, problem.basis, problem.c0, lam)
        cont = float(np.linalg.norm(motion.y_T - problem.goal))
        return float(cv.values[0]), grid, cont
    except DcjiError:
        return math.nan, math.nan, math.nan


ONE_GRID = {"coarse_steps": 0}
"""Everything on the plan's grid of 100 steps: no coarse grid first
(:func:`dcji_pin.planning.pipeline.optimize_on_grids` is the default)."""


def user(problem, **changes) -> dict:
    """``plan(problem, PlannerOptions(optimize="energy", **changes))``, timed; graded by
    :func:`_check`."""
    t0 = time.perf_counter()
    result = plan(problem, PlannerOptions(optimize="energy", **changes))
    seconds = time.perf_counter() - t0
    record = result.stages["objective"]
    energy, grid, cont = _check(problem, result.lam, result.steps)
    label = USER if not changes else USER[:-1] + ", " + ", ".join(
        f"{k}={v!r}".replace("'", '"') if isinstance(v, str) else f"{k} {v:g}"
        for k, v in changes.items()) + ")"
    start = "λ = 0" if result.strategy.get("path") == "optimize_from_start" else "λ = 0 (plan)"
    return {"solver": label, "start": start, "E": energy, "E_plan": record["before"],
            "grid_error": grid, "continuous_error": cont,
            "certified_error": result.continuous_error, "seconds": seconds,
            "seconds_optimize": record["seconds"], "seconds_setup": 0.0,
            "rollouts": result.rollouts, "iterations": record["iterations"],
            "status": record["stopped"], "lam": result.lam.tolist()}


LAM0 = {"optimize_start": "lam0"}
"""The SQP from λ0 itself (:func:`dcji_pin.planning.pipeline.optimize_from_start`), no plain plan."""
DIRECT = USER[:-1] + ', optimize_start="lam0")'
"""The label of the row of ``plan`` with :data:`LAM0`."""


def ours(problem, method: str, max_iterations: int = 200) -> dict:
    """plan → minimize (``method``) → one accurate integration, timed together."""
    options = PlannerOptions()
    t0 = time.perf_counter()
    result = plan(problem, options)
    t_plan = time.perf_counter() - t0
    ctx = Continuation(problem, options, None)
    ctx.use_grid(result.steps)
    E = ctx.evaluate(result.lam, 0)
    lam, _, report = minimize(ctx, result.lam, E, Energy(),
                              options=OptimizeOptions(method=method,
                                                      max_iterations=max_iterations))
    motion = integrate(problem.system, problem.basis, problem.c0, lam)
    seconds = time.perf_counter() - t0
    energy, grid, _ = _check(problem, lam, result.steps)
    return {"solver": f"plan + minimize ({method})", "start": "λ = 0 (plan)", "E": energy,
            "E_plan": report["before"], "grid_error": grid,
            "continuous_error": float(np.linalg.norm(motion.y_T - problem.goal)),
            "seconds": seconds, "seconds_plan": t_plan, "seconds_setup": 0.0,
            "rollouts": result.rollouts + report["rollouts"],
            "iterations": report["iterations"], "status": report["stopped"],
            "lam": lam.tolist()}


def ipopt(problem, inputs: str, how: str, x0, start: str, max_iter: int = 3000) -> dict:
    """:func:`benchmarks.ipopt_peer.solve`, graded by :func:`_check`."""
    out = peer.solve(problem, inputs, how, x0, max_iter)
    energy, grid, cont = _check(problem, out["lam"])
    return {"solver": peer.HOWS[how], "start": start, "E": energy, "grid_error": grid,
            "continuous_error": cont, "seconds": out["seconds"],
            "seconds_setup": out["seconds_setup"], "rollouts": out["rollouts"],
            "iterations": out["iterations"], "status": out["status"],
            "lam": out["lam"].tolist()}


def side_by_side(fns: list[Callable[[], dict]], repeats: int) -> list[dict]:
    """Each function's row of least seconds, the functions called in turn ``repeats`` times
    (side by side: a load that comes and goes meets all of them)."""
    rows: list[dict | None] = [None] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            row = fn()
            if rows[i] is None or row["seconds"] < rows[i]["seconds"]:
                rows[i] = row
    return rows


def _converged(row: dict, tol: float = 1e-8) -> bool:
    return math.isfinite(row["E"]) and row["grid_error"] <= tol


GOALS = 8
"""Seeded random goals per trident snake (:func:`benchmarks._runner.random_goals`) on which
the coarse grid is compared with one grid."""
SAME = 1e-4
"""Two optima count as the same when their energies differ by at most this, relative."""


def goals(study: Study, n: int = GOALS) -> None:
    """``plan(optimize="energy")`` against ``coarse_steps=0`` on ``n`` random goals of each
    trident snake (model-file basis, from rest), each pair run side by side; each λ graded by
    :func:`_check` (its E on 100 steps, its continuous error)."""
    table = Table(["model", "goals", "planned: coarse, one grid", "same optimum", "lower E: "
                   "coarse, one grid", "median time, coarse / one grid", "median rollouts: "
                   "coarse, one grid", "worst continuous ‖e‖"], [])
    ratios_all = []
    for name in ("trident_snake_body", "trident_snake_joint"):
        sysm = system(name)
        pairs = []
        for goal in random_goals(name, n):
            problem = Problem.from_system(sysm, goal=goal, c0=np.zeros(sysm.nv))
            runs = []
            for changes in ({}, ONE_GRID):
                t0 = time.perf_counter()
                try:
                    result = plan(problem, PlannerOptions(optimize="energy", **changes))
                except DcjiError:
                    runs.append(None)
                    continue
                seconds = time.perf_counter() - t0
                energy, _, cont = _check(problem, result.lam, result.steps)
                runs.append({"seconds": seconds, "rollouts": result.rollouts, "E": energy,
                             "continuous": cont})
            pairs.append(runs)
        both = [(a, b) for a, b in pairs if a is not None and b is not None]
        same = sum(abs(a["E"] - b["E"]) <= SAME * b["E"] for a, b in both)
        lower_c = sum(a["E"] < (1 - SAME) * b["E"] for a, b in both)
        lower_1 = sum(b["E"] < (1 - SAME) * a["E"] for a, b in both)
        ratios = [a["seconds"] / b["seconds"] for a, b in both]
        ratios_all += ratios
        planned = [sum(pair[i] is not None for pair in pairs) for i in (0, 1)]
        table.rows.append([
            name, str(n), f"{planned[0]}, {planned[1]}", str(same), f"{lower_c}, {lower_1}",
            f"{np.median(ratios):.2f}" if ratios else "—",
            f"{np.median([a['rollouts'] for a, _ in both]):.0f}, "
            f"{np.median([b['rollouts'] for _, b in both]):.0f}" if both else "—",
            e(max((x["continuous"] for pair in both for x in pair), default=math.nan))])
        study.records[f"goals_{name}"] = pairs
    study.add("### Random goals: from the coarse grid or on one grid")
    study.add(f"`plan(optimize=\"energy\")` (the coarse grid first, the default) and "
              f"`coarse_steps=0` (the plan and the whole optimisation on the plan's grid) on "
              f"{n} seeded random goals of each trident snake (the model file's basis, from "
              f"rest), the two calls of a goal run one after the other. \"Same optimum\": "
              f"energies within {SAME:g} relative; \"lower E\": how often one of the two "
              f"ended lower than the other (another local optimum); the medians and the "
              f"counts are over the goals both planned; a goal not planned raised a typed "
              f"error.")
    study.add(table)
    if ratios_all:
        study.add(study.target("random goals: median time from the coarse grid below that on "
                               "one grid", float(np.median(ratios_all)) < 1.0,
                               f"{np.median(ratios_all):.2f} of it"))


def run(quick: bool = False) -> Study:
    """The study (``quick``: the body inputs, the user's call, the default method and IPOPT's
    exact Hessian only)."""
    study = Study("energy", "Minimum energy: null-space SQP against IPOPT")
    cells = ("body",) if quick else ("body", "joint")
    repeats = 1 if quick else 3
    all_rows: dict[str, list[dict]] = {}
    for inputs in cells:
        problem = paper_problem(inputs)
        fns: list[Callable[[], dict]] = [lambda problem=problem: user(problem),
                                         lambda problem=problem: user(problem, **LAM0)]
        if not quick:
            fns.append(lambda problem=problem: user(problem, **ONE_GRID))
        hows = (("exact",) if quick else ("exact", "limited-memory")) if peer.ca else ()
        for how in hows:
            fns.append(lambda how=how, problem=problem, inputs=inputs: ipopt(
                problem, inputs, how, np.zeros(problem.basis.s), "λ = 0"))
        timed = side_by_side(fns, repeats)
        n_user = 2 if quick else 3
        rows = timed[:n_user]
        rows += [ours(problem, m) for m in (("sqp",) if quick else METHODS)]
        rows += timed[n_user:]
        if peer.ca is not None:
            if not quick:
                rows.append(ipopt(problem, inputs, "callback", np.zeros(problem.basis.s),
                                  "λ = 0", max_iter=300))
                plan_lam = plan(problem, PlannerOptions()).lam  # the reference optimum
                rows.append(ipopt(problem, inputs, "exact", plan_lam, "the DCJI plan"))
            study.records[f"{inputs}_fairness"] = peer.fairness(inputs, problem)
        all_rows[inputs] = rows
    study.records["rows"] = all_rows
    _report(study, all_rows)
    if not quick:
        goals(study)
    return study


def _report(study: Study, all_rows: dict[str, list[dict]]) -> None:
    if peer.ca is None:
        study.add("casadi is not installed (`pip install \"dcji-pin[bench]\"`): IPOPT not run.")
    for inputs, rows in all_rows.items():
        ipopt_ok = [r for r in rows if r["solver"].startswith("IPOPT") and _converged(r)]
        E_ref = min((r["E"] for r in ipopt_ok), default=math.nan)
        study.add(f"### {inputs} inputs")
        table = Table(["solver", "start", "E", "vs IPOPT's optimum", "‖e‖ grid",
                       "‖e‖ continuous", "rollouts", "iterations", "seconds",
                       "+ setup [s]", "status"], [])
        for r in rows:
            table.rows.append([r["solver"], r["start"], f"{r['E']:.5f}" if math.isfinite(
                r["E"]) else "—", f"{r['E'] / E_ref - 1:+.2%}" if math.isfinite(
                r["E"] / E_ref) else "—", e(r["grid_error"]), e(r["continuous_error"]),
                "—" if r["rollouts"] is None else str(r["rollouts"]), str(r["iterations"]),
                f"{r['seconds']:.3f}", f"{r['seconds_setup']:.3f}" if r["seconds_setup"]
                else "", r["status"]])
        study.add(table)
        top = rows[0]
        one = [r for r in rows[1:] if r["solver"].startswith(USER[:-1])
               and r["solver"] != DIRECT]
        fast = next(r for r in rows if r["solver"] == DIRECT)
        if one:
            c = one[0]
            study.add(f"On one grid ({c['solver']}: the plan and the whole optimisation on "
                      f"{STEPS} steps): E = {c['E']:.5f}, {c['rollouts']} rollouts, "
                      f"{c['seconds']:.3f} s; the default, from the coarse grid: "
                      f"{top['rollouts']} rollouts, {top['seconds']:.3f} s "
                      f"({top['seconds'] / c['seconds']:.2f} of the time). Plain DCJI plan on "
                      f"{STEPS} steps: E = {c['E_plan']:.5f}.")
        study.add(f"Of the {top['seconds']:.3f} s of `{USER}`, {top['seconds_optimize']:.3f} s "
                  f"are the optimisation on both grids (the rest: the plan on the coarse grid "
                  f"(E = {top['E_plan']:.5f} there), the certification, the report); its own "
                  f"certificate: continuous error {e(top['certified_error'])}.")
        if math.isfinite(E_ref):
            study.add(study.target(f"{inputs}: E within 1 % of IPOPT's optimum",
                                   top["E"] <= 1.01 * E_ref,
                                   f"{top['E']:.5f} vs {E_ref:.5f}"))
        study.add(study.target(f"{inputs}: end point exact (grid ≤ 1e-9, continuous ≤ 1e-6)",
                               top["grid_error"] <= 1e-9 and top["continuous_error"] <= 1e-6,
                               f"{e(top['grid_error'])}, {e(top['continuous_error'])}"))
        ok_fast = (_converged(fast) and math.isfinite(E_ref) and fast["E"] <= 1.01 * E_ref
                   and fast["grid_error"] <= 1e-9 and fast["continuous_error"] <= 1e-6)
        study.add(study.target(f"{inputs}: {DIRECT}: E within 1 % and the end point exact",
                               ok_fast, f"{fast['E']:.5f}, {e(fast['grid_error'])}, "
                                        f"{e(fast['continuous_error'])}, {fast['status']}"))
        zero = [r for r in rows if r["solver"].startswith("IPOPT") and r["start"] == "λ = 0"]
        for r in zero:
            ok = _converged(r) and math.isfinite(E_ref) and r["E"] <= 1.01 * E_ref
            if not ok:
                study.add(study.target(f"{inputs}: less time than {r['solver']} from λ = 0",
                                       True, f"IPOPT did not reach the optimum from λ = 0 "
                                             f"({r['status']})"))
                continue
            total = r["seconds"] + r["seconds_setup"]
            for who in (top, fast) if ok_fast else (top,):
                study.add(study.target(
                    f"{inputs}: {who['solver']} in less time than {r['solver']} from λ = 0, "
                    f"set-up + solve", who["seconds"] < total,
                    f"{who['seconds']:.3f} s vs {total:.3f} s"))
                study.add(study.target(
                    f"{inputs}: {who['solver']} in less time than {r['solver']} from λ = 0, "
                    f"its solve alone", who["seconds"] < r["seconds"],
                    f"{who['seconds']:.3f} s vs {r['seconds']:.3f} s"))
        key = f"{inputs}_fairness"
        if key in study.records:
            study.add(f"The transcription against our rollout at a seeded λ: max |ΔK|, "
                      f"|ΔE|/E = {study.records[key]:.1e}.")


def write_page(path: Path, study: Study, m: dict, command: str) -> None:
    """Replace the block between the markers of ``path`` by the study's Markdown."""
    text = path.read_text(encoding="utf-8")
    body = "\n\n".join([f"Generated by `{command}`; do not edit by hand.", machine_line(m),
                        *[b.markdown() if isinstance(b, Table) else b for b in study.blocks],
                        f"*This study took {study.seconds:.0f} s.*"])
    pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise SystemExit(f"{path}: no {BEGIN} ... {END} block")
    path.write_text(pattern.sub(lambda _: f"{BEGIN}\n{body}\n{END}", text), encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="benchmarks.bench_energy", description=__doc__.split(
        "\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--page", type=Path, help="rewrite the marked block of this page")
    parser.add_argument("--json", type=Path, help="write every record here")
    args = parser.parse_args(argv)
    command = " ".join(["python -m benchmarks.bench_energy",
                        *(sys.argv[1:] if argv is None else argv)])
    m = machine()
    study = timed_study(run, args.quick)
    m["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else []
    print(study.text())
    if args.page:
        write_page(args.page, study, m, command)
    if args.json:
        args.json.write_text(json.dumps(records([study], m, args.quick), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
