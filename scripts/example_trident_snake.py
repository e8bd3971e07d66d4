"""The trident snake of the paper (section 5): plan with the DC and the Moore-Penrose inverse.

    python scripts/example_trident_snake.py [--out DIR] [--quick] [--view]

Plans the model file's default problem, (x, y, θ) = (0, 0, 0) → (0.5, 0.5, π) in T = 2 s,
with both inverses and writes into DIR (default: a new temporary folder):

* ``plan_dc/``, ``plan_mp/``: result folders (results.json, trajectory.csv, plots);
* ``xy.png``, ``xy.svg``: both XY paths, the robot drawn along them;
* ``view.html``: the DCJI motion in meshcat, a self-contained page.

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
    """The Python API in about ten lines; returns the robot and the DCJI trajectory."""
    system = dcji_pin.load("trident_snake_body")                 # model file → System
    problem = Problem.from_system(system)                         # its [problem] table
    results = {inv: plan(problem, PlannerOptions(inverse=inv, steps=steps, tol=1e-9))
               for inv in ("dc", "mp")}
    for inv, r in results.items():
        m = r.metrics                                             # length [m], areas [m²]
        print(f"{inv}: |e| = {r.final_error:.1e} in {r.iterations} iterations, "
              f"{r.rollouts} rollouts, {r.seconds:.2f} s; length {m['length']:.4f} m, "
              f"area {m['area_lobes']:.5f} m²")
        dcji_pin.save_plan(r, out / f"plan_{inv}")                # results.json, CSV, plots
    plots.plot_xy({"DCJI": results["dc"].trajectory, "MPJI": results["mp"].trajectory},
                  system.robot, out / "xy", goal=problem.goal)
    (out / "view.html").write_text(viewer.animation_html(system.robot, results["dc"].trajectory))
    return system.robot, results["dc"].trajectory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="output folder (default: a new temp folder)")
    parser.add_argument("--quick", action="store_true", help="40 RK4 steps instead of the default 100")
    parser.add_argument("--view", action="store_true", help="also start a live meshcat viewer")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="dcji-pin-trident-"))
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
