"""Meshcat visualisation of a :class:`~dcji_pin.trajectory.Trajectory` on the URDF's visuals.

Two ways to look at a motion, both drawing ``robot.geometry("visual")`` with Pinocchio's
:class:`pinocchio.visualize.MeshcatVisualizer` (primitives and meshes, in the URDF materials'
colours) and playing the motion as a meshcat animation (one keyframe per 1/fps s):

* :func:`animation_html` returns a self-contained HTML page: no server, no socket, no network;
* :func:`serve` starts a live meshcat server bound to 127.0.0.1 only and returns a
  :class:`LiveViewer` (its URL; ``close()`` stops the server subprocess).

What meshcat 0.3.2 does, and what is done here about it (read in its source):

* ``Visualizer.static_html()`` asks the *server* for the scene (a zmq round trip,
  ``get_scene``): on its own it needs a running server subprocess. The page is built here
  in-process instead, by :class:`OfflineWindow`, which keeps the commands exactly as the
  server's scene tree does and writes the same page as the server: the viewer's
  ``main.min.js`` inlined, then each command as a base64 ``data:`` URL fed to
  ``viewer.handle_command_bytearray``. The animation is one more command
  (``set_animation``), written last; the page then plays it once on load.
* The server binds its zmq socket to 127.0.0.1, but its tornado HTTP server calls
  ``app.listen(port)`` with no address, i.e. on *all* interfaces (0.0.0.0 and ::), although
  the URL it prints says 127.0.0.1. :func:`serve` therefore starts meshcat's bridge through
  its own small launcher (:func:`_run_loopback_server`) that binds the HTTP server to
  127.0.0.1 as well.
* Its orbit controls always turn about the scene origin (0.3.2 has no command that moves the
  orbit target; translating ``/Cameras/default`` moves the eye only). To frame a motion,
  the scene's contents (robot, grid, axes) are translated by -target, so that the point
  looked at is the scene origin (see :class:`Camera`).
"""

from __future__ import annotations

import atexit
import base64
import math
import os
import queue
import subprocess
import sys
import tempfile
import threading
import time
import warnings
import webbrowser
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pinocchio as pin

from .errors import ResultError, ViewerError
from .model import RobotModel
from .trajectory import Trajectory

__all__ = [
    "LOOPBACK",
    "Camera",
    "LiveViewer",
    "OfflineWindow",
    "ResultError",
    "RobotScene",
    "ViewerError",
    "animation_html",
    "load_robot_scene",
    "offline_visualizer",
    "serve",
    "setup_scene",
]

LOOPBACK = "127.0.0.1"
"""The only address the live server listens on."""

BACKGROUND_TOP = (0.96, 0.96, 0.96)
BACKGROUND_BOTTOM = (0.69, 0.70, 0.73)
"""Background gradient (RGB in [0, 1]; meshcat 0.3.2's viewer scales by 255): neutral greys,
so that the URDF's colours read as they are (meshcat's default sky blue to midnight blue
swallows a blue body)."""

CAMERA_FOV = 75.0
"""Vertical field of view of meshcat's default camera [deg]."""

SERVER_TIMEOUT = 20.0
"""Seconds to wait for the server subprocess to start, and for it to answer a command."""

ROBOT_NODE = "robot"
"""The robot's node under ``/meshcat`` (visuals under ``/meshcat/robot/visuals``)."""

# import name -> pip distribution, for the install hints
_PIP_NAMES = {"meshcat": "meshcat", "zmq": "pyzmq", "umsgpack": "u-msgpack-python",
              "tornado": "tornado", "IPython": "ipython", "PIL": "Pillow"}


# ----------------------------------------------------------------------------- errors
def _meshcat() -> SimpleNamespace:
    """Import meshcat's modules and Pinocchio's MeshcatVisualizer, or raise ViewerError."""
    try:
        with warnings.catch_warnings():
            # meshcat 0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop: not ours to fix
            warnings.filterwarnings("ignore", message=r"zmq\.eventloop\.ioloop is deprecated",
                                    category=DeprecationWarning)
            import meshcat
        import meshcat.animation
        import meshcat.geometry
        import umsgpack
        import zmq
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:
        missing = (exc.name or "meshcat").split(".")[0]
        if missing == "meshcat":
            hint = "install it with: pip install meshcat"
        else:
            hint = (f"meshcat needs it: pip install {_PIP_NAMES.get(missing, missing)} "
                    f"(or reinstall meshcat: pip install --force-reinstall meshcat)")
        raise ViewerError(missing, hint) from exc
    except Exception as exc:  # a broken install fails in many ways: say so, with the cause
        raise ViewerError("meshcat", "reinstall it: pip install --force-reinstall meshcat",
                          f"meshcat cannot be imported ({type(exc).__name__}: {exc})") from exc
    viewer_js = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    if not viewer_js.is_file():
        raise ViewerError("meshcat", "reinstall it: pip install --force-reinstall meshcat",
                          f"meshcat's viewer script {viewer_js} is missing")
    return SimpleNamespace(meshcat=meshcat, animation=meshcat.animation,
                           geometry=meshcat.geometry, umsgpack=umsgpack, zmq=zmq,
                           MeshcatVisualizer=MeshcatVisualizer, viewer_js=viewer_js)


# ----------------------------------------------------------------------------- offline scene
def _split(path: str) -> tuple[str, ...]:
    return tuple(p for p in path.split("/") if p)


class OfflineWindow:
    """A meshcat window that keeps the scene in this process and writes it as one HTML page.

    It stands in for ``meshcat.visualizer.ViewerWindow`` (``meshcat.Visualizer(window=...)``):
    ``send`` applies a command the way the meshcat server's scene tree does (the last
    ``set_object`` / ``set_transform`` of a path wins, ``set_property`` accumulates until the
    next ``set_object``, ``delete`` drops a subtree), and ``get_scene`` returns the page that
    the server's ``get_scene`` would, with the animation last. No socket is opened.
    """

    def __init__(self, title: str = "dcji-pin"):
        self._mc = _meshcat()
        self.title = title
        self.web_url = None
        # path -> {"object": bytes | None, "properties": [bytes], "transform": bytes | None}
        self._nodes: dict[tuple[str, ...], dict[str, Any]] = {}
        self._animation: bytes | None = None

    def _node(self, path: tuple[str, ...]) -> dict[str, Any]:
        return self._nodes.setdefault(path, {"object": None, "properties": [],
                                             "transform": None})

    def send(self, command) -> None:
        """Apply one meshcat command (anything with ``lower()`` → {"type", "path", ...})."""
        data = command.lower()
        kind, path = data["type"], _split(data.get("path", ""))
        packed = self._mc.umsgpack.packb(data)
        if kind == "set_animation":
            self._animation = packed
        elif kind == "set_object":
            node = self._node(path)
            node["object"], node["properties"] = packed, []
        elif kind == "set_transform":
            self._node(path)["transform"] = packed
        elif kind == "set_property":
            self._node(path)["properties"].append(packed)
        elif kind == "delete":  # a subtree; the empty path clears the scene, as the server does
            for p in [p for p in self._nodes if p[:len(path)] == path]:
                del self._nodes[p]
            if not path:
                self._animation = None
        else:
            raise ViewerError("meshcat server", "use serve() for live-only commands",
                              f"the offline scene cannot run '{kind}'")

    def commands(self) -> list[bytes]:
        """The packed commands of the scene, in the order the page runs them."""
        out: list[bytes] = []
        for node in self._nodes.values():
            if node["object"] is not None:
                out.append(node["object"])
            out += node["properties"]
            if node["transform"] is not None:
                out.append(node["transform"])
        if self._animation is not None:
            out.append(self._animation)
        return out

    def get_scene(self) -> str:
        """The self-contained HTML page of the scene (meshcat's viewer script inlined)."""
        script = self._mc.viewer_js.read_text(encoding="utf-8")
        feed = "".join(
            f'fetch("data:application/octet-binary;base64,{base64.b64encode(c).decode()}")'
            ".then(r => r.arrayBuffer())"
            ".then(b => viewer.handle_command_bytearray(new Uint8Array(b)));\n"
            for c in self.commands()
        )
        title = (self.title.replace("&", "&amp;").replace("<", "&lt;")
                 .replace(">", "&gt;"))
        return (
            "<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>" + title
            + "</title>\n<style>body {margin: 0;} #meshcat-pane {width: 100vw; "
            "height: 100vh; overflow: hidden;}</style></head>\n<body>\n"
            '<div id="meshcat-pane"></div>\n<script>\n' + script + "\n</script>\n<script>\n"
            'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
            + feed + "</script>\n</body>\n</html>\n"
        )

    def get_image(self):
        """Not available offline (there is no browser to render)."""
        raise ViewerError("meshcat server", "use serve() and a browser to capture images",
                          "an offline scene has no renderer")

    def open(self):
        """Nothing to open: write :meth:`get_scene` to a file and open that."""
        raise ViewerError("meshcat server", "write animation_html() to a file and open it",
                          "an offline scene has no URL")


def offline_visualizer(title: str = "dcji-pin"):
    """A ``meshcat.Visualizer`` on an :class:`OfflineWindow`; ``.static_html()`` gives the page.

    Raises:
        ViewerError: meshcat is missing or broken.
    """
    mc = _meshcat()
    return mc.meshcat.Visualizer(window=OfflineWindow(title))


# ----------------------------------------------------------------------------- camera
@dataclass(frozen=True)
class Camera:
    """Where the viewer looks from, in the world frame.

    Attributes:
        target: the point looked at (and orbited about) [m], (3,).
        position: the eye [m], (3,).

    meshcat 0.3.2 always orbits the scene origin, so :func:`setup_scene` shows the world
    translated by -target: the grid and axes move with the robot, and what is seen is the
    world as it is, centred on ``target``.
    """

    target: tuple[float, float, float]
    position: tuple[float, float, float]

    @classmethod
    def framing(cls, points: np.ndarray, elevation: float = 50.0, azimuth: float = -60.0,
                margin: float = 0.08) -> Camera:
        """A camera that sees every point, looking at their bounding box's centre.

        Args:
            points: world points to keep in view [m], (K, 3) (or (K, 2): z = 0).
            elevation: the eye's elevation above the ground plane [deg].
            azimuth: the eye's direction about z, from +x [deg].
            margin: added to the bounding radius [m].
        """
        pts = np.asarray(points, dtype=float).reshape(-1, np.shape(points)[-1])
        if pts.shape[1] == 2:
            pts = np.column_stack([pts, np.zeros(len(pts))])
        if pts.size == 0 or not np.all(np.isfinite(pts)):
            raise ValueError("Camera.framing needs finite points, (K, 3) with K >= 1")
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius = float(np.max(np.linalg.norm(pts - centre, axis=1))) + margin
        distance = 1.1 * max(radius, 0.15) / math.sin(math.radians(CAMERA_FOV / 2))
        el, az = math.radians(elevation), math.radians(azimuth)
        eye = centre + distance * np.array([math.cos(el) * math.cos(az),
                                            math.cos(el) * math.sin(az), math.sin(el)])
        return cls(tuple(float(v) for v in centre), tuple(float(v) for v in eye))

    @classmethod
    def for_motion(cls, robot: RobotModel, traj: Trajectory, samples: int = 40) -> Camera:
        """:meth:`framing` of every frame origin of the robot over the motion."""
        return cls.framing(_motion_points(robot, traj, samples))


def _motion_points(robot: RobotModel, traj: Trajectory, samples: int) -> np.ndarray:
    """Frame origins of the robot at ``samples`` instants of the motion, (samples·nframes, 3)."""
    model, data = robot.model, robot.model.createData()
    idx = np.unique(np.linspace(0, len(traj.t) - 1, max(samples, 2)).round().astype(int))
    pts = []
    for i in idx:
        pin.framesForwardKinematics(model, data, robot.q_from_coordinates(traj.c[i]))
        pts += [f.translation.copy() for f in data.oMf]
    return np.array(pts)


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def setup_scene(vis, camera: Camera | None = None) -> None:
    """Neutral background and, when given, the camera (scene shifted by -target, eye placed).

    Args:
        vis: a ``meshcat.Visualizer`` (offline or live).
        camera: the view; ``None`` keeps meshcat's default camera.
    """
    vis["/Background"].set_property("top_color", list(BACKGROUND_TOP))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM))
    if camera is None:
        return
    shift = _translation(-np.asarray(camera.target, dtype=float))
    vis.set_transform(shift)  # /meshcat: everything this module draws
    vis["/Grid"].set_transform(shift)
    vis["/Axes"].set_transform(shift)
    d = np.asarray(camera.position, dtype=float) - np.asarray(camera.target, dtype=float)
    # the camera lives in meshcat's y-up "rotated" frame: (x, y, z)_world -> (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(d[0]), float(d[2]), float(-d[1])])


# ----------------------------------------------------------------------------- robot + motion
def _check_trajectory(robot: RobotModel, traj: Trajectory) -> None:
    if traj.c.ndim != 2 or traj.c.shape[1] != robot.nv:
        raise ValueError(f"the trajectory has {np.shape(traj.c)[-1]} coordinates "
                         f"({', '.join(traj.coordinate_names)}), the robot nv = {robot.nv} "
                         f"({', '.join(robot.coordinate_names)})")
    if len(traj.t) == 0 or len(traj.t) != len(traj.c):
        raise ValueError(f"the trajectory needs N >= 1 samples with len(t) = len(c), "
                         f"got {len(traj.t)} times and {len(traj.c)} rows")


def _resample(traj: Trajectory, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Times 0, 1/fps, ..., and T [s] (relative to t[0]), with c interpolated linearly there.

    Named coordinates are abelian (unwrapped angles, lengths), so linear interpolation in c
    is the right one. Returns (times (K,), c (K, nv)).
    """
    t = np.asarray(traj.t, dtype=float) - float(traj.t[0])
    duration = float(t[-1])
    times = np.arange(math.floor(duration * fps + 1e-9) + 1) / fps  # exactly k / fps
    if duration - times[-1] > 1e-9:
        times = np.append(times, duration)
    c = np.column_stack([np.interp(times, t, traj.c[:, j]) for j in range(traj.c.shape[1])])
    return times, c


class RobotScene:
    """The robot's visual geometry loaded into a meshcat visualizer, posed from coordinates c.

    Attributes:
        vis: the ``meshcat.Visualizer``.
        robot: the robot model.
        viz: Pinocchio's ``MeshcatVisualizer`` on ``robot.geometry("visual")``.
    """

    def __init__(self, vis, robot: RobotModel):
        mc = _meshcat()
        self.vis = vis
        self.robot = robot
        geom = robot.geometry("visual")
        self.viz = mc.MeshcatVisualizer(robot.model, None, geom)
        self.viz.initViewer(viewer=vis)
        self.viz.loadViewerModel(rootNodeName=ROBOT_NODE)

    def display(self, c: np.ndarray) -> None:
        """Pose the robot at named coordinates c (nv,) [m, rad]."""
        self.viz.display(self.robot.q_from_coordinates(np.asarray(c, dtype=float)))

    def animation(self, traj: Trajectory, fps: float = 30.0):
        """The motion as a ``meshcat.animation.Animation``: one keyframe per 1/fps s and at T.

        Each visual geometry gets a position and a quaternion track; keyframe k is at time
        t_k = k / fps [s] from the start of the trajectory (the last one at T exactly).
        """
        mc = _meshcat()
        anim = mc.animation.Animation(default_framerate=fps)
        times, cs = _resample(traj, fps)
        live = self.viz.viewer
        try:
            for tk, ck in zip(times, cs, strict=True):
                # Pinocchio places each geometry through viz.viewer[name].set_transform:
                # pointed at an animation frame, that becomes keyframes.
                self.viz.viewer = anim.at_frame(self.vis, float(tk * fps))
                self.display(ck)
        finally:
            self.viz.viewer = live
        return anim


def load_robot_scene(vis, robot: RobotModel, traj: Trajectory, fps: float = 30.0,
                     camera: Camera | None = None, play: bool = True) -> RobotScene:
    """Background, camera (default: :meth:`Camera.for_motion`), robot at c(0), the animation.

    Raises:
        ValueError: fps not positive, or the trajectory does not fit the robot.
        ViewerError: meshcat is missing or broken.
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    _check_trajectory(robot, traj)
    setup_scene(vis, camera if camera is not None else Camera.for_motion(robot, traj))
    scene = RobotScene(vis, robot)
    scene.display(traj.c[0])
    vis.set_animation(scene.animation(traj, fps), play=play, repetitions=1)
    return scene


def animation_html(robot: RobotModel, traj: Trajectory, fps: float = 30.0,
                   camera: Camera | None = None) -> str:
    """A self-contained HTML page that plays the motion on the robot's visual geometry.

    The page inlines meshcat's viewer script and the scene; it needs no server and no
    network (open it from disk). The animation plays once on load; meshcat's "Animations"
    panel replays and scrubs it.

    Args:
        robot: the robot model (its URDF's visual geometry and materials are drawn).
        traj: the motion, c: (N, nv) in the robot's coordinates.
        fps: keyframes per second [1/s].
        camera: the view; default frames the whole motion (:meth:`Camera.for_motion`).

    Raises:
        ValueError: fps not positive, or the trajectory does not fit the robot.
        ViewerError: meshcat is missing or broken.
    """
    vis = offline_visualizer(f"dcji-pin: {robot.model.name}")
    load_robot_scene(vis, robot, traj, fps, camera)
    return vis.static_html()


# ----------------------------------------------------------------------------- live server
def _run_loopback_server(host: str = LOOPBACK) -> None:  # pragma: no cover - subprocess
    """Body of the server subprocess: meshcat's zmq/websocket bridge, every socket on ``host``.

    Prints ``zmq_url=...`` and ``web_url=...`` (as meshcat's own server does), then serves
    until terminated, or until its parent process is gone (it runs in a session of its own,
    so that a Ctrl-C meant for the parent does not reach it first; a parent killed without
    closing it must not leave it behind).
    """
    import tornado.ioloop
    import tornado.web
    from meshcat.servers import zmqserver as zs

    parent = os.getppid()

    class LoopbackApplication(tornado.web.Application):
        def listen(self, port, address=None, **kwargs):  # meshcat passes no address
            return super().listen(port, address=host, **kwargs)

    class LoopbackBridge(zs.ZMQWebSocketBridge):
        def make_app(self):  # meshcat 0.3.2's routes, on a loopback-only application
            return LoopbackApplication([
                (r"/static/(.*)", zs.StaticFileHandlerNoCache,
                 {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}),
                (r"/", zs.WebSocketHandler, {"bridge": self}),
            ])

    bridge = LoopbackBridge(host=host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    def exit_if_orphaned() -> None:
        if os.getppid() != parent:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(exit_if_orphaned, 500).start()
    bridge.run()


class _LiveWindow:
    """A meshcat window talking to a server subprocess over zmq, with timeouts (no prints)."""

    def __init__(self, process: subprocess.Popen, zmq_url: str, web_url: str,
                 stderr_file) -> None:
        self._mc = _meshcat()
        self.server_proc = process
        self.zmq_url = zmq_url
        self.web_url = web_url
        self._stderr = stderr_file
        self._context = self._mc.zmq.Context.instance()
        self._socket = None
        self._connect()

    def _connect(self) -> None:
        zmq = self._mc.zmq
        if self._socket is not None:
            self._socket.close(linger=0)
        self._socket = self._context.socket(zmq.REQ)
        ms = int(SERVER_TIMEOUT * 1000)
        self._socket.setsockopt(zmq.RCVTIMEO, ms)
        self._socket.setsockopt(zmq.SNDTIMEO, ms)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(self.zmq_url)

    def _request(self, frames: list[bytes]) -> bytes:
        zmq = self._mc.zmq
        if self._socket is None:
            raise ViewerError("meshcat server", "start a new one with serve()",
                              "the viewer is closed")
        try:
            self._socket.send_multipart(frames)
            return self._socket.recv()
        except zmq.ZMQError as exc:
            self._connect()  # a REQ socket that missed its reply is stuck: start afresh
            raise ViewerError("meshcat server", self.server_output() or "see its output",
                              f"the meshcat server did not answer ({exc})") from None

    def send(self, command) -> None:
        """Send one meshcat command and wait for the server's acknowledgement."""
        data = command.lower()
        self._request([data["type"].encode(), data["path"].encode(),
                       self._mc.umsgpack.packb(data)])

    def get_scene(self) -> str:
        """The server's static page of the current scene."""
        return self._request([b"get_scene"]).decode("utf-8")

    def get_image(self):
        """Not supported here (needs a connected browser); use the page's own capture."""
        raise ViewerError("meshcat server", "use the browser's 'save_image'",
                          "image capture is not supported by dcji-pin's viewer")

    def open(self):
        """Open the viewer's URL in the default web browser."""
        webbrowser.open(self.web_url, new=2)
        return self

    def server_output(self) -> str:
        """The last lines the server wrote on stderr."""
        try:
            self._stderr.seek(0)
            text = self._stderr.read().decode("utf-8", "replace")
        except (OSError, ValueError):
            return ""
        return " | ".join(text.strip().splitlines()[-5:])

    def close(self) -> None:
        """Close the zmq socket and stop the server subprocess (terminate, then kill)."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
        proc = self.server_proc
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)
        for stream in (proc.stdout, self._stderr):
            if stream is not None and not stream.closed:
                stream.close()


def _start_server() -> tuple[subprocess.Popen, str, str, Any]:
    """Start :func:`_run_loopback_server` in a subprocess; (process, zmq URL, web URL, stderr)."""
    env = dict(os.environ)
    package_root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([package_root, *filter(None, [env.get("PYTHONPATH")])])
    stderr_file = tempfile.TemporaryFile()
    code = "from dcji_pin.viewer import _run_loopback_server; _run_loopback_server()"
    proc = subprocess.Popen([sys.executable, "-u", "-c", code], stdout=subprocess.PIPE,
                            stderr=stderr_file, stdin=subprocess.DEVNULL, env=env,
                            start_new_session=True)
    lines: queue.Queue[str | None] = queue.Queue()

    stdout = proc.stdout

    def pump() -> None:  # read (and keep draining) the server's stdout
        if stdout is not None:
            for raw in stdout:
                lines.put(raw.decode("utf-8", "replace").strip())
        lines.put(None)

    threading.Thread(target=pump, name="dcji-pin-meshcat-stdout", daemon=True).start()
    urls: dict[str, str] = {}
    deadline = time.monotonic() + SERVER_TIMEOUT
    while len(urls) < 2:
        try:
            line = lines.get(timeout=max(deadline - time.monotonic(), 0.01))
        except queue.Empty:
            line = None
        if line is None:  # the server ended, or did not start in time
            proc.kill()
            proc.wait()
            stderr_file.seek(0)
            err = stderr_file.read().decode("utf-8", "replace").strip().splitlines()
            stderr_file.close()
            raise ViewerError("meshcat server", " | ".join(err[-5:]) or "no output",
                              f"the meshcat server did not start (exit code {proc.returncode})")
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    return proc, urls["zmq_url"], urls["web_url"], stderr_file


class LiveViewer:
    """A running meshcat server (127.0.0.1 only) showing a robot; ``close()`` stops it.

    Attributes:
        url: the page to open, ``http://127.0.0.1:<port>/static/``.
        zmq_url: the server's command socket, ``tcp://127.0.0.1:<port>``.
        visualizer: the ``meshcat.Visualizer`` connected to it.
        scene: the loaded :class:`RobotScene`.
        process: the server subprocess.
    """

    def __init__(self, window: _LiveWindow):
        mc = _meshcat()
        self._window = window
        self.url = window.web_url
        self.zmq_url = window.zmq_url
        self.process = window.server_proc
        self.visualizer = mc.meshcat.Visualizer(window=window)
        self.scene: RobotScene | None = None
        atexit.register(self.close)

    @property
    def running(self) -> bool:
        """Whether the server subprocess is alive."""
        return self.process.poll() is None

    def wait(self, poll: float = 0.5) -> int:
        """Block until the server subprocess ends; its exit code (Ctrl-C raises as usual)."""
        while self.running:
            time.sleep(poll)
        return int(self.process.returncode)

    def server_output(self) -> str:
        """The last lines the server subprocess wrote on stderr ("" once closed)."""
        return self._window.server_output()

    def close(self) -> None:
        """Stop the server subprocess and release the socket (idempotent)."""
        atexit.unregister(self.close)
        self._window.close()

    def __enter__(self) -> LiveViewer:
        """The viewer itself (``with serve(...) as live:``)."""
        return self

    def __exit__(self, *exc) -> None:
        """Close on leaving the ``with`` block."""
        self.close()


def serve(robot: RobotModel, traj: Trajectory, fps: float = 30.0,
          open_browser: bool = False, camera: Camera | None = None) -> LiveViewer:
    """Start a live meshcat server on 127.0.0.1, load the robot and play the motion.

    The server is a subprocess that listens on 127.0.0.1 only (its zmq command socket and its
    HTTP/websocket server; meshcat's own server would put the latter on every interface).
    A browser that connects later gets the whole scene and the animation plays once; the
    page's "Animations" panel replays it.

    Args:
        robot: the robot model.
        traj: the motion, c: (N, nv) in the robot's coordinates.
        fps: keyframes per second [1/s].
        open_browser: open the URL in the default browser.
        camera: the view; default frames the whole motion.

    Returns:
        The :class:`LiveViewer` (``.url``; use it as a context manager or call ``close()``).

    Raises:
        ValueError: fps not positive, or the trajectory does not fit the robot.
        ViewerError: meshcat is missing or broken, or its server did not start or answer.
    """
    _meshcat()
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    _check_trajectory(robot, traj)
    proc, zmq_url, web_url, stderr_file = _start_server()
    window: _LiveWindow | None = None
    live: LiveViewer | None = None
    try:
        window = _LiveWindow(proc, zmq_url, web_url, stderr_file)
        live = LiveViewer(window)
        live.scene = load_robot_scene(live.visualizer, robot, traj, fps, camera)
    except BaseException:
        if live is not None:
            live.close()
        elif window is not None:
            window.close()
        else:
            proc.kill()
            proc.wait()
            stderr_file.close()
        raise
    if open_browser:
        window.open()
    return live
