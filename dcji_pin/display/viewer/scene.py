"""Draw a :class:`~dcji_pin.display.viewer.layout.Layout` into a meshcat visualizer (offline or live).

The robot, its faint copies at the start and the final configuration, and the animation are
Pinocchio's :class:`pinocchio.visualize.MeshcatVisualizer` on the URDF's visual geometry; the
paths, traces, markers, grid and legend are meshcat geometry drawn here. Node names under
``/meshcat``::

    grid                      the ground grid (meshcat's own /Grid and /Axes are hidden)
    motions/<k>/path          the base's XY path, a flat ribbon
    motions/<k>/traces/<f>    the ground trace of frame f (a wheel), a thin line
    motions/<k>/robot         the animated robot (visuals under .../robot/visuals)
    motions/<k>/start|final   its faint copies
    starts/<i>, goals/<i>     the start discs, the goal markers
    obstacles/<i>/solid|edges the obstacles: a cylinder or a prism, and its outline
    legend                    a tile on the ground with the legend as a texture
"""

from __future__ import annotations

import io
import math

import numpy as np

from ._meshcat import meshcat_modules
from .layout import CAMERA_FOV, GOAL_COLOR, START_COLOR, Layout, MotionLayout
from .solids import draw_obstacles

__all__ = ["BACKGROUND_BOTTOM", "BACKGROUND_TOP", "GHOST_OPACITY", "RobotScene", "draw_scene"]

BACKGROUND_TOP = (0.96, 0.96, 0.96)
BACKGROUND_BOTTOM = (0.80, 0.81, 0.83)
"""Background gradient (RGB in [0, 1]): neutral greys, so that colours read as they are."""

GHOST_OPACITY = 0.3
"""Opacity of the faint copies of the robot at the start and final configurations."""

GRID_COLOR = (0.55, 0.56, 0.60)
SEGMENT_COLOR = (0.45, 0.45, 0.45)


def _hex(rgb) -> int:
    r, g, b = (round(255 * min(max(float(v), 0.0), 1.0)) for v in rgb[:3])
    return (r << 16) | (g << 8) | b


def _pose(p, yaw: float = 0.0, roll_x: float = 0.0) -> np.ndarray:
    """A 4x4 transform: translation p, rotation Rz(yaw) Rx(roll_x)."""
    cz, sz, cx, sx = math.cos(yaw), math.sin(yaw), math.cos(roll_x), math.sin(roll_x)
    T = np.eye(4)
    T[:3, :3] = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ \
        np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    T[:3, 3] = p
    return T


def _ribbon(points: np.ndarray, width: float, z: float):
    """A flat strip of ``width`` along a ground polyline: (vertices (2n, 3), faces (2n-2, 3))."""
    xy = np.asarray(points, dtype=float)[:, :2]
    keep = np.r_[True, np.linalg.norm(np.diff(xy, axis=0), axis=1) > 1e-9]
    xy = xy[keep]
    if len(xy) < 2:
        return None
    tangent = np.gradient(xy, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-300)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) * (width / 2)
    n = len(xy)
    left, right = xy + normal, xy - normal
    vertices = np.column_stack([np.vstack([left, right]), np.full(2 * n, z)])
    i = np.arange(n - 1)
    faces = np.vstack([np.column_stack([i, n + i, i + 1]),
                       np.column_stack([i + 1, n + i, n + i + 1])])
    return vertices, faces


def _resample(traj, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Times 0, 1/fps, ..., T [s] (from t[0]) and c interpolated there: ((K,), (K, nv)).

    Named coordinates are abelian (unwrapped angles, lengths): linear interpolation in c is
    the right one.
    """
    t = np.asarray(traj.t, dtype=float) - float(traj.t[0])
    duration = float(t[-1])
    times = np.arange(math.floor(duration * fps + 1e-9) + 1) / fps  # exactly k / fps
    if duration - times[-1] > 1e-9:
        times = np.append(times, duration)
    c = np.column_stack([np.interp(times, t, traj.c[:, j]) for j in range(traj.c.shape[1])])
    return times, c


class RobotScene:
    """A robot's visual geometry in a meshcat visualizer, posed from named coordinates c.

    Attributes:
        robot: the robot model.
        viz: Pinocchio's ``MeshcatVisualizer`` on ``robot.geometry("visual")``.
        node: the robot's node under ``/meshcat``.
    """

    def __init__(self, vis, robot, node: str, color=None, opacity: float = 1.0):
        """Load the geometry under ``node``: the URDF's colours, or ``color`` (RGB) for all.

        ``opacity`` < 1 draws it translucent (a faint copy).
        """
        mc = meshcat_modules()
        self.robot, self.node = robot, node
        geom = robot.geometry("visual")
        if color is None and opacity < 1.0:
            geom = geom.copy()  # the robot's own model stays as the URDF says
            for obj in geom.geometryObjects:
                obj.meshColor = np.r_[obj.meshColor[:3], opacity]
        self.viz = mc.MeshcatVisualizer(robot.model, None, geom)
        self.viz.initViewer(viewer=vis)
        tint = None if color is None else [*map(float, color[:3]), float(opacity)]
        self.viz.loadViewerModel(rootNodeName=node, visual_color=tint)

    def display(self, c: np.ndarray) -> None:
        """Pose the robot at named coordinates c (nv,) [m, rad]."""
        self.viz.display(self.robot.q_from_coordinates(np.asarray(c, dtype=float)))

    def record(self, anim, vis, traj, fps: float) -> None:
        """Add the motion to ``anim``: keyframe k at t_k = k / fps [s], the last at T."""
        live = self.viz.viewer
        try:
            for tk, ck in zip(*_resample(traj, fps), strict=True):
                # Pinocchio places each geometry through viz.viewer[name].set_transform:
                # pointed at an animation frame, that becomes keyframes.
                self.viz.viewer = anim.at_frame(vis, float(tk * fps))
                self.display(ck)
        finally:
            self.viz.viewer = live


def _legend_png(lay: Layout, px_per_row: int = 64) -> bytes:
    """The legend as a PNG of the tile's aspect: one row per entry, swatch then text."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    w, h = lay.legend_size
    rows = len(lay.legend)
    height_px = px_per_row * (rows + 0.6)
    dpi = 100
    fig = Figure(figsize=(height_px * w / h / dpi, height_px / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, w / h * (rows + 0.6))
    ax.set_ylim(rows + 0.3, -0.3)
    ax.axis("off")
    fig.patch.set_facecolor("white")
    font = 0.42 * px_per_row * 72 / dpi
    for i, e in enumerate(lay.legend):
        y = i + 0.5
        if e.kind == "path":
            ax.plot([0.3, 1.5], [y, y], color=e.color, lw=0.16 * px_per_row * 72 / dpi,
                    solid_capstyle="butt")
        else:
            marker = {"start": "o", "obstacle": "s"}.get(e.kind, "*")
            ax.plot([0.9], [y], marker, color=e.color, ms=0.45 * px_per_row * 72 / dpi)
        ax.text(1.9, y, e.text, va="center", ha="left", fontsize=font, color="black")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, facecolor="white")
    return buf.getvalue()


def _draw_motion(vis, mc, lay: Layout, k: int, part: MotionLayout, tinted: bool) -> RobotScene:
    g = mc.geometry
    node = f"motions/{k}"
    color = part.color
    if part.path is not None:
        strip = _ribbon(part.path, lay.path_width, 2 * lay.lift)
        if strip is not None:
            vis[f"{node}/path"].set_object(g.TriangularMeshGeometry(*strip),
                                           g.MeshBasicMaterial(color=_hex(color)))
    for name, trace in part.traces.items():
        pts = np.column_stack([trace[:, :2], np.full(len(trace), lay.lift)])
        vis[f"{node}/traces/{name}"].set_object(
            g.Line(g.PointsGeometry(pts.T), g.LineBasicMaterial(color=_hex(color))))
    tint = color if tinted else None
    for which, c in (("start", part.c_start), ("final", part.c_final)):
        RobotScene(vis, part.motion.robot, f"{node}/{which}", tint, GHOST_OPACITY).display(c)
    robot = RobotScene(vis, part.motion.robot, f"{node}/robot", tint)
    robot.display(part.c_start)
    return robot


def _draw_markers(vis, mc, lay: Layout) -> None:
    g = mc.geometry
    L = lay.scale
    disc = 0.025 * L
    flat = _pose([0, 0, 0], roll_x=math.pi / 2)  # meshcat's cylinder axis is y: turn it to z
    for i, s in enumerate(lay.starts):
        vis[f"starts/{i}"].set_object(g.Cylinder(3 * lay.lift, disc),
                                      g.MeshBasicMaterial(color=_hex(START_COLOR)))
        vis[f"starts/{i}"].set_transform(_pose([s[0], s[1], 2.5 * lay.lift]) @ flat)
    red = g.MeshBasicMaterial(color=_hex(GOAL_COLOR))
    for i, goal in enumerate(lay.goals):
        p = goal.position
        node = f"goals/{i}"
        if goal.kind == "base_pose":
            vis[f"{node}/disc"].set_object(g.Cylinder(3 * lay.lift, disc), red)
            vis[f"{node}/disc"].set_transform(_pose([p[0], p[1], 3.5 * lay.lift]) @ flat)
            length, width = 0.14 * L, 0.012 * L
            head = 0.045 * L
            verts = np.array([[0, -width / 2, 0], [length - head, -width / 2, 0],
                              [length - head, width / 2, 0], [0, width / 2, 0],
                              [length - head, -head / 1.6, 0], [length, 0, 0],
                              [length - head, head / 1.6, 0]])
            faces = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
            vis[f"{node}/arrow"].set_object(g.TriangularMeshGeometry(verts, faces), red)
            top = lay.pin_height
            vis[f"{node}/arrow"].set_transform(_pose([p[0], p[1], top], yaw=goal.value[2]))
            vis[f"{node}/head"].set_object(g.Sphere(0.018 * L), red)
            vis[f"{node}/head"].set_transform(_pose([p[0], p[1], top]))
            pole = np.array([[p[0], p[1], 0.0], [p[0], p[1], top]])
            vis[f"{node}/pole"].set_object(g.Line(g.PointsGeometry(pole.T),
                                                  g.LineBasicMaterial(color=_hex(GOAL_COLOR))))
            for j, s in enumerate(lay.starts):  # the straight segment, as in the figures
                seg = np.array([[s[0], s[1], lay.lift], [p[0], p[1], lay.lift]])
                vis[f"{node}/segment/{j}"].set_object(g.Line(
                    g.PointsGeometry(seg.T), g.LineBasicMaterial(color=_hex(SEGMENT_COLOR))))
        else:
            vis[f"{node}/point"].set_object(g.Sphere(0.02 * L), red)
            vis[f"{node}/point"].set_transform(_pose(p))
            drop = np.array([p, [p[0], p[1], 0.0]])
            vis[f"{node}/drop"].set_object(g.Line(g.PointsGeometry(drop.T),
                                                  g.LineBasicMaterial(color=_hex(GOAL_COLOR))))
            vis[f"{node}/disc"].set_object(g.Cylinder(3 * lay.lift, 0.6 * disc), red)
            vis[f"{node}/disc"].set_transform(_pose([p[0], p[1], 2.5 * lay.lift]) @ flat)


def draw_scene(vis, lay: Layout, fps: float = 30.0, play: bool = True) -> list[RobotScene]:
    """Draw the layout: background, grid, obstacles, paths, traces, ghosts, markers, legend,
    camera, robots.

    The robots stand at their start configurations, and one animation (every robot, one
    keyframe per 1/fps s) plays once when a page opens.

    Args:
        vis: a ``meshcat.Visualizer`` (offline or live).
        lay: the :class:`~dcji_pin.display.viewer.layout.Layout`.
        fps: keyframes per second [1/s].
        play: start the animation on load.

    Returns:
        The animated robots, one :class:`RobotScene` per motion.

    Raises:
        ValueError: fps not positive.
        ViewerError: meshcat is missing or broken.
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    mc = meshcat_modules()
    g = mc.geometry
    vis["/Background"].set_property("top_color", list(BACKGROUND_TOP))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM))
    vis["/Grid"].set_property("visible", False)  # drawn here, at the scene's scale
    vis["/Axes"].set_property("visible", False)
    # meshcat 0.3.2 orbits the origin only: shift the world so that the target is there
    target = np.asarray(lay.camera.target, dtype=float)
    vis.set_transform(_pose(-target))
    d = np.asarray(lay.camera.position, dtype=float) - target
    # the camera lives in meshcat's y-up "rotated" frame: (x, y, z)_world -> (x, z, -y)
    camera = vis["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [float(d[0]), float(d[2]), float(-d[1])])
    camera.set_property("fov", CAMERA_FOV)

    grid = lay.grid_lines.reshape(-1, 3)
    vis["grid"].set_object(g.LineSegments(g.PointsGeometry(grid.T),
                                          g.LineBasicMaterial(color=_hex(GRID_COLOR))))
    draw_obstacles(vis, g, lay.obstacles, lay.obstacle_height)
    tinted = len(lay.motions) > 1
    robots = [_draw_motion(vis, mc, lay, k, part, tinted) for k, part in enumerate(lay.motions)]
    _draw_markers(vis, mc, lay)

    w, h = lay.legend_size
    texture = g.ImageTexture(image=g.PngImage(_legend_png(lay)))
    vis["legend"].set_object(g.Box([w, h, lay.lift]),
                             g.MeshBasicMaterial(map=texture, color=0xFFFFFF))
    vis["legend"].set_transform(_pose(lay.legend_centre, yaw=lay.legend_yaw))

    anim = mc.animation.Animation(default_framerate=fps)
    for robot, part in zip(robots, lay.motions, strict=True):
        robot.record(anim, vis, part.motion.trajectory, fps)
    vis.set_animation(anim, play=play, repetitions=1)
    return robots
