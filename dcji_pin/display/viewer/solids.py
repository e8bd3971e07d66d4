"""Obstacles as solids on the ground: circles as cylinders, convex polygons as prisms.

The obstacles are :mod:`dcji_pin.obstacles`' ``Circle(center, radius)`` and convex
``Polygon(vertices)`` in the world XY plane [m]. They stand on the ground (z = 0) up to a
height h [m] (:func:`obstacle_height`). They are drawn under ``/meshcat/obstacles/<i>``:
``.../solid`` is the body and ``.../edges`` its outline, in a muted colour
(:data:`OBSTACLE_COLOR`).

* A circle is meshcat's ``Cylinder(h, radius)``, turned so that its axis is z, placed at
  (cx, cy, h/2).
* A polygon is a ``TriangularMeshGeometry`` in world coordinates (:func:`prism`): the top
  and bottom caps and one quad per edge. Each face has its own vertices, so the faces are
  shaded flat.

:func:`read_obstacles` reads the ``"obstacles"`` list of a ``results.json``. A missing key
means no obstacles, so older result folders still load.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence

import numpy as np

from ...errors import DcjiError, ResultError

__all__ = ["OBSTACLE_COLOR", "OBSTACLE_OPACITY", "draw_obstacles", "footprint", "obstacle_height",
           "prism", "read_obstacles"]

OBSTACLE_COLOR = (0.62, 0.45, 0.38)
"""The obstacles' colour (RGB in [0, 1]): a muted brown, apart from the motions' palette, the
start's green and the goal's red."""
OBSTACLE_OPACITY = 0.8
"""The obstacles' opacity: a robot behind one still shows through."""
EDGE_COLOR = (0.35, 0.25, 0.21)


def is_circle(obstacle) -> bool:
    """Whether the obstacle is a circle (it has a centre and a radius)."""
    return hasattr(obstacle, "radius") and hasattr(obstacle, "center")


def footprint(obstacle, segments: int = 48) -> np.ndarray:
    """The obstacle's outline on the ground [m], (k, 2): a polygon's vertices, or ``segments``
    points on the circle."""
    if is_circle(obstacle):
        a = 2 * math.pi * np.arange(segments) / segments
        return np.asarray(obstacle.center, dtype=float) + obstacle.radius * np.column_stack(
            [np.cos(a), np.sin(a)])
    return np.asarray(obstacle.vertices, dtype=float).reshape(-1, 2)


def obstacle_height(top: float, scale: float) -> float:
    """The obstacles' height h [m]: the robots' height ``top`` [m] (the highest frame origin),
    at least a tenth of the scene's size ``scale`` [m]."""
    return max(float(top), 0.1 * float(scale))


def prism(vertices, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A convex polygon (k, 2) [m], counter-clockwise, extruded from z = 0 to z = ``height``.

    Returns:
        (vertices (6k, 3) [m], faces (4k - 4, 3)): the top cap (k vertices, faces
        fanned from vertex 0, facing up), the bottom cap (k, facing down), then four
        vertices per edge (two triangles facing out), every face counter-clockwise seen
        from outside.
    """
    V = np.asarray(vertices, dtype=float).reshape(-1, 2)
    k = len(V)
    top = np.column_stack([V, np.full(k, float(height))])
    bottom = np.column_stack([V, np.zeros(k)])
    fan = np.arange(1, k - 1)
    faces = [np.column_stack([np.zeros(k - 2, int), fan, fan + 1]),            # top, up
             k + np.column_stack([np.zeros(k - 2, int), fan + 1, fan])]         # bottom, down
    sides = []
    for i in range(k):
        j = (i + 1) % k
        base = 2 * k + 4 * i
        sides += [bottom[i], bottom[j], top[j], top[i]]
        faces.append(np.array([[base, base + 1, base + 2], [base, base + 2, base + 3]]))
    return np.vstack([top, bottom, np.array(sides)]), np.vstack(faces)


def read_obstacles(data: Mapping, path: str | os.PathLike = "results.json") -> tuple:
    """The obstacles a ``results.json`` records under ``"obstacles"`` (none if absent).

    Each entry is an obstacle's dict form (``{"type": "circle", "center": [x, y], "radius":
    r}``, ``{"type": "polygon", "vertices": [[x, y], ...]}``), read with
    :func:`dcji_pin.obstacles.obstacle_from_dict`.

    Raises:
        ResultError: "obstacles" is not a list, or an entry is not a valid obstacle (the
            message gives its index and why).
    """
    from ...obstacles import obstacle_from_dict

    entries = data.get("obstacles", [])
    if entries is None:
        return ()
    if not isinstance(entries, list):
        raise ResultError(path, f"'obstacles' must be a list of obstacles, got {entries!r}")
    out = []
    for i, entry in enumerate(entries):
        try:
            out.append(obstacle_from_dict(entry))
        except DcjiError as exc:
            raise ResultError(path, f"obstacles[{i}]: {exc}") from None
    return tuple(out)


def unique(obstacles: Sequence) -> tuple:
    """The obstacles without repeats, in order (motions of one problem share them)."""
    out: list = []
    for o in obstacles:
        if o not in out:
            out.append(o)
    return tuple(out)


def _hex(rgb) -> int:
    r, g, b = (round(255 * min(max(float(v), 0.0), 1.0)) for v in rgb[:3])
    return (r << 16) | (g << 8) | b


def _edges(outline: np.ndarray, height: float, vertical: bool) -> np.ndarray:
    """The outline's segments at z = 0 and z = height (and the vertical edges), (2E, 3)."""
    a, b = outline, np.roll(outline, -1, axis=0)
    segs = [np.column_stack([a, np.full(len(a), z), b, np.full(len(a), z)])
            for z in (0.0, height)]
    if vertical:
        segs.append(np.column_stack([a, np.zeros(len(a)), a, np.full(len(a), height)]))
    return np.vstack(segs).reshape(-1, 3)


def draw_obstacles(vis, geometry, obstacles: Sequence, height: float) -> None:
    """Draw each obstacle as a solid of ``height`` [m] under ``obstacles/<i>`` of ``vis``.

    Args:
        vis: a ``meshcat.Visualizer``.
        geometry: the ``meshcat.geometry`` module.
        obstacles: ``Circle`` / ``Polygon`` obstacles.
        height: h [m].
    """
    g = geometry
    for i, obstacle in enumerate(obstacles):
        node = f"obstacles/{i}"
        material = g.MeshLambertMaterial(color=_hex(OBSTACLE_COLOR), opacity=OBSTACLE_OPACITY)
        if is_circle(obstacle):
            cx, cy = (float(v) for v in obstacle.center)
            vis[f"{node}/solid"].set_object(g.Cylinder(height, float(obstacle.radius)),
                                            material)
            T = np.eye(4)  # meshcat's cylinder axis is y: Rx(π/2) turns it to z
            T[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
            T[:3, 3] = [cx, cy, height / 2]
            vis[f"{node}/solid"].set_transform(T)
        else:
            vis[f"{node}/solid"].set_object(
                g.TriangularMeshGeometry(*prism(obstacle.vertices, height)), material)
        edges = _edges(footprint(obstacle), height, vertical=not is_circle(obstacle))
        vis[f"{node}/edges"].set_object(g.LineSegments(
            g.PointsGeometry(edges.T), g.LineBasicMaterial(color=_hex(EDGE_COLOR))))
