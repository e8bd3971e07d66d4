"""Path metrics: length and the two areas on shapes whose values are known."""

import numpy as np

from dcji_pin.motion.metrics import area_lobes, area_signed, metrics, path_length, refine_xy
from dcji_pin.motion.trajectory import Trajectory


def traj_from(t, xy, dxy=None):
    c = np.column_stack([xy, np.zeros(len(t))])
    cdot = None if dxy is None else np.column_stack([dxy, np.zeros(len(t))])
    return Trajectory(t, c, np.zeros((len(t), 1)), ("x", "y", "theta"), ("u1",), cdot)


def test_straight_line_length_is_sqrt2_over_2():
    t = np.linspace(0, 2, 11)
    xy = np.column_stack([t / 4, t / 4])
    m = metrics(traj_from(t, xy, np.full((11, 2), 0.25)))
    assert abs(m["length"] - np.sqrt(2) / 2) < 1e-14
    assert abs(m["area_signed"]) < 1e-15 and abs(m["area_lobes"]) < 1e-15


def test_half_circle_area_and_length_with_hermite_refinement():
    # a half circle of radius ρ from (0, 0) to (2ρ, 0): area πρ²/2, length πρ
    rho, n = 0.25, 21
    t = np.linspace(0, 1, n)
    ang = np.pi * (1 - t)
    xy = np.column_stack([rho + rho * np.cos(ang), rho * np.sin(ang)])
    dxy = np.column_stack([rho * np.pi * np.sin(ang), -rho * np.pi * np.cos(ang)])
    m = metrics(traj_from(t, xy, dxy))
    assert abs(m["length"] - np.pi * rho) < 1e-5
    assert abs(abs(m["area_signed"]) - np.pi * rho**2 / 2) < 1e-5
    coarse = metrics(traj_from(t, xy))  # no velocities: the polyline, visibly less accurate
    assert abs(coarse["length"] - np.pi * rho) > 1e-4


def test_lobes_do_not_cancel():
    # an S curve: one lobe above, one below the chord from (0,0) to (2,0), each of area 1/2·π/4
    t = np.linspace(0, 1, 4001)
    xy = np.column_stack([2 * t, 0.5 * np.sin(2 * np.pi * t)])
    assert abs(area_signed(xy)) < 1e-9
    exact = 2 / np.pi  # ∫_0^2 |0.5 sin(πx)| dx = 0.5 · 2 · 2/π
    assert abs(area_lobes(xy) - exact) < 1e-6


def test_refine_keeps_nodes():
    t = np.linspace(0, 1, 5)
    xy = np.column_stack([t, t**2])
    dxy = np.column_stack([np.ones(5), 2 * t])
    fine = refine_xy(traj_from(t, xy, dxy), 8)
    np.testing.assert_allclose(fine[::8], xy)
    assert path_length(fine) > path_length(xy)
