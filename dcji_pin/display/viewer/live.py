"""A live meshcat server on 127.0.0.1 showing a scene; :class:`LiveViewer` to hold and stop it.

The server is meshcat's own zmq/websocket bridge in a subprocess; the scene is drawn into it
through meshcat's own client (``meshcat.Visualizer(zmq_url=...)``), by the same
:func:`~dcji_pin.display.viewer.scene.draw_scene` that the HTML export records, so both show the
same scene. What is still done here, and why:

* meshcat 0.3.2's HTTP server calls ``app.listen(port)`` with no address, i.e. on *every*
  interface (0.0.0.0 and ::), although the URL it prints says 127.0.0.1 and its zmq socket
  is on 127.0.0.1. No option changes that, so the bridge is started with a tornado
  application whose ``listen`` binds to 127.0.0.1 (:func:`run_server`).
* The server runs in a session of its own (a Ctrl-C meant for the parent must not stop it
  before the parent closes it), so it watches its parent and exits when the parent is gone.
* The client gets a receive timeout, so that a dead server is an error, not a hang.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import math
import os
import selectors
import subprocess
import sys
import tempfile
import time
import webbrowser
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ...errors import ViewerError
from ._meshcat import meshcat_modules
from .layout import Camera, Goal, Motion, layout
from .scene import RobotScene, draw_scene

if TYPE_CHECKING:
    from ...motion.trajectory import Trajectory
    from ...robot.model import RobotModel

__all__ = ["LOOPBACK", "SERVER_TIMEOUT", "LiveViewer", "run_server", "serve", "serve_scene"]

LOOPBACK = "127.0.0.1"
"""The only address the live server listens on."""

SERVER_TIMEOUT = 20.0
"""Seconds to wait for the server subprocess to start, and for it to answer a command."""


def run_server(host: str = LOOPBACK) -> None:  # pragma: no cover - runs in the subprocess
    """The server subprocess: meshcat's bridge with every socket on ``host``.

    Prints ``zmq_url=...`` and ``web_url=...`` on stdout (as meshcat's own server does), then
    points stdout at /dev/null (nobody reads it any more) and serves until terminated or
    until its parent process is gone.
    """
    import tornado.ioloop
    import tornado.web
    from meshcat.servers import zmqserver as zs

    parent = os.getppid()

    class LoopbackApplication(tornado.web.Application):
        def listen(self, port, address=None, **kwargs):  # meshcat passes no address
            return super().listen(port, address=host, **kwargs)

    class LoopbackBridge(zs.ZMQWebSocketBridge):
        def make_app(self):  # meshcat 0.3.2's routes, on the loopback-only application
            return LoopbackApplication(super().make_app().wildcard_router.rules)

    bridge = LoopbackBridge(host=host)
    print(f"zmq_url={bridge.zmq_url}\nweb_url={bridge.web_url}", flush=True)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)

    def exit_if_orphaned() -> None:
        if os.getppid() != parent:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(exit_if_orphaned, 500).start()
    bridge.run()


def _tail(stream) -> str:
    """The last lines written to a temporary file, joined by ' | '."""
    try:
        stream.seek(0)
        text = stream.read().decode("utf-8", "replace")
    except (OSError, ValueError):
        return ""
    return " | ".join(text.strip().splitlines()[-5:])


def _start_server() -> tuple[subprocess.Popen, str, str, io.BufferedRandom]:
    """Start :func:`run_server` in a subprocess: (process, zmq URL, web URL, its stderr)."""
    env = dict(os.environ)
    package_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join([package_root, *filter(None, [env.get("PYTHONPATH")])])
    stderr = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", "from dcji_pin.display.viewer.live import run_server; run_server()"],
        stdout=subprocess.PIPE, stderr=stderr, stdin=subprocess.DEVNULL, env=env,
        start_new_session=True)
    out = b""
    deadline = time.monotonic() + SERVER_TIMEOUT
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        while out.count(b"\n") < 2 and time.monotonic() < deadline:
            if sel.select(timeout=max(deadline - time.monotonic(), 0.0)):
                chunk = os.read(proc.stdout.fileno(), 4096)
                if not chunk:  # the server ended
                    break
                out += chunk
    proc.stdout.close()
    urls = dict(line.partition("=")[::2] for line in out.decode("utf-8", "replace").splitlines())
    if "zmq_url" not in urls or "web_url" not in urls:
        proc.kill()
        proc.wait()
        err = _tail(stderr)
        stderr.close()
        raise ViewerError("meshcat server", err or "no output",
                          f"the meshcat server did not start (exit code {proc.returncode})")
    return proc, urls["zmq_url"], urls["web_url"], stderr


class LiveViewer:
    """A running meshcat server (127.0.0.1 only) showing a scene; ``close()`` stops it.

    Attributes:
        url: the page to open, ``http://127.0.0.1:<port>/static/``.
        zmq_url: the server's command socket, ``tcp://127.0.0.1:<port>``.
        visualizer: meshcat's ``Visualizer`` connected to it (draw more with it).
        robots: the animated robots, one :class:`~dcji_pin.display.viewer.scene.RobotScene` per
            motion.
        process: the server subprocess.
    """

    def __init__(self, process: subprocess.Popen, zmq_url: str, web_url: str, stderr):
        mc = meshcat_modules()
        self.process, self.zmq_url, self.url = process, zmq_url, web_url
        self._stderr = stderr
        self.robots: list[RobotScene] = []
        atexit.register(self.close)
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
            self.visualizer = mc.meshcat.Visualizer(zmq_url=zmq_url)
        socket = self.visualizer.window.zmq_socket
        ms = int(SERVER_TIMEOUT * 1000)
        for option in (mc.zmq.RCVTIMEO, mc.zmq.SNDTIMEO):
            socket.setsockopt(option, ms)
        socket.setsockopt(mc.zmq.LINGER, 0)
        self._zmq = mc.zmq

    @property
    def running(self) -> bool:
        """Whether the server subprocess is alive."""
        return self.process.poll() is None

    def draw(self, motions: Sequence[Motion], fps: float = 30.0,
             camera: Camera | None = None) -> None:
        """Draw the scene of ``motions`` in place of what the server shows (as
        :func:`~dcji_pin.display.viewer.html.scene_html` draws it).

        Raises:
            ValueError: no motion, or fps not positive.
            ViewerError: the server did not answer within :data:`SERVER_TIMEOUT`.
        """
        lay = layout(motions, camera)
        try:
            self.visualizer.delete()
            self.robots = draw_scene(self.visualizer, lay, fps)
        except self._zmq.ZMQError as exc:
            raise ViewerError("meshcat server", self.server_output() or "see its output",
                              f"the meshcat server did not answer ({exc})") from None

    def open(self) -> LiveViewer:
        """Open :attr:`url` in the default web browser."""
        webbrowser.open(self.url, new=2)
        return self

    def wait(self, poll: float = 0.5) -> int:
        """Block until the server subprocess ends; its exit code (Ctrl-C raises as usual)."""
        while self.running:
            time.sleep(poll)
        return int(self.process.returncode)

    def server_output(self) -> str:
        """The last lines the server subprocess wrote on stderr ("" once closed)."""
        return _tail(self._stderr)

    def close(self) -> None:
        """Stop the server subprocess and release the socket (idempotent)."""
        atexit.unregister(self.close)
        self.visualizer.window.zmq_socket.close(linger=0)
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=5)
        if not self._stderr.closed:
            self._stderr.close()

    def __enter__(self) -> LiveViewer:
        """The viewer itself (``with serve(...) as live:``)."""
        return self

    def __exit__(self, *exc) -> None:
        """Close on leaving the ``with`` block."""
        self.close()


def serve_scene(motions: Sequence[Motion], fps: float = 30.0, open_browser: bool = False,
                camera: Camera | None = None) -> LiveViewer:
    """Start a live meshcat server on 127.0.0.1 and draw the scene of ``motions`` into it.

    A browser that connects later gets the whole scene, and the animation plays once; the
    page's "Animations" panel replays it.

    Returns:
        The :class:`LiveViewer` (``.url``; use it as a context manager or call ``close()``).

    Raises:
        ValueError: no motion, or fps not positive.
        ViewerError: meshcat is missing or broken, or its server did not start or answer.
    """
    meshcat_modules()
    lay = layout(motions, camera)  # ValueError before a process is started
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    proc, zmq_url, web_url, stderr = _start_server()
    live: LiveViewer | None = None
    try:
        live = LiveViewer(proc, zmq_url, web_url, stderr)
        live.draw([m.motion for m in lay.motions], fps, lay.camera)
    except BaseException:
        if live is not None:
            live.close()
        else:
            proc.kill()
            proc.wait()
            stderr.close()
        raise
    if open_browser:
        live.open()
    return live


def serve(robot: RobotModel, traj: Trajectory, fps: float = 30.0, open_browser: bool = False,
          camera: Camera | None = None, goal: Goal | None = None,
          traced_frames: Sequence[str] = (), label: str = "",
          obstacles: Sequence = ()) -> LiveViewer:
    """:func:`serve_scene` of one robot's motion (arguments as in
    :func:`~dcji_pin.display.viewer.html.animation_html`)."""
    return serve_scene([Motion(robot, traj, label, goal, tuple(traced_frames),
                               obstacles=tuple(obstacles))], fps, open_browser, camera)
