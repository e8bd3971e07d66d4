"""Parallel parking of the differential drive: a sideways move only Lie brackets give.

    python scripts/example_diff_drive.py [--out DIR] [--quick] [--view]

Plans the model file's default problem — end 0.3 m to the left with the same heading,
(0, 0, 0) → (0, 0.3, 0) in T = 10 s, from a slow straight drive (λ0, since at rest the
endogenous Jacobian has rank 2) — with the DC inverse and writes into DIR (default: a new
temporary folder): ``plan/`` (a result folder: results.json, trajectory.csv, plots),
``xy.png``/``.svg`` (the path, the robot drawn along it), ``controls.png``/``.svg`` (the wheel
speeds) and ``view.html`` (the motion in meshcat, a self-contained page).

``--quick`` uses 40 RK4 steps instead of the default 100; ``--view`` also starts a live meshcat viewer on
127.0.0.1 (Ctrl-C stops it). Nothing opens a window otherwise.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import dcji_pin
from dcji_pin.display import plots, viewer
from dcji_pin.motion.rollout import DEFAULT_STEPS
from dcji_pin.planning.planner import PlannerOptions, Problem, plan


def example(out: Path, steps: int):
    """The Python API in about ten lines; returns the robot and the trajectory."""
    system = dcji_pin.load("diff_drive")                          # model file → System
    problem = Problem.from_system(system)                         # its [problem] table
    result = plan(problem, PlannerOptions(inverse="dc", steps=steps, tol=1e-9))
    m = result.metrics                                            # length [m], areas [m²]
    print(f"dc: |e| = {result.final_error:.1e} in {result.iterations} iterations, "
          f"{result.rollouts} rollouts, {result.seconds:.2f} s; length {m['length']:.4f} m")
    dcji_pin.save_plan(result, out / "plan")                      # results.json, CSV, plots
    plots.plot_xy({"DCJI": result.trajectory}, system.robot, out / "xy", goal=problem.goal)
    plots.plot_controls(result.trajectory, out / "controls")      # ω_l, ω_r [rad/s]
    (out / "view.html").write_text(viewer.animation_html(system.robot, result.trajectory))
    return system.robot, result.trajectory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="output folder (default: a new temp folder)")
    parser.add_argument("--quick", action="store_true", help="40 RK4 steps instead of the default 100")
    parser.add_argument("--view", action="store_true", help="also start a live meshcat viewer")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="dcji-pin-diff-drive-"))
    out.mkdir(parents=True, exist_ok=True)
    robot, traj = example(out, 40 if args.quick else DEFAULT_STEPS)
    print(f"wrote {out}")
    if args.view:
        with viewer.serve(robot, traj) as live:
            print(f"live viewer: {live.url} (Ctrl-C stops it)")
            try:
                live.wait()
            except KeyboardInterrupt:
                pass


if __name__ == "__main__":
    main()
