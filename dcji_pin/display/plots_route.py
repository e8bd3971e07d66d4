"""A global route in the XY plot: OMPL's route of the base, dashed beside the planned path.

:func:`route_points` (from :mod:`dcji_pin.results.reader`) reads the route from a plan's
``strategy`` (results.json's ``strategy["global"]``: the route's ``curve`` when it is a car
path, else its ``states``); :func:`draw_route` draws it into the axes of
:func:`dcji_pin.display.plots.plot_xy`.
"""

from __future__ import annotations

import numpy as np

from ..results.reader import route_points

__all__ = ["ROUTE_COLOR", "ROUTE_GID", "draw_route", "route_points"]

ROUTE_GID = "route"
"""The ``gid`` of the route's artists."""
ROUTE_COLOR = (0.45, 0.45, 0.45)
"""A mid grey (RGB in [0, 1]): the route's dashes and its states' marks."""


def draw_route(ax, points) -> None:
    """Draw a route's points (n, ≥ 2) [m] as a dashed line, labelled "route (OMPL)"."""
    P = np.asarray(points, dtype=float)[:, :2]
    ax.plot(P[:, 0], P[:, 1], "--", color=ROUTE_COLOR, lw=1.4, zorder=1, gid=ROUTE_GID,
            label="route (OMPL)")
