"""The docs' obstacle figures: a plan's XY plot and its meshcat page with obstacles beside it.

    python scripts/obstacle_figures.py [--out docs/images]

Plans the trident snake's own problem (``models/trident_snake_body.toml``, free space), puts a
circle and a convex polygon beside the path, and draws them:

* ``xy_obstacles.png``: :func:`dcji_pin.display.plots.plot_xy` with ``obstacles=``, the margin
  (dashed), and the wheels' minimum clearance (:func:`dcji_pin.display.plots.clearance_mark`);
* ``view_obstacles.png``: the page of :func:`dcji_pin.display.viewer.scene_html`, rendered by headless
  Chromium (see docs/viewer.md; left out, with a note, when Chromium is missing).

The pictures do not depend on the planner avoiding the obstacles: they are placed next to
the free-space plan's path.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import dcji_pin
from dcji_pin.display import plots, viewer
from dcji_pin.obstacles import Circle, Polygon

ROOT = Path(__file__).resolve().parents[1]
OBSTACLES = (Circle((0.12, 0.42), 0.08),
             Polygon(((0.46, -0.06), (0.62, -0.02), (0.66, 0.12), (0.53, 0.13))))
WHEEL_RADIUS = 0.02  # [m]: kept clear about each wheel frame
MARGIN = 0.02  # [m]


def screenshot(html: str, png: Path) -> bool:
    """Render the page with headless Chromium (the flags of the viewer's tests)."""
    exe = shutil.which("chromium")
    if exe is None:
        print("chromium not found: view_obstacles.png left out", file=sys.stderr)
        return False
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "page.html"
        page.write_text(html, encoding="utf-8")
        cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
               "--no-first-run", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", f"--user-data-dir={tmp}/p",
               "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
               "--host-resolver-rules=MAP * ~NOTFOUND", "--window-size=800,600",
               "--virtual-time-budget=8000", f"--screenshot={png}", page.as_uri()]
        subprocess.run(cmd, capture_output=True, timeout=120, check=True)
    return png.is_file()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    args = parser.parse_args()
    system = dcji_pin.load(ROOT / "models" / "trident_snake_body.toml")
    problem = dcji_pin.Problem.from_system(system)
    result = dcji_pin.plan(problem)
    traj = result.trajectory
    wheels = dict.fromkeys(viewer.constrained_frames(system), WHEEL_RADIUS)
    mark = plots.clearance_mark(OBSTACLES, traj, system, frames=wheels)
    args.out.mkdir(parents=True, exist_ok=True)
    plots.plot_xy({"DCJI": traj}, system, args.out / "xy_obstacles", goal=problem.goal,
                  formats=("png",), obstacles=OBSTACLES, margin=MARGIN, clearance=mark)
    print(f"minimum clearance: {mark.frame} {mark.value * 1e3:.1f} mm to obstacle "
          f"{mark.obstacle}")
    motion = viewer.Motion.from_plan(result, "DCJI")
    motion = viewer.Motion(motion.robot, motion.trajectory, motion.label, motion.goal,
                           motion.traced_frames, motion.color, OBSTACLES)
    screenshot(viewer.scene_html([motion]), args.out / "view_obstacles.png")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
