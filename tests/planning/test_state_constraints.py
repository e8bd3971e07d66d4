"""State and input constraints: penalties' derivatives, and plans checked on their own motion.

Every scenario is checked the way a user's robot would see it: the returned controls are
integrated by the tests' own integrator (``tests/independent.py``: DOP853 at tight
tolerances, G from [A; S]⁻¹ or the paper's closed forms), the clearances computed by
Pinocchio's forward kinematics and closed-form distances (circles, axis-aligned boxes), the
joint values and |u(t)| read from that motion on a dense grid.
"""

from __future__ import annotations

from dataclasses import replace

import independent
import numpy as np
import pinocchio as pin
import pytest
from scenarios import parking

import dcji_pin
from dcji_pin.errors import ConstraintViolation, FrameNotFound, ProblemError
from dcji_pin.motion import costs as fn
from dcji_pin.motion.rollout import Rollout
from dcji_pin.obstacles import Circle, ClearanceFrame, Polygon
from dcji_pin.planning.planner import plan
from dcji_pin.planning.problem import Problem
from dcji_pin.planning.schemes.base import Continuation
from dcji_pin.planning.state_constraints import (
    EnforceOptions,
    build,
    check_feasible,
    enforce,
    report,
    require,
)
from dcji_pin.planning.state_constraints.terms import Penalty, frame_id, frame_points

DENSE = 2001  # samples of the independent motion


# ---------------------------------------------------------------- independent geometry
def _box(x0, x1, y0, y1) -> Polygon:
    return Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def _box_sd(box: Polygon, p: np.ndarray) -> np.ndarray:
    """The closed-form signed distance of an axis-aligned box."""
    V = np.asarray(box.vertices)
    lo, hi = V.min(axis=0), V.max(axis=0)
    q = np.abs(p - 0.5 * (lo + hi)) - 0.5 * (hi - lo)
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def _sd(obstacle, p: np.ndarray) -> np.ndarray:
    if isinstance(obstacle, Circle):
        return np.hypot(p[:, 0] - obstacle.center[0], p[:, 1] - obstacle.center[1]) \
            - obstacle.radius
    return _box_sd(obstacle, p)


def _xy(system, C: np.ndarray, disc: ClearanceFrame) -> np.ndarray:
    """The disc's centre at every row of C (n, nv), by Pinocchio's forward kinematics."""
    model = system.robot.model
    data = model.createData()
    name = "base_mount" if disc.frame == "base" else disc.frame
    fid = model.getFrameId(name)
    out = np.empty((len(C), 2))
    for i, c in enumerate(C):
        pin.framesForwardKinematics(model, data, pin.integrate(model, pin.neutral(model), c))
        out[i] = data.oMf[fid].act(np.asarray(disc.offset))[:2]
    return out


def _motion(problem, lam):
    """(t, c (n, nv), u (n, m)) of λ's controls on the tests' own integration."""
    t = np.linspace(0.0, problem.basis.T, DENSE)
    sol = independent.integrate(problem, lam, t_eval=t)
    u = np.array([problem.basis.u(lam, ti) for ti in t])
    return t, sol.y.T, u


def _min_clearance(problem, lam) -> float:
    _, C, _ = _motion(problem, lam)
    return min(float(np.min(_sd(o, _xy(problem.system, C, d)) - d.radius))
               for o in problem.obstacles for d in problem.clearance_frames)


def _end_error(problem, lam) -> float:
    sol = independent.integrate(problem, lam)
    return float(np.linalg.norm(independent.output(problem.system, sol.y[:, -1])
                                - problem.goal))


def _plain(problem):
    """The problem without its state constraints (same goal, basis, start)."""
    return replace(problem, obstacles=(), joint_limits=False, u_max=None)


def _constrained(problem, method="imbalanced", **kw):
    """(the plain plan, λ after the constraint stage run from it, the stage's record)."""
    result = plan(_plain(problem))
    ctx = Continuation(problem, result.options, None)
    ctx.use_grid(result.steps)
    lam, E, record = enforce(ctx, result.lam, None, EnforceOptions(method=method, **kw))
    assert np.linalg.norm(E.K - problem.goal) < result.options.tol
    return result, lam, record


# ---------------------------------------------------------------- scenarios
@pytest.fixture(scope="module")
def trident():
    return dcji_pin.load("trident_snake_body")


GAP = 0.15  # half-width of the trident's gap [m]
FRAMES = ([ClearanceFrame(f"wheel_{i}", 0.02) for i in (1, 2, 3)]
          + [ClearanceFrame(f"motor_{i}", 0.012) for i in (1, 2, 3)]
          + [ClearanceFrame(f"link_{i}", 0.004, (0.06, 0.0, 0.0)) for i in (1, 2, 3)])


def _gap(system) -> Problem:
    """The trident snake drives 1 m through a 0.3 m gap between two walls at x ∈ [0, 0.1]."""
    walls = [_box(0.0, 0.1, GAP, 0.6), _box(0.0, 0.1, -0.6, -GAP)]
    return Problem.from_system(system, goal=(1.0, 0.0, 0.0), obstacles=walls,
                               clearance_frames=FRAMES, margin=0.01)


@pytest.mark.parametrize("method", ["imbalanced", "nullspace"])
def test_diff_drive_parks_between_two_obstacles(diff_drive, method):
    problem = parking(diff_drive)
    result, lam, _ = _constrained(problem, method)
    assert _min_clearance(problem, result.lam) < -0.1  # the plain plan drives through one
    assert _min_clearance(problem, lam) >= 0.0  # the constrained one keeps clear
    assert _min_clearance(problem, lam) >= problem.margin - 2e-3  # and about its margin
    assert _end_error(problem, lam) < 1e-6


def test_trident_passes_a_gap_narrower_than_its_plain_sweep(trident):
    problem = _gap(trident)
    result, lam, _ = _constrained(problem)
    # the plain motion's sweep where it crosses the walls' x range is wider than the gap
    _, C, _ = _motion(problem, result.lam)
    ys = []
    for d in FRAMES:
        p = _xy(trident, C, d)
        inside = (p[:, 0] > 0.0) & (p[:, 0] < 0.1)
        ys.append(np.abs(p[inside, 1]) + d.radius)
    assert np.max(np.concatenate(ys)) > GAP
    assert _min_clearance(problem, result.lam) < 0.0
    assert _min_clearance(problem, lam) >= 0.0
    assert _end_error(problem, lam) < 1e-6


def test_joint_limits_keep_the_links_from_folding_through(trident):
    problem = Problem.from_system(trident, joint_limits=True)  # the paper's goal
    result, lam, _ = _constrained(problem)
    lo, hi = -3.14159, 3.14159  # urdf/trident_snake.urdf
    joints = [trident.robot.coordinate_index(f"joint_{i}") for i in (1, 2, 3)]
    _, C_plain, _ = _motion(problem, result.lam)
    assert C_plain[:, joints].min() < lo - 0.1  # without limits the link folds through
    _, C, _ = _motion(problem, lam)
    assert C[:, joints].min() >= lo and C[:, joints].max() <= hi
    assert _end_error(problem, lam) < 1e-6


def test_input_bounds(diff_drive):
    plain = Problem.from_system(diff_drive)
    base = plan(plain)
    u_peak = np.abs(_motion(plain, base.lam)[2]).max(axis=0)
    u_max = 0.8 * u_peak
    problem = Problem.from_system(diff_drive, u_max=u_max)
    _, lam, _ = _constrained(problem)
    _, _, U = _motion(problem, lam)
    assert np.all(np.abs(U).max(axis=0) <= u_max)
    assert _end_error(problem, lam) < 1e-6


def test_report_matches_the_independent_clearance(diff_drive):
    problem = parking(diff_drive)
    result = plan(_plain(problem))
    entries = report(problem, result.trajectory, result.certificate.motion)
    assert [e["kind"] for e in entries] == ["clearance", "clearance"]
    near = min(entries, key=lambda e: e["slack"])
    assert near["obstacle"] == {"type": "circle", "center": [0.65, 0.4], "radius": 0.15}
    assert not near["satisfied"]
    # the report's dense minimum agrees with the independent motion's (both dense grids)
    assert near["min_clearance"] == pytest.approx(_min_clearance(problem, result.lam), abs=2e-4)
    assert 0.0 <= near["t"] <= problem.basis.T
    with pytest.raises(ConstraintViolation, match="circle") as info:
        require(entries)  # a plan that violates a constraint is no success
    assert info.value.worst == near["slack"]


# ---------------------------------------------------------------- failures are explicit
def test_goal_inside_an_obstacle(diff_drive):
    problem = Problem.from_system(diff_drive, obstacles=[Circle((0.0, 0.3), 0.05)])
    with pytest.raises(ConstraintViolation, match="goal is inside") as info:
        check_feasible(problem)
    assert info.value.worst == pytest.approx(-0.05)


def test_start_in_collision(diff_drive):
    problem = Problem.from_system(diff_drive, obstacles=[_box(-0.1, 0.1, -0.1, 0.05)])
    with pytest.raises(ConstraintViolation, match="start is in collision") as info:
        check_feasible(problem)
    assert info.value.worst == pytest.approx(-0.05)
    assert info.value.t == 0.0


def test_input_bounds_too_small_for_the_distance(diff_drive):
    # wheel radius 0.05 m: the base moves at most 0.05 u_max; 0.3 m in T = 10 s needs 0.6
    problem = Problem.from_system(diff_drive, u_max=0.5)
    with pytest.raises(ConstraintViolation, match=r"at most 0\.025 m/s"):
        check_feasible(problem)
    check_feasible(Problem.from_system(diff_drive, u_max=0.7))  # no conclusion: no error


def test_a_wall_across_the_way_is_a_constraint_violation(diff_drive):
    problem = Problem.from_system(diff_drive, obstacles=[_box(-50.0, 50.0, 0.14, 0.16)])
    check_feasible(problem)  # start and goal are clear: only planning can tell
    with pytest.raises(ConstraintViolation) as info:
        _constrained(problem, max_iterations=15)
    assert "polygon" in info.value.constraint and info.value.worst < 0.02


# ---------------------------------------------------------------- derivatives
def _random_nodes(system, n=7, seed=0):
    rng = np.random.default_rng(seed)
    c = rng.uniform(-0.6, 0.6, (n, system.nv))
    q = np.array([system.robot.q_from_coordinates(ci) for ci in c])
    return np.linspace(0, 1, n), c, q, rng.uniform(-2, 2, (n, system.m))


def _all_constraints(system):
    kw = {"clearance_frames": [ClearanceFrame("wheel_1", 0.05, (0.03, 0.02, 0.0)),
                               ("base", 0.1)],
          "obstacles": [Circle((0.3, 0.2), 0.2), _box(-0.2, 0.1, -0.5, -0.25)],
          "margin": 0.5, "joint_limits": True, "u_max": [1.5, 1.0, 0.8]}
    return Problem.from_system(system, **kw)


def test_penalty_partials_against_central_differences(trident):
    problem = _all_constraints(trident)
    t, c, q, u = _random_nodes(trident)
    c[:, 3:] = np.random.default_rng(1).uniform(-3.0, 3.0, (len(c), 3))  # near the limits
    q = np.array([trident.robot.q_from_coordinates(ci) for ci in c])
    robot, h = trident.robot, 1e-6
    kinds = set()
    for con in build(problem):
        pen = Penalty(con, 1.0)
        ell, l_c, l_u = pen.terms(trident, t, c, q, u)
        if not np.any(ell > 0):
            continue
        kinds.add(con.kind)
        for k in range(trident.nv):
            dc = np.zeros(trident.nv)
            dc[k] = h
            cp, cm = c + dc, c - dc
            qp = np.array([robot.q_from_coordinates(x) for x in cp])
            qm = np.array([robot.q_from_coordinates(x) for x in cm])
            fd = (pen.terms(trident, t, cp, qp, u)[0]
                  - pen.terms(trident, t, cm, qm, u)[0]) / (2 * h)
            np.testing.assert_allclose(l_c[:, k], fd, rtol=1e-5, atol=1e-8)
        for k in range(trident.m):
            du = np.zeros(trident.m)
            du[k] = h
            fd = (pen.terms(trident, t, c, q, u + du)[0]
                  - pen.terms(trident, t, c, q, u - du)[0]) / (2 * h)
            np.testing.assert_allclose(l_u[:, k], fd, rtol=1e-5, atol=1e-8)
    assert kinds == {"clearance", "joint_limit", "input_bound"}


def test_frame_point_jacobian_with_an_offset(trident):
    *_, q, _ = _random_nodes(trident, 3, seed=4)
    fid = frame_id(trident, "link_2")
    offset = (0.06, -0.01, 0.02)
    _, Jp = frame_points(trident, q, fid, offset)
    for i in range(len(q)):
        fd = trident.robot.central_difference(
            lambda qq: frame_points(trident, qq[None], fid, offset, False)[0][0], q[i])
        np.testing.assert_allclose(Jp[i], fd, atol=1e-8)


def test_penalty_integral_gradient_against_differences(trident):
    """∇z(λ) (the running cost through the RK4 sensitivities) against central differences."""
    problem = _all_constraints(trident)
    rollout = Rollout(trident, problem.basis, problem.c0, steps=40)
    lam = 0.4 * np.random.default_rng(2).normal(size=rollout.s)
    pens = [Penalty(con, 1.0) for con in build(problem)]
    cv = fn.evaluate(rollout, lam, pens)
    assert np.sum(cv.values > 0) >= 3
    _gradient_matches_differences(rollout, lam, pens, cv, rtol=1e-5, atol=1e-10)


def _gradient_matches_differences(rollout, lam, costs, cv, rtol: float, atol: float) -> None:
    """cv.gradient (k, s) against central differences of the costs' values in each λ_j."""
    h = 1e-6
    for k in range(rollout.s):
        d = np.zeros(rollout.s)
        d[k] = h
        fd = (fn.evaluate(rollout, lam + d, costs, gradient=False).values
              - fn.evaluate(rollout, lam - d, costs, gradient=False).values) / (2 * h)
        np.testing.assert_allclose(cv.gradient[:, k], fd, rtol=rtol, atol=atol)


# ---------------------------------------------------------------- problem data
def test_problem_validation(diff_drive, trident):
    with pytest.raises(ProblemError, match="u_max"):
        Problem.from_system(diff_drive, u_max=[1.0, 2.0, 3.0])
    with pytest.raises(ProblemError, match="u_max"):
        Problem.from_system(diff_drive, u_max=[1.0, -2.0])
    with pytest.raises(ProblemError, match="joint_limits"):
        Problem.from_system(diff_drive, joint_limits=True)  # continuous wheels: no limits
    with pytest.raises(FrameNotFound):
        Problem.from_system(trident, obstacles=[Circle((1, 1), 0.1)],
                            clearance_frames=[("wheel_9", 0.1)])
    with pytest.raises(ProblemError, match="margin"):
        Problem.from_system(trident, margin=-1.0)
    p = Problem.from_system(trident)
    assert not p.has_state_constraints and build(p) == []
    p = Problem.from_system(trident, u_max=2.0)
    assert p.has_state_constraints and p.u_max.tolist() == [2.0, 2.0, 2.0]


# ---------------------------------------------------------------- command line
def test_cli_obstacles_and_bounds_reach_the_problem(tmp_path, capsys):
    from dcji_pin.cli import main
    from dcji_pin.cli.plan import problem_from_args

    args = build_args(["diff_drive", "--obstacle", "circle", "0.5", "0", "0.1",
                       "--obstacle", "polygon", "1", "1", "2", "1", "2", "2",
                       "--clearance-frame", "base", "0.1", "--margin", "0.05",
                       "--u-max", "3", "4"])
    _, problem = problem_from_args(args)
    assert problem.obstacles == (Circle((0.5, 0.0), 0.1),
                                 Polygon(((1.0, 1.0), (2.0, 1.0), (2.0, 2.0))))
    assert problem.clearance_frames == (ClearanceFrame("base", 0.1),)
    assert problem.margin == 0.05 and problem.u_max.tolist() == [3.0, 4.0]
    assert main(["plan", "diff_drive", "--obstacle", "circle", "0", "0.3", "0.05",
                 "--out", str(tmp_path / "r"), "--quiet", "--no-plots"]) == 1
    assert "goal is inside" in capsys.readouterr().err
    assert not (tmp_path / "r" / "results.json").exists()
    assert main(["plan", "diff_drive", "--obstacle", "circle", "0", "0.3",
                 "--out", str(tmp_path / "r"), "--quiet"]) == 2
    assert "circle X Y R" in capsys.readouterr().err


def build_args(argv):
    from dcji_pin.cli import build_parser

    return build_parser().parse_args(["plan", *argv])


# ---------------------------------------------------------------- model files
def _model_file(tmp_path, problem_lines: str, tail: str = ""):
    from dcji_pin.model_file import bundled_models

    src = bundled_models()["diff_drive"]
    urdf = (src.parent.parent / "urdf" / "diff_drive.urdf").as_posix()
    text = src.read_text().replace('urdf = "../urdf/diff_drive.urdf"', f'urdf = "{urdf}"')
    text = text.replace("T = 10.0\n", "T = 10.0\n" + problem_lines + "\n")
    path = tmp_path / "dd.toml"
    path.write_text(text + "\n" + tail)
    return path


def test_model_file_keys(tmp_path):
    frames = ('clearance_frames = [{ frame = "base", radius = 0.1 }, '
              '{ frame = "left_wheel", radius = 0.05, offset = [0, 0.01, 0] }]')
    path = _model_file(tmp_path, frames + '\nmargin = 0.03\nu_max = [4.0, inf]',
                       '[[problem.obstacles]]\ntype = "circle"\ncenter = [0.65, 0.4]\n'
                       'radius = 0.15\n\n[[problem.obstacles]]\ntype = "polygon"\n'
                       'vertices = [[1.2, 0.2], [1.2, 0.6], [1.5, 0.6], [1.5, 0.2]]\n')
    problem = Problem.from_system(dcji_pin.load(path))
    assert problem.obstacles == (Circle((0.65, 0.4), 0.15),
                                 _box(1.2, 1.5, 0.2, 0.6))  # clockwise, stored CCW
    assert problem.clearance_frames == (ClearanceFrame("base", 0.1),
                                        ClearanceFrame("left_wheel", 0.05, (0.0, 0.01, 0.0)))
    assert problem.margin == 0.03 and problem.u_max.tolist() == [4.0, np.inf]
    assert [c.kind for c in build(problem)] == ["clearance"] * 4 + ["input_bound"]


@pytest.mark.parametrize(("lines", "tail", "key", "shown"), [
    ("margin = -1", "", "problem.margin", "-1"),
    ("u_max = [1, -2]", "", "problem.u_max[1]", "-2"),
    ('clearance_frames = [{ frame = "base", radius = -0.1 }]', "",
     "problem.clearance_frames[0].radius", "-0.1"),
    ('clearance_frames = [{ frame = "base", size = 1 }]', "", "problem.clearance_frames[0]",
     "size"),
    ("", '[[problem.obstacles]]\ntype = "circle"\ncenter = [0, 0]\nradius = 0\n',
     "problem.obstacles[0].radius", "got 0"),
    ("", '[[problem.obstacles]]\ntype = "circle"\ncentre = [0, 0]\nradius = 0.1\n',
     "problem.obstacles[0]", "centre"),
    ("", '[[problem.obstacles]]\ntype = "square"\n', "problem.obstacles[0].type", "'square'"),
    ("", '[[problem.obstacles]]\ncenter = [0, 0]\nradius = 0.1\n', "problem.obstacles[0].type",
     "missing"),
    ("", '[[problem.obstacles]]\ntype = "polygon"\nvertices = [[0, 0], [1, 0], [2, 0]]\n',
     "problem.obstacles[0].vertices", "[2.0, 0.0]"),
    ("", '[[problem.obstacles]]\ntype = "polygon"\nvertices = [[0, 0], [1, "a"], [2, 1]]\n',
     "problem.obstacles[0].vertices[1]", "numbers"),
])
def test_model_file_errors_name_the_key(tmp_path, lines, tail, key, shown):
    from dcji_pin.errors import ModelFileError

    path = _model_file(tmp_path, lines, tail)
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(path)
    assert info.value.key == key
    assert str(path) in str(info.value) and f"[{key}]" in str(info.value)
    assert shown in info.value.reason


_CIRCLE = '[[problem.obstacles]]\ntype = "circle"\ncenter = [0.5, 0.5]\nradius = 0.1\n'


def test_misspelt_clearance_frame_in_a_model_file_names_the_file_and_the_key(tmp_path):
    path = _model_file(tmp_path, 'clearance_frames = [{ frame = "base", radius = 0.1 }, '
                                 '{ frame = "left_whel", radius = 0.05 }]', _CIRCLE)
    system = dcji_pin.load(path)
    with pytest.raises(FrameNotFound) as info:
        Problem.from_system(system)
    err = info.value
    assert (err.path, err.key, err.name) == (str(path), "problem.clearance_frames[1].frame",
                                             "left_whel")
    model = system.robot.model
    assert set(err.frames) == {"base"} | {f.name for f in model.frames}
    message = str(err)
    assert str(path) in message and "[problem.clearance_frames[1].frame]" in message
    assert "'left_whel'" in message and "left_wheel" in message
    # the Python API names no model file for frames it was given
    with pytest.raises(FrameNotFound) as info:
        Problem.from_system(system, clearance_frames=[("left_whel", 0.05)])
    assert info.value.path is None and "model file" not in str(info.value)
    assert "base" in info.value.frames


def test_misspelt_clearance_frame_on_the_command_line_names_the_option(tmp_path, capsys):
    from dcji_pin.cli import main
    from dcji_pin.cli.plan import problem_from_args
    from dcji_pin.errors import OptionFrameNotFound

    argv = ["diff_drive", "--obstacle", "circle", "0.5", "0.5", "0.1",
            "--clearance-frame", "base", "0.1", "--clearance-frame", "left_whel", "0.05"]
    with pytest.raises(OptionFrameNotFound) as info:
        problem_from_args(build_args(argv))
    err = info.value
    assert (err.option, err.words, err.occurrence, err.name) == (
        "--clearance-frame", ("left_whel", "0.05"), 2, "left_whel")
    assert "left_wheel" in err.frames and "base" in err.frames
    assert main(["plan", *argv, "--out", str(tmp_path / "r"), "--quiet", "--no-plots"]) == 2
    stderr = capsys.readouterr().err
    assert "--clearance-frame left_whel 0.05" in stderr and "'left_whel' not found" in stderr
    assert "left_wheel" in stderr and "model file" not in stderr


# ---------------------------------------------------------------- through plan()
def test_plan_keeps_the_constraints_and_the_end_point(diff_drive):
    """plan() itself: the constraint stage, the certification, the report, all checked on the
    tests' own integration of the returned controls."""
    problem = parking(diff_drive)
    result = plan(problem)
    assert result.success
    assert _end_error(problem, result.lam) < result.options.tol_continuous
    own = _min_clearance(problem, result.lam)
    assert own >= 0.0
    reported = min(e["slack"] for e in result.constraints)
    assert reported == pytest.approx(own, abs=2e-4)
    assert result.stages["constraints"]["iterations"] >= 1


def _urdf_limits(system) -> dict[str, tuple[float, float]]:
    """{joint: (lower, upper)} read from the URDF's <limit> tags (not the planner's parse)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(system.spec.robot.urdf).getroot()
    return {j.get("name"): (float(j.find("limit").get("lower")),
                            float(j.find("limit").get("upper")))
            for j in root.iter("joint") if j.get("type") in ("revolute", "prismatic")}


@pytest.fixture(scope="module")
def joint_inputs():
    return dcji_pin.load("trident_snake_joint")


def _joint_extremes(problem, lam) -> dict[str, tuple[float, float]]:
    _, C, _ = _motion(problem, lam)
    robot = problem.system.robot
    return {name: (float(C[:, robot.coordinate_index(name)].min()),
                   float(C[:, robot.coordinate_index(name)].max()))
            for name in _urdf_limits(problem.system)}


def test_joint_inputs_keep_their_limits_on_the_paper_goal(joint_inputs):
    """The paper's Table 2 model and goal (0.5, 0.5, π) within the URDF's joint limits: the
    plain plan folds link 2 to φ2 ≈ −4.8 rad, beyond −π; the planned motion keeps every joint
    inside on the tests' own integration (eq. 44 by DOP853), with the end point certified."""
    problem = Problem.from_system(joint_inputs, joint_limits=True)
    limits = _urdf_limits(joint_inputs)
    plain = _joint_extremes(problem, plan(_plain(problem)).lam)
    assert plain["joint_2"][0] < limits["joint_2"][0] - 1.0  # the shortcut the limits forbid
    result = plan(problem)
    assert result.success
    assert result.stages["constraints"]["singular_keep"] > 0  # the second pass did it
    for name, (lo, hi) in _joint_extremes(problem, result.lam).items():
        assert lo >= limits[name][0] and hi <= limits[name][1], name
    assert _end_error(problem, result.lam) < result.options.tol_continuous


def test_without_the_singularity_penalty_the_stage_stops_at_the_guard(joint_inputs):
    """singular_keep = 0: the stage drives the motion toward a singular configuration until
    the σ guard (sigma_factor) stops it, and says so."""
    problem = Problem.from_system(joint_inputs, joint_limits=True)
    with pytest.raises(ConstraintViolation) as info:
        _constrained(problem, singular_keep=0.0)
    assert info.value.constraint.startswith("joint_2 lower limit")
    assert info.value.worst < 0.0 and "σ_min of [A; S]" in info.value.reason


def test_enforce_options_name_the_bad_field():
    for field, value in (("singular_keep", -0.1), ("singular_keep", float("nan")),
                         ("damping", -1.0), ("sigma_factor", 0.0), ("rows", "all")):
        with pytest.raises(ProblemError) as info:
            EnforceOptions(**{field: value}).validate()
        assert info.value.field == field


def test_sigma_min_vanishes_where_eq_44_is_singular(joint_inputs):
    """σ_min(N(q)) is zero where the paper's a(φ) of eq. (44) is (φ1 = φ2 = φ3 = π: the
    wheels fold onto the body's centre), positive at the start."""
    from dcji_pin.planning.state_constraints.singular import sigma_min
    from dcji_pin.studies.reference import trident_snake as ts

    robot = joint_inputs.robot
    folded = np.array([0.2, -0.1, 0.3, np.pi, np.pi, np.pi])
    assert ts.a_phi(folded) == pytest.approx(0.0, abs=1e-9)
    assert sigma_min(joint_inputs, ts.model_q_from_paper(robot, folded)) < 1e-9
    assert sigma_min(joint_inputs, ts.model_q_from_paper(robot, np.zeros(6))) > 0.1


def test_sigma_gradient_against_central_differences(joint_inputs):
    from dcji_pin.planning.state_constraints.singular import sigma_gradient, sigma_min

    robot, h = joint_inputs.robot, 1e-6
    for c in np.random.default_rng(5).uniform(-2.5, 2.5, (4, joint_inputs.nv)):
        s, grad = sigma_gradient(joint_inputs, c)
        fd = np.array([(sigma_min(joint_inputs, robot.q_from_coordinates(c + h * e))
                        - sigma_min(joint_inputs, robot.q_from_coordinates(c - h * e)))
                       / (2 * h) for e in np.eye(joint_inputs.nv)])
        assert s == pytest.approx(sigma_min(joint_inputs, robot.q_from_coordinates(c)))
        np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)


def test_singularity_penalty_gradient_against_differences(joint_inputs):
    """∇z(λ) of the singularity penalty through the RK4 sensitivities, against central
    differences, at the plain plan of the paper's goal (σ_min small on part of the motion)."""
    from dcji_pin.planning.state_constraints.singular import SingularityPenalty, sigma_min

    problem = Problem.from_system(joint_inputs)
    lam = plan(problem).lam
    rollout = Rollout(joint_inputs, problem.basis, problem.c0, steps=40)
    traj = rollout.evaluate(lam, jacobian=False, metric=False, trajectory=True).trajectory
    sig = [sigma_min(joint_inputs, joint_inputs.robot.q_from_coordinates(c)) for c in traj.c]
    pen = [SingularityPenalty(1.5 * min(sig))]  # active where σ < 3 σ_min
    cv = fn.evaluate(rollout, lam, pen)
    assert cv.values[0] > 0
    _gradient_matches_differences(rollout, lam, pen, cv, rtol=1e-4, atol=1e-9)


def test_cli_plan_writes_the_constraints(tmp_path, capsys):
    import json

    from dcji_pin.cli import main

    out = tmp_path / "r"
    assert main(["plan", "diff_drive", "--goal", "1", "0.4", "0", "--obstacle", "circle",
                 "0.65", "0.4", "0.15", "--obstacle", "circle", "1.35", "0.4", "0.15",
                 "--clearance-frame", "base", "0.1", "--quiet", "--no-plots",
                 "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    data = json.loads((out / "results.json").read_text())
    worst = min(data["constraints"], key=lambda e: e["slack"])
    assert worst["satisfied"] and worst["kind"] == "clearance"
    assert f"min clearance {worst['slack']:.4g} m" in summary and ": ok" in summary
    problem = parking(dcji_pin.load("diff_drive"))
    assert _min_clearance(problem, np.asarray(data["lam"])) >= 0.0


def test_plan_with_the_energy_objective_keeps_clear(diff_drive):
    """--optimize energy on top of the constraints: the optimiser's soft ``keep`` penalties
    (Penalty's default factor 2) hold the accurate motion clear."""
    from dcji_pin.planning.options import PlannerOptions

    problem = parking(diff_drive)
    result = plan(problem, PlannerOptions(optimize="energy"))
    assert _min_clearance(problem, result.lam) >= 0.0
    assert _end_error(problem, result.lam) < result.options.tol_continuous


def test_unbounded_inputs_leave_the_plan_alone(diff_drive):
    problem = Problem.from_system(diff_drive, u_max=float("inf"))
    assert problem.has_state_constraints and build(problem) == []
    result, lam, record = _constrained(problem)
    assert record["iterations"] == 0 and np.array_equal(lam, result.lam)
