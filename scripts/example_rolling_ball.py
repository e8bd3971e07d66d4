"""The rolling ball's two classic problems: move with the same orientation, turn in place.

    python scripts/example_rolling_ball.py [--out DIR] [--quick] [--png]

The plate-ball system of models/rolling_ball.toml (a solid ball, radius 0.1 m, 1 kg, that
rolls without slipping or spinning; inputs the centre's velocity (ẋ, ẏ)), T = 5 s, planned
with the DC inverse from the model file's λ0 (the centre on a small circle):

* ``move``: to (0.3, 0.2) with the orientation it started with, y_d = (0.3, 0.2, 0, 0, 0);
* ``turn``: back to (0, 0), turned by 90° about the vertical, y_d = (0, 0, 0, 0, π/2) —
  in place, yet only by rolling around.

Writes into DIR (default: a new temporary folder) ``move/`` and ``turn/`` (result folders:
results.json, trajectory.csv, plots), ``xy.png``/``.svg`` (both paths of the centre) and
``move.html``, ``turn.html`` (each motion in meshcat: the ball's coloured great circles and
its black dot show it turn). ``--quick`` uses 40 RK4 steps instead of the default 100;
``--png`` also renders ``docs/images/view_rolling_ball.png`` with headless Chromium.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import tempfile
from pathlib import Path

import dcji_pin
from dcji_pin.display import plots, viewer
from dcji_pin.motion.rollout import DEFAULT_STEPS
from dcji_pin.planning.planner import PlannerOptions, Problem, plan

GOALS = {"move": [0.3, 0.2, 0.0, 0.0, 0.0], "turn": [0.0, 0.0, 0.0, 0.0, math.pi / 2]}


def example(out: Path, steps: int) -> dict:
    """Both problems through the Python API; returns {name: trajectory}."""
    system = dcji_pin.load("rolling_ball")
    trajectories = {}
    for name, goal in GOALS.items():
        problem = Problem.from_system(system, goal=goal)
        result = plan(problem, PlannerOptions(inverse="dc", steps=steps))
        print(f"{name}: |e| = {result.final_error:.1e}, continuous {result.continuous_error:.1e} "
              f"in {result.iterations} iterations, {result.rollouts} rollouts, "
              f"{result.seconds:.2f} s; length {result.metrics['length']:.4f} m")
        dcji_pin.save_plan(result, out / name)
        (out / f"{name}.html").write_text(viewer.animation_html(system.robot, result.trajectory))
        trajectories[name] = result.trajectory
    plots.plot_xy(trajectories, system.robot, out / "xy")
    return trajectories


def render(page: Path, png: Path) -> None:
    """A screenshot of a meshcat page by headless Chromium (/work/shared/BROWSER.md)."""
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu",
                        "--disable-quic", "--no-first-run", "--disable-background-networking",
                        "--disable-component-update", "--disable-sync",
                        f"--user-data-dir={profile}", "--use-gl=swiftshader",
                        "--enable-unsafe-swiftshader", "--window-size=800,600",
                        "--virtual-time-budget=8000", f"--screenshot={png}",
                        page.resolve().as_uri()], check=True, capture_output=True, timeout=300)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="output folder (default: a new temp folder)")
    parser.add_argument("--quick", action="store_true", help="40 RK4 steps instead of 100")
    parser.add_argument("--png", action="store_true",
                        help="render docs/images/view_rolling_ball.png (headless Chromium)")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="dcji-pin-rolling-ball-"))
    out.mkdir(parents=True, exist_ok=True)
    example(out, 40 if args.quick else DEFAULT_STEPS)
    if args.png:
        render(out / "turn.html",
               Path(__file__).resolve().parents[1] / "docs" / "images" / "view_rolling_ball.png")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
