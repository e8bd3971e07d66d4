"""The meshcat viewer: the scene's geometry, the page, a real browser's rendering, the server."""

from __future__ import annotations

import base64
import math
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
from dcji_pin.display import viewer
from dcji_pin.errors import DcjiError, FrameNotFound
from dcji_pin.motion.trajectory import Trajectory

MODEL = Path(__file__).resolve().parents[2] / "models" / "trident_snake_body.toml"
WIDTH, HEIGHT = 800, 600
GOAL = (0.5, 0.5, math.pi)
MAGENTA = (0.85, 0.10, 0.60)  # a path colour that no URDF material of the trident snake has


@pytest.fixture(scope="module")
def system():
    return dcji_pin.load(MODEL)


@pytest.fixture(scope="module")
def robot(system):
    return system.robot


def arc(robot, bend: float = 0.15, n: int = 61, T: float = 2.0) -> Trajectory:
    """From the origin to GOAL's (x, y) on a bent path (bend > 0: left of the chord), joints
    waving, θ from 0 to π."""
    t = np.linspace(0.0, T, n)
    s = t / T
    chord = np.array(GOAL[:2])
    normal = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
    xy = s[:, None] * chord + bend * np.sin(np.pi * s)[:, None] * normal
    c = np.column_stack([xy, GOAL[2] * s, 0.4 * np.sin(2 * np.pi * s),
                         -0.4 * np.sin(2 * np.pi * s), 0.3 * np.sin(2 * np.pi * s)])
    return Trajectory(t=t, c=c, u=np.zeros((n, 3)), coordinate_names=tuple(robot.coordinate_names),
                      input_names=("vx", "vy", "wz"))


def motion(system, bend=0.15, label="", color=None) -> viewer.Motion:
    return viewer.Motion(system.robot, arc(system.robot, bend), label,
                         viewer.Goal("base_pose", GOAL), viewer.constrained_frames(system), color)


def page_commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a page, decoded, in page order.

    Each is a ``fetch("data:application/octet-binary;base64,...")``, in dcji-pin's pages as
    in meshcat server's.
    """
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def transforms(commands: list[dict]) -> dict[str, np.ndarray]:
    """Path -> the last 4x4 set_transform of each node."""
    return {c["path"]: np.array(c["matrix"]).reshape(4, 4).T
            for c in commands if c["type"] == "set_transform"}


def project(camera: viewer.Camera, p) -> np.ndarray:
    """Pixel (column, row) of a world point for a perspective camera of CAMERA_FOV (vertical)
    at camera.position, looking at camera.target, z up, in a WIDTH x HEIGHT view."""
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


# ----------------------------------------------------------------------------- the geometry
def test_path_traces_and_ghosts_are_the_trajectory(system, robot):
    m = motion(system)
    lay = viewer.layout([m])
    (part,) = lay.motions
    traj = m.trajectory
    np.testing.assert_array_equal(part.path[:, :2], traj.xy)
    np.testing.assert_array_equal(part.path[:, 2], 0.0)
    np.testing.assert_array_equal(part.c_start, traj.c[0])
    np.testing.assert_array_equal(part.c_final, traj.c[-1])
    assert set(part.traces) == {"wheel_1", "wheel_2", "wheel_3"}
    # the wheel traces: each wheel's world position by forward kinematics at every sample
    data = robot.model.createData()
    for k in (0, 17, len(traj.t) - 1):
        pin.forwardKinematics(robot.model, data, robot.q_from_coordinates(traj.c[k]))
        for name, trace in part.traces.items():
            p = pin.updateFramePlacement(robot.model, data, robot.frame_id(name)).translation
            np.testing.assert_allclose(trace[k], [p[0], p[1], 0.0], atol=1e-12)

    # the drawn ghosts stand where forward kinematics puts each geometry at c(0) and c(T)
    cmds = page_commands(viewer.scene_html([m]))
    placed = transforms(cmds)
    geom = robot.geometry("visual")
    gdata = geom.createData()
    for which, c in (("start", traj.c[0]), ("final", traj.c[-1]), ("robot", traj.c[0])):
        pin.forwardKinematics(robot.model, data, robot.q_from_coordinates(c))
        pin.updateGeometryPlacements(robot.model, data, geom, gdata)
        for gid, obj in enumerate(geom.geometryObjects):
            M = placed[f"/meshcat/motions/0/{which}/visuals/{obj.name}"]
            np.testing.assert_allclose(M[:3, 3], gdata.oMg[gid].translation, atol=1e-6)
            np.testing.assert_allclose(M[:3, :3], gdata.oMg[gid].rotation, atol=1e-6)
    # the ghosts are faint, the robot is not
    materials = {c["path"]: c["object"]["materials"][0] for c in cmds
                 if c["type"] == "set_object" and "/visuals/" in c["path"]}
    assert all(mat["opacity"] == pytest.approx(viewer.GHOST_OPACITY) and mat["transparent"]
               for p, mat in materials.items() if "/start/" in p or "/final/" in p)
    assert all(not mat.get("transparent", False) for p, mat in materials.items()
               if "/robot/" in p)


def test_the_camera_sees_the_whole_motion(system, robot):
    for bend in (0.15, -0.3):
        m = motion(system, bend)
        lay = viewer.layout([m])
        lo, hi = lay.bounds
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        ground = np.vstack([corners, lay.legend_corners])
        px = np.array([project(lay.camera, p) for p in ground])
        assert np.all((px >= 0) & (px <= [WIDTH, HEIGHT])), px
        # and it is not framed from afar: the picture fills most of the view
        assert np.ptp(px[:, 0]) > 0.6 * WIDTH or np.ptp(px[:, 1]) > 0.6 * HEIGHT
        # from above, at an angle, looking down
        eye, target = np.array(lay.camera.position), np.array(lay.camera.target)
        elevation = np.degrees(np.arcsin((eye - target)[2] / np.linalg.norm(eye - target)))
        assert elevation == pytest.approx(55.0)
        # every frame origin of the robot over the motion lies in the bounds
        data = robot.model.createData()
        for c in m.trajectory.c:
            pin.framesForwardKinematics(robot.model, data, robot.q_from_coordinates(c))
            for f in data.oMf:
                assert np.all(f.translation >= lo - 1e-12) and np.all(f.translation <= hi + 1e-12)


@pytest.mark.parametrize("model", ["trident_snake_body", "diff_drive", "tiago"])
def test_the_grid_fits_the_robot_s_size(model):
    system = dcji_pin.load(model)
    robot = system.robot
    c0 = robot.coordinates_from_q(robot.q_neutral)
    c = np.tile(c0, (5, 1))
    c[:, 0] = np.linspace(0.0, 0.4, 5)
    traj = Trajectory(t=np.linspace(0, 1, 5), c=c, u=np.zeros((5, 1)),
                      coordinate_names=tuple(robot.coordinate_names), input_names=("u",))
    wheels = viewer.constrained_frames(system)
    lay = viewer.layout([viewer.Motion(robot, traj, traced_frames=wheels)])
    L = lay.scale
    assert L == pytest.approx(float(np.max(lay.bounds[1] - lay.bounds[0])))
    # a 1-2-5 step of about L/8: between L/8 and L/8 * 2.5
    assert L / 8 <= lay.grid_step <= 2.5 * L / 8 + 1e-12
    mantissa = lay.grid_step / 10 ** math.floor(math.log10(lay.grid_step) + 1e-9)
    assert min(abs(mantissa - m) for m in (1, 2, 5)) < 1e-9
    # the lines lie on multiples of the step and the grid covers the motion
    xs = lay.grid_lines[:, :, :2].reshape(-1, 2)
    np.testing.assert_allclose(np.round(xs / lay.grid_step) * lay.grid_step, xs, atol=1e-9)
    assert np.all(xs.min(axis=0) < lay.bounds[0, :2]) and np.all(xs.max(axis=0) > lay.bounds[1, :2])


def test_nice_step_and_bad_inputs(system, robot):
    assert [viewer.nice_step(v) for v in (0.07, 0.1, 0.11, 0.3, 4.9, 7.0)] == \
        pytest.approx([0.1, 0.1, 0.2, 0.5, 5.0, 10.0])
    traj = arc(robot)
    for fps in (0, -5, float("nan")):
        with pytest.raises(ValueError, match="fps"):
            viewer.animation_html(robot, traj, fps=fps)
    narrow = Trajectory(t=traj.t, c=traj.c[:, :3], u=traj.u, coordinate_names=("x", "y", "theta"),
                        input_names=traj.input_names)
    with pytest.raises(ValueError, match="nv = 6"):
        viewer.animation_html(robot, narrow)
    with pytest.raises(FrameNotFound):
        viewer.Motion(robot, traj, traced_frames=("no_such_frame",))
    with pytest.raises(ValueError, match="kind"):
        viewer.Goal("pose", (0, 0, 0))
    with pytest.raises(ValueError, match="3 finite"):
        viewer.Goal("base_pose", (0, 0))
    with pytest.raises(ValueError, match="at least one"):
        viewer.layout([])


def test_goal_markers(system, robot):
    lay = viewer.layout([motion(system)])
    placed = transforms(page_commands(viewer.scene_html([motion(system)])))
    arrow = placed["/meshcat/goals/0/arrow"]
    # the heading arrow points along θ = π, above the robot at the goal's (x, y)
    np.testing.assert_allclose(arrow[:3, 0], [math.cos(GOAL[2]), math.sin(GOAL[2]), 0], atol=1e-12)
    np.testing.assert_allclose(arrow[:2, 3], GOAL[:2])
    assert arrow[2, 3] > lay.bounds[1, 2]
    # a frame-position goal is a point at the position
    goal = viewer.Goal("frame_position", (0.3, -0.2, 0.4))
    m = viewer.Motion(robot, arc(robot), goal=goal)
    placed = transforms(page_commands(viewer.scene_html([m])))
    np.testing.assert_allclose(placed["/meshcat/goals/0/point"][:3, 3], goal.value)
    assert viewer.layout([m]).bounds[1, 2] >= 0.4


def test_a_plan_s_motion_carries_its_goal_and_wheels(system):
    problem = dcji_pin.Problem.from_system(system)
    result = dcji_pin.plan(problem, dcji_pin.PlannerOptions(steps=40, tol=1e-8))
    m = viewer.Motion.from_plan(result, "dc")
    assert m.goal.kind == "base_pose" and m.traced_frames == ("wheel_1", "wheel_2", "wheel_3")
    np.testing.assert_array_equal(m.goal.value, problem.goal)
    # the path drawn ends where the plan put the base: at the goal's (x, y)
    part = viewer.layout([m]).motions[0]
    np.testing.assert_allclose(part.path[-1, :2], problem.goal[:2], atol=1e-6)
    tiago = dcji_pin.load("tiago")
    goal = viewer.Goal(tiago.output_map.spec.type, (1.0, 0.2, 0.9))
    assert goal.kind == "frame_position" and goal.position[2] == 0.9
    assert viewer.constrained_frames(tiago) == ("wheel_left_joint", "wheel_right_joint")


def test_page_is_self_contained_and_plays_the_motion(system, robot):
    m = motion(system)
    html = viewer.scene_html([m], fps=20)
    # no server and no network: the viewer script is inlined; the only URL is an XML namespace
    assert "<script src" not in html and "<link" not in html
    assert set(re.findall(r"https?://[^\s\"'<>)]+", html)) <= {"http://www.w3.org/1999/xhtml"}
    # run one after another, in the order sent
    feed = html.split("var viewer = new MeshCat.Viewer")[1]
    assert feed.count("chain = chain.then(() => fetch(") == len(page_commands(html))
    commands = page_commands(html)
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert commands[-1] is anim and anim["options"]["play"]
    geom = robot.geometry("visual")
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert set(clips) == {f"/meshcat/motions/0/robot/visuals/{g.name}"
                          for g in geom.geometryObjects}
    # keyframes every 1/fps s up to T, each at the geometry's placement by forward kinematics
    traj = m.trajectory
    clip = clips["/meshcat/motions/0/robot/visuals/link_2_0"]
    position = next(t for t in clip["tracks"] if t["name"] == ".position")
    times = np.array([k["time"] for k in position["keys"]]) / clip["fps"]
    np.testing.assert_allclose(times, np.arange(41) / 20, atol=1e-12)
    data, gdata = robot.model.createData(), geom.createData()
    gid = geom.getGeometryId("link_2_0")
    for k in (0, 7, 40):
        c = np.array([np.interp(times[k], traj.t, traj.c[:, j]) for j in range(robot.nv)])
        pin.forwardKinematics(robot.model, data, robot.q_from_coordinates(c))
        pin.updateGeometryPlacements(robot.model, data, geom, gdata)
        np.testing.assert_allclose(position["keys"][k]["value"], gdata.oMg[gid].translation,
                                   atol=1e-6)


@pytest.mark.parametrize(("module", "pip_name"), [("meshcat", "meshcat"),
                                                  ("umsgpack", "u-msgpack-python")])
def test_missing_meshcat_is_a_viewer_error_with_an_install_hint(robot, monkeypatch, module,
                                                                pip_name):
    monkeypatch.setitem(sys.modules, module, None)  # makes `import <module>` fail
    with pytest.raises(viewer.ViewerError) as info:
        viewer.animation_html(robot, arc(robot))
    err = info.value
    assert isinstance(err, DcjiError)
    assert err.missing == module
    assert f"pip install {pip_name}" in err.hint and f"pip install {pip_name}" in str(err)
    with pytest.raises(viewer.ViewerError):
        viewer.serve(robot, arc(robot))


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


def colour_mask(image: np.ndarray, rgb, tol: float = 0.05) -> np.ndarray:
    """Pixels of exactly this colour (unlit materials), whose 2x2 block all is: solid areas.

    The erosion drops 1-pixel lines (the wheel traces, the grid) and antialiased edges.
    """
    m = np.abs(image - np.asarray(rgb)).max(axis=-1) < tol
    return m[:-1, :-1] & m[1:, :-1] & m[:-1, 1:] & m[1:, 1:]


def near(mask: np.ndarray, px, radius: float) -> int:
    """How many mask pixels lie within radius of pixel px = (column, row)."""
    rows, cols = np.nonzero(mask)
    return int(np.sum(np.hypot(cols - px[0], rows - px[1]) <= radius))


def test_browser_shows_path_start_goal_and_robot(system, robot, tmp_path):
    m = motion(system, color=MAGENTA)
    lay = viewer.layout([m])
    shot = screenshot(viewer.scene_html([m]), tmp_path, "one")
    path = colour_mask(shot, MAGENTA)
    xy = m.trajectory.xy
    start, goal = (project(lay.camera, (*xy[i], 0.0)) for i in (0, -1))
    assert near(path, start, 60) > 20, "no path colour near the start"
    assert near(path, goal, 60) > 20, "no path colour near the goal"
    # along the path (away from the robots at its ends), the path colour is where it projects
    for s in (0.3, 0.5, 0.7):
        i = round(s * (len(xy) - 1))
        assert near(path, project(lay.camera, (*xy[i], 0.0)), 8) > 0, f"path missing at {s}"
    assert near(path, project(lay.camera, (0.5, -0.1, 0.0)), 60) == 0  # nothing where it isn't
    # the goal marker: red at the pin's head, above the goal
    red = colour_mask(shot, viewer.GOAL_COLOR)
    head = project(lay.camera, (*GOAL[:2], lay.pin_height))
    assert near(red, head, 20) > 20, f"{red.sum()} goal-red pixels, none at the pin"
    # the robot in its URDF colours (lit: compare hue, not the exact colour), at the goal
    body = (0.15, 0.35, 0.85)
    chroma = shot / np.maximum(shot.sum(axis=-1, keepdims=True), 1e-6)
    blue = np.abs(chroma - np.divide(body, sum(body))).max(axis=-1) < 0.05
    assert near(blue, goal, 60) > 100


def test_browser_shows_two_cases_in_two_colours(system, tmp_path):
    left, right = motion(system, 0.2, "left"), motion(system, -0.2, "right")
    lay = viewer.layout([left, right])
    colours = [p.color for p in lay.motions]
    assert colours == [viewer.PALETTE[0], viewer.PALETTE[1]]
    shot = screenshot(viewer.scene_html([left, right]), tmp_path, "two")
    for m, colour, other in ((left, colours[0], colours[1]), (right, colours[1], colours[0])):
        mine, theirs = colour_mask(shot, colour), colour_mask(shot, other)
        xy = m.trajectory.xy
        for s in (0.35, 0.5, 0.65):
            p = project(lay.camera, (*xy[round(s * (len(xy) - 1))], 0.0))
            assert near(mine, p, 8) > 0, f"{m.label}: its colour is missing at {s}"
            assert near(theirs, p, 8) == 0, f"{m.label}: the other colour at {s}"
    # the legend tile shows both swatches
    legend = [project(lay.camera, p) for p in lay.legend_corners]
    centre = np.mean(legend, axis=0)
    for colour in colours:
        assert near(colour_mask(shot, colour), centre, np.ptp(np.array(legend)[:, 0]) / 2) > 20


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


def scene_of(html: str) -> set[tuple[str, str, bytes]]:
    """What a page leaves standing, as a browser runs it: (type, path, packed command), uuids
    blanked (they differ per run); of several set_transform / set_object of one path, or
    set_property of one property, the last."""
    last: dict[tuple[str, ...], bytes] = {}
    for c in page_commands(html):
        packed = re.sub(rb"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", b"",
                        umsgpack.packb(c))
        last[(c["type"], c.get("path", ""), c.get("property", ""))] = packed
    return {(k[0], k[1], v) for k, v in last.items()}


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads Linux's /proc/net/tcp")
def test_live_server_listens_on_loopback_only_and_shows_the_same_scene(system):
    motions = [motion(system, 0.2, "a"), motion(system, -0.2, "b")]
    live = viewer.serve_scene(motions)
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
        # the server holds the same scene as the offline page
        assert scene_of(live.visualizer.static_html()) == scene_of(viewer.scene_html(motions))
        live.draw(motions[:1], fps=10)  # a new scene replaces the old one
        assert scene_of(live.visualizer.static_html()) == scene_of(
            viewer.scene_html(motions[:1], fps=10))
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
        "from dcji_pin.display import viewer\n"
        "from dcji_pin.motion.trajectory import Trajectory\n"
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


# ----------------------------------------------------------------------------- obstacles
def obstacles():
    from dcji_pin.obstacles import Circle, Polygon

    return (Circle((0.45, 0.05), 0.07),
            Polygon(((0.0, 0.3), (0.12, 0.25), (0.2, 0.42), (0.05, 0.48))))


def with_obstacles(m: viewer.Motion, obs) -> viewer.Motion:
    return viewer.Motion(m.robot, m.trajectory, m.label, m.goal, m.traced_frames, m.color, obs)


def buffer(attribute: dict) -> np.ndarray:
    """A BufferGeometry attribute (meshcat packs numpy arrays as msgpack Ext), (count, size)."""
    dtype = {"Float32Array": np.float32, "Uint32Array": np.uint32}[attribute["type"]]
    return np.frombuffer(attribute["array"].data, dtype=dtype).reshape(-1, attribute["itemSize"])


def scene_objects(commands: list[dict]) -> dict[str, dict]:
    return {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}


def test_obstacles_are_drawn_as_solids_where_they_stand(system):
    obs = obstacles()
    m = with_obstacles(motion(system), obs)
    lay = viewer.layout([m])
    h = lay.obstacle_height
    # as tall as the robot, at least a tenth of the scene
    assert h == pytest.approx(max(viewer.layout([motion(system)]).bounds[1, 2], 0.1 * lay.scale))
    cmds = page_commands(viewer.scene_html([m]))
    objects, placed = scene_objects(cmds), transforms(cmds)
    assert sorted(p for p in objects if p.startswith("/meshcat/obstacles/")) == [
        "/meshcat/obstacles/0/edges", "/meshcat/obstacles/0/solid",
        "/meshcat/obstacles/1/edges", "/meshcat/obstacles/1/solid"]
    # the circle: a cylinder of its radius and height h, standing on the ground at its centre
    (cylinder,) = objects["/meshcat/obstacles/0/solid"]["geometries"]
    assert cylinder["type"] == "CylinderGeometry"
    assert cylinder["radiusTop"] == cylinder["radiusBottom"] == obs[0].radius
    assert cylinder["height"] == pytest.approx(h)
    M = placed["/meshcat/obstacles/0/solid"]
    # meshcat's cylinder: axis y, y in [-h/2, h/2], radius in the xz plane
    a = np.linspace(0, 2 * np.pi, 9)
    local = np.array([[r * np.cos(t), y, r * np.sin(t), 1.0] for t in a
                      for y, r in ((-h / 2, obs[0].radius), (h / 2, obs[0].radius))])
    world = (M @ local.T).T[:, :3]
    np.testing.assert_allclose(np.hypot(*(world[:, :2] - obs[0].center).T), obs[0].radius,
                               atol=1e-12)
    np.testing.assert_allclose(sorted(set(np.round(world[:, 2], 12))), [0.0, h], atol=1e-12)
    # the polygon: a closed prism over its vertices from z = 0 to h, faces facing out: its
    # volume by the divergence theorem is area × h
    (mesh,) = objects["/meshcat/obstacles/1/solid"]["geometries"]
    V = buffer(mesh["data"]["attributes"]["position"]).astype(float)
    F = buffer(mesh["data"]["index"]).astype(int)
    P = np.asarray(obs[1].vertices)
    expected = {(x, y, z) for x, y in P for z in (0.0, h)}
    got = {tuple(v) for v in np.round(V, 6)}
    assert got == {tuple(np.round(v, 6)) for v in expected}
    volume = np.sum(np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]]))) / 6
    area = 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
    assert volume == pytest.approx(area * h, rel=1e-5)
    for path in ("/meshcat/obstacles/0/solid", "/meshcat/obstacles/1/solid"):
        (material,) = objects[path]["materials"]
        r, g, b = (round(255 * v) for v in viewer.OBSTACLE_COLOR)
        assert material["color"] == (r << 16) | (g << 8) | b
    assert [e.kind for e in lay.legend][-1] == "obstacle"


def test_obstacles_are_in_view_shared_once_and_absent_when_none(system):
    from dcji_pin.obstacles import Circle

    far = Circle((1.4, -0.6), 0.2)  # away from the motion: the camera must still frame it
    m = with_obstacles(motion(system), (*obstacles(), far))
    lay = viewer.layout([m, with_obstacles(motion(system, -0.2), (far,))])
    assert lay.obstacles == (*obstacles(), far)  # shared ones once
    ring = [(*far.center + far.radius * np.array([np.cos(t), np.sin(t)]), z)
            for t in np.linspace(0, 2 * np.pi, 13) for z in (0.0, lay.obstacle_height)]
    px = np.array([project(lay.camera, p) for p in ring])
    assert np.all((px >= 0) & (px <= [WIDTH, HEIGHT])), px
    assert np.all(lay.bounds[1, :2] >= np.asarray(far.center) + far.radius - 1e-9)
    # a motion without obstacles: no obstacle node, as before
    plain = page_commands(viewer.scene_html([motion(system)]))
    assert not [c for c in plain if "/obstacles" in c.get("path", "")]
    assert viewer.layout([motion(system)]).obstacles == ()


def test_read_obstacles_from_results_json():
    obs = obstacles()
    data = {"obstacles": [o.to_dict() for o in obs]}
    assert viewer.read_obstacles(data) == obs
    assert viewer.read_obstacles({"model": "diff_drive"}) == ()  # an older result: none
    bad = {"obstacles": [obs[0].to_dict(), {"type": "circle", "center": [0, 0], "radius": -1}]}
    with pytest.raises(viewer.ResultError, match=r"obstacles\[1\].*radius"):
        viewer.read_obstacles(bad, "plan/results.json")
    with pytest.raises(viewer.ResultError, match="list"):
        viewer.read_obstacles({"obstacles": {"type": "circle"}})


def test_browser_shows_the_obstacles(system, tmp_path):
    obs = obstacles()
    m = with_obstacles(motion(system, color=MAGENTA), obs)
    lay = viewer.layout([m])
    shot = screenshot(viewer.scene_html([m]), tmp_path, "obstacles")
    # lit and translucent: compare the hue (chromaticity), as for the robot
    chroma = shot / np.maximum(shot.sum(axis=-1, keepdims=True), 1e-6)
    target = np.divide(viewer.OBSTACLE_COLOR, sum(viewer.OBSTACLE_COLOR))
    brown = np.abs(chroma - target).max(axis=-1) < 0.02
    h = lay.obstacle_height
    cylinder_top = project(lay.camera, (*obs[0].center, h))
    prism_top = project(lay.camera, (*np.mean(obs[1].vertices, axis=0), h))
    assert near(brown, cylinder_top, 10) > 100, "no obstacle colour on the cylinder"
    assert near(brown, prism_top, 10) > 100, "no obstacle colour on the prism"
    assert near(brown, project(lay.camera, (0.5, -0.1, 0.0)), 30) == 0  # the bare ground
    # the same scene without obstacles has none of it there
    plain = screenshot(viewer.scene_html([motion(system, color=MAGENTA)]), tmp_path, "plain")
    chroma = plain / np.maximum(plain.sum(axis=-1, keepdims=True), 1e-6)
    assert near(np.abs(chroma - target).max(axis=-1) < 0.02, cylinder_top, 10) == 0


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads Linux's /proc/net/tcp")
def test_live_server_shows_the_obstacles_of_the_page(system):
    motions = [with_obstacles(motion(system, 0.2, "a"), obstacles())]
    with viewer.serve_scene(motions) as live:
        assert {addr for addr, _ in listening_sockets(live.process.pid)} == {"127.0.0.1"}
        held = scene_of(live.visualizer.static_html())
        assert held == scene_of(viewer.scene_html(motions))
        assert {path for _, path, _ in held if "/obstacles/" in path} == {
            f"/meshcat/obstacles/{i}/{part}" for i in (0, 1) for part in ("solid", "edges")}


def test_a_plan_s_motion_carries_its_problem_s_obstacles(system, robot):
    from types import SimpleNamespace

    problem = dcji_pin.Problem.from_system(system, obstacles=[o.to_dict() for o in obstacles()])
    result = SimpleNamespace(problem=problem, trajectory=arc(robot))  # what from_plan reads
    m = viewer.Motion.from_plan(result, "dc")
    assert m.obstacles == obstacles() == problem.obstacles
    assert viewer.layout([m]).obstacles == obstacles()
