"""Obstacles: signed distances against closed forms, gradients against finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dcji_pin.errors import ProblemError
from dcji_pin.obstacles import Circle, Polygon, obstacle_from_dict

SQUARE = Polygon(((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)))
TRIANGLE = Polygon(((0.0, 0.0), (2.0, 0.0), (0.5, 1.5)))


def _square_sd(p: np.ndarray) -> np.ndarray:
    """The closed-form signed distance of the unit square [0, 1]²."""
    q = np.abs(p - 0.5) - 0.5  # the box SDF
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(np.max(q, axis=1), 0.0)
    return outside + inside


def _fd(obstacle, p: np.ndarray, h: float = 1e-6) -> np.ndarray:
    g = np.empty_like(p)
    for j in range(2):
        dp = np.zeros(2)
        dp[j] = h
        g[:, j] = (obstacle.signed_distance(p + dp) - obstacle.signed_distance(p - dp)) / (2 * h)
    return g


def test_circle_closed_form():
    c = Circle((0.5, -0.2), 0.3)
    p = np.random.default_rng(0).uniform(-2, 2, (200, 2))
    r = np.hypot(p[:, 0] - 0.5, p[:, 1] + 0.2)
    np.testing.assert_allclose(c.signed_distance(p), r - 0.3, atol=1e-15)
    assert c.signed_distance([0.5, -0.2])[0] == pytest.approx(-0.3)
    np.testing.assert_allclose(c.gradient(p), _fd(c, p), atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(c.gradient(p), axis=1), 1.0)
    assert np.allclose(np.linalg.norm(c.gradient([0.5, -0.2]), axis=1), 1.0)  # the centre


def test_square_against_box_sdf():
    p = np.random.default_rng(1).uniform(-1.5, 2.5, (500, 2))
    np.testing.assert_allclose(SQUARE.signed_distance(p), _square_sd(p), atol=1e-14)


@pytest.mark.parametrize("poly", [SQUARE, TRIANGLE], ids=["square", "triangle"])
def test_polygon_gradient_matches_finite_differences(poly):
    p = np.random.default_rng(2).uniform(-1.0, 2.5, (400, 2))
    # away from the non-smooth sets (medial axis inside, vertex normals outside): keep points
    # whose two nearest edges differ by more than the FD step
    d_fd = _fd(poly, p)
    g = poly.gradient(p)
    a = np.asarray(poly.vertices)
    smooth = np.min(np.linalg.norm(p[:, None] - a[None], axis=2), axis=1) > 1e-3
    ok = smooth & (np.linalg.norm(d_fd, axis=1) > 1 - 1e-6)  # FD straddling a kink is shorter
    assert ok.sum() > 300
    np.testing.assert_allclose(g[ok], d_fd[ok], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(g, axis=1), 1.0)


def test_triangle_closed_form_points():
    # outside a vertex: the distance to it; outside an edge: to its line; inside: the
    # smallest distance to the edges' lines, negated
    assert TRIANGLE.signed_distance([-1.0, -1.0])[0] == pytest.approx(math.sqrt(2))
    assert TRIANGLE.signed_distance([1.0, -0.25])[0] == pytest.approx(0.25)
    p = np.array([0.8, 0.4])
    lines = []
    V = np.asarray(TRIANGLE.vertices)
    for i in range(3):
        a, b = V[i], V[(i + 1) % 3]
        e = b - a
        lines.append(abs(e[0] * (p - a)[1] - e[1] * (p - a)[0]) / np.linalg.norm(e))
    assert TRIANGLE.signed_distance(p)[0] == pytest.approx(-min(lines))


def test_clockwise_is_stored_counter_clockwise():
    cw = Polygon(((0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)))
    V = np.asarray(cw.vertices)
    area2 = np.sum(V[:, 0] * np.roll(V[:, 1], -1) - np.roll(V[:, 0], -1) * V[:, 1])
    assert area2 == pytest.approx(2.0)  # positive: counter-clockwise
    assert cw.vertices[0] == (0.0, 0.0)  # the first vertex kept
    p = np.random.default_rng(3).uniform(-1, 2, (50, 2))
    np.testing.assert_allclose(cw.signed_distance(p), _square_sd(p), atol=1e-14)


@pytest.mark.parametrize("obstacle", [Circle((1.0, 2.0), 0.5), SQUARE, TRIANGLE])
def test_dict_round_trip(obstacle):
    d = obstacle.to_dict()
    assert d["type"] == obstacle.type
    back = obstacle_from_dict(d)
    assert back == obstacle
    assert type(obstacle).from_dict(d) == obstacle


@pytest.mark.parametrize("bad", [
    {"type": "circle", "center": [0, 0], "radius": 0},
    {"type": "circle", "center": [0, 0], "radius": -1},
    {"type": "circle", "center": [0, float("nan")], "radius": 1},
    {"type": "circle", "center": [0, 0, 0], "radius": 1},
    {"type": "circle", "center": [0, 0]},
    {"type": "circle", "center": [0, 0], "radius": 1, "colour": "red"},
    {"type": "polygon", "vertices": [[0, 0], [1, 0]]},
    {"type": "polygon", "vertices": [[0, 0], [1, 0], [2, 0]]},  # collinear
    {"type": "polygon", "vertices": [[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]]},  # reflex
    {"type": "polygon", "vertices": [[0, 0], [1, 0], [1, 0], [0, 1]]},  # repeated
    {"type": "polygon",  # a pentagram: every corner turns the same way, winds twice
     "vertices": [[math.cos(a), math.sin(a)] for a in np.arange(5) * 4 * math.pi / 5]},
    {"type": "polygon", "vertices": "square"},
    {"type": "ellipse"},
    [1, 2, 3],
])
def test_bad_obstacles_are_typed_errors(bad):
    with pytest.raises(ProblemError) as info:
        obstacle_from_dict(bad)
    assert info.value.field == "obstacle"


def test_random_convex_polygons_against_brute_force():
    """Random convex hulls: |d| is the distance to the densely sampled boundary, the sign
    says inside (by the hull's own facet equations)."""
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(7)
    for _ in range(20):
        pts = rng.normal(size=(12, 2))
        hull = ConvexHull(pts)
        poly = Polygon(tuple(map(tuple, pts[hull.vertices])))  # scipy: counter-clockwise
        V = pts[hull.vertices]
        s = np.linspace(0.0, 1.0, 2001)[:, None]
        boundary = np.vstack([V[i] + s * (V[(i + 1) % len(V)] - V[i]) for i in range(len(V))])
        p = rng.uniform(-3, 3, (100, 2))
        dist = np.min(np.linalg.norm(p[:, None] - boundary[None], axis=2), axis=1)
        inside = np.all(p @ hull.equations[:, :2].T + hull.equations[:, 2] <= 0, axis=1)
        d = poly.signed_distance(p)
        np.testing.assert_array_equal(d < 0, inside)
        np.testing.assert_allclose(np.abs(d), dist, atol=2e-3)  # the samples' spacing
