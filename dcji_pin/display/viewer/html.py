"""A self-contained HTML page of a scene: meshcat's viewer script and the commands inlined.

meshcat 0.3.2's own ``Visualizer.static_html()`` asks a running server for the page. Here
the commands are recorded in this process instead (:class:`CommandRecorder`, a window that
keeps every command in the order sent) and written the way that server writes its page:
``main.min.js`` inlined, then each command as a base64 ``data:`` URL fed to
``viewer.handle_command_bytearray``, in the order sent, as a live browser receives them.
The page needs no server and no network.
"""

from __future__ import annotations

import base64
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ._meshcat import meshcat_modules
from .layout import Camera, Goal, Layout, Motion, layout
from .scene import draw_scene

if TYPE_CHECKING:
    from ...motion.trajectory import Trajectory
    from ...robot.model import RobotModel

__all__ = ["CommandRecorder", "animation_html", "page", "record_scene", "scene_html"]


class CommandRecorder:
    """A meshcat window (``meshcat.Visualizer(window=...)``) that records the commands sent.

    Attributes:
        commands: each command, msgpack-packed as meshcat sends it, in order.
    """

    def __init__(self):
        self._umsgpack = meshcat_modules().umsgpack
        self.commands: list[bytes] = []
        self.web_url = None

    def send(self, command) -> None:
        """Record one meshcat command (anything with ``lower()``)."""
        self.commands.append(self._umsgpack.packb(command.lower()))


def page(commands: Sequence[bytes], title: str = "dcji-pin") -> str:
    """The HTML page that runs the packed meshcat ``commands`` in order."""
    script = meshcat_modules().viewer_js.read_text(encoding="utf-8")
    # each command as meshcat's own page feeds it (a data: URL), chained: one after another,
    # in the order sent (the animation, last, finds its objects)
    feed = "".join(
        "chain = chain.then(() => fetch(\"data:application/octet-binary;base64,"
        f'{base64.b64encode(c).decode()}"))'
        ".then(r => r.arrayBuffer())"
        ".then(b => viewer.handle_command_bytearray(new Uint8Array(b)));\n"
        for c in commands)
    title = title.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return ("<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>" + title
            + "</title>\n<style>body {margin: 0;} #meshcat-pane {width: 100vw; "
            "height: 100vh; overflow: hidden;}</style></head>\n<body>\n"
            '<div id="meshcat-pane"></div>\n<script>\n' + script + "\n</script>\n<script>\n"
            'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
            "var chain = Promise.resolve();\n" + feed +
            "</script>\n</body>\n</html>\n")


def record_scene(lay: Layout, fps: float = 30.0) -> list[bytes]:
    """The packed meshcat commands that draw ``lay`` (:func:`~dcji_pin.display.viewer.scene.draw_scene`)."""
    mc = meshcat_modules()
    recorder = CommandRecorder()
    draw_scene(mc.meshcat.Visualizer(window=recorder), lay, fps)
    return recorder.commands


def scene_html(motions: Sequence[Motion], fps: float = 30.0, camera: Camera | None = None,
               title: str = "dcji-pin") -> str:
    """A self-contained HTML page showing one or several motions (see :func:`layout`).

    Each motion's base path lies on the ground as a ribbon in its colour and its wheels'
    traces as thin lines; faint copies of the robot stand at the start and the final
    configuration; the goal is marked; a legend tile names the motions; the robots play the
    motion once on load (meshcat's "Animations" panel replays and scrubs it).

    Raises:
        ValueError: no motion, or fps not positive.
        ViewerError: meshcat is missing or broken.
    """
    return page(record_scene(layout(motions, camera), fps), title)


def animation_html(robot: RobotModel, traj: Trajectory, fps: float = 30.0,
                   camera: Camera | None = None, goal: Goal | None = None,
                   traced_frames: Sequence[str] = (), label: str = "",
                   obstacles: Sequence = ()) -> str:
    """A self-contained HTML page of one robot's motion (:func:`scene_html` of one motion).

    Args:
        robot: the robot model (its URDF's visual geometry and materials are drawn).
        traj: the motion, c: (N, nv) in the robot's coordinates.
        fps: keyframes per second [1/s].
        camera: the view; default frames the whole motion from above at an angle.
        goal: the goal marker, or None.
        traced_frames: frames whose ground traces are drawn (the wheels).
        label: the legend's text for the path.
        obstacles: ``Circle`` / ``Polygon`` obstacles drawn on the ground.

    Raises:
        ValueError: fps not positive, or the trajectory does not fit the robot.
        ViewerError: meshcat is missing or broken.
    """
    motion = Motion(robot, traj, label, goal, tuple(traced_frames), obstacles=tuple(obstacles))
    return scene_html([motion], fps, camera, f"dcji-pin: {robot.model.name}")
