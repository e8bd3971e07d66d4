"""TIAGo: drive the base and move the arm together to bring the tool to a point.

    python scripts/example_tiago.py [--out DIR] [--quick] [--view]

Plans the model file's default problem — the tool (arm_tool_link) from (0.651, −0.116, 0.983)
to (1.05, 0.18, 0.88) m in T = 5 s, 9 inputs (two wheel speeds, seven arm joint speeds),
one harmonic — with the Moore-Penrose inverse (``--inverse dc``: the DC inverse, whose
stiff flow the homotopy follows with linearly implicit steps), and writes into DIR
(default: a new temporary folder): ``plan/`` (a result folder: results.json, trajectory.csv,
plots), ``coordinates.png``/``.svg`` (arm joints and θ against t) and ``view.html`` (the
motion in meshcat, a self-contained page). Needs example-robot-data.

``--quick`` uses 40 RK4 steps instead of the default 100; ``--view`` also starts a live meshcat viewer on
127.0.0.1 (Ctrl-C stops it). Nothing opens a window otherwise.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import dcji_pin
from dcji_pin.display import plots, viewer
from dcji_pin.motion.rollout import DEFAULT_STEPS
from dcji_pin.planning.planner import PlannerOptions, Problem, plan


def example(out: Path, steps: int, inverse: str = "mp"):
    """The Python API in about ten lines; returns the robot and the trajectory."""
    system = dcji_pin.load("tiago")                               # model file → System
    problem = Problem.from_system(system)                         # its [problem] table
    result = plan(problem, PlannerOptions(inverse=inverse, steps=steps, tol=1e-9))
    tool = system.output(system.robot.q_from_coordinates(result.trajectory.c[-1]))  # (3,) [m]
    print(f"{inverse}: |e| = {result.final_error:.1e} in {result.iterations} iterations, "
          f"{result.rollouts} rollouts, {result.seconds:.2f} s; tool at "
          f"{np.array2string(tool, precision=4)} m; base path {result.metrics['length']:.3f} m")
    dcji_pin.save_plan(result, out / "plan")                      # results.json, CSV, plots
    plots.plot_coordinates(result.trajectory, out / "coordinates")  # joints [rad], θ [rad]
    (out / "view.html").write_text(viewer.animation_html(system.robot, result.trajectory))
    return system.robot, result.trajectory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="output folder (default: a new temp folder)")
    parser.add_argument("--quick", action="store_true", help="40 RK4 steps instead of 100")
    parser.add_argument("--inverse", choices=("mp", "dc", "damped"), default="mp",
                        help="Jacobian inverse (default: mp)")
    parser.add_argument("--view", action="store_true", help="also start a live meshcat viewer")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="dcji-pin-tiago-"))
    out.mkdir(parents=True, exist_ok=True)
    robot, traj = example(out, 40 if args.quick else DEFAULT_STEPS, args.inverse)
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
