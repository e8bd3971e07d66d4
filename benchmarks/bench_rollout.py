"""The cost of one rollout (K, J, R): the generic path against closed forms, per stage, scaling.

* One rollout of the generic Pinocchio path (:class:`dcji_pin.motion.rollout.Rollout` on the URDF
  and a model file) against the paper's closed forms in vectorised numpy
  (``scripts/trident_closed_form.py``: G43, G44, ∂(Gu)/∂q, M_corrected; the same RK4, step
  count and batched Ξ and R), timed side by side, with their agreement. Target: the generic
  rollout no slower than the closed form (ratio ≤ 1) for both input choices.
* Per stage: what the RK4 loop runs (v = G(q)u recorded on the tape; of it, the Pinocchio
  calls) against what the tape forms for all stages at once after the loop (G and ∂(Gu)/∂q),
  and the closed forms' stage; M(q) per node by CRBA and in closed form.
* Scaling of one rollout with s (harmonics), the step count and the robot.
* The compiled kernel (:mod:`dcji_pin.motion.kernel`, C++ on Pinocchio) against the Python path, on
  every robot, timed side by side: per stage and per rollout. Targets: ≤ 1.5 µs per stage on
  the trident snake, ≤ 3 µs on TIAGo, a rollout ≥ 8× faster than the Python path.

    python -m benchmarks.bench_rollout [--quick] [--markdown out.md] [--json out.json]
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_rollout.py
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
import pinocchio as pin

from benchmarks._runner import (
    CELLS,
    ROOT,
    Study,
    Table,
    best_of,
    e,
    interleaved,
    main_for,
    paper_problem,
    per_call,
    progress,
    seeded_lam,
    system,
)
from dcji_pin.motion import kernel
from dcji_pin.motion.rollout import DEFAULT_STEPS, Rollout
from dcji_pin.motion.tape import StageTape
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.robot.system import System
from dcji_pin.studies.paper import MODELS
from dcji_pin.studies.reference.trident_snake import paper_v_indices

sys.path.insert(0, str(ROOT / "scripts"))
from trident_closed_form import ClosedFormRollout, M_corrected_batch, stage43, stage44

TARGET_RATIO = 1.0
"""Generic rollout / closed-form rollout."""
TARGET_KERNEL_US = {"trident_snake_body": 1.5, "trident_snake_joint": 1.5, "tiago": 3.0}
"""The compiled kernel's µs per stage (one rollout with K, J, R over its 4N + 1 stages)."""
TARGET_KERNEL_SPEEDUP = 8.0
"""Python rollout / compiled rollout (K, J, R), every robot."""
TARGET_PAPER_SPEEDUP = 5.0
"""``dcji-pin paper``'s four cells: Python path / compiled kernel (summed planning time)."""


def paper_cells_both_ways(repeats: int) -> list[dict]:
    """The four cells of ``dcji-pin paper`` planned on the compiled kernel and on the Python
    path, cell by cell side by side (best of ``repeats``): seconds, rollouts, length."""
    out = []
    for inputs, inverse in CELLS:
        problem = paper_problem(inputs)
        rec = {"cell": f"{inputs} {inverse}"}
        for k in ("compiled", "python"):
            options = PlannerOptions(inverse=inverse.lower(), kernel=k)
            t, res = best_of(lambda p=problem, o=options: plan(p, o), repeats)
            rec[k] = {"seconds": t, "rollouts": res.rollouts,
                      "length": res.metrics.get("length", float("nan")),
                      "steps": res.steps, "continuous_error": res.continuous_error}
        rec["speedup"] = rec["python"]["seconds"] / rec["compiled"]["seconds"]
        rec["length_diff"] = abs(rec["compiled"]["length"] - rec["python"]["length"])
        out.append(rec)
    return out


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
    """µs of one recorded stage (the loop's part) and of the tape's ``finish`` per stage."""
    tape = StageTape(sysm, 1)

    def one_stage():
        tape.reset()
        tape.velocity(q, u)
    ro.evaluate(lam, metric=ro.metric_resolved)  # fills the rollout's tape
    full = ro.tape
    n = full.n
    return {"us_stage_loop": 1e6 * per_call(one_stage, number),
            "us_finish_per_stage": 1e6 * per_call(full.finish, max(number // 50, 5)) / n,
            "us_finish_no_derivatives_per_stage":
                1e6 * per_call(lambda: full.finish(False), max(number // 50, 5)) / n}


def closed_form(inputs: str, steps: int, repeats: int, number: int) -> tuple[dict, dict]:
    """Generic against closed-form rollout, and per-stage costs, for one input choice."""
    problem = paper_problem(inputs)
    sysm = problem.system
    generic = Rollout(sysm, problem.basis, problem.c0, steps, kernel="python")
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
    rec = {"robot": MODELS[inputs], "inputs": inputs, "steps": steps, "s": generic.s,
           "seconds_generic": t_g, "seconds_closed_form": t_c, "ratio": t_g / t_c,
           "agreement": agree}
    q_paper = C["c"][steps // 2]
    q = sysm.robot.q_from_coordinates(E.trajectory.c[steps // 2])
    u = E.trajectory.u[steps // 2]
    stage_cf = stage43 if inputs == "body" else stage44
    Q_nodes = np.array([sysm.robot.q_from_coordinates(c) for c in E.trajectory.c])
    stage = {"robot": MODELS[inputs], "frames": len(sysm.rows.keys),
             **stage_costs(sysm, generic, lam, q, u, number),
             "us_pinocchio_calls": 1e6 * per_call(_pinocchio_only(sysm, q), number),
             "us_closed_form": 1e6 * per_call(lambda: stage_cf(q_paper, u), number),
             "us_M_nodes_generic": 1e6 * per_call(lambda: sysm.M_batch(Q_nodes), 20)
             / (steps + 1),
             "us_M_nodes_closed_form": 1e6 * per_call(lambda: M_corrected_batch(C["c"]), 20)
             / (steps + 1)}
    return rec, stage


def rollout_seconds(problem: Problem, steps: int, repeats: int, lam=None) -> dict:
    """Min seconds of one rollout with K, J, R and with K only, on the Python path and on the
    compiled kernel when it is built (side by side)."""
    ro = Rollout(problem.system, problem.basis, problem.c0, steps, kernel="python")
    lam = problem.lam0 + seeded_lam(ro.s, scale=0.1) if lam is None else lam
    fns = [lambda: ro.evaluate(lam, metric=ro.metric_resolved),
           lambda: ro.evaluate(lam, jacobian=False, metric=False)]
    if kernel.available():
        kr = Rollout(problem.system, problem.basis, problem.c0, steps, kernel="compiled")
        fns += [lambda: kr.evaluate(lam, metric=kr.metric_resolved),
                lambda: kr.evaluate(lam, jacobian=False, metric=False)]
    times = interleaved(fns, repeats) + [float("nan")] * (4 - len(fns))
    full, k_only, k_full, k_k_only = times
    return {"steps": steps, "s": ro.s, "seconds": full, "seconds_K_only": k_only,
            "us_per_stage": 1e6 * full / (4 * steps), "seconds_kernel": k_full,
            "seconds_kernel_K_only": k_k_only,
            "us_per_stage_kernel": 1e6 * k_full / (4 * steps + 1),
            "kernel_speedup": full / k_full}


def scaling(harmonics, step_counts, robots, steps: int, repeats: int) -> dict:
    """One rollout against s, the step count and the robot."""
    by_s = []
    for h in harmonics:
        p = paper_problem("body", harmonics=h)
        by_s.append({"robot": "trident_snake_body", "harmonics": h,
                     **rollout_seconds(p, steps, repeats, seeded_lam(p.basis.s))})
    p = paper_problem("body")
    by_steps = [{"robot": "trident_snake_body",
                 **rollout_seconds(p, n, repeats, seeded_lam(p.basis.s))} for n in step_counts]
    by_robot = []
    for name in robots:
        progress(f"rollout: scaling, {name}")
        s = system(name)
        p = Problem.from_system(s)
        rec = {"robot": name, "nq": s.nq, "nv": s.nv, "m": s.m, "frames": len(s.rows.keys),
               **rollout_seconds(p, steps, repeats)}
        ro = Rollout(s, p.basis, p.c0, steps, kernel="python")
        u = np.random.default_rng(5).standard_normal(s.m)
        rec.update(stage_costs(s, ro, p.lam0 + seeded_lam(ro.s, scale=0.1), s.q0(), u, 500))
        by_robot.append(rec)
    return {"s": by_s, "steps": by_steps, "robots": by_robot}


def ms(x: float) -> str:
    return f"{1e3 * x:.2f}"


def run(quick: bool) -> Study:
    """The study (quick: 24 steps, fewer repetitions, two robots)."""
    steps = 24 if quick else DEFAULT_STEPS
    study = Study("rollout", "One rollout: the generic path, the closed forms, scaling")
    progress("rollout: generic against closed forms")
    repeats = 3 if quick else 25
    pairs = [closed_form(inputs, steps, repeats, 200 if quick else 2000)
             for inputs in ("body", "joint")]
    recs, stages = [p[0] for p in pairs], [p[1] for p in pairs]
    worst = max(recs, key=lambda r: r["ratio"])
    met = worst["ratio"] <= TARGET_RATIO
    study.add("### Against the closed forms",
              f"One rollout (K, J, R; trident snake, the paper's problem, λ seeded) of the "
              f"generic Pinocchio path and of the paper's closed forms in vectorised numpy "
              f"(`scripts/trident_closed_form.py`), same RK4 with {steps} steps, timed "
              f"interleaved (best of {repeats} each); K, J, R agree to rounding:",
              Table(["robot", "steps", "s", "generic [ms]", "closed form [ms]", "ratio",
                     "K diff", "J rel. diff", "R rel. diff"],
                    [[r["robot"], r["steps"], r["s"], ms(r["seconds_generic"]),
                      ms(r["seconds_closed_form"]), f"{r['ratio']:.2f}",
                      e(r["agreement"]["K_abs"]), e(r["agreement"]["J_rel"]),
                      e(r["agreement"]["R_rel"])] for r in recs]),
              study.target("one generic rollout no slower than the closed forms (ratio ≤ 1), "
                           "both input choices", met,
                           ", ".join(f"{r['ratio']:.2f} ({r['inputs']})" for r in recs)),
              "Per stage (one (q, u) of the RK4 loop) [µs]: the generic path records v in the "
              "loop and forms G, ∂(Gu)/∂q for all stages at once after it (batched):",
              Table(["robot", "frames", "generic: in the loop", "of which Pinocchio calls",
                     "generic: after the loop (G, ∂(Gu)/∂q)", "of which G alone",
                     "closed form: G, v, ∂(Gu)/∂q", "M per node: CRBA",
                     "M per node: closed form"],
                    [[r["robot"], r["frames"], f"{r['us_stage_loop']:.1f}",
                      f"{r['us_pinocchio_calls']:.1f}", f"{r['us_finish_per_stage']:.2f}",
                      f"{r['us_finish_no_derivatives_per_stage']:.2f}",
                      f"{r['us_closed_form']:.1f}", f"{r['us_M_nodes_generic']:.2f}",
                      f"{r['us_M_nodes_closed_form']:.2f}"] for r in stages]))
    robots = (("trident_snake_body", "diff_drive") if quick else
              ("trident_snake_body", "trident_snake_joint", "diff_drive", "diff_drive_unicycle",
               "tiago"))
    sc = scaling((2, 4) if quick else (2, 4, 7, 12), (12, 24) if quick else (100, 300, 1000),
                 robots, steps, 2 if quick else 15)
    study.add("### Scaling",
              f"One rollout (K, J, R, and K alone, timed interleaved) against s (trident "
              f"snake, body inputs, {steps} steps), the step count (s = 15) and the robot "
              f"(each model file's default problem, {steps} steps):",
              Table(["harmonics", "s", "steps", "K, J, R [ms]", "K only [ms]", "µs per stage"],
                    [[r["harmonics"], r["s"], r["steps"], ms(r["seconds"]),
                      ms(r["seconds_K_only"]), f"{r['us_per_stage']:.1f}"] for r in sc["s"]]),
              Table(["steps", "s", "K, J, R [ms]", "K only [ms]", "µs per stage"],
                    [[r["steps"], r["s"], ms(r["seconds"]), ms(r["seconds_K_only"]),
                      f"{r['us_per_stage']:.1f}"] for r in sc["steps"]]),
              Table(["robot", "nq", "nv", "m", "frames", "s", "K, J, R [ms]", "K only [ms]",
                     "µs per stage", "in the loop [µs]", "after the loop, per stage [µs]"],
                    [[r["robot"], r["nq"], r["nv"], r["m"], r["frames"], r["s"],
                      ms(r["seconds"]), ms(r["seconds_K_only"]), f"{r['us_per_stage']:.1f}",
                      f"{r['us_stage_loop']:.1f}", f"{r['us_finish_per_stage']:.2f}"]
                     for r in sc["robots"]]))
    kr = sc["robots"]
    if kernel.available():
        us_met = all(r["us_per_stage_kernel"] <= TARGET_KERNEL_US[r["robot"]]
                     for r in kr if r["robot"] in TARGET_KERNEL_US)
        speed_met = all(r["kernel_speedup"] >= TARGET_KERNEL_SPEEDUP for r in kr)
        study.add("### The compiled kernel",
                  f"The same rollouts (each model file's default problem, {steps} steps, K, J, "
                  f"R) on the compiled kernel (`src/kernel.cpp`: C++ on Pinocchio's C++ API, "
                  f"bound with nanobind; `dcji_pin.motion.kernel`) and on the Python path, timed "
                  f"interleaved; µs per stage = one rollout over its 4N + 1 stages (the RK4 "
                  f"stages, ∂(Gu)/∂q, Ξ, M by CRBA and R included):",
                  Table(["robot", "Python K, J, R [ms]", "kernel K, J, R [ms]",
                         "kernel K only [ms]", "kernel µs per stage", "Python / kernel"],
                        [[r["robot"], ms(r["seconds"]), ms(r["seconds_kernel"]),
                          ms(r["seconds_kernel_K_only"]), f"{r['us_per_stage_kernel']:.2f}",
                          f"{r['kernel_speedup']:.1f}"] for r in kr]),
                  study.target("kernel ≤ 1.5 µs per stage on the trident snake, ≤ 3 µs on "
                               "TIAGo", us_met,
                               ", ".join(f"{r['robot']} {r['us_per_stage_kernel']:.2f} µs"
                                         for r in kr if r["robot"] in TARGET_KERNEL_US)),
                  study.target("a kernel rollout ≥ 8× faster than the Python path, every "
                               "robot", speed_met,
                               ", ".join(f"{r['kernel_speedup']:.1f}×" for r in kr)))
        progress("rollout: the paper's cells on both paths")
        cells = paper_cells_both_ways(1 if quick else 3)
        total = [sum(c[k]["seconds"] for c in cells) for k in ("python", "compiled")]
        same = all(c["compiled"]["rollouts"] == c["python"]["rollouts"]
                   and c["length_diff"] <= 1e-10 for c in cells)
        study.add("`dcji-pin paper`'s four cells (default options, certified), planned on both "
                  f"paths cell by cell, best of {1 if quick else 3}:",
                  Table(["cell", "Python [s]", "kernel [s]", "Python / kernel",
                         "rollouts Python / kernel", "final steps", "length [m]",
                         "length diff"],
                        [[c["cell"], f"{c['python']['seconds']:.3f}",
                          f"{c['compiled']['seconds']:.3f}", f"{c['speedup']:.1f}",
                          f"{c['python']['rollouts']} / {c['compiled']['rollouts']}",
                          c["compiled"]["steps"], f"{c['compiled']['length']:.9f}",
                          e(c["length_diff"])] for c in cells]),
                  study.target("`dcji-pin paper`'s four cells ≥ 5× faster on the kernel, "
                               "identical rollouts, lengths within 1e-10",
                               total[0] / total[1] >= TARGET_PAPER_SPEEDUP and same,
                               f"{total[0] / total[1]:.1f}× ({total[0]:.2f} s against "
                               f"{total[1]:.2f} s); rollouts "
                               f"{'identical' if same else 'differ'}; largest length diff "
                               f"{e(max(c['length_diff'] for c in cells))}"))
        study.records["paper_cells"] = cells
    study.records.update(steps=steps, rollout_cost=recs, stage_cost=stages,
                         target={"ratio_max": TARGET_RATIO, "ratio_worst": worst["ratio"],
                                 "met": met}, scaling=sc)
    return study


if __name__ == "__main__":
    main_for(run, "bench_rollout")
