"""The global stage: a route from OMPL, the exact end point from the Jacobian inverse.

:func:`plan_global` plans a problem whose ``global_route`` is set:

1. with ``planner = "auto"``, the local plan first (:func:`dcji_pin.planning.planner.plan`: the
   straight path, the alternatives, the stages); when it succeeds it is the plan;
2. :func:`~dcji_pin.planning.global_route.search.search_route`: OMPL's route of the base among the
   obstacles (:class:`~dcji_pin.errors.NoRoute` when there is none);
3. :func:`waypoints`: the route's states as waypoints y_1, …, y_k of a bent output path
   from K(λ0) to y_d;
4. :func:`dcji_pin.planning.planner.plan` with that route
   (:func:`~dcji_pin.planning.global_route.track.follow_route`): the scheme from λ0 to y_1,
   on to each waypoint in turn and to y_d, the motion drawn onto the route
   (:class:`~dcji_pin.planning.global_route.track.RouteTracking`), then the constraint
   stage, the optional optimisation and the certification as always.

The plan's ``strategy`` is ``{"path": "global", "global": {planner, space, states, length,
seconds, checks, ended, time, seed}, "waypoints": [...]}``, or with ``"auto"`` and a local
plan that succeeded, the local strategy with ``"global": {"planner": "auto", "used":
False}``.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ...errors import NonholonomicSystemError, NoRoute, PlanningError
from ...spec import AUTO
from .drive import HeadingTracking, routed_basis, routed_steps
from .scene import base_pose_indices
from .search import Route, require_ompl, search_route
from .track import RouteTracking, follow_route

__all__ = ["plan_global", "waypoints"]


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def waypoints(problem, route: Route) -> list[np.ndarray]:
    """The route's inner states as output waypoints y_1, …, y_k, each (r,).

    x and y are the state's. θ (when the output has it) is the state's yaw in the car
    spaces; in ``se2``, where the search's yaw is not a heading, it is the heading of the
    route at the state (the mean direction of the segments in and out). θ is unwrapped
    from the start's value along the route. Every other output component moves from its
    start value to y_d's in proportion to the route's XY length so far.
    """
    names = list(problem.system.output_map.names)
    robot = problem.system.robot
    y0 = np.array([problem.c0[robot.coordinate_index(n)] for n in names], dtype=float)
    S = route.states
    inner = S[1:-1]
    if not len(inner):
        return []
    if route.space == "se2":
        seg = np.diff(S[:, :2], axis=0)
        heading = np.arctan2(seg[:, 1], seg[:, 0])  # (n − 1,)
        d = _wrap(heading[1:] - heading[:-1])
        yaw = heading[:-1] + 0.5 * d
    else:
        yaw = inner[:, 2]
    ix, iy = names.index("x"), names.index("y")
    cum = np.cumsum(np.r_[0.0, np.hypot(*np.diff(S[:, :2], axis=0).T)])
    frac = cum[1:-1] / max(cum[-1], 1e-300)
    out = []
    theta = y0[names.index("theta")] if "theta" in names else 0.0
    for i, (x, y) in enumerate(inner[:, :2]):
        w = y0 + frac[i] * (problem.goal - y0)
        w[ix], w[iy] = x, y
        if "theta" in names:
            theta = theta + float(_wrap(yaw[i] - theta))
            w[names.index("theta")] = theta
        out.append(w)
    return out


def plan_global(problem, options, progress, plan):
    """Plan ``problem`` with its global stage (``problem.global_route``; see the module).

    Args:
        problem: the problem (its ``global_route`` set).
        options, progress: as :func:`dcji_pin.planning.planner.plan` takes them.
        plan: :func:`dcji_pin.planning.planner.plan` itself (the planner calls this function, and
            this function the planner: passed, not imported, so that imports go one way).

    Returns:
        The :class:`~dcji_pin.plan_result.PlanResult` (its problem is ``problem``).

    Raises:
        ExtraMissing: ``ompl`` is not installed (before any planning).
        NoRoute: OMPL found no route (after the local plan failed, with ``"auto"``).
        PlanningError and subclasses: the plan along the route failed (as
            :func:`dcji_pin.planning.planner.plan`).
    """
    opts = problem.global_route
    require_ompl("the global stage" if opts.planner == AUTO else f"--global {opts.planner}")
    local = replace(problem, global_route=None)
    t0 = time.perf_counter()
    events: list[str] = []
    if opts.planner == AUTO:
        try:
            result = plan(local, options, progress)
        except (PlanningError, NonholonomicSystemError) as exc:
            events.append(f"the local plan failed ({type(exc).__name__}: {exc}); a global "
                          f"route from OMPL's {opts.search_planner}")
        else:
            result.strategy["global"] = {"planner": AUTO, "used": False}
            return replace(result, problem=problem)
    try:
        route = search_route(local, opts)
    except NoRoute as exc:
        if events:
            exc.extend("; the local plan had failed before it")
        raise
    events.append(f"global route: OMPL's {route.planner} in {route.space}, "
                  f"{len(route.states)} states, {route.length:.4g} m, {route.seconds:.3g} s, "
                  f"{route.checks} validity checks (ended by {route.ended})")
    if route.ended == "time":
        events.append(f"the search's time ({opts.time:g} s) ended it before {opts.checks} "
                      f"checks: the route depends on the machine's speed")
    events += [f"ompl: {line}" for line in route.log]
    ix, iy, ith = base_pose_indices(local.system)
    if route.space == "se2":
        ys = waypoints(local, route)
        tracking = RouteTracking(route.dense, local.basis.T, ix, iy)
    else:  # a car path: straight to y_d, then its (x, y) and heading tracked
        ys, before = [], local.basis
        local = routed_basis(local, route)
        options = routed_steps(options, local.basis)
        tracking = HeadingTracking.of(local.system, route, local.basis.T,
                                      float(local.c0[ith]))
        if local.basis is not before:
            events.append(f"a car path of {route.length:.3g} m: the plan's basis has "
                          f"{local.basis.harmonics} harmonics (the model's {before.harmonics}), "
                          f"{options.steps} RK4 steps")
    follow = follow_route(ys, tracking)
    try:
        result = plan(local, options, progress, route=follow)
    except PlanningError as exc:
        exc.extend(f" (along the global route of {len(ys)} waypoints)" if ys else
                   f" (along the global {route.space} route)")
        raise
    result.events[:0] = events
    result.strategy["global"] = {**route.to_dict(), "time": opts.time, "seed": opts.seed,
                                 "requested": opts.planner}
    result.strategy["waypoints"] = [y.tolist() for y in ys]
    # the seconds include the local plan and the search
    return replace(result, problem=replace(problem, basis=local.basis, lam0=local.lam0),
                   seconds=time.perf_counter() - t0)
