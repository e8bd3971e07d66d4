"""Minimum torque against minimum energy on the paper's problem, ``--optimize`` through plan().

The problem: the trident snake with joint inputs (eq. 44), the paper's goal and basis
(``models/trident_snake_joint.toml``), and the same at rest at both ends (``rest = "both"``).
Each row is one :func:`dcji_pin.planning.planner.plan` as ``dcji-pin plan`` runs it: the plain
DCJI plan, then ``optimize = "energy"`` (:class:`~dcji_pin.motion.costs.Energy`) and
``optimize = "torque"`` (:class:`~dcji_pin.motion.torque_cost.TorqueCost`, ∫ τᵀ τ dt), timed
side by side in turn (the least of ``--repeats`` rounds), with the planner's own rollouts,
its SQP iterations on both grids and why the last one stopped. Each result is graded the
same way on its accurate motion (:func:`dcji_pin.motion.continuous.integrate`, 2001 samples,
trapezoids): the continuous end-point error, E = ∫ uᵀ F u dt, ∫ τᵀ τ dt and the peak |τ|.

    python -m benchmarks.bench_torque [--repeats 1] [--json out.json] [--page docs/dynamics.md]

``--page`` rewrites the block between ``<!-- bench_torque:begin -->`` and
``<!-- bench_torque:end -->`` of that page.
"""

from __future__ import annotations

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_torque.py
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import dcji_pin
from dcji_pin.motion.continuous import continuous_error, integrate
from dcji_pin.motion.dynamics import ReducedDynamics
from dcji_pin.planning.planner import PlannerOptions, Problem, plan


def grade(system, problem, lam) -> dict:
    """The continuous error, E, ∫ τᵀ τ dt and the peak |τ| of λ on its accurate motion."""
    basis = problem.basis
    motion = integrate(system, basis, problem.c0, lam)
    t = np.linspace(0.0, basis.T, 2001)
    c = np.asarray(motion.dense(t)).T
    q = np.array([system.robot.q_from_coordinates(ci) for ci in c])
    dyn = ReducedDynamics(system).along(t, q, basis.u(lam, t), basis.u_rate(lam, t))
    return {"continuous_error": continuous_error(motion, problem.goal),
            "energy": float(np.trapezoid(2.0 * dyn.kinetic, t)),  # uᵀ F u = 2 × kinetic
            "torque": float(np.trapezoid((dyn.tau ** 2).sum(axis=1), t)),
            "peak_tau": float(np.abs(dyn.tau).max())}


def run(repeats: int = 1) -> list[dict]:
    system = dcji_pin.load("trident_snake_joint")
    rows = []
    for rest in ("none", "both"):
        problem = Problem.from_system(system, rest=rest)
        best: dict = {}
        for _ in range(repeats):
            for name in (None, "energy", "torque"):
                t0 = time.perf_counter()
                result = plan(problem, PlannerOptions(optimize=name))
                seconds = time.perf_counter() - t0
                if name not in best or seconds < best[name]["seconds"]:
                    record = result.stages.get("objective", {})
                    best[name] = {"rest": rest, "objective": name or "none (the DCJI plan)",
                                  "seconds": seconds, "rollouts": result.rollouts,
                                  "iterations": record.get("iterations", 0),
                                  "stopped": record.get("stopped", "-"),
                                  **grade(system, problem, result.lam)}
        rows.extend(best[k] for k in (None, "energy", "torque"))
    return rows


def table(rows: list[dict]) -> str:
    lines = ["| rest | optimize | rollouts | seconds | SQP iterations | stopped "
             "| continuous error | ∫uᵀFu dt | ∫τᵀτ dt [N²m²s] | peak abs(τ) [N·m] |",
             "| --- | --- | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: |"]
    for r in rows:
        lines.append(f"| {r['rest']} | {r['objective']} | {r['rollouts']} | {r['seconds']:.1f} "
                     f"| {r['iterations']} | {r['stopped']} "
                     f"| {r['continuous_error']:.1e} | {r['energy']:.4g} | {r['torque']:.4g} "
                     f"| {r['peak_tau']:.3g} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--json", metavar="FILE")
    parser.add_argument("--page", metavar="MD")
    args = parser.parse_args(argv)
    rows = run(args.repeats)
    text = table(rows)
    print(text)
    if args.page:
        page = Path(args.page)
        old = page.read_text(encoding="utf-8")
        begin, end = "<!-- bench_torque:begin -->", "<!-- bench_torque:end -->"
        i, j = old.index(begin) + len(begin), old.index(end)
        command = f"python -m benchmarks.bench_torque --repeats {args.repeats} --page {args.page}"
        page.write_text(old[:i] + f"\n\nOutput of `{command}`:\n\n{text}\n\n" + old[j:],
                        encoding="utf-8")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
