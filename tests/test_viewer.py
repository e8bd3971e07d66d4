"""The meshcat viewer: page contents, a real browser's rendering, the live server's sockets."""

from __future__ import annotations

import base64
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from urllib.parse import urlparse

import matplotlib.image as mpimg
import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import dcji_pin
from dcji_pin import viewer
from dcji_pin.errors import DcjiError
from dcji_pin.trajectory import Trajectory

MODEL = Path(__file__).resolve().parents[1] / "models" / "trident_snake_body.toml"
WIDTH, HEIGHT = 800, 600
BODY_BLUE = (0.15, 0.35, 0.85)  # urdf/trident_snake.urdf, material body_blue
LINK_ORANGE = (0.95, 0.5, 0.1)  # material link_orange


@pytest.fixture(scope="module")
def robot():
    return dcji_pin.load(MODEL).robot


def short_trajectory(robot, T: float = 1.0, n: int = 51) -> Trajectory:
    """A short arc of the trident snake (0.1 m, half a turn of the joints)."""
    t = np.linspace(0.0, T, n)
    s = t / T
    c = np.column_stack([0.1 * np.sin(np.pi * s), 0.1 * (1 - np.cos(np.pi * s)), 0.5 * s,
                         0.4 * np.sin(2 * np.pi * s), -0.4 * np.sin(2 * np.pi * s),
                         0.3 * np.sin(2 * np.pi * s)])
    return Trajectory(t=t, c=c, u=np.zeros((n, 3)), coordinate_names=tuple(robot.coordinate_names),
                      input_names=("vx", "vy", "wz"))


def page_commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a page, decoded, in page order."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def material_color(rgb) -> int:
    """The integer colour Pinocchio's MeshcatVisualizer gives a URDF rgba."""
    r, g, b = (int(v * 255) for v in rgb)
    return r * 256**2 + g * 256 + b


# ----------------------------------------------------------------------------- the page itself
def test_page_is_self_contained_and_holds_robot_and_animation(robot):
    traj = short_trajectory(robot)
    html = viewer.animation_html(robot, traj, fps=20)
    # no server and no network: the viewer script is inlined; the only URL is an XML namespace
    assert "<script src" not in html and "<link" not in html
    assert set(re.findall(r"https?://[^\s\"'<>)]+", html)) <= {"http://www.w3.org/1999/xhtml"}
    commands = page_commands(html)
    geom = robot.geometry("visual")
    objects = [c for c in commands if c["type"] == "set_object"]
    assert len(objects) == len(geom.geometryObjects) == 13
    colors = {c["object"]["materials"][0]["color"] for c in objects}
    assert material_color(BODY_BLUE) in colors and material_color(LINK_ORANGE) in colors
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert commands[-1] is anim and anim["options"]["play"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert set(clips) == {f"/meshcat/robot/visuals/{g.name}" for g in geom.geometryObjects}

    # keyframes every 1/fps s up to T, each at the geometry's placement by forward kinematics
    clip = clips["/meshcat/robot/visuals/link_2_0"]
    position = next(t for t in clip["tracks"] if t["name"] == ".position")
    times = np.array([k["time"] for k in position["keys"]]) / clip["fps"]
    np.testing.assert_allclose(times, np.arange(21) / 20, atol=1e-12)
    data, gdata = robot.model.createData(), geom.createData()
    gid = geom.getGeometryId("link_2_0")
    for k in (0, 7, 20):
        c = np.array([np.interp(times[k], traj.t, traj.c[:, j]) for j in range(robot.nv)])
        pin.forwardKinematics(robot.model, data, robot.q_from_coordinates(c))
        pin.updateGeometryPlacements(robot.model, data, geom, gdata)
        np.testing.assert_allclose(position["keys"][k]["value"], gdata.oMg[gid].translation,
                                   atol=1e-9)


def test_bad_fps_and_mismatched_trajectory(robot):
    traj = short_trajectory(robot)
    for fps in (0, -5, float("nan")):
        with pytest.raises(ValueError, match="fps"):
            viewer.animation_html(robot, traj, fps=fps)
    narrow = Trajectory(t=traj.t, c=traj.c[:, :3], u=traj.u, coordinate_names=("x", "y", "theta"),
                        input_names=traj.input_names)
    with pytest.raises(ValueError, match="nv = 6"):
        viewer.animation_html(robot, narrow)


@pytest.mark.parametrize(("module", "pip_name"), [("meshcat", "meshcat"),
                                                  ("umsgpack", "u-msgpack-python")])
def test_missing_meshcat_is_a_viewer_error_with_an_install_hint(robot, monkeypatch, module,
                                                                pip_name):
    monkeypatch.setitem(sys.modules, module, None)  # makes `import <module>` fail
    with pytest.raises(viewer.ViewerError) as info:
        viewer.animation_html(robot, short_trajectory(robot))
    err = info.value
    assert isinstance(err, DcjiError)
    assert err.missing == module
    assert f"pip install {pip_name}" in err.hint and f"pip install {pip_name}" in str(err)
    with pytest.raises(viewer.ViewerError):
        viewer.serve(robot, short_trajectory(robot))


# ----------------------------------------------------------------------------- in a browser
def chromium() -> str:
    exe = shutil.which("chromium")
    if exe is None:
        pytest.fail("chromium is not installed: the HTML page must be rendered by a real "
                    "browser (Debian: apt-get install -y chromium; CI installs it in .ci/run)")
    return exe


def screenshot(html: str, folder: Path, name: str) -> np.ndarray:
    """Render a page with headless Chromium (see /work/shared/BROWSER.md), as RGB (H, W, 3)."""
    page = folder / f"{name}.html"
    page.write_text(html, encoding="utf-8")
    png = folder / f"{name}.png"
    with tempfile.TemporaryDirectory() as profile:
        cmd = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
               "--no-first-run", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
               "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
               "--host-resolver-rules=MAP * ~NOTFOUND",  # no network, should the page want one
               f"--window-size={WIDTH},{HEIGHT}", "--virtual-time-budget=8000",
               f"--screenshot={png}", page.resolve().as_uri()]
        run = subprocess.run(cmd, capture_output=True, timeout=90, check=False)
    assert run.returncode == 0 and png.is_file(), run.stderr.decode(errors="replace")[-2000:]
    return mpimg.imread(png)[..., :3]


def colour_mask(image: np.ndarray, rgb, tol: float = 0.06) -> np.ndarray:
    """Pixels of a colour (any brightness), whose 3x3 neighbourhood all is: solid parts only.

    Chromaticity (r, g, b)/(r + g + b) is compared, so Phong shading's brightness changes do
    not matter; the erosion drops thin antialiased lines (meshcat's axes, blended with the
    background, pass through many hues).
    """
    total = image.sum(axis=-1, keepdims=True)
    chroma = image / np.maximum(total, 1e-6)
    target = np.asarray(rgb) / np.sum(rgb)
    m = (np.abs(chroma - target).max(axis=-1) < tol) & (total[..., 0] > 0.25)
    out = m.copy()
    out[0, :] = out[-1, :] = out[:, 0] = out[:, -1] = False
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out[1:-1, 1:-1] &= m[1 + dy:m.shape[0] - 1 + dy, 1 + dx:m.shape[1] - 1 + dx]
    return out


def project(camera: viewer.Camera, p) -> np.ndarray:
    """Pixel (column, row) of a world point for meshcat's perspective camera (75° vertical)."""
    eye, target = np.asarray(camera.position), np.asarray(camera.target)
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.asarray(p, dtype=float) - eye
    tan = np.tan(np.radians(viewer.CAMERA_FOV / 2))
    ndc_x = (d @ r) / ((d @ f) * tan * WIDTH / HEIGHT)
    ndc_y = (d @ u) / ((d @ f) * tan)
    return np.array([(ndc_x + 1) / 2 * WIDTH, (1 - ndc_y) / 2 * HEIGHT])


def test_browser_shows_the_robot_in_its_urdf_colours(robot, tmp_path):
    traj = short_trajectory(robot)
    camera = viewer.Camera.for_motion(robot, traj)
    shot = screenshot(viewer.animation_html(robot, traj, camera=camera), tmp_path, "robot")
    empty_vis = viewer.offline_visualizer()
    viewer.setup_scene(empty_vis, camera)
    empty = screenshot(empty_vis.static_html(), tmp_path, "empty")

    blue, orange = colour_mask(shot, BODY_BLUE), colour_mask(shot, LINK_ORANGE)
    assert blue.sum() > 300, f"{blue.sum()} body-blue pixels"
    assert orange.sum() > 40, f"{orange.sum()} link-orange pixels"
    assert colour_mask(empty, BODY_BLUE).sum() <= 3
    assert colour_mask(empty, LINK_ORANGE).sum() <= 3
    # the blue body stands on the path: its centroid is where the camera sees the body's
    # centre at some instant of the motion
    rows, cols = np.nonzero(blue)
    centroid = np.array([cols.mean(), rows.mean()])
    body_z = 0.02  # body_joint: 0.02 m above base_link
    on_path = [project(camera, (x, y, body_z)) for x, y in traj.xy]
    assert min(np.linalg.norm(centroid - p) for p in on_path) < 25
    # and the scene differs from the empty one mostly there
    assert np.abs(shot - empty).max(axis=-1)[blue].min() > 0.05


# ----------------------------------------------------------------------------- live server
def listening_sockets(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket in LISTEN state owned by process pid (Linux)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state != "0A" or inode not in inodes:  # 0A: LISTEN
                continue
            addr_hex, port_hex = local.split(":")
            raw = bytes.fromhex(addr_hex)
            if width == 8:
                addr = socket.inet_ntop(socket.AF_INET, raw[::-1])
            else:  # four little-endian 32-bit words
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                addr = socket.inet_ntop(socket.AF_INET6, words)
            found.append((addr, int(port_hex, 16)))
    return found


def non_loopback_address() -> str | None:
    """This machine's address on its default route, if it has one (no packet is sent)."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.123", 9))  # TEST-NET-1: only picks the outgoing interface
            addr = s.getsockname()[0]
    except OSError:
        return None
    return None if addr.startswith("127.") or addr == "0.0.0.0" else addr


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads Linux's /proc/net/tcp")
def test_live_server_listens_on_loopback_only_and_close_stops_it(robot):
    traj = short_trajectory(robot)
    live = viewer.serve(robot, traj)
    try:
        web, zmq = urlparse(live.url), urlparse(live.zmq_url)
        assert web.hostname == "127.0.0.1" and zmq.hostname == "127.0.0.1"
        assert live.running
        sockets = listening_sockets(live.process.pid)
        assert {port for _, port in sockets} == {web.port, zmq.port}, sockets
        assert all(addr == "127.0.0.1" for addr, _ in sockets), sockets
        with urllib.request.urlopen(live.url, timeout=10) as response:
            assert response.status == 200 and b"meshcat" in response.read().lower()
        other = non_loopback_address()
        if other is not None:  # the same port is closed on the machine's other address
            for port in (web.port, zmq.port):
                with pytest.raises(OSError), socket.create_connection((other, port), timeout=3):
                    pass
        # the server holds the whole scene: the same commands as the offline page
        assert len(page_commands(live.visualizer.static_html())) == len(
            page_commands(viewer.animation_html(robot, traj)))
    finally:
        live.close()
    assert live.process.poll() is not None
    assert not live.running
    live.close()  # idempotent


def _gone(pid: int) -> bool:
    status = Path(f"/proc/{pid}/status")
    try:
        state = next(line for line in status.read_text().splitlines()
                     if line.startswith("State:"))
    except (OSError, StopIteration):
        return True
    return "Z" in state.split()[1]  # a zombie has exited


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads Linux's /proc")
def test_live_server_exits_when_its_parent_is_killed(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(
        "import sys, time\n"
        "import numpy as np\n"
        "import dcji_pin\n"
        "from dcji_pin import viewer\n"
        "from dcji_pin.trajectory import Trajectory\n"
        f"robot = dcji_pin.load({str(MODEL)!r}).robot\n"
        "t = np.linspace(0, 1, 5)\n"
        "traj = Trajectory(t=t, c=np.zeros((5, 6)), u=np.zeros((5, 3)),\n"
        "                  coordinate_names=tuple(robot.coordinate_names),\n"
        "                  input_names=('a', 'b', 'c'))\n"
        "live = viewer.serve(robot, traj)\n"
        "print(live.process.pid, flush=True)\n"
        "time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE)
    try:
        server_pid = int(parent.stdout.readline())
        assert not _gone(server_pid)
    finally:
        parent.kill()  # SIGKILL: no atexit, no close()
        parent.wait()
        parent.stdout.close()
    deadline = time.monotonic() + 10
    while not _gone(server_pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _gone(server_pid), "the meshcat server outlived its parent"
