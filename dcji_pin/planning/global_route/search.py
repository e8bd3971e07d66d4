"""The route: OMPL searches the base's pose space for a collision-free path to the goal.

:func:`search_route` builds an OMPL ``SimpleSetup`` on SE(2) (or the Reeds–Shepp / Dubins
space of a turning radius) bounded by :meth:`BaseScene.extent`, with a state validity
checker from :class:`~dcji_pin.planning.global_route.scene.BaseScene` (the problem's obstacles,
clearance discs and margin) checked every ``RESOLUTION`` metres along an edge, runs the
planner until it has a route and ``checks`` validity checks are done (or ``time`` is up),
and shortens the route with OMPL's ``PathSimplifier.simplifyMax``. OMPL's random numbers
are seeded (``ompl.util.RNG.setSeed(seed + 1)``) before anything samples, and its messages
go to a file whose lines come back as :attr:`Route.log` instead of to the terminal.

The wheel (``ompl`` 2.0.1) is an optional dependency: without it, :func:`require_ompl`
raises :class:`~dcji_pin.errors.ExtraMissing` naming the ``global`` extra.
"""

from __future__ import annotations

import importlib
import math
import os
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from ...errors import ExtraMissing, NoRoute, ProblemError
from ...spec import PLANNERS, GlobalOptions
from .scene import BaseScene, base_pose_indices, resolve_space

__all__ = ["RESOLUTION", "Route", "goal_pose", "require_ompl", "search_route"]

RESOLUTION = 0.01
"""The distance between validity checks along an edge of the search [m]."""


def require_ompl(what: str = "--global"):
    """The modules ``(ompl.base, ompl.geometric, ompl.util)``.

    Raises:
        ExtraMissing: ``ompl`` cannot be imported (``pip install "dcji-pin[global]"``).
    """
    try:
        return tuple(importlib.import_module(f"ompl.{m}")
                     for m in ("base", "geometric", "util"))
    except ImportError:
        raise ExtraMissing("global", "ompl", what) from None


@dataclass(frozen=True)
class Route:
    """A route of the base found by OMPL.

    Attributes:
        planner: the planner's name (a key of :data:`~dcji_pin.spec.PLANNERS`).
        space: the search space.
        states: the simplified route's states (n, 3): x [m], y [m], θ [rad] (θ wrapped to
            (−π, π]; in ``se2`` it is the search's, not a heading).
        dense: the route interpolated every ``RESOLUTION`` metres or less (N, 3).
        length: its length in the XY plane [m] (of ``dense``).
        seconds: the search's wall time, the simplification included [s].
        checks: the validity checks the search made.
        ended: "checks" (the deterministic end) or "time" (the time limit stopped it).
        log: OMPL's messages.
        turning_radius: the car paths' turning radius [m] (None in ``se2``).
    """

    planner: str
    space: str
    states: np.ndarray
    dense: np.ndarray
    length: float
    seconds: float
    checks: int
    ended: str
    log: tuple[str, ...] = ()
    turning_radius: float | None = None

    def to_dict(self) -> dict:
        """results.json's form (``strategy["global"]``): the states, and for a car path its
        curve every 5 cm or less (``curve``)."""
        d = {"planner": self.planner, "space": self.space, "states": self.states.tolist(),
             "length": self.length, "seconds": self.seconds, "checks": self.checks,
             "ended": self.ended}
        if self.space != "se2":
            d["turning_radius"] = self.turning_radius
            step = max(1, round(0.05 / RESOLUTION))
            d["curve"] = np.vstack([self.dense[::step], self.dense[-1:]]).tolist()
        return d


def _space(ob, opts: GlobalOptions, low, high):
    if opts.space == "reeds_shepp":
        space = ob.ReedsSheppStateSpace(opts.turning_radius)
    elif opts.space == "dubins":
        space = ob.DubinsStateSpace(opts.turning_radius)
    else:
        space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    for i in range(2):
        bounds.setLow(i, float(low[i]))
        bounds.setHigh(i, float(high[i]))
    space.setBounds(bounds)
    return space


def _pose(space, pose) -> object:
    s = space.allocState()
    s.setX(float(pose[0]))
    s.setY(float(pose[1]))
    s.setYaw(float(pose[2]))
    return s


def _states(path) -> np.ndarray:
    return np.array([[s.getX(), s.getY(), s.getYaw()]
                     for s in (path.getState(i) for i in range(path.getStateCount()))])


def search_route(problem, opts: GlobalOptions) -> Route:
    """Search a route of the base from the start c0 to the goal's pose (see the module).

    The goal's pose is the output's (x, y, θ) (θ = 0 when the output has no θ);
    ``space = "auto"`` is resolved first (:func:`~dcji_pin.planning.global_route.scene.
    resolve_space`: the route's ``space`` says which).

    Raises:
        ExtraMissing: ``ompl`` is not installed.
        NoRoute: no exact route within ``opts.time`` (also when the start or the goal is
            not free).
        ProblemError: the robot has no planar base, or its output no x and y.
    """
    ob, og, ou = require_ompl()
    system = problem.system
    opts = resolve_space(problem, opts)
    ix, iy, ith = base_pose_indices(system)
    start = np.array([problem.c0[ix], problem.c0[iy], problem.c0[ith]])
    goal = goal_pose(problem)
    scene = BaseScene(problem)
    name = opts.search_planner
    t0 = time.perf_counter()
    for what, pose in (("start", start), ("goal", goal)):
        if not scene.free(*pose):
            raise NoRoute(name, 0.0, opts.time, f"the {what} pose {np.round(pose, 4).tolist()} "
                          f"is not clear of the obstacles by the margin")
    low, high = scene.extent(start, goal)
    handle, log_path = tempfile.mkstemp(prefix="dcji-ompl-", suffix=".log")
    os.close(handle)
    previous = ou.getLogLevel()
    ou.useOutputHandler(ou.OutputHandlerFile(log_path))
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(opts.seed + 1)  # every sampler made below draws its seed from it
        ou.setLogLevel(ou.LOG_WARN)
        space = _space(ob, opts, low, high)
        setup = og.SimpleSetup(space)
        count = [0]

        def valid(state) -> bool:
            count[0] += 1
            return scene.free(state.getX(), state.getY(), state.getYaw())

        setup.setStateValidityChecker(valid)
        si = setup.getSpaceInformation()
        si.setStateValidityCheckingResolution(RESOLUTION / space.getMaximumExtent())
        setup.setStartAndGoalStates(_pose(space, start), _pose(space, goal))
        planner = getattr(og, PLANNERS[name])(si)
        if opts.range is not None and hasattr(planner, "setRange"):
            planner.setRange(opts.range)
        setup.setPlanner(planner)
        deadline = t0 + opts.time
        ended = "checks"
        budget = [opts.checks]

        def stop() -> bool:
            return count[0] >= budget[0] or time.perf_counter() > deadline

        # rounds of `checks` validity checks (a planner keeps its tree between rounds): the
        # route is the one at the end of the first round that has one, whatever the speed
        while True:
            setup.solve(ob.PlannerTerminationCondition(stop))
            if setup.haveExactSolutionPath():
                break
            if time.perf_counter() > deadline:
                ended = "time"
                break
            budget[0] = count[0] + max(opts.checks, 1)
        if ended != "time" and time.perf_counter() > deadline and count[0] < budget[0]:
            ended = "time"
        if not setup.haveExactSolutionPath():
            raise NoRoute(name, time.perf_counter() - t0, opts.time,
                          f"no exact route after {count[0]} validity checks")
        path = setup.getSolutionPath()
        og.PathSimplifier(si).simplifyMax(path)
        states = _states(path)
        path.interpolate(max(path.getStateCount(),
                             math.ceil(_xy_length(states, space, path) / RESOLUTION) + 1))
        dense = _states(path)
        checks = count[0]
    finally:
        ou.setLogLevel(previous)
        ou.restorePreviousOutputHandler()
        with open(log_path, encoding="utf-8", errors="replace") as f:
            log = tuple(line.strip() for line in f if line.strip())
        os.unlink(log_path)
    length = float(np.sum(np.hypot(*np.diff(dense[:, :2], axis=0).T)))
    return Route(name, opts.space, states, dense, length, time.perf_counter() - t0, checks,
                 ended, log, None if opts.space == "se2" else opts.turning_radius)


def _xy_length(states: np.ndarray, space, path) -> float:
    """A bound on the route's XY length for the interpolation's count: its length in the
    space's metric (the car path's arc length; SE(2) adds half the turned angle)."""
    return max(float(path.length()), float(np.sum(np.hypot(*np.diff(states[:, :2], axis=0).T))))


def goal_pose(problem) -> np.ndarray:
    """The goal's base pose (x, y, θ) from y_d (θ = 0 when the output has none), (3,).

    Raises:
        ProblemError: the output has no x or no y.
    """
    names = list(problem.system.output_map.names)
    if not {"x", "y"} <= set(names):
        raise ProblemError("global", names, "the global stage needs an output with the base's "
                           "x and y (a base_pose or coordinates output)")
    g = problem.goal
    theta = g[names.index("theta")] if "theta" in names else 0.0
    return np.array([g[names.index("x")], g[names.index("y")], theta], dtype=float)
