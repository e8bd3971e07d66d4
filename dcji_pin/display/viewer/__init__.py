"""Meshcat views of planned motions: the robot, its path, its start and its goal, in 3-D.

One scene, two ways to look at it:

* :func:`scene_html` / :func:`animation_html` return a self-contained HTML page (no server,
  no network: open it from disk);
* :func:`serve_scene` / :func:`serve` start a live meshcat server bound to 127.0.0.1 only
  and return a :class:`LiveViewer` (its URL; ``close()`` stops the server).

The scene (:func:`layout`, drawn by :func:`draw_scene`): each motion's base path as a ribbon
on the ground and its wheels' traces as thin lines, faint copies of the robot at the start and
the final configuration, the goal (a disc with a heading arrow for a base pose, a point for a
frame position), the obstacles (cylinders and prisms on the ground), a ground grid at the
scene's scale, a legend tile, and a camera that frames it all from above at an angle. Several
motions share one scene, each in its own colour.

Modules: :mod:`~dcji_pin.display.viewer.layout` (the scene as numbers), :mod:`~dcji_pin.display.viewer.camera`
(the view), :mod:`~dcji_pin.display.viewer.scene`
(drawing it with meshcat and Pinocchio's ``MeshcatVisualizer``), :mod:`~dcji_pin.display.viewer.html`
(the offline page), :mod:`~dcji_pin.display.viewer.live` (the live server),
:mod:`~dcji_pin.display.viewer.solids` (the obstacles' solids, and reading them from results.json).
"""

from ...errors import ResultError, ViewerError
from .html import CommandRecorder, animation_html, page, record_scene, scene_html
from .layout import (
    ASPECT,
    CAMERA_FOV,
    GOAL_COLOR,
    PALETTE,
    START_COLOR,
    Camera,
    Goal,
    Layout,
    LegendEntry,
    Motion,
    MotionLayout,
    constrained_frames,
    layout,
    nice_step,
)
from .live import LOOPBACK, SERVER_TIMEOUT, LiveViewer, serve, serve_scene
from .scene import GHOST_OPACITY, RobotScene, draw_scene
from .solids import OBSTACLE_COLOR, OBSTACLE_OPACITY, prism, read_obstacles

__all__ = [
    "ASPECT",
    "CAMERA_FOV",
    "GHOST_OPACITY",
    "GOAL_COLOR",
    "LOOPBACK",
    "OBSTACLE_COLOR",
    "OBSTACLE_OPACITY",
    "PALETTE",
    "SERVER_TIMEOUT",
    "START_COLOR",
    "Camera",
    "CommandRecorder",
    "Goal",
    "Layout",
    "LegendEntry",
    "LiveViewer",
    "Motion",
    "MotionLayout",
    "ResultError",
    "RobotScene",
    "ViewerError",
    "animation_html",
    "constrained_frames",
    "draw_scene",
    "layout",
    "nice_step",
    "page",
    "prism",
    "read_obstacles",
    "record_scene",
    "scene_html",
    "serve",
    "serve_scene",
]
