"""Time the four figures of a plan (xy, error, controls, coordinates), PNG alone and PNG + SVG.

    python benchmarks/bench_plots.py [--model diff_drive] [--repeat 3]

Plans the model file's default problem once, then, in a fresh Python process per format set
(so that the first figure pays matplotlib's import and font loading, as ``dcji-pin plan``
does), draws and saves the four figures ``dcji_pin.results.folder`` writes, and prints the time
of each figure and the total, best of ``--repeat`` processes. The target (issue 14): the
plan's figures in ≤ 1 s total.
"""

from __future__ import annotations

import argparse
import json
import pickle
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

CHILD = textwrap.dedent("""
    import json, pickle, sys, time
    from pathlib import Path
    t0 = time.perf_counter()
    from dcji_pin.display import plots
    import dcji_pin
    data = pickle.loads(Path(sys.argv[1]).read_bytes())
    formats = tuple(sys.argv[3].split(","))
    system = dcji_pin.load(data["model"])
    out = Path(sys.argv[2])
    times = {"import": time.perf_counter() - t0}
    traj, goal, errors = data["trajectory"], data["goal"], data["errors"]
    t = time.perf_counter()
    plots.plot_xy({"DC": traj}, system.robot, out / "xy", goal=goal, formats=formats)
    times["xy"] = time.perf_counter() - t
    t = time.perf_counter()
    plots.plot_error(errors, out / "error", label="DC", formats=formats)
    times["error"] = time.perf_counter() - t
    t = time.perf_counter()
    plots.plot_controls(traj, out / "controls", formats=formats)
    times["controls"] = time.perf_counter() - t
    t = time.perf_counter()
    plots.plot_coordinates(traj, out / "coordinates", formats=formats)
    times["coordinates"] = time.perf_counter() - t
    print(json.dumps(times))
""")

FIGURES = ("xy", "error", "controls", "coordinates")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="diff_drive")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    import dcji_pin

    system = dcji_pin.load(args.model)
    problem = dcji_pin.Problem.from_system(system)
    result = dcji_pin.plan(problem)
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "plan.pickle"
        data.write_bytes(pickle.dumps({"model": args.model, "trajectory": result.trajectory,
                                       "goal": list(problem.goal),
                                       "errors": list(result.errors)}))
        print(f"model {args.model}: four figures of one plan, best of {args.repeat} fresh "
              f"processes [s] (import: python + dcji_pin + matplotlib)")
        print(f"{'formats':<10}{'import':>8}" + "".join(f"{f:>13}" for f in FIGURES)
              + f"{'figures':>10}")
        for formats in ("png", "png,svg"):
            best = None
            for _ in range(args.repeat):
                out = Path(tempfile.mkdtemp(dir=tmp))
                run = subprocess.run([sys.executable, "-c", CHILD, str(data), str(out), formats],
                                     capture_output=True, text=True, check=True)
                times = json.loads(run.stdout.strip().splitlines()[-1])
                total = sum(times[f] for f in FIGURES)
                if best is None or total < best[0]:
                    best = (total, times)
            total, times = best
            print(f"{formats:<10}{times['import']:>8.3f}"
                  + "".join(f"{times[f]:>13.3f}" for f in FIGURES) + f"{total:>10.3f}")


if __name__ == "__main__":
    main()
