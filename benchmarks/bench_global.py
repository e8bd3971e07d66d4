"""Cluttered scenes (issue #25): the local planner, ``--global auto``, OMPL's control RRT.

Scenes (start (0, 0, 0), the base's disc of radius 0.15 m, margin 0.02 m): the U-trap of the
issue, a zig-zag corridor of three offset walls, a parking row of five boxes with one free
spot (the goal parked in it), and seeded random fields of 10 and 30 discs (``--seeds`` seeds
each, 20 by default). Robots: the differential drive, the car and the body-input trident
snake, each with its model file's basis, T and λ0. For every scene and robot:

* feasible: OMPL's rrtstar (the default :class:`~dcji_pin.spec.GlobalOptions`) finds a
  route for the robot's clearance disc;
* (a) the local planner alone: :func:`dcji_pin.plan` without a global stage;
* (b) ``--global auto``: the local plan, and when it fails, the plan along OMPL's rrtstar
  route. (a)'s plan is (b)'s when it succeeds (auto runs exactly it first), so (b) is timed
  as (a)'s time plus, after a failure, the routed plan's;
* (c) OMPL's control RRT (``ompl.control.RRT``) with the robot's kinematics ċ = G(c) u as
  its propagator (RK4, step T/100, controls piecewise constant, |u_i| ≤ 1.5 max |u_i| of the
  robot's plan of the U-trap), the same validity checker, a goal region of 0.05 around y_d
  in the output, ``--rrt-time`` seconds. Its end-point error on the continuous system is its
  controls integrated by DOP853 (rtol 1e-10) from c0.

A success of (a) or (b) is certified (‖k(q(T)) − y_d‖ ≤ 1e-6 on the continuous system) and
collision-free on the accurate motion (the base's disc clear of every obstacle at every
sample of the accurate motion, by :class:`~dcji_pin.planning.global_route.BaseScene`); the
table counts apart the successes that also keep the planner's margin there. A success of (c)
is an exact solution of OMPL's (within 0.05) whose states keep the margin.

    python -m benchmarks.bench_global [--seeds 20] [--seeds30 N] [--robots diff_drive,car,...]
        [--rrt-time 5] [--cache runs.jsonl] [--page docs/global.md] [--json out.json]

``--page`` rewrites the block between ``<!-- bench_global:begin -->`` and
``<!-- bench_global:end -->``; ``--cache`` keeps each scene's record as it is measured, and a
second run with the same cache measures only the scenes it lacks.
"""

from __future__ import annotations

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_global.py
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import json
import math
import os
import re
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from benchmarks._runner import Table, machine, machine_line, median, num, progress
from dcji_pin.errors import DcjiError
from dcji_pin.obstacles import Circle, Polygon
from dcji_pin.planning.global_route import BaseScene, GlobalOptions, search_route
from dcji_pin.planning.global_route.search import goal_pose
from dcji_pin.planning.planner import plan
from dcji_pin.planning.problem import Problem
from dcji_pin.robot.system import load

ROBOTS = ("diff_drive", "car", "trident_snake_body")
RADIUS = 0.15
"""The base's clearance disc [m]."""
MARGIN = 0.02
"""The problems' margin (the planner's default) [m]."""
GOAL_TOLERANCE = 0.05
"""The control RRT's goal region around y_d (in the output) [output units]."""
BEGIN, END = "<!-- bench_global:begin -->", "<!-- bench_global:end -->"


def _box(x0, y0, x1, y1) -> Polygon:
    return Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def scenes(seeds: int, seeds30: int | None = None) -> list[dict]:
    """Every scene: name, kind, obstacles, goal pose (x, y, θ); ``seeds`` random fields of
    10 discs and ``seeds30`` (default: ``seeds``) of 30."""
    out = [{"name": "U-trap", "kind": "U-trap", "goal": (3.0, 0.0, 0.0),
            "obstacles": [_box(1.2, -0.8, 1.4, 0.8), _box(0.4, 0.8, 1.4, 1.0),
                          _box(0.4, -1.0, 1.4, -0.8)]},
           {"name": "zig-zag", "kind": "zig-zag", "goal": (3.0, 0.0, 0.0),
            "obstacles": [_box(-0.5, 1.5, 3.5, 1.7), _box(-0.5, -1.7, 3.5, -1.5),
                          _box(0.7, -1.5, 0.8, 0.6), _box(1.45, -0.6, 1.55, 1.5),
                          _box(2.2, -1.5, 2.3, 0.6)]},
           {"name": "parking", "kind": "parking", "goal": (1.6, 1.3, math.pi / 2),
            "obstacles": [_box(x - 0.25, 1.0, x + 0.25, 1.6) for x in (0.0, 0.8, 2.4, 3.2)]
            + [_box(-0.4, 1.6, 3.6, 1.8)]}]
    for n in (10, 30):
        for seed in range(seeds if n == 10 or seeds30 is None else seeds30):
            out.append({"name": f"{n} discs, seed {seed}", "kind": f"{n} discs",
                        "goal": (3.0, 0.0, 0.0), "obstacles": _discs(n, seed)})
    return out


def _discs(n: int, seed: int) -> list[Circle]:
    """n discs of radius U(0.1, 0.25) m, centres U([0.3, 2.7] × [−1.2, 1.2]), none within
    0.05 m of the robot's disc (with its margin) at the start or the goal."""
    rng = np.random.default_rng([25, n, seed])
    out: list[Circle] = []
    while len(out) < n:
        c, r = rng.uniform([0.3, -1.2], [2.7, 1.2]), rng.uniform(0.1, 0.25)
        if min(np.hypot(*(c - (0.0, 0.0))), np.hypot(*(c - (3.0, 0.0)))) > r + RADIUS + 0.07:
            out.append(Circle(tuple(c), r))
    return out


def problem(robot: str, scene: dict) -> Problem:
    """The robot's problem in the scene (its model file's basis, T, λ0, q0)."""
    system = load(robot)
    names = list(system.output_map.names)
    gx, gy, gth = scene["goal"]
    goal = [{"x": gx, "y": gy, "theta": gth}.get(n, 0.0) for n in names]
    return Problem.from_system(system, goal=goal, obstacles=scene["obstacles"],
                               clearance_frames=[("base", RADIUS)])


def _clear(p: Problem, result) -> float:
    """The least slack of the base's disc on the accurate motion's samples [m]."""
    names = list(p.system.robot.coordinate_names)
    c = result.trajectory.c
    poses = c[:, [names.index("x"), names.index("y"), names.index("theta")]]
    return float(BaseScene(p).slack(poses).min())


def _planned(p: Problem, global_route=None) -> dict:
    t0 = time.perf_counter()
    try:
        result = plan(replace(p, global_route=global_route))
    except DcjiError as exc:
        return {"ok": False, "seconds": time.perf_counter() - t0, "failure": type(exc).__name__}
    seconds = time.perf_counter() - t0
    slack = _clear(p, result)
    xy = result.trajectory.xy
    g = result.strategy.get("global") or {}
    return {"ok": bool(result.success and slack + p.margin >= -1e-9), "seconds": seconds,
            "certified": float(result.continuous_error), "slack": slack,
            "length": float(np.sum(np.hypot(*np.diff(xy, axis=0).T))),
            "route_length": g.get("length"), "u_max": np.abs(result.trajectory.u).max(
                axis=0).tolist()}


def control_rrt(p: Problem, u_bound: np.ndarray, seconds: float, seed: int = 1) -> dict:
    """OMPL's control RRT on ċ = G(c) u (see the module); its record."""
    from ompl import base as ob
    from ompl import control as oc
    from ompl import util as ou

    system = p.system
    names = list(system.robot.coordinate_names)
    ix, iy, ith = names.index("x"), names.index("y"), names.index("theta")
    out_idx = [names.index(n) for n in system.output_map.names]
    scene = BaseScene(p)
    low, high = scene.extent(p.c0[[ix, iy, ith]], goal_pose(p))
    nv, m, T = system.nv, system.m, p.basis.T
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed)
    space = ob.RealVectorStateSpace(nv)
    bounds = ob.RealVectorBounds(nv)
    for i in range(nv):
        lo, hi = ((low[0], high[0]) if i == ix else (low[1], high[1]) if i == iy
                  else (-1e3, 1e3))
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    space.setBounds(bounds)
    controls = oc.RealVectorControlSpace(space, m)
    cb = ob.RealVectorBounds(m)
    for i in range(m):
        cb.setLow(i, -float(u_bound[i]))
        cb.setHigh(i, float(u_bound[i]))
    controls.setBounds(cb)
    setup = oc.SimpleSetup(controls)
    h = T / 100

    def rhs(c, u):
        return system.G(system.robot.q_from_coordinates(c)) @ u

    def propagate(start, control, duration, result):
        c = np.array([start[i] for i in range(nv)])
        u = np.array([control[i] for i in range(m)])
        steps = max(1, round(duration / h))
        dt = duration / steps
        c_start = c
        try:
            for _ in range(steps):
                k1 = rhs(c, u)
                k2 = rhs(c + 0.5 * dt * k1, u)
                k3 = rhs(c + 0.5 * dt * k2, u)
                k4 = rhs(c + dt * k3, u)
                c = c + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        except DcjiError:  # a singular configuration (the car's steering at ±π/2): no motion
            c = c_start
        for i in range(nv):
            result[i] = float(c[i])

    setup.setStatePropagator(propagate)
    setup.setStateValidityChecker(lambda s: scene.free(s[ix], s[iy], s[ith]))
    si = setup.getSpaceInformation()
    si.setPropagationStepSize(h)
    si.setMinMaxControlDuration(1, 20)
    goal = p.goal

    class OutputGoal(ob.GoalRegion):
        def distanceGoal(self, s):
            return float(np.linalg.norm([s[i] for i in out_idx] - goal))

    region = OutputGoal(si)
    region.setThreshold(GOAL_TOLERANCE)
    start = space.allocState()
    for i in range(nv):
        start[i] = float(p.c0[i])
    setup.setStartState(start)
    setup.setGoal(region)
    setup.setPlanner(oc.RRT(si))
    t0 = time.perf_counter()
    setup.solve(seconds)
    elapsed = time.perf_counter() - t0
    exact = bool(setup.haveExactSolutionPath())
    if not setup.haveSolutionPath():
        return {"ok": False, "seconds": elapsed}
    path = setup.getSolutionPath()
    states = np.array([[path.getState(k)[i] for i in range(nv)]
                       for k in range(path.getStateCount())])
    c = p.c0.astype(float).copy()
    duration = 0.0
    try:
        for k in range(path.getControlCount()):
            u = np.array([path.getControl(k)[i] for i in range(m)])
            d = path.getControlDuration(k)
            sol = solve_ivp(lambda _t, x, u=u: rhs(x, u), (0.0, d), c, method="DOP853",
                            rtol=1e-10, atol=1e-11)
            c = sol.y[:, -1]
            duration += d
        error = float(np.linalg.norm(c[out_idx] - goal))
    except DcjiError:  # the continuous motion reaches a singular configuration
        error = None
    slack = float(scene.slack(states[:, [ix, iy, ith]]).min())
    return {"ok": exact and slack >= 0 and error is not None, "seconds": elapsed,
            "exact": exact, "singular": error is None,
            "continuous_error": error, "duration": duration,
            "ompl_error": float(np.linalg.norm(states[-1, out_idx] - goal))}


def measure(robot: str, scene: dict, u_bound, rrt_time: float) -> dict:
    """One scene's record for one robot."""
    p = problem(robot, scene)
    rec: dict = {"robot": robot, "scene": scene["name"], "kind": scene["kind"]}
    t0 = time.perf_counter()
    try:
        route = search_route(p, GlobalOptions())
        rec["feasible"], rec["route_seconds"] = True, route.seconds
    except DcjiError:
        rec["feasible"], rec["route_seconds"] = False, time.perf_counter() - t0
    rec["local"] = _planned(p)
    if rec["local"]["ok"]:
        rec["auto"] = {**rec["local"], "routed": False}
    else:
        routed = _planned(p, GlobalOptions(planner="rrtstar"))
        rec["auto"] = {**routed, "routed": True,
                       "seconds": rec["local"]["seconds"] + routed["seconds"]}
    rec["rrt"] = control_rrt(p, np.asarray(u_bound), rrt_time) if rrt_time > 0 else None
    return rec


def _seconds(rec: dict) -> float:
    """The seconds a record took to measure (summed from its parts when it has no total)."""
    if "seconds" in rec:
        return rec["seconds"]
    parts = [rec["route_seconds"], rec["local"]["seconds"], (rec["rrt"] or {}).get("seconds", 0)]
    if rec["auto"].get("routed"):
        parts.append(rec["auto"]["seconds"])
    return float(sum(parts))


def _key(rec: dict) -> tuple[str, str]:
    return rec["robot"], rec["scene"]


def run(seeds: int, robots, rrt_time: float, cache: Path | None,
        measure_missing: bool = True, seeds30: int | None = None) -> list[dict]:
    """Every (robot, scene) record: from ``cache`` when it has it, else measured (and
    appended to it); without ``measure_missing``, the cached ones only."""
    done = {}
    if cache is not None and cache.is_file():
        for line in cache.read_text().splitlines():
            rec = json.loads(line)
            done[_key(rec)] = rec
    out = []
    all_scenes = scenes(seeds, seeds30)
    for robot in robots:
        u_bound = None
        for scene in all_scenes:
            rec = done.get((robot, scene["name"]))
            if rec is None and not measure_missing:
                continue
            if rec is None:
                if u_bound is None:  # the robot's own U-trap plan sets the RRT's bounds
                    first = done.get((robot, "U-trap")) or measure(robot, all_scenes[0],
                                                                   np.ones(9), 0.0)
                    u_bound = 1.5 * np.asarray(first["auto"].get("u_max") or np.ones(9))
                t0 = time.perf_counter()
                rec = measure(robot, scene, u_bound, rrt_time)
                rec["u_bound"] = u_bound.tolist()
                rec["seconds"] = time.perf_counter() - t0
                progress(f"{robot} / {scene['name']}: feasible {rec['feasible']}, local "
                         f"{rec['local']['ok']}, auto {rec['auto']['ok']}, rrt "
                         f"{(rec['rrt'] or {}).get('ok')} ({time.perf_counter() - t0:.0f} s)")
                if cache is not None:
                    with cache.open("a") as f:
                        f.write(json.dumps(rec) + "\n")
            elif u_bound is None and rec.get("u_bound"):
                u_bound = np.asarray(rec["u_bound"])
            out.append(rec)
    return out


def _ok(rec: dict | None, margin: bool = False) -> bool:
    """A method's success: (a), (b) certified and collision-free on the accurate motion
    (with ``margin``: keeping the margin too), from its numbers (a record cached before the
    criterion was written down is judged the same way); (c) its own ``ok``."""
    if not rec:
        return False
    if "certified" not in rec or "slack" not in rec:
        return bool(rec["ok"]) and not margin
    return rec["certified"] <= 1e-6 and rec["slack"] + (0.0 if margin else MARGIN) >= -1e-9


def _rate(recs, method) -> str:
    ok = [r for r in recs if _ok(r[method])]
    return f"{len(ok)}/{len(recs)}"


def _median(recs, method, key) -> float:
    vals = [r[method][key] for r in recs if _ok(r[method]) and r[method].get(key) is not None]
    return median(vals) if vals else math.nan


def tables(records: list[dict], rrt_time: float) -> tuple[Table, list[tuple], str]:
    """The page's table, the done-when checks (robot, plans, feasible, all checked), and a
    note on the control RRT."""
    rows, checks = [], []
    kinds = list(dict.fromkeys(r["kind"] for r in records))
    robots = list(dict.fromkeys(r["robot"] for r in records))
    for robot in robots:
        for kind in kinds:
            recs = [r for r in records if r["robot"] == robot and r["kind"] == kind]
            if not recs:
                continue
            feas = [r for r in recs if r["feasible"]]
            rrt = [r for r in recs if r["rrt"]]
            rows.append([robot, kind, f"{len(feas)}/{len(recs)}",
                         _rate(feas, "local"), num(_median(feas, "local", "seconds"), ".1f"),
                         _rate(feas, "auto"), _margin_kept(feas),
                         num(_median(feas, "auto", "seconds"), ".1f"),
                         num(_median(feas, "auto", "route_length")),
                         num(_median(feas, "auto", "length")),
                         _rate(rrt, "rrt") if rrt else "—",
                         num(_median(rrt, "rrt", "seconds"), ".1f") if rrt else "—",
                         _err_median(rrt)])
            if kind == "30 discs":
                ok = [r for r in feas if _ok(r["auto"])]
                kept = [r for r in ok if _ok(r["auto"], margin=True)]
                least = min((r["auto"]["slack"] + MARGIN for r in ok), default=math.nan)
                checks.append((robot, len(ok), len(feas), len(kept), least))
    header = ["robot", "scenes", "feasible", "(a) local", "(a) median s", "(b) auto",
              "(b) margin kept", "(b) median s", "route m", "planned path m",
              "(c) control RRT", "(c) median s", "(c) end-point error"]
    note = (f"(c) ran {rrt_time:g} s per scene." if rrt_time > 0 else
            "(c) was not run (--rrt-time 0).")
    singular = [r for r in records if r["rrt"] and r["rrt"].get("singular")]
    if singular:
        note += (f" In {len(singular)} scenes ({', '.join(sorted({r['robot'] for r in singular}))})"
                 f" (c)'s controls drive the continuous motion into a singular configuration "
                 f"(the car's steering at ±π/2): no end point, left out of its error's median.")
    return Table(header, rows), checks, note


def _margin_kept(recs) -> str:
    """(b)'s successes that keep the margin on the accurate motion, of its successes."""
    ok = [r for r in recs if _ok(r["auto"])]
    return f"{sum(_ok(r['auto'], margin=True) for r in ok)}/{len(ok)}"


def _err_median(recs) -> str:
    vals = [r["rrt"]["continuous_error"] for r in recs
            if r["rrt"] and r["rrt"].get("continuous_error") is not None]
    return f"{median(vals):.2g}" if vals else "—"


def markdown(records, seeds, rrt_time, command, m, seconds, seeds30=None) -> str:
    table, checks, note = tables(records, rrt_time)
    size = (f"{seeds} seeds per random field" if seeds30 in (None, seeds) else
            f"{seeds} seeds of the 10-disc fields and {seeds30} of the 30-disc ones")
    short = "" if min(seeds, seeds30 or seeds) >= 20 else " (the issue's size is 20 of each)"
    lines = [f"Generated by `{command}` in {seconds / 60:.0f} min of measuring: {size}{short}. "
             + machine_line(m),
             "Rates count the feasible scenes (OMPL's rrtstar finds a route for the base's "
             "disc, in the space `auto` picks: Reeds–Shepp paths for the car, SE(2) for the "
             "others); (b) margin kept counts its successes whose accurate motion also keeps "
             "the margin; times are medians over the successes [s]; route and planned path are "
             "the medians of (b)'s routed successes (XY lengths [m]); (c)'s end-point error "
             "is the median distance of its controls' continuous end point from y_d. " + note,
             table.markdown()]
    for robot, ok, feas, kept, least in checks:
        rate = ok / feas if feas else math.nan
        lines.append(f"Target ({robot}, 30 discs): `--global auto` plans ≥ 95 % of the "
                     f"feasible scenes, every success certified (≤ 1e-6) and collision-free "
                     f"on the accurate motion: {'met' if rate >= 0.95 else '**not met**'} "
                     f"({ok}/{feas}); {kept} of the {ok} successes also keep the margin of "
                     f"{MARGIN * 1000:.0f} mm there (the least clearance: "
                     f"{least * 1000:.1f} mm).")
    return "\n\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="benchmarks.bench_global",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds per random field")
    parser.add_argument("--seeds30", type=int,
                        help="seeds of the 30-disc fields (default: --seeds)")
    parser.add_argument("--robots", default=",".join(ROBOTS))
    parser.add_argument("--rrt-time", type=float, default=5.0,
                        help="the control RRT's time per scene [s] (0: not run)")
    parser.add_argument("--cache", type=Path, help="a JSON-lines file of measured scenes")
    parser.add_argument("--page", type=Path, help="rewrite the marked block of this page")
    parser.add_argument("--json", type=Path, help="write every record here")
    parser.add_argument("--from-cache", action="store_true",
                        help="measure nothing: the page from the records of --cache")
    args = parser.parse_args(argv)
    command = " ".join(["python -m benchmarks.bench_global",
                        *(sys.argv[1:] if argv is None else argv)])
    m = machine()
    t0 = time.perf_counter()
    records = run(args.seeds, args.robots.split(","), args.rrt_time, args.cache,
                  not args.from_cache, args.seeds30)
    seconds = sum(_seconds(r) for r in records) if args.from_cache else \
        time.perf_counter() - t0
    m["loadavg_end"] = list(os.getloadavg())
    text = markdown(records, args.seeds, args.rrt_time, command, m, seconds,
                    args.seeds30)
    print(text)
    if args.page:
        page = args.page.read_text()
        block = f"{BEGIN}\n{text}\n{END}"
        new, n = re.subn(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _m: block, page,
                         flags=re.S)
        if n != 1:
            raise SystemExit(f"{args.page}: no block {BEGIN} ... {END}")
        args.page.write_text(new)
    if args.json:
        args.json.write_text(json.dumps({"machine": m, "records": records}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
