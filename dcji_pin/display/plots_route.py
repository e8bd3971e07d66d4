"""A global route in the XY plot: OMPL's route of the base, dashed beside the planned path.

:func:`route_points` reads the route from a plan's ``strategy`` (results.json's
``strategy["global"]``: the route's ``curve`` when it is a car path, else its ``states``);
:func:`draw_route` draws it into the axes of :func:`dcji_pin.display.plots.plot_xy`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ROUTE_COLOR", "ROUTE_GID", "draw_route", "route_points"]

ROUTE_GID = "route"
"""The ``gid`` of the route's artists."""
ROUTE_COLOR = (0.45, 0.45, 0.45)
"""A mid grey (RGB in [0, 1]): the route's dashes and its states' marks."""


def route_points(strategy: dict) -> np.ndarray | None:
    """The XY points (n, 2) [m] of a plan's global route, or None when it has none."""
    g = strategy.get("global") if isinstance(strategy, dict) else None
    if not isinstance(g, dict) or not g.get("states"):
        return None
    points = np.asarray(g.get("curve") or g["states"], dtype=float)
    if points.ndim != 2 or points.shape[1] < 2 or not np.all(np.isfinite(points[:, :2])):
        return None
    return points[:, :2]


def draw_route(ax, points) -> None:
    """Draw a route's points (n, ≥ 2) [m] as a dashed line, labelled "route (OMPL)"."""
    P = np.asarray(points, dtype=float)[:, :2]
    ax.plot(P[:, 0], P[:, 1], "--", color=ROUTE_COLOR, lw=1.4, zorder=1, gid=ROUTE_GID,
            label="route (OMPL)")
