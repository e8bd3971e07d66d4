"""Benchmarks of dcji-pin on the paper's experiment: schemes, rollout cost, step count, scaling.

Usage::

    python scripts/bench.py                  # the full run (several minutes), tables on stdout
    python scripts/bench.py --quick          # a few seconds: one cell, small step counts
    python scripts/bench.py --json bench.json --markdown bench.md
    python scripts/bench.py --baseline 7d26ff3   # also time a git revision's code (before/after)

Sections (each a table on stdout, a list of records in the JSON):

``schemes``
    The four cells of section 5 (inputs body / joint × inverse MP / DC; the problem built as
    :func:`dcji_pin.paper.run_paper` builds it: raw trig basis with 2 harmonics, s = 15,
    q0 = 0, y_d = (0.5, 0.5, π), T = 2), planned by the paper's Euler scheme (γΔθ = 0.1),
    scheme "flow" (adaptive DOP853 in θ) and the default "homotopy", each against the flow
    limit (scheme "flow" with ``flow_rtol`` = 1e-11). Targets of the homotopy: ≤ 40 rollouts,
    |length / length_flow_limit − 1| ≤ 1e-4, ‖e‖ < 1e-9, in every cell.
``rollout_cost``
    One rollout (K, J, R) through the generic Pinocchio path against the paper's closed forms
    in vectorised numpy (``scripts/trident_closed_form.py``), same RK4, same step count, with
    their agreement; the per-stage cost of both; a cProfile of the generic rollout.
``steps_accuracy``
    Length and area of the four cells' flow limits against the RK4 step count, relative to the
    finest; the recommended step count is the smallest whose deviations are all ≤ 1e-4.
``experiment``
    The planning time of the four cells of ``dcji-pin paper`` (target: ≤ 2 s), and with
    ``--baseline REV`` the same (and one rollout) with the code of revision REV, run in a
    subprocess from ``git archive`` (the model files and URDF of this checkout).
``scaling``
    One rollout against s (harmonics 2, 4, 7, 12), the step count (100, 300, 1000) and the
    robot (trident snake, differential drive, TIAGo with its arm).

Timing: ``time.perf_counter``; every time is the minimum over repetitions, and what is
compared is measured side by side (interleaved) in the same run. The machine may be shared:
the load average at the start is recorded. Nothing here changes the environment (OpenBLAS
settings are reported, not set).
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import io
import json
import math
import os
import platform
import pstats
import subprocess
import sys
import tarfile
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
import pinocchio as pin
import scipy

import dcji_pin
from dcji_pin.paper import GOAL, MODELS, run_paper
from dcji_pin.planner import PlannerOptions, PlanResult, Problem, plan
from dcji_pin.reference.trident_snake import paper_v_indices
from dcji_pin.rollout import DEFAULT_STEPS, Rollout
from dcji_pin.system import System, load
from dcji_pin.tape import StageTape

sys.path.insert(0, str(Path(__file__).resolve().parent))
from trident_closed_form import (
    ClosedFormRollout,
    M_corrected_batch,
    stage43,
    stage44,
)

ROOT = Path(__file__).resolve().parents[1]
CELLS = (("body", "MP"), ("body", "DC"), ("joint", "MP"), ("joint", "DC"))
FLOW_LIMIT_RTOL = 1e-11
"""``flow_rtol`` of the flow-limit reference."""
TARGET_ROLLOUTS = 40
TARGET_LENGTH_RTOL = 1e-4
TARGET_ERROR = 1e-9
TARGET_PLANNING_SECONDS = 2.0
TARGET_RATIO = 1.0  # generic rollout / closed-form rollout (issue: "ratio <= 1.0")
STEPS_RTOL = 1e-4
"""The step count is accurate enough when length and area are within this of the finest."""


# ----------------------------------------------------------------------------- helpers
def machine() -> dict:
    """Processor, cores, versions, load: what the timings were measured on."""
    model = platform.processor() or ""
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    return {"cpu": model, "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "pinocchio": pin.__version__,
            "dcji_pin": dcji_pin.__version__,
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
            "loadavg_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


_SYSTEMS: dict[str, System] = {}


def system(name: str) -> System:
    """A bundled model, loaded once."""
    if name not in _SYSTEMS:
        _SYSTEMS[name] = load(name)
    return _SYSTEMS[name]


def paper_problem(inputs: str, harmonics: int = 2) -> Problem:
    """The paper's problem for ``inputs`` ("body" | "joint"), as :func:`run_paper` builds it."""
    s = system(MODELS[inputs])
    return Problem.from_system(s, goal=GOAL, T=2.0, harmonics=harmonics, family="trig",
                               normalized=False, c0=np.zeros(s.nv), lam0="zero")


def best_of(fn, repeats: int) -> tuple[float, object]:
    """(min seconds, last value) of ``repeats`` calls of fn()."""
    best, value = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t0)
    return best, value


def interleaved(fns: list, repeats: int) -> list[float]:
    """Min seconds of each function, called in turn ``repeats`` times (side by side)."""
    best = [math.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


def per_call(fn, number: int, repeats: int = 5) -> float:
    """Seconds per call of fn(): min over ``repeats`` of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeats)) / number


def rel(a: float, b: float) -> float:
    """a / b − 1."""
    return a / b - 1.0


def seeded_lam(s: int, seed: int = 2017, scale: float = 0.3) -> np.ndarray:
    """A reproducible λ (s,)."""
    return scale * np.random.default_rng(seed).standard_normal(s)


# ----------------------------------------------------------------------------- schemes
SCHEMES = (("euler", {"scheme": "euler", "gamma_dtheta": 0.1}),
           ("flow", {"scheme": "flow"}),
           ("homotopy", {"scheme": "homotopy"}))


def plan_record(inputs: str, inverse: str, scheme: str, options: dict, steps: int,
                res: PlanResult, seconds: float) -> dict:
    """A record of one plan."""
    return {"inputs": inputs, "inverse": inverse, "scheme": scheme, "options": options,
            "steps": steps, "rollouts": res.rollouts, "iterations": res.iterations,
            "seconds": seconds, "final_error": res.final_error, "converged": res.success,
            "tol": res.options.tol, "length": res.metrics["length"],
            "area": res.metrics["area_lobes"]}


def bench_cell(inputs: str, inverse: str, steps: int, repeats: int,
               flow_limit_rtol: float) -> list[dict]:
    """Every scheme in one cell, against the flow limit (the first record)."""
    problem = paper_problem(inputs)

    def planned(opts: dict) -> PlanResult:
        return plan(problem, PlannerOptions(inverse=inverse.lower(), steps=steps, **opts))

    ref_opts = {"scheme": "flow", "flow_rtol": flow_limit_rtol}
    runs = [("flow_limit", ref_opts, *best_of(lambda: planned(ref_opts), 1))]
    for name, opts in SCHEMES:
        runs.append((name, opts, *best_of(lambda opts=opts: planned(opts), repeats)))
    ref = runs[0][3]
    L_ref, A_ref = ref.metrics["length"], ref.metrics["area_lobes"]
    records = []
    for name, opts, t, res in runs:
        rec = plan_record(inputs, inverse, name, opts, steps, res, t)
        rec.update(length_flow_limit=L_ref, area_flow_limit=A_ref,
                   length_rel_diff=rel(rec["length"], L_ref),
                   area_rel_diff=rel(rec["area"], A_ref))
        records.append(rec)
    return records


def bench_schemes(cells, steps: int, repeats: int, flow_limit_rtol: float) -> list[dict]:
    """Every scheme in every cell, against the flow limit."""
    return [rec for inputs, inverse in cells
            for rec in bench_cell(inputs, inverse, steps, repeats, flow_limit_rtol)]


HOMOTOPY_SETTINGS = ({}, {"corrector_tol": 3e-4}, {"corrector_tol": 3e-3}, {"order": 3},
                     {"order": 5}, {"pece": True})
"""Settings of the homotopy scheme tried besides its defaults (``homotopy_settings``)."""


def bench_homotopy_settings(cells, steps: int, settings, limits: dict) -> list[dict]:
    """The homotopy with other values of its options, against the flow limits ``limits``."""
    records = []
    for opts in settings:
        for inputs, inverse in cells:
            res = plan(paper_problem(inputs), PlannerOptions(
                inverse=inverse.lower(), steps=steps, scheme="homotopy", **opts))
            L_ref = limits[(inputs, inverse)]
            records.append({"inputs": inputs, "inverse": inverse, "options": opts,
                            "rollouts": res.rollouts, "final_error": res.final_error,
                            "length": res.metrics["length"], "length_flow_limit": L_ref,
                            "length_rel_diff": rel(res.metrics["length"], L_ref)})
    return records


def scheme_targets(records: list[dict]) -> list[dict]:
    """The homotopy's targets, cell by cell."""
    out = []
    for r in records:
        if r["scheme"] != "homotopy":
            continue
        t = {"inputs": r["inputs"], "inverse": r["inverse"], "rollouts": r["rollouts"],
             "rollouts_ok": r["rollouts"] <= TARGET_ROLLOUTS,
             "length_rel_diff": r["length_rel_diff"],
             "length_ok": abs(r["length_rel_diff"]) <= TARGET_LENGTH_RTOL,
             "final_error": r["final_error"], "error_ok": r["final_error"] < TARGET_ERROR}
        t["met"] = t["rollouts_ok"] and t["length_ok"] and t["error_ok"]
        out.append(t)
    return out


# ----------------------------------------------------------------------------- rollout cost
def _pinocchio_only(sysm: System, q: np.ndarray):
    """The Pinocchio calls of one recorded stage and nothing else, as a function."""
    model, data = sysm.robot.model, sysm.robot.data
    rf = {"LOCAL": pin.LOCAL, "LOCAL_WORLD_ALIGNED": pin.LOCAL_WORLD_ALIGNED}
    keys = [(fid, rf[ref]) for fid, ref in sysm.rows.keys]

    def calls():
        pin.computeJointJacobians(model, data, q)
        for fid, r in keys:
            pin.getFrameJacobian(model, data, fid, r)
    return calls


def stage_costs(sysm: System, ro: Rollout, lam: np.ndarray, q: np.ndarray, u: np.ndarray,
                number: int) -> dict:
    """µs of one recorded stage (the loop's part) and of ``finish`` per stage of a rollout."""
    tape = StageTape(sysm, 1)

    def one_stage():
        tape.reset()
        tape.velocity(q, u)
    ro.evaluate(lam, metric=ro.metric_resolved)  # fills the rollout's tape
    full = ro._tape
    n = full.n
    return {"us_stage_loop": 1e6 * per_call(one_stage, number),
            "us_finish_per_stage": 1e6 * per_call(full.finish, max(number // 50, 5)) / n,
            "us_finish_no_derivatives_per_stage":
                1e6 * per_call(lambda: full.finish(False), max(number // 50, 5)) / n}


def bench_rollout_cost(steps: int, repeats: int) -> tuple[list[dict], list[dict]]:
    """Generic vs closed-form rollout (K, J, R) and per-stage costs, both input choices."""
    pairs = [rollout_cost(inputs, steps, repeats) for inputs in ("body", "joint")]
    return [p[0] for p in pairs], [p[1] for p in pairs]


def rollout_cost(inputs: str, steps: int, repeats: int) -> tuple[dict, dict]:
    """Generic vs closed-form rollout and per-stage costs for one input choice."""
    problem = paper_problem(inputs)
    sysm = problem.system
    generic = Rollout(sysm, problem.basis, problem.c0, steps)
    closed = ClosedFormRollout(inputs, problem.basis, np.zeros(6), steps)
    lam = seeded_lam(generic.s)
    E = generic.evaluate(lam, trajectory=True)
    C = closed.evaluate(lam)
    idx = paper_v_indices(sysm.robot)
    agree = {"K_abs": float(np.abs(E.K - C["K"]).max()),
             "J_rel": float(np.abs(E.J - C["J"]).max() / np.abs(E.J).max()),
             "R_rel": float(np.abs(E.R - C["R"]).max() / np.abs(E.R).max()),
             "c_abs": float(np.abs(E.trajectory.c[:, idx] - C["c"]).max())}
    t_g, t_c = interleaved([lambda: generic.evaluate(lam), lambda: closed.evaluate(lam)],
                           repeats)
    record = {"robot": MODELS[inputs], "inputs": inputs, "steps": steps,
              "s": generic.s, "seconds_generic": t_g, "seconds_closed_form": t_c,
              "ratio": t_g / t_c, "agreement": agree}
    # one stage (q, u) of the motion, both ways
    q_paper = C["c"][steps // 2]
    q = sysm.robot.q_from_coordinates(E.trajectory.c[steps // 2])
    u = E.trajectory.u[steps // 2]
    stage_cf = stage43 if inputs == "body" else stage44
    n = 2000
    Q_nodes = np.array([sysm.robot.q_from_coordinates(c) for c in E.trajectory.c])
    stage = {
        "robot": MODELS[inputs], "frames": len(sysm.rows.keys),
        **stage_costs(sysm, generic, lam, q, u, n),
        "us_pinocchio_calls": 1e6 * per_call(_pinocchio_only(sysm, q), n),
        "us_closed_form": 1e6 * per_call(lambda: stage_cf(q_paper, u), n),
        "us_M_nodes_generic": 1e6 * per_call(lambda: sysm.M_batch(Q_nodes), 50)
        / (steps + 1),
        "us_M_nodes_closed_form": 1e6 * per_call(lambda: M_corrected_batch(C["c"]), 50)
        / (steps + 1)}
    return record, stage


def profile_rollout(steps: int, lines: int = 14) -> list[str]:
    """The top of cProfile (by own time) of three generic rollouts of the body cell."""
    problem = paper_problem("body")
    ro = Rollout(problem.system, problem.basis, problem.c0, steps)
    lam = seeded_lam(ro.s)
    ro.evaluate(lam)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(3):
        ro.evaluate(lam)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(lines)
    text = buf.getvalue().replace(str(ROOT) + "/", "").replace(sys.prefix + "/", "")
    out = [ln.rstrip() for ln in text.splitlines() if ln.strip()]
    head = [ln.strip() for ln in out if "function calls" in ln]
    start = next(i for i, ln in enumerate(out) if ln.lstrip().startswith("ncalls"))
    return head + out[start:start + lines + 1]


# ----------------------------------------------------------------------------- step count
def bench_steps_accuracy(cells, step_counts, flow_rtol: float) -> dict:
    """Length and area of each cell's flow limit against the step count."""
    records = []
    for inputs, inverse in cells:
        problem = paper_problem(inputs)
        rows = []
        for n in step_counts:
            res = plan(problem, PlannerOptions(scheme="flow", flow_rtol=flow_rtol,
                                               inverse=inverse.lower(), steps=n))
            rows.append({"inputs": inputs, "inverse": inverse, "steps": n,
                         "length": res.metrics["length"], "area": res.metrics["area_lobes"],
                         "rollouts": res.rollouts, "final_error": res.final_error})
        finest = rows[-1]
        for r in rows:
            r["length_rel_diff"] = rel(r["length"], finest["length"])
            r["area_rel_diff"] = rel(r["area"], finest["area"])
        records.extend(rows)
    ok = [n for n in step_counts[:-1]
          if all(max(abs(r["length_rel_diff"]), abs(r["area_rel_diff"])) <= STEPS_RTOL
                 for r in records if r["steps"] == n)]
    return {"method": "flow", "flow_rtol": flow_rtol, "steps": list(step_counts),
            "reference_steps": step_counts[-1], "rtol": STEPS_RTOL, "records": records,
            "recommended": min(ok) if ok else step_counts[-1], "default": DEFAULT_STEPS}


# ----------------------------------------------------------------------------- experiment
def bench_experiment(steps: int, repeats: int) -> dict:
    """The four cells of ``dcji-pin paper`` (no variants): planning seconds."""
    runs = []
    for _ in range(repeats):
        report = run_paper(steps=steps, variants=False)
        runs.append({"planning_seconds": sum(c.result.seconds for c in report.cases),
                     "wall_seconds": report.seconds,
                     "rollouts": {f"{c.inputs} {c.inverse}": c.result.rollouts
                                  for c in report.cases}})
    planning = [r["planning_seconds"] for r in runs]
    return {"steps": steps, "repetitions": repeats, "runs": runs,
            "planning_seconds_min": min(planning),
            "planning_seconds_median": float(np.median(planning)),
            "target_seconds": TARGET_PLANNING_SECONDS,
            "met": float(np.median(planning)) <= TARGET_PLANNING_SECONDS}


_BASELINE_SCRIPT = r"""
import json, math, sys, time
sys.path.insert(0, sys.argv[1])
import numpy as np
import dcji_pin
from dcji_pin.planner import PlannerOptions, Problem, plan
from dcji_pin.rollout import Rollout
from dcji_pin.system import load
root, steps, repeats = sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
assert dcji_pin.__file__.startswith(sys.argv[1]), dcji_pin.__file__
out = {"rollout_seconds": {}, "planning_seconds": [], "rollouts": {}}
problems = {}
for inputs in ("body", "joint"):
    s = load(f"{root}/models/trident_snake_{inputs}.toml")
    problems[inputs] = p = Problem.from_system(
        s, goal=(0.5, 0.5, math.pi), T=2.0, harmonics=2, family="trig", normalized=False,
        c0=np.zeros(s.nv), lam0="zero")
    ro = Rollout(s, p.basis, p.c0, steps)
    lam = 0.3 * np.random.default_rng(2017).standard_normal(ro.s)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter(); ro.evaluate(lam); best = min(best, time.perf_counter() - t0)
    out["rollout_seconds"][inputs] = best
for _ in range(max(1, repeats // 3)):
    total = 0.0
    for inputs in ("body", "joint"):
        for inverse in ("mp", "dc"):
            r = plan(problems[inputs], PlannerOptions(inverse=inverse, steps=steps))
            total += r.seconds
            out["rollouts"][f"{inputs} {inverse.upper()}"] = r.rollouts
    out["planning_seconds"].append(total)
print(json.dumps(out))
"""


def bench_baseline(rev: str, steps: int, repeats: int) -> dict:
    """Rollout and four-cell planning times with the package of git revision ``rev``."""
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "dcji_pin"],
                                 capture_output=True, check=True).stdout
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            if hasattr(tarfile, "data_filter"):
                tar.extractall(tmp, filter="data")
            else:  # pragma: no cover - Python < 3.10.12 / 3.11.4
                tar.extractall(tmp)
        proc = subprocess.run([sys.executable, "-c", _BASELINE_SCRIPT, tmp, str(ROOT),
                               str(steps), str(repeats)], capture_output=True, text=True,
                              check=True)
    out = json.loads(proc.stdout)
    out.update(rev=rev, steps=steps,
               planning_seconds_min=min(out["planning_seconds"]))
    return out


def this_checkout_like_baseline(steps: int, repeats: int) -> dict:
    """The same measurement as :func:`bench_baseline`, with this checkout's code."""
    out = {"rollout_seconds": {}, "planning_seconds": [], "rollouts": {}, "steps": steps}
    for inputs in ("body", "joint"):
        p = paper_problem(inputs)
        ro = Rollout(p.system, p.basis, p.c0, steps)
        lam = seeded_lam(ro.s)
        out["rollout_seconds"][inputs] = best_of(lambda ro=ro, lam=lam: ro.evaluate(lam),
                                                   repeats)[0]
    for _ in range(max(1, repeats // 3)):
        total = 0.0
        for inputs, inverse in CELLS:
            r = plan(paper_problem(inputs), PlannerOptions(inverse=inverse.lower(), steps=steps))
            total += r.seconds
            out["rollouts"][f"{inputs} {inverse}"] = r.rollouts
        out["planning_seconds"].append(total)
    out["planning_seconds_min"] = min(out["planning_seconds"])
    return out


# ----------------------------------------------------------------------------- scaling
def rollout_seconds(problem: Problem, steps: int, repeats: int, lam=None) -> dict:
    """Min seconds of one rollout with K, J, R and with K only."""
    ro = Rollout(problem.system, problem.basis, problem.c0, steps)
    lam = problem.lam0 + seeded_lam(ro.s, scale=0.1) if lam is None else lam
    full, k_only = interleaved([lambda: ro.evaluate(lam, metric=ro.metric_resolved),
                                lambda: ro.evaluate(lam, jacobian=False, metric=False)],
                               repeats)
    return {"steps": steps, "s": ro.s, "seconds": full, "seconds_K_only": k_only,
            "us_per_stage": 1e6 * full / (4 * steps)}


def bench_scaling(harmonics, step_counts, robots, steps: int, repeats: int) -> dict:
    """One rollout against s, the step count and the robot."""
    by_s = []
    for h in harmonics:
        p = paper_problem("body", harmonics=h)
        by_s.append({"robot": "trident_snake_body", "harmonics": h, **rollout_seconds(
            p, steps, repeats, seeded_lam(p.basis.s))})
    by_steps = []
    p = paper_problem("body")
    for n in step_counts:
        by_steps.append({"robot": "trident_snake_body", **rollout_seconds(
            p, n, repeats, seeded_lam(p.basis.s))})
    by_robot = []
    for name in robots:
        s = system(name)
        p = Problem.from_system(s)
        rec = {"robot": name, "nq": s.nq, "nv": s.nv, "m": s.m, "l": s.l,
               "raw_rows": s.constraints.raw.n, "frames": len(s.rows.keys),
               **rollout_seconds(p, steps, repeats)}
        ro = Rollout(s, p.basis, p.c0, steps)
        u = np.random.default_rng(5).standard_normal(s.m)
        rec.update(stage_costs(s, ro, p.lam0 + seeded_lam(ro.s, scale=0.1), s.q0(), u, 1000))
        by_robot.append(rec)
    return {"s": by_s, "steps": by_steps, "robots": by_robot}


# ----------------------------------------------------------------------------- tables
def _table(header: list[str], rows: list[list]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    out += ["| " + " | ".join(str(x) for x in row) + " |" for row in rows]
    return "\n".join(out)


def markdown(res: dict) -> str:
    """Every table of a benchmark result, as markdown."""
    m = res["machine"]
    parts = [f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, numpy "
             f"{m['numpy']}, scipy {m['scipy']}, pinocchio {m['pinocchio']}; load average at "
             f"the start {', '.join(f'{x:.2f}' for x in m['loadavg_start'] or [])}."
             + (" Quick run." if res["settings"]["quick"] else "")]
    st = res["settings"]
    parts.append(f"### Schemes (RK4 {st['steps']} steps, tol {TARGET_ERROR:g}; flow limit: "
                 f"scheme flow, flow_rtol {st['flow_limit_rtol']:g}; seconds: best of "
                 f"{st['repetitions']})")
    parts.append(_table(
        ["cell", "scheme", "rollouts", "seconds", "‖e‖", "length", "flow limit",
         "rel. diff", "area rel. diff"],
        [[f"{r['inputs']} {r['inverse']}", r["scheme"], r["rollouts"], f"{r['seconds']:.2f}",
          f"{r['final_error']:.1e}", f"{r['length']:.7f}", f"{r['length_flow_limit']:.7f}",
          f"{r['length_rel_diff']:+.1e}", f"{r['area_rel_diff']:+.1e}"]
         for r in res["schemes"]]))
    parts.append("Homotopy targets (≤ 40 rollouts, |length rel. diff| ≤ 1e-4, ‖e‖ < 1e-9):")
    parts.append(_table(["cell", "rollouts", "length rel. diff", "‖e‖", "met"],
                        [[f"{t['inputs']} {t['inverse']}",
                          f"{t['rollouts']} ({'ok' if t['rollouts_ok'] else 'over'})",
                          f"{t['length_rel_diff']:+.1e} ({'ok' if t['length_ok'] else 'over'})",
                          f"{t['final_error']:.1e}", "yes" if t["met"] else "**no**"]
                         for t in res["targets"]]))
    hs = res["homotopy_settings"]
    cells = list(dict.fromkeys((r["inputs"], r["inverse"]) for r in hs))
    rows = []
    for key in dict.fromkeys(json.dumps(r["options"], sort_keys=True) for r in hs):
        mine = {(r["inputs"], r["inverse"]): r for r in hs
                if json.dumps(r["options"], sort_keys=True) == key}
        rows.append([", ".join(f"{k} = {v}" for k, v in json.loads(key).items()) or "defaults"]
                    + [f"{mine[c]['rollouts']} / {mine[c]['length_rel_diff']:+.1e}"
                       for c in cells])
    parts.append("Other settings of the homotopy (rollouts / length rel. diff to the flow limit):")
    parts.append(_table(["options", *(f"{i} {v}" for i, v in cells)], rows))
    parts.append("### One rollout (K, J, R): generic Pinocchio path vs closed forms")
    parts.append(_table(
        ["robot", "steps", "s", "generic [ms]", "closed form [ms]", "ratio", "K diff",
         "J rel. diff", "R rel. diff"],
        [[r["robot"], r["steps"], r["s"], f"{1e3 * r['seconds_generic']:.2f}",
          f"{1e3 * r['seconds_closed_form']:.2f}", f"{r['ratio']:.2f}",
          f"{r['agreement']['K_abs']:.1e}", f"{r['agreement']['J_rel']:.1e}",
          f"{r['agreement']['R_rel']:.1e}"] for r in res["rollout_cost"]]))
    worst = max(res["rollout_cost"], key=lambda r: r["ratio"])
    target = res["rollout_cost_target"]
    parts.append(f"Target ratio ≤ {target['ratio_max']:g} for both input choices: "
                 f"{'met' if target['met'] else 'NOT met'} "
                 f"(largest: {worst['ratio']:.2f}, {worst['robot']}).")
    parts.append("Per stage (one (q, u) of the RK4 loop) [µs]; the generic path records v in "
                 "the loop and forms G, ∂(Gu)/∂q for all stages at once after it:")
    parts.append(_table(
        ["robot", "frames", "generic: in the loop", "of which Pinocchio calls",
         "generic: after the loop (G, ∂(Gu)/∂q)", "of which G and the condition check",
         "closed form: G, v, ∂(Gu)/∂q", "M per node: CRBA", "M per node: closed form"],
        [[r["robot"], r["frames"], f"{r['us_stage_loop']:.1f}",
          f"{r['us_pinocchio_calls']:.1f}", f"{r['us_finish_per_stage']:.2f}",
          f"{r['us_finish_no_derivatives_per_stage']:.2f}",
          f"{r['us_closed_form']:.1f}", f"{r['us_M_nodes_generic']:.2f}",
          f"{r['us_M_nodes_closed_form']:.2f}"] for r in res["stage_cost"]]))
    parts.append("cProfile of the generic rollout (body inputs, 3 rollouts, by own time):")
    parts.append("```\n" + "\n".join(res["profile"]) + "\n```")
    sa = res["steps_accuracy"]
    parts.append(f"### Accuracy against the step count (flow limit, flow_rtol "
                 f"{sa['flow_rtol']:g}; relative to {sa['reference_steps']} steps)")
    rows = []
    for r in sa["records"]:
        rows.append([f"{r['inputs']} {r['inverse']}", r["steps"], f"{r['length']:.8f}",
                     f"{r['length_rel_diff']:+.1e}", f"{r['area']:.8f}",
                     f"{r['area_rel_diff']:+.1e}"])
    parts.append(_table(["cell", "steps", "length", "rel. diff", "area", "rel. diff"], rows))
    parts.append(f"Smallest step count with every deviation ≤ {sa['rtol']:g}: "
                 f"**{sa['recommended']}** (default: {sa['default']}).")
    ex = res["experiment"]
    parts.append(f"### Whole experiment (the four cells of `dcji-pin paper`, {ex['steps']} "
                 f"steps)")
    rows = [["this checkout", ex["steps"], f"{ex['planning_seconds_min']:.2f}",
             f"{ex['planning_seconds_median']:.2f}",
             ", ".join(str(v) for v in ex["runs"][-1]["rollouts"].values())]]
    b, a = res.get("baseline"), res.get("same_steps_as_baseline")
    if b is not None:
        rows.append([f"revision {b['rev']}", b["steps"], f"{b['planning_seconds_min']:.2f}",
                     "", ", ".join(str(v) for v in b["rollouts"].values())])
        rows.append(["this checkout", a["steps"], f"{a['planning_seconds_min']:.2f}", "",
                     ", ".join(str(v) for v in a["rollouts"].values())])
    parts.append(_table(["code", "steps", "planning [s] (min)", "median", "rollouts"], rows))
    parts.append(f"Target ≤ {ex['target_seconds']:g} s (median): "
                 f"{'met' if ex['met'] else '**not met**'}.")
    if b is not None:
        parts.append(_table(
            [f"one rollout (K, J, R), {b['steps']} steps", f"revision {b['rev']} [ms]",
             "this checkout [ms]", "speed-up"],
            [[k, f"{1e3 * b['rollout_seconds'][k]:.1f}",
              f"{1e3 * a['rollout_seconds'][k]:.1f}",
              f"{b['rollout_seconds'][k] / a['rollout_seconds'][k]:.2f}×"]
             for k in ("body", "joint")]))
    sc = res["scaling"]
    parts.append("### Scaling of one rollout")
    parts.append(_table(["harmonics", "s", "steps", "K, J, R [ms]", "K only [ms]",
                         "µs per stage"],
                        [[r["harmonics"], r["s"], r["steps"], f"{1e3 * r['seconds']:.2f}",
                          f"{1e3 * r['seconds_K_only']:.2f}", f"{r['us_per_stage']:.1f}"]
                         for r in sc["s"]]))
    parts.append(_table(["steps", "s", "K, J, R [ms]", "K only [ms]", "µs per stage"],
                        [[r["steps"], r["s"], f"{1e3 * r['seconds']:.2f}",
                          f"{1e3 * r['seconds_K_only']:.2f}", f"{r['us_per_stage']:.1f}"]
                         for r in sc["steps"]]))
    parts.append(_table(["robot", "nq", "nv", "m", "frames", "s", "steps", "K, J, R [ms]",
                         "K only [ms]", "µs per stage", "in the loop [µs]",
                         "after the loop, per stage [µs]"],
                        [[r["robot"], r["nq"], r["nv"], r["m"], r["frames"], r["s"],
                          r["steps"], f"{1e3 * r['seconds']:.2f}",
                          f"{1e3 * r['seconds_K_only']:.2f}", f"{r['us_per_stage']:.1f}",
                          f"{r['us_stage_loop']:.1f}", f"{r['us_finish_per_stage']:.2f}"]
                         for r in sc["robots"]]))
    return "\n\n".join(parts) + "\n"


# ----------------------------------------------------------------------------- main
def run(quick: bool, baseline: str | None) -> dict:
    """Every section; returns the JSON-ready result."""
    steps = 24 if quick else DEFAULT_STEPS
    repeats = 1 if quick else 3
    cells = CELLS[:1] if quick else CELLS
    flow_limit_rtol = 1e-8 if quick else FLOW_LIMIT_RTOL
    res: dict = {"machine": machine(),
                 "settings": {"quick": quick, "steps": steps, "repetitions": repeats,
                              "flow_limit_rtol": flow_limit_rtol,
                              "cells": [list(c) for c in cells]}}

    def section(name, fn):
        t0 = time.perf_counter()
        print(f"bench: {name} ...", file=sys.stderr, flush=True)
        out = fn()
        print(f"bench: {name} done in {time.perf_counter() - t0:.1f} s", file=sys.stderr,
              flush=True)
        return out

    res["schemes"] = section("schemes", lambda: bench_schemes(cells, steps, repeats,
                                                              flow_limit_rtol))
    res["targets"] = scheme_targets(res["schemes"])
    limits = {(r["inputs"], r["inverse"]): r["length_flow_limit"] for r in res["schemes"]}
    res["homotopy_settings"] = section("homotopy settings", lambda: bench_homotopy_settings(
        cells, steps, HOMOTOPY_SETTINGS[:2] if quick else HOMOTOPY_SETTINGS, limits))
    cost_steps = steps
    res["rollout_cost"], res["stage_cost"] = section(
        "rollout cost", lambda: bench_rollout_cost(cost_steps, 3 if quick else 15))
    worst = max(r["ratio"] for r in res["rollout_cost"])
    res["rollout_cost_target"] = {"ratio_max": TARGET_RATIO, "ratio_worst": worst,
                                  "met": worst <= TARGET_RATIO}
    res["profile"] = profile_rollout(cost_steps)
    res["steps_accuracy"] = section("steps accuracy", lambda: bench_steps_accuracy(
        cells, (12, 24, 48) if quick else (50, 100, 150, 200, 400),
        1e-7 if quick else 1e-10))
    res["experiment"] = section("experiment", lambda: bench_experiment(steps, 1 if quick
                                                                         else 3))
    res["baseline"] = res["same_steps_as_baseline"] = None
    if baseline:
        base_steps = 24 if quick else 200
        res["baseline"] = section(f"baseline {baseline}", lambda: bench_baseline(
            baseline, base_steps, 3 if quick else 6))
        res["same_steps_as_baseline"] = section(
            "same measurement, this checkout", lambda: this_checkout_like_baseline(
                base_steps, 3 if quick else 6))
    res["scaling"] = section("scaling", lambda: bench_scaling(
        (2, 4) if quick else (2, 4, 7, 12), (12, 24) if quick else (100, 300, 1000),
        ("trident_snake_body", "diff_drive") if quick else
        ("trident_snake_body", "trident_snake_joint", "diff_drive", "diff_drive_unicycle",
         "tiago"), 12 if quick else DEFAULT_STEPS, 2 if quick else 7))
    res["machine"]["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") \
        else None
    return res


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="one cell, small step counts, fewer repetitions (a few seconds)")
    parser.add_argument("--json", type=Path, help="write the records to this JSON file")
    parser.add_argument("--markdown", type=Path, help="write the tables to this file")
    parser.add_argument("--baseline", metavar="REV",
                        help="also time the package of this git revision (e.g. 7d26ff3)")
    args = parser.parse_args(argv)
    res = run(args.quick, args.baseline)
    text = markdown(res)
    print(text)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1) + "\n")
    if args.markdown:
        args.markdown.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
