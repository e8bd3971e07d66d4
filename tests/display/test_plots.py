"""Figures: files written, robot drawn where and as often as it should be, sketch geometry."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

import dcji_pin
from dcji_pin.display import plots
from dcji_pin.errors import FrameNotFound
from dcji_pin.motion.trajectory import Trajectory

MODEL = Path(__file__).resolve().parents[2] / "models" / "trident_snake_body.toml"
R_BODY = 0.12  # circumradius of the body triangle [m] (urdf/trident_snake.urdf)
L_LINK = 0.12  # link length [m]
R_WHEEL = 0.02  # wheel radius [m]
ALPHAS = (-2 * np.pi / 3, 0.0, 2 * np.pi / 3)  # vertex angles in the body frame [rad]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def robot():
    return dcji_pin.load(MODEL).robot


def arc_trajectory(robot, n: int = 81, radius: float = 0.5, T: float = 2.0) -> Trajectory:
    """A quarter circle from (0, 0) to (R, R) about (0, R), heading along it, joints waving."""
    t = np.linspace(0.0, T, n)
    phi = 0.5 * np.pi * t / T
    s = t / T
    c = np.column_stack([radius * np.sin(phi), radius * (1 - np.cos(phi)), phi,
                         0.6 * np.sin(2 * np.pi * s), -0.5 * np.sin(2 * np.pi * s),
                         0.4 * np.sin(4 * np.pi * s)])
    u = np.column_stack([np.cos(t), np.sin(t), 0.25 * np.pi / T * np.ones(n)])
    return Trajectory(t=t, c=c, u=u, coordinate_names=tuple(robot.coordinate_names),
                      input_names=("vx", "vy", "wz"))


def robot_artists(fig, kind: str):
    ax = fig.axes[0]
    return [a for a in [*ax.lines, *ax.patches] if a.get_gid() == f"{plots.ROBOT_GID}-{kind}"]


def assert_png_svg(stem: Path) -> np.ndarray:
    png, svg = stem.parent / f"{stem.name}.png", stem.parent / f"{stem.name}.svg"
    assert png.read_bytes()[:8] == PNG_MAGIC
    image = mpimg.imread(png)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100
    root = ET.parse(svg).getroot()
    assert root.tag.endswith("svg")
    assert len(list(root.iter())) > 20  # a drawing, not an empty document
    return image


# ----------------------------------------------------------------------------- files
def test_every_figure_writes_valid_png_and_svg(robot, tmp_path):
    traj = arc_trajectory(robot)
    plots.plot_xy({"DCJI": traj}, robot, tmp_path / "xy", goal=(0.5, 0.5, np.pi / 2))
    plots.plot_error([1.0, 0.1, 1e-3, 1e-6], tmp_path / "error", label="DCJI")
    plots.plot_controls(traj, tmp_path / "controls")
    plots.plot_coordinates(traj, tmp_path / "coordinates")
    for stem in ("xy", "error", "controls", "coordinates"):
        assert_png_svg(tmp_path / stem)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_save_figure_drops_a_png_suffix_and_creates_folders(robot, tmp_path):
    fig = plots.plot_controls(arc_trajectory(robot))
    png, svg = plots.save_figure(fig, tmp_path / "sub" / "fig2.png")
    assert (png.name, svg.name) == ("fig2.png", "fig2.svg")
    assert_png_svg(tmp_path / "sub" / "fig2")
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["fig2.png", "fig2.svg"]


# ----------------------------------------------------------------------------- robot drawing
@pytest.mark.parametrize("instants", [1, 3, 5])
def test_plot_xy_draws_the_robot_once_per_instant(robot, instants):
    traj = arc_trajectory(robot)
    fig = plots.plot_xy({"DCJI": traj}, robot, instants=instants, goal=(0.5, 0.5))
    # the trident snake: one body triangle, three links and three wheels per instant
    assert len(robot_artists(fig, "body")) == instants
    assert len(robot_artists(fig, "link")) == 3 * instants
    assert len(robot_artists(fig, "wheel")) == 3 * instants
    # two paths: twice as many
    fig2 = plots.plot_xy({"a": traj, "b": traj}, robot, instants=instants)
    assert len(robot_artists(fig2, "link")) == 6 * instants


def test_plot_xy_without_robot_draws_paths_start_goal_segment(robot):
    traj = arc_trajectory(robot)
    fig = plots.plot_xy({"DCJI": traj, "MP": traj}, None, goal=(0.5, 0.5))
    ax = fig.axes[0]
    assert not robot_artists(fig, "link") and not robot_artists(fig, "body")
    gids = [line.get_gid() for line in ax.lines]
    assert gids.count("path") == 2 and gids.count("start") == 1 and gids.count("goal") == 1
    (segment,) = [line for line in ax.lines if line.get_gid() == "segment"]
    assert segment.get_linestyle() == "--"
    np.testing.assert_allclose(segment.get_xydata(), [[0, 0], [0.5, 0.5]], atol=1e-12)
    path = next(line for line in ax.lines if line.get_gid() == "path")
    np.testing.assert_allclose(path.get_xydata(), traj.xy)
    assert ax.get_aspect() == 1.0


def _rot(a: float) -> np.ndarray:
    return np.array([np.cos(a), np.sin(a)])


def _match(actual: list[np.ndarray], expected: list[np.ndarray], atol: float = 1e-9) -> None:
    """Each expected item is some actual item (orientation-free for 2-point items)."""
    assert len(actual) == len(expected)
    for e in expected:
        assert any(a.shape == e.shape and (np.allclose(a, e, atol=atol)
                                           or np.allclose(a[::-1], e, atol=atol))
                   for a in actual), f"{e} not drawn; drawn: {actual}"


@pytest.mark.parametrize("k", [0, 40, 80])
def test_sketch_is_the_trident_snake_in_closed_form(robot, k):
    traj = arc_trajectory(robot)
    x, y, th, *phis = traj.c[k]
    sketch = plots.robot_sketch(robot, traj.c[k])
    base = np.array([x, y])
    vertices = [base + R_BODY * _rot(th + a) for a in ALPHAS]
    link_ends = [v + L_LINK * _rot(th + a + p) for v, a, p in zip(vertices, ALPHAS, phis,
                                                                 strict=True)]
    (triangle,) = sketch.polygons
    assert triangle.shape == (3, 2)
    for v in vertices:
        assert np.min(np.linalg.norm(triangle - v, axis=1)) < 1e-9
    _match(sketch.segments, [np.array([v, e]) for v, e in zip(vertices, link_ends,
                                                              strict=True)])
    # wheel bars: centred at the link ends, along the link (the wheel frame's x), 2 r_w long
    bars = []
    for e, a, p in zip(link_ends, ALPHAS, phis, strict=True):
        along = _rot(th + a + p)
        bars.append(np.array([e - R_WHEEL * along, e + R_WHEEL * along]))
    _match(sketch.wheels, bars)


def test_plot_xy_png_has_robot_pixels_near_the_start(robot, tmp_path):
    traj = arc_trajectory(robot)

    def dark_and_green_near_start(draw_robot: bool) -> tuple[int, int]:
        stem = tmp_path / ("with" if draw_robot else "without")
        fig = plots.plot_xy({"DCJI": traj}, robot if draw_robot else None, stem,
                            goal=(0.5, 0.5))
        image = mpimg.imread(stem.parent / f"{stem.name}.png")[..., :3]
        ax = fig.axes[0]
        scale = 150.0 / fig.dpi  # save_figure writes 150 dpi; transforms are at fig.dpi
        height = image.shape[0]

        def to_pixel(p):
            px, py = ax.transData.transform(p) * scale
            return px, height - py

        # a window of ±0.27 m about the start (covers the robot there), inside the axes
        # and outside the legend
        (x0, y1), (x1, y0) = to_pixel((-0.27, -0.27)), to_pixel((0.27, 0.27))
        box = ax.bbox.extents * scale  # x0, y0, x1, y1 (y up)
        cols = np.arange(image.shape[1])
        rows = np.arange(height)
        inside = ((cols[None, :] > max(x0, box[0] + 3)) & (cols[None, :] < min(x1, box[2] - 3))
                  & (rows[:, None] > max(y0, height - box[3] + 3))
                  & (rows[:, None] < min(y1, height - box[1] - 3)))
        legend = ax.get_legend().get_window_extent().extents * scale
        inside &= ~((cols[None, :] >= legend[0] - 2) & (cols[None, :] <= legend[2] + 2)
                    & (rows[:, None] >= height - legend[3] - 2)
                    & (rows[:, None] <= height - legend[1] + 2))
        # links (0.2 grey) and wheels (black): dark; nothing else in the axes is
        dark = (image.max(axis=-1) < 0.35) & inside
        # the start marker (tab:green), at the start's pixel: checks the pixel mapping
        sx, sy = to_pixel((0.0, 0.0))
        patch = image[int(sy) - 3:int(sy) + 4, int(sx) - 3:int(sx) + 4]
        green = np.sum((patch[..., 1] > 0.5) & (patch[..., 0] < 0.35) & (patch[..., 2] < 0.35))
        return int(dark.sum()), int(green)

    dark_with, green_with = dark_and_green_near_start(True)
    dark_without, green_without = dark_and_green_near_start(False)
    assert green_with > 10 and green_without > 10
    assert dark_without < 5
    assert dark_with > 300


def test_plot_xy_wheel_frames_and_bad_input(robot):
    traj = arc_trajectory(robot)
    fig = plots.plot_xy(traj, robot, instants=2, wheel_frames=["wheel_1"])
    assert len(robot_artists(fig, "wheel")) == 2
    with pytest.raises(FrameNotFound, match="valid frames"):
        plots.plot_xy(traj, robot, wheel_frames=["no_such_wheel"])
    with pytest.raises(ValueError, match="instants"):
        plots.plot_xy(traj, robot, instants=-1)
    with pytest.raises(ValueError, match="goal"):
        plots.plot_xy(traj, robot, goal=(0.5,))


# ----------------------------------------------------------------------------- other figures
def test_plot_error_log_scale_and_several_series():
    fig = plots.plot_error({"DCJI": [1.0, 1e-2, 1e-5], "MP": [1.0, 0.3, 0.02, 1e-4]})
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    assert [line.get_label() for line in ax.lines] == ["DCJI", "MP"]
    np.testing.assert_array_equal(ax.lines[1].get_xdata(), [0, 1, 2, 3])
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), [1.0, 0.3, 0.02, 1e-4])
    single = plots.plot_error(np.array([2.0, 1.0]), label="run").axes[0]
    assert single.get_yscale() == "log" and single.lines[0].get_label() == "run"


def test_plot_controls_and_coordinates_draw_the_data(robot):
    traj = arc_trajectory(robot)
    ax = plots.plot_controls(traj).axes[0]
    assert len(ax.lines) == 3
    for i, line in enumerate(ax.lines):
        np.testing.assert_array_equal(line.get_xdata(), traj.t)
        np.testing.assert_array_equal(line.get_ydata(), traj.u[:, i])
    fig = plots.plot_coordinates(traj)
    joints_ax, theta_ax = fig.axes
    assert [line.get_label() for line in joints_ax.lines] == ["joint_1", "joint_2", "joint_3"]
    np.testing.assert_array_equal(joints_ax.lines[2].get_ydata(), traj.column("joint_3"))
    np.testing.assert_array_equal(theta_ax.lines[0].get_ydata(), traj.column("theta"))


# ----------------------------------------------------------------------------- formats, axles
def test_formats_writes_only_what_is_asked(robot, tmp_path):
    fig = plots.plot_controls(arc_trajectory(robot), tmp_path / "c", formats=("png",))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.png"]
    (svg,) = plots.save_figure(fig, tmp_path / "d", formats=("svg",))
    assert svg.name == "d.svg" and ET.parse(svg).getroot().tag.endswith("svg")
    for bad in ((), ("pdf",)):
        with pytest.raises(ValueError, match="formats"):
            plots.save_figure(fig, tmp_path / "e", formats=bad)


def test_every_constrained_frame_is_drawn_along_its_rolling_direction():
    """The car's two axles (no_slip frames without "wheel" in their names) are bars along
    the car's heading (rear) and the steered heading θ + φ (front), at the axles' middles."""
    car = dcji_pin.load("car")
    L = 0.32  # the wheelbase of urdf/car.urdf
    c = np.array([0.4, -0.2, 0.7, 0.3])  # x, y, θ, steering φ
    sketch = plots.robot_sketch(car, c)
    assert len(sketch.wheels) == 2
    rear, front = sketch.wheels
    front_mid = c[:2] + L * np.array([np.cos(c[2]), np.sin(c[2])])
    for bar, mid, heading in ((rear, c[:2], c[2]), (front, front_mid, c[2] + c[3])):
        np.testing.assert_allclose(bar.mean(axis=0), mid, atol=1e-12)
        d = bar[1] - bar[0]
        np.testing.assert_allclose(d / np.linalg.norm(d), [np.cos(heading), np.sin(heading)],
                                   atol=1e-12)
    # given the robot alone, the name rule draws the four wheel links instead, off the axles
    by_name = plots.robot_sketch(car.robot, c).wheels
    assert len(by_name) == 4
    assert min(np.linalg.norm(b.mean(axis=0) - c[:2]) for b in by_name) > 0.1
    traj = Trajectory(np.array([0.0, 1.0]), np.vstack([c, c]), np.zeros((2, 2)),
                      tuple(car.robot.coordinate_names), ("v", "omega"))
    fig = plots.plot_xy(traj, car, instants=2)
    assert len(robot_artists(fig, "wheel")) == 4


def test_diff_drive_wheels_are_drawn_across_their_spin_axis():
    system = dcji_pin.load("diff_drive")
    c = np.array([0.0, 0.0, 0.5, 1.3, -2.0])  # the wheels' spin angles do not turn the bars
    sketch = plots.robot_sketch(system, c)
    assert len(sketch.wheels) == 2
    for bar in sketch.wheels:
        d = bar[1] - bar[0]
        np.testing.assert_allclose(abs(d @ [np.cos(0.5), np.sin(0.5)]), np.linalg.norm(d),
                                   rtol=1e-12)
        assert np.linalg.norm(d) == pytest.approx(0.1)  # the tyre's diameter, 2 × 0.05 m


# ----------------------------------------------------------------------------- obstacles
def _obstacles():
    from dcji_pin.obstacles import Circle, Polygon

    return (Circle((0.45, 0.12), 0.08),
            Polygon(((0.05, 0.35), (0.2, 0.3), (0.25, 0.5), (0.08, 0.55))),
            Circle((1.6, -0.9), 0.3))  # far from the path: the axes must still hold it


def _agg_draw(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()  # applies the equal aspect: the limits as saved


def test_plot_xy_draws_each_obstacle_as_given_and_its_margin(robot):
    from dcji_pin.display.plots_obstacles import MARGIN_GID, OBSTACLE_GID

    obstacles = _obstacles()
    margin = 0.03
    fig = plots.plot_xy({"DCJI": arc_trajectory(robot)}, robot, goal=(0.5, 0.5),
                        obstacles=obstacles, margin=margin)
    ax = fig.axes[0]
    drawn = [p for p in ax.patches if p.get_gid() == OBSTACLE_GID]
    margins = [p for p in ax.patches if p.get_gid() == MARGIN_GID]
    assert len(drawn) == len(margins) == 3
    circle, polygon, far = drawn
    for patch, obstacle in ((circle, obstacles[0]), (far, obstacles[2])):
        np.testing.assert_allclose(patch.center, obstacle.center, rtol=0, atol=0)
        assert patch.radius == obstacle.radius
        assert patch.get_fill() and 0 < patch.get_facecolor()[3] < 1  # semi-transparent
        assert patch.get_edgecolor()[3] == 1.0
    xy = polygon.get_xy()  # matplotlib closes the path: the first vertex again at the end
    np.testing.assert_array_equal(xy[:-1], obstacles[1].vertices)
    np.testing.assert_array_equal(xy[-1], obstacles[1].vertices[0])
    # the margins: circles of radius r + m; the polygon's outline at distance m everywhere
    assert margins[0].radius == pytest.approx(obstacles[0].radius + margin, abs=1e-15)
    assert margins[0].get_linestyle() == "--" and not margins[0].get_fill()
    outline = margins[1].get_xy()
    np.testing.assert_allclose(obstacles[1].signed_distance(outline), margin, atol=1e-12)
    # ... and it goes all the way round once: its area is the Minkowski sum's, A + P m + π m²
    # (less the arcs' chords: 10° steps keep sin(θ)/θ of π m², 0.5 % of it)
    V = np.asarray(obstacles[1].vertices)

    def area(P):
        return 0.5 * abs(np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]))

    perimeter = np.sum(np.linalg.norm(np.roll(V, -1, axis=0) - V, axis=1))
    assert area(outline) == pytest.approx(area(V) + perimeter * margin + np.pi * margin**2,
                                          abs=0.006 * np.pi * margin**2)
    assert [t.get_text() for t in ax.get_legend().get_texts()][:2] == ["obstacle",
                                                                       "margin 30.0 mm"]


def test_plot_xy_axes_hold_the_path_and_every_obstacle(robot):
    obstacles = _obstacles()
    traj = arc_trajectory(robot)
    for draw_robot in (None, robot):
        fig = plots.plot_xy(traj, draw_robot, obstacles=obstacles, margin=0.05)
        _agg_draw(fig)
        ax = fig.axes[0]
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        boxes = [np.array([[o.center[0] - o.radius - 0.05, o.center[1] - o.radius - 0.05],
                           [o.center[0] + o.radius + 0.05, o.center[1] + o.radius + 0.05]])
                 for o in obstacles if hasattr(o, "radius")]
        boxes.append(np.vstack([np.min(obstacles[1].vertices, axis=0) - 0.05,
                                np.max(obstacles[1].vertices, axis=0) + 0.05]))
        boxes.append(np.vstack([traj.xy.min(axis=0), traj.xy.max(axis=0)]))
        for lo, hi in boxes:
            assert x0 <= lo[0] and hi[0] <= x1 and y0 <= lo[1] and hi[1] <= y1, \
                ((x0, x1, y0, y1), lo, hi)
    # no obstacles: the figure is as before (no obstacle artist, the same limits)
    plain = plots.plot_xy(traj, robot)
    _agg_draw(plain)
    assert not [p for p in plain.axes[0].patches if "obstacle" in str(p.get_gid())]
    assert plain.axes[0].get_xlim()[1] < 1.3  # the far circle (x >= 1.3) is not in view


def test_clearance_mark_is_the_closed_form_minimum_and_is_drawn():
    from dcji_pin.display.plots_obstacles import CLEARANCE_GID
    from dcji_pin.obstacles import Circle, Polygon

    # the base along y = 0 from x = 0 to 1: 0.3 m from the circle (at x = 0.3), 0.2 m from
    # the square's top edge y = -0.2 (for x in [0.6, 0.8])
    n = 101
    t = np.linspace(0.0, 1.0, n)
    traj = Trajectory(t=t, c=np.column_stack([t, np.zeros(n), np.zeros(n)]), u=np.zeros((n, 2)),
                      coordinate_names=("x", "y", "theta"), input_names=("v", "w"))
    obstacles = (Circle((0.3, 0.5), 0.2),
                 Polygon(((0.6, -0.5), (0.8, -0.5), (0.8, -0.2), (0.6, -0.2))))
    mark = plots.clearance_mark(obstacles, traj, radius=0.05)
    assert mark.obstacle == 1 and mark.value == pytest.approx(0.2 - 0.05, abs=1e-12)
    assert 0.6 - 1e-12 <= mark.point[0] <= 0.8 + 1e-12 and mark.point[1] == 0.0
    assert plots.clearance_mark(obstacles[:1], traj).point == pytest.approx((0.3, 0.0))
    assert plots.clearance_mark((), traj) is None
    fig = plots.plot_xy(traj, obstacles=obstacles, clearance=mark)
    ax = fig.axes[0]
    (segment,) = [line for line in ax.lines if line.get_gid() == CLEARANCE_GID]
    np.testing.assert_allclose(segment.get_xydata(), [mark.point, (mark.point[0], -0.2)],
                               atol=1e-12)
    (label,) = [a for a in ax.texts if a.get_gid() == CLEARANCE_GID]
    assert label.get_text() == "150.0 mm"
    (disc,) = [p for p in ax.patches if p.get_gid() == f"{CLEARANCE_GID}-frame"]
    assert disc.radius == 0.05 and tuple(disc.center) == mark.point
    # a mapping of the fields does the same; a mark of an obstacle not drawn is an error
    fig2 = plots.plot_xy(traj, obstacles=obstacles, clearance={
        "point": [0.3, 0.0], "obstacle": 0, "value": 1.25, "frame": "base"})
    (label2,) = [a for a in fig2.axes[0].texts if a.get_gid() == CLEARANCE_GID]
    assert label2.get_text() == "base: 1.250 m"
    with pytest.raises(ValueError, match="obstacle 2"):
        plots.plot_xy(traj, obstacles=obstacles, clearance=dataclass_replace(mark, obstacle=2))
    with pytest.raises(ValueError, match="margin"):
        plots.plot_xy(traj, obstacles=obstacles, margin=-0.01)


def dataclass_replace(obj, **changes):
    import dataclasses

    return dataclasses.replace(obj, **changes)


def test_clearance_mark_of_the_wheels_is_their_closed_form_distance(robot):
    from dcji_pin.obstacles import Circle

    traj = arc_trajectory(robot)
    disc = Circle((0.45, 0.12), 0.08)
    rho = 0.02
    mark = plots.clearance_mark([disc], traj, robot, frames=dict.fromkeys(
        ("wheel_1", "wheel_2", "wheel_3"), rho))
    # the wheels by the trident snake's closed form: body vertex, then the link
    x, y, th = traj.c[:, 0], traj.c[:, 1], traj.c[:, 2]
    best = np.inf
    for i, a in enumerate(ALPHAS):
        phi = traj.c[:, 3 + i]
        wx = x + R_BODY * np.cos(th + a) + L_LINK * np.cos(th + a + phi)
        wy = y + R_BODY * np.sin(th + a) + L_LINK * np.sin(th + a + phi)
        d = np.hypot(wx - 0.45, wy - 0.12) - 0.08 - rho
        if d.min() < best:
            best, where, frame = d.min(), (wx[d.argmin()], wy[d.argmin()]), f"wheel_{i + 1}"
    assert mark.value == pytest.approx(best, abs=1e-12)
    assert mark.point == pytest.approx(where, abs=1e-12) and mark.frame == frame
    assert mark.radius == rho


def test_clearance_from_report_marks_the_reported_minimum_where_the_disc_is(robot):
    """The constraint report's least clearance, marked at the disc's centre at its time: the
    base's disc with an offset, and a wheel, by the trident snake's closed form."""
    from dcji_pin.obstacles import Circle, ClearanceFrame
    from dcji_pin.planning.state_constraints.report import report

    system = dcji_pin.load(MODEL)
    traj = arc_trajectory(robot)
    disc = Circle((0.45, 0.12), 0.08)
    frames = (ClearanceFrame("wheel_1", 0.02), ClearanceFrame("base", 0.1, (0.05, 0.0, 0.0)))
    problem = dcji_pin.Problem.from_system(system, obstacles=[disc], clearance_frames=frames)
    entries = report(problem, traj)
    mark = plots.clearance_from_report(entries, problem.obstacles, traj, system)
    # closed form at the samples: the base disc's centre (x, y) + R(θ) (0.05, 0)
    x, y, th = traj.c[:, 0], traj.c[:, 1], traj.c[:, 2]
    bx, by = x + 0.05 * np.cos(th), y + 0.05 * np.sin(th)
    d_base = np.hypot(bx - 0.45, by - 0.12) - 0.08 - 0.1
    phi = traj.c[:, 3]
    wx = x + R_BODY * np.cos(th + ALPHAS[0]) + L_LINK * np.cos(th + ALPHAS[0] + phi)
    wy = y + R_BODY * np.sin(th + ALPHAS[0]) + L_LINK * np.sin(th + ALPHAS[0] + phi)
    d_wheel = np.hypot(wx - 0.45, wy - 0.12) - 0.08 - 0.02
    assert d_base.min() < d_wheel.min()  # the base's disc is the nearer one here
    k = int(np.argmin(d_base))
    assert (mark.frame, mark.radius, mark.obstacle) == ("base", 0.1, 0)
    assert mark.value == pytest.approx(d_base[k], abs=1e-12)
    assert mark.point == pytest.approx((bx[k], by[k]), abs=1e-12)
    # clearance_mark over the same discs finds the same minimum
    again = plots.clearance_mark(problem.obstacles, traj, system, frames=problem.clearance_frames)
    assert (again.frame, again.obstacle) == ("base", 0)
    assert again.value == pytest.approx(d_base[k], abs=1e-12)
    assert again.point == pytest.approx(mark.point, abs=1e-12)
    # between samples: c(t) interpolated; no clearance entry: no mark; an unknown obstacle
    half = dict(entries[0], t=float(traj.t[10] + traj.t[11]) / 2, min_clearance=-1.0)
    between = plots.clearance_from_report([half], problem.obstacles, traj, system)
    c_mid = 0.5 * (traj.c[10] + traj.c[11])
    w = (c_mid[0] + R_BODY * np.cos(c_mid[2] + ALPHAS[0])
         + L_LINK * np.cos(c_mid[2] + ALPHAS[0] + c_mid[3]),
         c_mid[1] + R_BODY * np.sin(c_mid[2] + ALPHAS[0])
         + L_LINK * np.sin(c_mid[2] + ALPHAS[0] + c_mid[3]))
    assert between.point == pytest.approx(w, abs=1e-12) and between.value == -1.0
    assert plots.clearance_from_report([{"kind": "joint_limit"}], (), traj, system) is None
    with pytest.raises(ValueError, match="not one of"):
        plots.clearance_from_report(entries, [Circle((9.0, 9.0), 1.0)], traj, system)


def test_clearance_mark_keeps_two_discs_of_one_frame_apart(robot):
    from dcji_pin.obstacles import Circle, ClearanceFrame

    traj = arc_trajectory(robot)
    disc = Circle((0.45, 0.12), 0.08)
    x, y, th = traj.c[:, 0], traj.c[:, 1], traj.c[:, 2]
    best = {}
    for dx in (0.3, -0.3):  # two points of the base, ahead and behind, radius 0
        d = np.hypot(x + dx * np.cos(th) - 0.45, y + dx * np.sin(th) - 0.12) - 0.08
        best[dx] = d.min()
    for order in ((0.3, -0.3), (-0.3, 0.3)):
        frames = [ClearanceFrame("base", 0.0, (dx, 0.0, 0.0)) for dx in order]
        mark = plots.clearance_mark([disc], traj, robot, frames=frames)
        assert mark.value == pytest.approx(min(best.values()), abs=1e-12)
