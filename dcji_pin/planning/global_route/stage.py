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
   stage, the optional optimisation and the certification as always. Along a car path
   (``reeds_shepp``, ``dubins``) there are no waypoints: the straight plan to y_d is drawn
   onto the route's (x, y) and heading within the joint limits
   (:class:`~dcji_pin.planning.global_route.drive.HeadingTracking`), on a basis and an RK4
   grid sized to the route (:func:`~dcji_pin.planning.global_route.drive.routed_basis`,
   :func:`routed_steps`);
5. when that plan fails, steps 2–4 again with OMPL's next seed, :data:`ROUTES` routes in
   all; then the first plan's failure is raised.

The plan's ``strategy`` is ``{"path": "global", "global": {planner, space, states, length,
seconds, checks, ended, time, seed (the route's), attempt (after a retry), turning_radius
(car paths)}, "waypoints": [...]}``, or with ``"auto"`` and a local
plan that succeeded, the local strategy with ``"global": {"planner": "auto", "used":
False}``.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ...errors import NonholonomicSystemError, NoRoute, PlanningError
from ...spec import AUTO
from ..options import with_options
from .drive import STEPS_PER_HARMONIC, HeadingTracking, routed_basis
from .scene import base_pose_indices
from .search import Route, require_ompl, search_route
from .track import RouteTracking, follow_route

__all__ = ["ROUTES", "plan_global", "waypoints"]

ROUTES = 3
"""The routes tried (OMPL's seeds seed, seed + 1, …) before the plan along them fails."""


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
    error: PlanningError | None = None
    for attempt in range(ROUTES):
        seed = opts.seed + attempt
        try:
            route = search_route(local, replace(opts, seed=seed))
        except NoRoute as exc:
            if error is not None:  # a later seed found none: the first plan's failure
                raise error from None
            if events:
                exc.extend("; the local plan had failed before it")
            raise
        try:
            result, planned, ys = _along(local, options, progress, plan, route, events, opts)
            break
        except (PlanningError, NonholonomicSystemError) as exc:
            error = exc if error is None else error
            if attempt == ROUTES - 1:
                raise error from None
            events.append(f"the plan along the route of seed {seed} failed "
                          f"({type(exc).__name__}: {exc}); the route of seed {seed + 1}")
    result.strategy["global"] = {**route.to_dict(), "time": opts.time, "seed": seed,
                                 "requested": opts.planner}
    if attempt:
        result.strategy["global"]["attempt"] = attempt + 1
    result.strategy["waypoints"] = [y.tolist() for y in ys]
    # the seconds include the local plan and the search
    return replace(result, problem=replace(problem, basis=planned.basis, lam0=planned.lam0),
                   seconds=time.perf_counter() - t0)


def routed_steps(options, basis):
    """``options`` with at least :data:`~dcji_pin.planning.global_route.drive.
    STEPS_PER_HARMONIC` RK4 steps per harmonic of a trig ``basis``."""
    steps = STEPS_PER_HARMONIC * getattr(basis, "harmonics", 0)
    return options if steps <= options.steps else with_options(options, steps=steps)


def _along(local, options, progress, plan, route: Route, events: list[str], opts):
    """The plan along ``route`` (step 4 of the module): (its result, the problem it
    planned (a car path's basis), the waypoints); ``events`` gets the route's lines."""
    events = [*events, f"global route: OMPL's {route.planner} in {route.space}, "
                       f"{len(route.states)} states, {route.length:.4g} m, "
                       f"{route.seconds:.3g} s, {route.checks} validity checks "
                       f"(ended by {route.ended})"]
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
        xy = RouteTracking(route.dense, local.basis.T, ix, iy)
        tracking = HeadingTracking.of(local.system, xy, route, float(local.c0[ith]))
        if local.basis is not before:
            events.append(f"a car path of {route.length:.3g} m: the plan's basis has "
                          f"{local.basis.harmonics} harmonics (the model's {before.harmonics}), "
                          f"{options.steps} RK4 steps")
    try:
        result = plan(local, options, progress, route=follow_route(ys, tracking))
    except PlanningError as exc:
        exc.extend(f" (along the global route of {len(ys)} waypoints)" if ys else
                   f" (along the global {route.space} route)")
        raise
    result.events[:0] = events
    return result, local, ys
