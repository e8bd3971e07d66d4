"""The cost of one rollout (K, J, R): the generic path against closed forms, per stage, scaling.

* One rollout of the generic Pinocchio path (:class:`dcji_pin.motion.rollout.Rollout` on the URDF and
  a model file) against the paper's closed forms in vectorised numpy
  (``scripts/trident_closed_form.py``: G43, G44, ∂(Gu)/∂q, M_corrected; the same RK4, step
  count and batched Ξ and R), timed side by side, with their agreement. Target: the generic
  rollout no slower than the closed form (ratio ≤ 1) for both input choices.
* Per stage: what the RK4 loop runs (v = G(q)u recorded on the tape; of it, the Pinocchio
  calls) against what the tape forms for all stages at once after the loop (G and ∂(Gu)/∂q),
  and the closed forms' stage; M(q) per node by CRBA and in closed form.
* Scaling of one rollout with s (harmonics), the step count and the robot.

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
    ROOT,
    Study,
    Table,
    e,
    interleaved,
    main_for,
    paper_problem,
    per_call,
    progress,
    seeded_lam,
    system,
)
from dcji_pin.motion.rollout import DEFAULT_STEPS, Rollout
from dcji_pin.motion.tape import StageTape
from dcji_pin.planning.planner import Problem
from dcji_pin.robot.system import System
from dcji_pin.studies.paper import MODELS
from dcji_pin.studies.reference.trident_snake import paper_v_indices

sys.path.insert(0, str(ROOT / "scripts"))
from trident_closed_form import ClosedFormRollout, M_corrected_batch, stage43, stage44

TARGET_RATIO = 1.0
"""Generic rollout / closed-form rollout."""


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
    """Min seconds of one rollout with K, J, R and with K only (side by side)."""
    ro = Rollout(problem.system, problem.basis, problem.c0, steps)
    lam = problem.lam0 + seeded_lam(ro.s, scale=0.1) if lam is None else lam
    full, k_only = interleaved([lambda: ro.evaluate(lam, metric=ro.metric_resolved),
                                lambda: ro.evaluate(lam, jacobian=False, metric=False)],
                               repeats)
    return {"steps": steps, "s": ro.s, "seconds": full, "seconds_K_only": k_only,
            "us_per_stage": 1e6 * full / (4 * steps)}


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
        ro = Rollout(s, p.basis, p.c0, steps)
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
    study.records.update(steps=steps, rollout_cost=recs, stage_cost=stages,
                         target={"ratio_max": TARGET_RATIO, "ratio_worst": worst["ratio"],
                                 "met": met}, scaling=sc)
    return study


if __name__ == "__main__":
    main_for(run, "bench_rollout")
