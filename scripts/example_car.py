"""Parking a kinematic car (the bicycle model): a URDF with its own planar root joint.

    python scripts/example_car.py [--out DIR] [--quick] [--view]

Plans the model file's default problem (``models/car.toml``) — pull into a parallel spot
0.35 m to the left and 0.6 m ahead, same heading, wheels straight: output (x, y, θ,
steering) = (0.6, 0.35, 0, 0) in T = 10 s — with the Moore–Penrose and the DC inverse, and
reports the steering joint's URDF limit (±0.5 rad) along each motion: the DCJI weighs the
inputs by the kinetic energy, where steering is cheap, and turns the wheels far past the
limit; the Moore–Penrose plan keeps within it. Writes into DIR (default: a new temporary
folder): ``plan_mp/`` and ``plan_dc/`` (result folders), ``xy.png``/``.svg`` (both paths,
the car drawn along the first, its axles as bars), ``controls.png``/``.svg`` (v and ω of the
MP plan) and ``view.html`` (the MP motion in meshcat, a self-contained page).

``--quick`` uses 40 RK4 steps instead of the default 100; ``--view`` also starts a live
meshcat viewer on 127.0.0.1 (Ctrl-C stops it). Nothing opens a window otherwise.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import dcji_pin
from dcji_pin.display import plots, viewer
from dcji_pin.motion.limit_violations import format_violations, limit_violations
from dcji_pin.motion.rollout import DEFAULT_STEPS
from dcji_pin.planning.planner import PlannerOptions, Problem, plan


def example(out: Path, steps: int):
    """Plan with both inverses, report the limits; returns the system and the MP trajectory."""
    system = dcji_pin.load("car")                                 # model file → System
    problem = Problem.from_system(system)                         # its [problem] table
    paths = {}
    for inverse in ("mp", "dc"):
        result = plan(problem, PlannerOptions(inverse=inverse, steps=steps, tol=1e-9))
        print(f"{inverse}: |e| = {result.final_error:.1e} in {result.iterations} iterations, "
              f"{result.rollouts} rollouts, {result.seconds:.2f} s; length "
              f"{result.metrics['length']:.4f} m")
        for line in format_violations(limit_violations(system.robot, result.trajectory)):
            print(f"{inverse}: joint limits: {line}")
        dcji_pin.save_plan(result, out / f"plan_{inverse}")      # results.json, CSV, plots
        paths[f"J#{inverse.upper()}"] = result.trajectory
    plots.plot_xy(paths, system, out / "xy", goal=problem.goal[:3])  # the axles as bars
    traj = paths["J#MP"]
    plots.plot_controls(traj, out / "controls")                  # v [m/s], ω [rad/s]
    (out / "view.html").write_text(viewer.animation_html(system.robot, traj))
    return system, traj


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="output folder (default: a new temp folder)")
    parser.add_argument("--quick", action="store_true",
                        help="40 RK4 steps instead of the default 100")
    parser.add_argument("--view", action="store_true", help="also start a live meshcat viewer")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="dcji-pin-car-"))
    out.mkdir(parents=True, exist_ok=True)
    system, traj = example(out, 40 if args.quick else DEFAULT_STEPS)
    print(f"wrote {out}")
    if args.view:
        with viewer.serve(system.robot, traj) as live:
            print(f"live viewer: {live.url} (Ctrl-C stops it)")
            try:
                live.wait()
            except KeyboardInterrupt:
                pass


if __name__ == "__main__":
    main()
