"""The robot in the ground plane: the sketch that the XY figures draw of it at one configuration.

The robot is drawn generically from its Pinocchio kinematics at q = ``robot.q_from_coordinates(c)``,
projected onto the ground plane XY:

* a joint with three or more child joints (the trident snake's body) is drawn as the polygon
  through their origins, filled; one or two child joints are joined to it by segments;
* each joint is joined by a segment to the body frames of its links that lie away from it
  and from its child joints (the trident snake's links end at their wheels);
* each constrained frame is drawn as a short bar along its rolling direction, when a
  :class:`~dcji_pin.robot.system.System` is given: a ``no_slip`` frame across its no-slip axis
  (an axle frame too), a ``rolling`` wheel across its spin axis, both in the ground plane;
  given a robot only, the frames whose name contains "wheel" are drawn, along their local
  x axis — or, when that axis is near vertical (a spinning wheel's link frame), across
  their local y axis. The bar is the wheel's diameter (its visual cylinder or sphere at the
  frame) or :data:`DEFAULT_WHEEL_LENGTH`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from matplotlib.axes import Axes
from matplotlib.patches import Polygon

from ..errors import DcjiError
from ..robot.model import RobotModel

__all__ = ["DEFAULT_WHEEL_LENGTH", "ROBOT_GID", "RobotSketch", "bar_specs", "constrained_frames",
           "draw_robot", "robot_sketch", "wheel_length"]

ROBOT_GID = "robot"
"""Prefix of the ``gid`` of every artist that draws the robot (``robot-body``, ``robot-link``,
``robot-wheel``), so that a caller can find them in ``ax.lines`` / ``ax.patches``."""

LINK_COLOR = "0.2"
WHEEL_COLOR = "black"
DEFAULT_WHEEL_LENGTH = 0.04
"""Wheel bar length [m] when the wheel's visual geometry gives no radius."""

EPS_XY = 1e-3
"""[m]: points closer than this in XY are the same point of the sketch."""


class RobotSketch:
    """What :func:`~dcji_pin.display.plots.plot_xy` draws of a robot at one configuration, in the
    ground plane.

    Attributes:
        polygons: closed polygons through ≥ 3 sibling joints' origins, each (k, 2) [m].
        segments: link segments, each (2, 2) [m] (start, end).
        wheels: wheel bars, each (2, 2) [m] (one end, other end).
    """

    def __init__(self, polygons: list[np.ndarray], segments: list[np.ndarray],
                 wheels: list[np.ndarray]):
        self.polygons = polygons
        self.segments = segments
        self.wheels = wheels


def constrained_frames(system) -> list[tuple[str, np.ndarray]]:
    """The frames a system's wheel constraints act on, each with its rolling direction.

    Returns:
        [(frame name, axis (3,))]: the sketch's bar runs along (R axis) × ẑ in the ground
        plane, R the frame's rotation — axis = the no-slip axis of a ``no_slip`` frame, the
        spin axis (in the joint frame) of a ``rolling`` wheel. Rows from Python have none.
    """
    robot = system.robot
    out: list[tuple[str, np.ndarray]] = []
    for spec in system.constraints.specs:
        if spec.type == "no_slip":
            axis = np.eye(3)["xyz".index(spec.axis)]
            out.append((spec.frame, axis))
        elif spec.type == "rolling":
            joint = robot.model.joints[robot.joint_id(spec.joint)]
            axis = _joint_axis(joint)
            if axis is not None:
                out.append((spec.joint, axis))
    return out


def _joint_axis(joint) -> np.ndarray | None:
    """The axis (3,) of a revolute joint in its own frame (None if not revolute)."""
    kind = joint.shortname()
    for suffix, axis in (("X", 0), ("Y", 1), ("Z", 2)):
        if kind in (f"JointModelR{suffix}", f"JointModelRUB{suffix}"):
            return np.eye(3)[axis]
    if "Unaligned" in kind and "Revolute" in kind:
        return np.asarray(joint.axis, dtype=float).copy()
    return None


def bar_specs(robot: RobotModel, wheel_frames, system) -> list[tuple[int, np.ndarray | None]]:
    """The wheel bars of the sketch as [(frame id, axis (3,) or None)]: the frames named in
    ``wheel_frames`` (no axis: the name rule), else a system's constrained frames with their
    rolling axes, else the robot's frames whose name contains "wheel"."""
    if wheel_frames is not None:
        return [(robot.frame_id(n), None) for n in wheel_frames]
    if system is not None:
        return [(robot.frame_id(n), axis) for n, axis in constrained_frames(system)]
    return [(i, None) for i, f in enumerate(robot.model.frames) if "wheel" in f.name.lower()]


def wheel_length(robot: RobotModel, frame_id: int) -> float:
    """Twice the radius of the first cylinder or sphere hung on the frame's link, else default."""
    frame = robot.model.frames[frame_id]
    try:
        geom_model = robot.geometry("visual")
    except (DcjiError, RuntimeError, ValueError, OSError):  # no usable geometry: default bar
        return DEFAULT_WHEEL_LENGTH
    for obj in geom_model.geometryObjects:
        if obj.parentJoint != frame.parentJoint:
            continue
        # The geometry must sit at the wheel frame (within a few mm) to be its tyre.
        frame_pos = frame.placement.translation
        if np.linalg.norm(obj.placement.translation - frame_pos) > 5e-3:
            continue
        radius = getattr(obj.geometry, "radius", None)
        if radius is not None and radius > 0:
            return 2.0 * float(radius)
    return DEFAULT_WHEEL_LENGTH


def _virtual_base_joints(robot: RobotModel) -> set[int]:
    """Ids of the joints that carry only the base's x and/or y coordinates."""
    by_joint: dict[str, set[str]] = {}
    for coord in robot.coordinates:
        by_joint.setdefault(coord.joint, set()).add(coord.name)
    return {robot.model.getJointId(name) for name, coords in by_joint.items()
            if coords and coords <= {"x", "y"}}


def robot_sketch(robot, c: np.ndarray,
                 wheel_frames: Sequence[str] | None = None, *, _bars=None,
                 _lengths=None) -> RobotSketch:
    """The ground-plane sketch of the robot at named coordinates c (nv,).

    Args:
        robot: the robot model, or a :class:`~dcji_pin.robot.system.System` (then its
            constrained frames are drawn: see the module docstring).
        c: named coordinates (nv,) [m, rad].
        wheel_frames: frame names drawn as wheels; default: the system's constrained
            frames, or, for a robot, every frame whose name contains "wheel" (frames at the
            same place are drawn once).

    Raises:
        FrameNotFound: a name of ``wheel_frames`` is not a frame of the model.
    """
    system = None if isinstance(robot, RobotModel) else robot
    robot = robot if system is None else system.robot
    bars = _bars if _bars is not None else bar_specs(robot, wheel_frames, system)
    lengths = _lengths if _lengths is not None else {
        fid: wheel_length(robot, fid) for fid, _ in bars}
    model, data = robot.model, robot.model.createData()
    q = robot.q_from_coordinates(np.asarray(c, dtype=float))
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    origin = [data.oMi[j].translation[:2].copy() for j in range(model.njoints)]  # (2,) each

    # The planar base's translation joints (x, y), when they are joints of their own, have no
    # physical extent: the sketch starts at the joint that carries θ.
    virtual = _virtual_base_joints(robot)
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        if j not in virtual:
            children[model.parents[j]].append(j)

    polygons, segments = [], []
    for j in range(1, model.njoints):
        if j in virtual:
            continue
        kids = children[j]
        if len(kids) >= 3:
            pts = np.array([origin[k] for k in kids])
            centre = pts.mean(axis=0)
            order = np.argsort(np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0]))
            polygons.append(pts[order])
        else:
            segments += [np.array([origin[j], origin[k]]) for k in kids
                         if np.linalg.norm(origin[k] - origin[j]) > EPS_XY]
        # links: body frames of this joint away from it and from its child joints
        anchors = [origin[j]] + [origin[k] for k in kids]
        ends: list[np.ndarray] = []
        for fid, frame in enumerate(model.frames):
            if frame.parentJoint != j or frame.type != pin.FrameType.BODY:
                continue
            p = data.oMf[fid].translation[:2]
            if min(np.linalg.norm(p - a) for a in anchors + ends) > EPS_XY:
                ends.append(p.copy())
                segments.append(np.array([origin[j], p]))

    wheels: list[np.ndarray] = []
    centres: list[np.ndarray] = []
    for fid, axis in bars:
        M = data.oMf[fid]
        p = M.translation[:2]
        if any(np.linalg.norm(p - o) <= EPS_XY for o in centres):
            continue
        if axis is not None:  # along (R axis) × ẑ: across the no-slip or spin axis
            a = M.rotation @ axis
            d = np.array([a[1], -a[0]])
            if np.linalg.norm(d) < 0.5:  # the axis is near vertical: no direction to draw
                continue
            d /= np.linalg.norm(d)
        else:
            x_xy, y_xy = M.rotation[:2, 0], M.rotation[:2, 1]
            if np.linalg.norm(x_xy) >= 0.5:
                d = x_xy / np.linalg.norm(x_xy)
            elif np.linalg.norm(y_xy) >= 0.5:
                d = np.array([-y_xy[1], y_xy[0]]) / np.linalg.norm(y_xy)
            else:  # a wheel frame lying flat: no rolling direction in the ground plane
                continue
        half = 0.5 * lengths[fid] * d
        centres.append(p.copy())
        wheels.append(np.array([p - half, p + half]))
    return RobotSketch(polygons, segments, wheels)


def draw_robot(ax: Axes, sketch: RobotSketch, color, alpha: float = 1.0) -> None:
    for poly in sketch.polygons:
        ax.add_patch(Polygon(poly, closed=True, facecolor=color, edgecolor=color,
                             alpha=0.35 * alpha, lw=1.2, zorder=3, gid=f"{ROBOT_GID}-body"))
    for seg in sketch.segments:
        ax.plot(seg[:, 0], seg[:, 1], color=LINK_COLOR, lw=1.6, alpha=alpha,
                solid_capstyle="round", zorder=4, gid=f"{ROBOT_GID}-link")
    for bar in sketch.wheels:
        ax.plot(bar[:, 0], bar[:, 1], color=WHEEL_COLOR, lw=3.5, alpha=alpha,
                solid_capstyle="butt", zorder=5, gid=f"{ROBOT_GID}-wheel")
