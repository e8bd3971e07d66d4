"""The docs' U-trap figure: OMPL's route (dashed) and the plan along it.

    python scripts/global_figure.py [--out docs/images] [--robot car]

Plans the issue's U-trap (the differential drive from (0, 0, 0) to (3, 0, 0), a U open
towards the start, the base's disc of 0.15 m) with the global stage (rrtstar, seed 0) and
draws the plan's XY plot, the route and the minimum clearance: ``global_utrap.png``; with
``--robot car`` the car's (to (3, 0, 0, 0): wheels straight), ``global_utrap_car.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import dcji_pin
from dcji_pin.display import plots
from dcji_pin.display.plots_obstacles import clearance_from_report
from dcji_pin.display.plots_route import route_points
from dcji_pin.obstacles import Polygon
from dcji_pin.planning.global_route import GlobalOptions

ROOT = Path(__file__).resolve().parents[1]
BOXES = ((1.2, -0.8, 1.4, 0.8), (0.4, 0.8, 1.4, 1.0), (0.4, -1.0, 1.4, -0.8))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    parser.add_argument("--robot", choices=("diff_drive", "car"), default="diff_drive")
    args = parser.parse_args()
    system = dcji_pin.load(args.robot)
    name = "global_utrap" if args.robot == "diff_drive" else f"global_utrap_{args.robot}"
    obstacles = [Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1))) for x0, y0, x1, y1 in BOXES]
    goal = [3.0, 0.0, 0.0] + [0.0] * (system.r - 3)
    problem = dcji_pin.Problem.from_system(system, goal=goal, obstacles=obstacles,
                                           clearance_frames=[("base", 0.15)],
                                           global_route=GlobalOptions(planner="rrtstar"))
    result = dcji_pin.plan(problem)
    mark = clearance_from_report(result.constraints, problem.obstacles, result.trajectory,
                                 system.robot)
    args.out.mkdir(parents=True, exist_ok=True)
    plots.plot_xy({"DCJI along the route": result.trajectory}, system,
                  args.out / name, goal=problem.goal, formats=("png",),
                  obstacles=obstacles, margin=problem.margin, clearance=mark,
                  route=route_points(result.strategy))
    g = result.strategy["global"]
    least = min(e["slack"] for e in result.constraints)
    print(f"{args.out / (name + '.png')}: {g['space']} route {g['length']:.3f} m "
          f"({len(g['states'])} states), continuous error {result.continuous_error:.2e}, "
          f"least clearance {1000 * least:.1f} mm, basis of {result.problem.basis.harmonics} "
          f"harmonics")


if __name__ == "__main__":
    main()
