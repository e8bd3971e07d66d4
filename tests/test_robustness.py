"""Robustness: every bad input ends in a specific exception that carries its data, and on the
command line in one line on stderr with a non-zero exit code; singular Jacobians are caught;
results are written atomically and reproduced bit for bit; Ctrl-C ends cleanly.

The catalogue of bad inputs, with the tests of each (here and elsewhere), is on the docs'
robustness page (docs/robustness.md). Cases already covered by ``tests/test_model_files.py``,
``tests/cli/test_cli_model.py``, ``tests/cli/test_cli_view.py`` and
``tests/display/test_viewer.py`` are not repeated here.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import subprocess
import sys
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from toml_writer import write_model

import dcji_pin
from dcji_pin.cli import EXIT_INTERRUPTED, EXIT_USER_ERROR, main
from dcji_pin.errors import (
    ConstraintRankError,
    Diverged,
    IntegrationError,
    IterationLimit,
    ModelError,
    ModelFileError,
    ProblemError,
    SingularInputError,
    SingularJacobian,
    SingularMatrixError,
    UnsupportedJoint,
    URDFError,
)
from dcji_pin.motion.basis import LegendreBasis, TrigBasis
from dcji_pin.motion.rollout import Rollout
from dcji_pin.motion.tape import stage
from dcji_pin.planning.inverses import Damped, DynamicallyConsistent, MoorePenrose, make_inverse
from dcji_pin.planning.planner import PlannerOptions, PlanResult, Problem, plan
from dcji_pin.results import io as dio

ROOT = Path(__file__).resolve().parents[1]
TRIDENT = ROOT / "urdf" / "trident_snake.urdf"
PLAIN = {"restarts": 0, "rest_perturbation": 0.0}
"""The plain scheme: no bent paths, no start-at-rest rule (tests of the scheme's own failures)."""
DIFF_DRIVE = ROOT / "urdf" / "diff_drive.urdf"
EXIT_PLANNING_FAILED = 1  # dcji_pin.cli.plan: the planner failed


# ------------------------------------------------------------------ helpers
def diff_drive(**problem) -> dict:
    """The differential drive (wheel-speed inputs) with no lam0: it starts at rest."""
    return {
        "name": "dd_test",
        "robot": {"urdf": str(DIFF_DRIVE)},
        "constraints": [{"type": "rolling", "joint": j, "radius": 0.05}
                        for j in ("left_wheel_joint", "right_wheel_joint")],
        "inputs": [{"joint": "left_wheel_joint"}, {"joint": "right_wheel_joint"}],
        "output": {"type": "base_pose"},
        "problem": {"goal": [0.3, 0.3, 0.0], "T": 10.0, **problem},
    }


def trident_joint(**problem) -> dict:
    return {
        "name": "tj_test",
        "robot": {"urdf": str(TRIDENT)},
        "constraints": [{"type": "no_slip", "frame": f"wheel_{i}", "axis": "y"}
                        for i in (1, 2, 3)],
        "inputs": [{"joint": f"joint_{i}"} for i in (1, 2, 3)],
        "output": {"type": "base_pose"},
        "problem": {"goal": [0.5, 0.5, "pi"], "T": 2.0, **problem},
    }


def parallel_rows() -> dict:
    """Two no-slip rows at vertex 1 (frames link_1, motor_1): rank 2, except at φ1 = 0 where
    they are parallel (rank 1). From φ1 = 0.5 the constant input φ̇1 = −1 (raw trig basis,
    0 harmonics: u = λ) reaches φ1 = 0 at t = 0.5, a node of every grid with an even number
    of steps (or a midpoint)."""
    return {
        "name": "parallel_rows",
        "robot": {"urdf": str(TRIDENT)},
        "constraints": [{"type": "no_slip", "frame": "link_1", "axis": "y"},
                        {"type": "no_slip", "frame": "motor_1", "axis": "y"}],
        "inputs": [{"joint": "joint_1"}, {"joint": "joint_2"}, {"joint": "joint_3"},
                   {"frame": "base_link", "component": "wz"}],
        "output": {"type": "base_pose"},
        "problem": {"q0": {"joint_1": 0.5}, "goal": [0.1, 0.0, 0.0], "T": 1.0,
                    "basis": {"family": "trig", "harmonics": 0, "normalized": False},
                    "lam0": [-1.0, 0.0, 0.0, 0.0]},
    }


@functools.cache
def system(name: str):
    return dcji_pin.load(name)


def one_error_line(capfd, prefix: str = "dcji-pin: error: ") -> str:
    """stderr (file-descriptor level) is exactly one line, no traceback; stdout is empty."""
    captured = capfd.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and "Warning" not in captured.err
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]


def no_leftovers(folder: Path) -> None:
    """No temporary files or folders (``.<name>.*.tmp`` / ``.old``) are left in ``folder``."""
    left = [p.name for p in folder.iterdir() if p.name.startswith(".")]
    assert left == [], left


def plan_args(model: str, out: Path, *extra: str) -> list[str]:
    return ["plan", model, "--quiet", "--no-plots", "--out", str(out), *extra]


# ====================================================================== model files, CLI
@pytest.mark.parametrize(("case", "words"), [
    ("unknown key", "[robot]: unknown key(s) colour"),
    ("wrong type", "[problem.basis.harmonics]: expected int"),
    ("missing field", "missing required key(s) output"),
    ("nan goal", "[problem.goal[0]]: must be finite"),
    ("inf radius", "[constraints[0].radius]: must be finite"),
    ("not utf-8", "not UTF-8"),
    ("missing urdf", "no such file"),
    ("empty urdf", "cannot be parsed"),
    ("binary urdf", "cannot be parsed"),
    ("floating joint", "JointModelFreeFlyer"),
    ("unknown wheel frame", "frame 'wheel_9' not found; valid frames:"),
    ("no inputs left", "the constraints leave no inputs"),
    ("input count", "3 inputs named, but nv - rank A = 5 - 3 = 2"),
    ("singular inputs at q0", "the input choice is singular at q ="),
])
def test_bad_model_files_are_one_line_on_the_command_line(capfd, tmp_path, case, words):
    data = diff_drive()
    if case == "unknown key":
        data["robot"]["colour"] = "red"
    elif case == "wrong type":
        data["problem"]["basis"] = {"harmonics": "two"}
    elif case == "missing field":
        del data["output"]
    elif case == "nan goal":
        data["problem"]["goal"] = [math.nan, 0.0, 0.0]
    elif case == "inf radius":
        data["constraints"][0]["radius"] = math.inf
    elif case == "missing urdf":
        data["robot"]["urdf"] = str(tmp_path / "nowhere.urdf")
    elif case in ("empty urdf", "binary urdf", "floating joint"):
        urdf = tmp_path / "robot.urdf"
        if case == "empty urdf":
            urdf.write_text("")
        elif case == "binary urdf":
            urdf.write_bytes(bytes(range(256)) * 2)
        else:
            urdf.write_text('<robot name="r"><link name="a"/><link name="b"/>'
                            '<joint name="free" type="floating"><parent link="a"/>'
                            '<child link="b"/></joint></robot>')
        data["robot"]["urdf"] = str(urdf)
    elif case == "unknown wheel frame":
        data = trident_joint()
        data["constraints"][1]["frame"] = "wheel_9"
    elif case == "no inputs left":
        data["constraints"] += [{"type": "no_slip", "frame": "caster", "axis": "x"},
                                {"type": "no_slip", "frame": "caster", "axis": "y"}]
    elif case == "input count":
        data["inputs"].append({"frame": "base_link", "component": "vx"})
    elif case == "singular inputs at q0":
        data = trident_joint(q0={"joint_1": "2*pi/3", "joint_3": "-2*pi/3"})
    path = write_model(tmp_path, data)
    if case == "not utf-8":
        path.write_bytes(path.read_bytes().replace(b'"dd_test"', b'"dd\xff"'))
    assert main(["model", str(path)]) == EXIT_USER_ERROR
    line = one_error_line(capfd)
    assert words in line


# ========================================================================= model files, API
@pytest.mark.parametrize(("where", "value", "key"), [
    (("problem", "goal"), [0.0, math.nan, 0.0], "problem.goal[1]"),
    (("problem", "goal"), [0.0, 0.0, "1e999"], "problem.goal[2]"),
    (("problem", "q0"), {"x": math.nan}, "problem.q0.x"),
    (("problem", "lam0"), [0.0] * 9 + [math.inf], "problem.lam0[9]"),
    (("robot", "lock_values"), {"left_wheel_joint": math.nan}, "robot.lock_values"
                                                               ".left_wheel_joint"),
])
def test_non_finite_numbers_in_a_model_file_name_their_key(tmp_path, where, value, key):
    data = diff_drive()
    data[where[0]][where[1]] = value
    path = write_model(tmp_path, data)
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(path)
    assert info.value.path == str(path)
    assert info.value.key == key and "must be finite" in info.value.reason


def test_a_model_file_that_is_not_utf8_is_a_model_file_error(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "Größe"\n'.encode("latin-1"))
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(path)
    assert (info.value.path, info.value.key) == (str(path), "")
    assert "not UTF-8" in info.value.reason


def test_a_joint_that_is_not_1_dof_is_a_model_error(tmp_path):
    urdf = tmp_path / "free.urdf"
    urdf.write_text('<robot name="r"><link name="a"/><link name="b"/>'
                    '<joint name="free" type="floating"><parent link="a"/><child link="b"/>'
                    '</joint></robot>')
    data = diff_drive()
    data["robot"]["urdf"] = str(urdf)
    with pytest.raises(ModelError) as info:
        dcji_pin.load(write_model(tmp_path, data))
    assert isinstance(info.value, UnsupportedJoint)
    assert "joint 'free'" in str(info.value) and "lock_joints" in str(info.value)


def test_empty_and_binary_urdfs_are_urdf_errors(tmp_path):
    for name, content in (("empty.urdf", b""), ("binary.urdf", bytes(range(256)))):
        path = tmp_path / name
        path.write_bytes(content)
        with pytest.raises(URDFError) as info:
            dcji_pin.robot.model.load_robot(path)
        assert info.value.path == str(path.resolve())
        assert info.value.reason.startswith("cannot be parsed")


def test_a_non_finite_configuration_is_a_problem_error():
    s = system("diff_drive")
    for bad in (math.nan, math.inf):
        q = s.q0().copy()
        q[2] = bad
        for method in (s.G, s.A, s.S, s.F, s.M, s.output, s.output_jacobian):
            with pytest.raises(ProblemError) as info:
                method(q)
            assert info.value.field == "q" and "finite" in info.value.reason
        for method in (partial(stage, s), lambda q, u, s=s: stage(s, q, u).dGu):
            with pytest.raises(ProblemError):
                method(q, np.ones(s.m))


# ======================================================================== problems, API
@pytest.mark.parametrize(("kwargs", "field", "words"), [
    ({"goal": [0.5, 0.5, 0.0, 1.0]}, "goal", "expected 3 values (x, y, theta)"),
    ({"goal": [0.5, 0.5, -math.inf]}, "goal", "finite"),
    ({"goal": [0.5, "north", 0.0]}, "goal", "expected numbers"),
    ({"c0": np.zeros(7)}, "q0", "expected 6 coordinates (x, y, theta, joint_1"),
    ({"c0": np.full(6, math.nan)}, "q0", "finite"),
    ({"c0": {"theta": math.inf}}, "q0", "finite"),
    ({"c0": {"theta": "east"}}, "q0", "expected numbers"),
    ({"T": math.nan}, "T", "finite number > 0"),
    ({"T": math.inf}, "T", "finite number > 0"),
    ({"T": "soon"}, "T", "expected numbers"),
    ({"T": [1.0, 2.0]}, "T", "finite number > 0"),
    ({"harmonics": -1}, "harmonics", ">= 0"),
    ({"harmonics": 1.5}, "harmonics", "integer"),
    ({"harmonics": math.nan}, "harmonics", "integer"),
    ({"harmonics": True}, "harmonics", "integer"),
    ({"family": "fourier"}, "basis.family", "'trig' or 'legendre'"),
    ({"lam0": np.zeros(14)}, "lam0", "expected s = 15 numbers"),
    ({"lam0": np.r_[np.zeros(14), math.nan]}, "lam0", "finite"),
    ({"lam0": "random"}, "lam0", "'zero' or s numbers"),
    ({"lam0": ["a"] * 15}, "lam0", "expected numbers"),
])
def test_bad_problems_name_their_field(kwargs, field, words):
    """Beyond tests/planning/test_planner.py::test_problem_validation (short goal, NaN/inf goal,
    T = 0, T < 0, 5 coordinates, 3 λ's)."""
    with pytest.raises(ProblemError) as info:
        Problem.from_system(system("trident_snake_body"), **kwargs)
    err = info.value
    assert err.field == field, err
    assert words in err.reason
    given = next(iter(kwargs.values()))
    if words == "expected numbers":  # kept as given
        assert err.value is given
    elif field in ("goal", "q0", "lam0", "T") and not isinstance(given, (str, dict)):
        # the value is kept (as a list for arrays, a float for T), NaN-aware
        assert isinstance(err.value, (float, list))
        np.testing.assert_array_equal(np.asarray(err.value, dtype=float),
                                      np.asarray(given, dtype=float))


@pytest.mark.parametrize(("family", "harmonics"), [("trig", 0), ("legendre", 0)])
def test_a_basis_smaller_than_the_output_is_refused(family, harmonics):
    """The differential drive has m = 2 < r = 3: one function per input gives s = 2 < r."""
    s = system("diff_drive")
    assert (s.m, s.r) == (2, 3)
    with pytest.raises(ProblemError) as info:
        Problem.from_system(s, family=family, harmonics=harmonics)
    assert (info.value.field, info.value.value) == ("basis", 2)
    assert "s = 2 < r = 3" in info.value.reason
    # s = r is enough: the trident snake (m = r = 3) with 0 harmonics
    p = Problem.from_system(system("trident_snake_body"), family=family, harmonics=harmonics)
    assert p.basis.s == 3


def test_bases_refuse_bad_sizes_directly():
    for make, field in ((lambda: TrigBasis(1.0, 2, -1), "harmonics"),
                        (lambda: LegendreBasis(1.0, 2, -1), "degree"),
                        (lambda: TrigBasis(0.0, 2, 1), "T"),
                        (lambda: TrigBasis(math.nan, 2, 1), "T"),
                        (lambda: TrigBasis(1.0, 0, 1), "m")):
        with pytest.raises(ProblemError) as info:
            make()
        assert info.value.field == field


@pytest.mark.parametrize(("changes", "field"), [
    ({"tol": 0.0}, "tol"), ({"tol": math.inf}, "tol"),
    ({"gamma_dtheta": -0.1}, "gamma_dtheta"), ({"gamma_dtheta": math.nan}, "gamma_dtheta"),
    ({"divergence_factor": math.inf}, "divergence_factor"),
    ({"singular_rtol": math.nan}, "singular_rtol"), ({"singular_rtol": -1e-12}, "singular_rtol"),
    ({"singular_rtol": math.inf}, "singular_rtol"),
    ({"damping": math.nan}, "damping"), ({"damping": -1.0}, "damping"),
    ({"steps": 0}, "steps"), ({"steps": 2.5}, "steps"),
    ({"max_iterations": 0}, "max_iterations"),
    ({"scheme": ["euler"]}, "scheme"), ({"inverse": "pinv"}, "inverse"),
    ({"inverse": None}, "inverse"), ({"on_singular": "ignore"}, "on_singular"),
])
def test_bad_options_name_their_field(changes, field):
    """Beyond tests/planning/test_planner.py::test_options_validation (scheme, tol NaN)."""
    problem = Problem.from_system(system("trident_snake_body"))
    with pytest.raises(ProblemError) as info:
        plan(problem, PlannerOptions(**changes))
    assert info.value.field == field
    value = next(iter(changes.values()))
    assert info.value.value is value or info.value.value == value or (
        isinstance(value, float) and math.isnan(value) and math.isnan(info.value.value))


def test_too_few_rollout_steps_for_the_metric_is_a_problem_error():
    """R(λ) = Σ w_n P_nᵀ F P_n needs the quadrature to resolve the basis: a trig basis with
    k = 5 functions per input needs steps >= 5 (f(0) = f(T)); fewer gave a singular R and a
    meaningless 'singular Jacobian' or a rank error at |q| ~ 1e12."""
    problem = Problem.from_system(system("trident_snake_body"))
    assert problem.basis.k == 5
    with pytest.raises(ProblemError) as info:
        plan(problem, PlannerOptions(steps=4))
    assert (info.value.field, info.value.value) == ("steps", 4)
    assert "steps >= 5" in info.value.reason
    ro = Rollout(problem.system, problem.basis, problem.c0, 4)
    assert not ro.metric_resolved and Rollout(problem.system, problem.basis, problem.c0,
                                              5).metric_resolved
    ro.evaluate(problem.lam0, metric=False)  # K and J need no metric
    # Moore-Penrose needs no metric either: the same grid plans
    res = plan(problem, PlannerOptions(inverse="mp", steps=4))
    assert res.success


def test_rollout_refuses_bad_shapes_and_values():
    problem = Problem.from_system(system("trident_snake_body"))
    s = problem.system
    with pytest.raises(ProblemError) as info:
        Rollout(s, problem.basis, np.zeros(5))
    assert info.value.field == "q0"
    with pytest.raises(ProblemError) as info:
        Rollout(s, problem.basis, np.r_[np.zeros(5), math.nan])
    assert info.value.field == "q0"
    with pytest.raises(ProblemError) as info:
        Rollout(s, TrigBasis(2.0, 2, 1), problem.c0)  # m = 2 for a system with m = 3
    assert info.value.field == "basis"
    ro = Rollout(s, problem.basis, problem.c0, 10)
    for lam in (np.zeros(14), np.full(15, math.nan)):
        with pytest.raises(ProblemError) as info:
            ro.evaluate(lam)
        assert info.value.field == "lam"


# ====================================================================== problems, CLI plan
@pytest.mark.parametrize(("model", "args", "words"), [
    ("trident_snake_body", ["--T", "inf"], "T: the horizon must be a finite number > 0"),
    ("diff_drive", ["--basis", "legendre", "--harmonics", "0"], "basis: s = 2 < r = 3"),
    ("trident_snake_body", ["--tol", "nan"], "tol: must be a finite number > 0"),
    ("trident_snake_body", ["--gamma-dtheta", "inf"], "gamma_dtheta: must be a finite"),
    ("trident_snake_body", ["--steps", "3"], "steps: the metric R(λ) would be singular"),
    ("trident_snake_body", ["--max-iterations", "0"], "max_iterations: must be an integer >= 1"),
])
def test_bad_plan_arguments_are_one_line_and_write_nothing(capfd, tmp_path, model, args, words):
    """Beyond tests/cli/test_cli_plan.py::test_bad_input_is_one_line_exit_2_and_no_folder."""
    out = tmp_path / "out"
    assert main(plan_args(model, out, *args)) == EXIT_USER_ERROR
    line = one_error_line(capfd)
    assert words in line
    assert not out.exists()
    no_leftovers(tmp_path)


# =================================================================== singular Jacobians
def test_inverses_on_a_jacobian_with_a_zero_row():
    """J (3, 10) with a zero row: J Jᵀ and D = J R⁻¹ Jᵀ are singular by construction."""
    rng = np.random.default_rng(3)
    J = rng.standard_normal((3, 10))
    J[1] = 0.0
    Q, _ = np.linalg.qr(rng.standard_normal((10, 10)))
    R = Q @ np.diag(rng.uniform(0.5, 2.0, 10)) @ Q.T
    for inverse, matrix in ((MoorePenrose(), "J Jᵀ"), (DynamicallyConsistent(), "J R⁻¹ Jᵀ")):
        with pytest.raises(SingularMatrixError) as info:
            inverse.inverse(J, R)
        err = info.value
        assert err.matrix == matrix
        assert err.sigma_min == 0.0 and err.sigma_max > 0.0
        assert matrix in str(err)
    # the damped inverse stays finite and is an inverse on the rows J does have
    for metric in ("mp", "dc"):
        res = Damped(1e-3, metric).inverse(J, R)
        assert np.all(np.isfinite(res.Jsharp)) and res.sigma_min == 0.0
        JJ = J @ res.Jsharp
        np.testing.assert_array_equal(JJ[1], 0.0)
        np.testing.assert_allclose(JJ[np.ix_([0, 2], [0, 2])], np.eye(2), atol=1e-5)
    # a zero damping is the exact inverse again, and as singular
    with pytest.raises(SingularMatrixError):
        Damped(0.0, "mp").inverse(J)
    # nearly singular: factorable, but σ_min ≤ 1e-12 σ_max flags it (the planner's default)
    J[1] = 1e-9 * J[0] + 1e-20
    res = MoorePenrose().inverse(J)
    assert res.sigma_min <= 1e-12 * res.sigma_max


def test_make_inverse_names_the_valid_ones():
    with pytest.raises(ProblemError) as info:
        make_inverse("pinv")
    assert info.value.field == "inverse" and "mp, dc, damped" in info.value.reason


@pytest.mark.parametrize("scheme", ["homotopy", "euler", "flow"])
@pytest.mark.parametrize("inverse", ["dc", "mp"])
def test_singular_start_raises_singular_jacobian(inverse, scheme):
    """The differential drive at rest (λ0 = 0): J has a zero row (no lateral motion to first
    order), its mobility matrices have rank 2. Was a bare numpy LinAlgError."""
    problem = Problem.from_system(system("diff_drive"), lam0="zero", goal=[0.3, 0.3, 0.0])
    with pytest.raises(SingularJacobian) as info:
        plan(problem, PlannerOptions(**PLAIN, inverse=inverse, scheme=scheme, steps=10))
    err = info.value
    assert err.sigma_min == 0.0 and err.threshold > 0.0
    assert err.sigma_min <= err.threshold
    history = err.result["history"]
    assert history[0].iteration == 0
    assert history[0].error == pytest.approx(math.hypot(0.3, 0.3), rel=1e-12)
    if scheme != "flow":  # the flow counts right-hand-side evaluations as iterations
        assert err.iteration == 0
    assert "singular Jacobian at iteration" in str(err)


def test_singular_start_switches_to_the_damped_inverse_on_request():
    problem = Problem.from_system(system("diff_drive"), lam0="zero", goal=[0.3, 0.3, 0.0])
    result = plan(problem, PlannerOptions(**PLAIN, steps=10, on_singular="damp"))
    assert result.success and np.all(np.isfinite(result.lam))
    assert "singular at iteration 0" in result.events[0]
    assert "damped inverse (mu = 0.001)" in result.events[0]
    # no damping, no fallback
    with pytest.raises(SingularJacobian) as info:
        plan(problem, PlannerOptions(**PLAIN, steps=10, on_singular="damp", damping=0.0))
    assert info.value.iteration == 0


def test_damping_cannot_move_along_a_direction_the_jacobian_does_not_see():
    """Parallel parking from rest: the error (0, -0.3, 0) is orthogonal to the image of J(0),
    so the damped step is exactly zero; the plan ends at the iteration limit, not in NaN."""
    problem = Problem.from_system(system("diff_drive"), lam0="zero")
    with pytest.raises(IterationLimit) as info:
        plan(problem, PlannerOptions(**PLAIN, scheme="euler", steps=10, on_singular="damp",
                                     max_iterations=3))
    assert info.value.error == pytest.approx(0.3, rel=1e-12)
    assert [h.error for h in info.value.result["history"]] == [info.value.error] * 4


def test_rank_of_the_constraints_changing_during_a_rollout(tmp_path):
    s = dcji_pin.load(write_model(tmp_path, parallel_rows()))
    assert (s.l, s.m) == (2, 4)
    problem = Problem.from_system(s)
    for steps in (4, 200):
        with pytest.raises(ConstraintRankError) as info:
            Rollout(s, problem.basis, problem.c0, steps).evaluate(problem.lam0)
        err = info.value
        assert (err.rank, err.expected) == (1, 2)
        c = s.robot.coordinates_from_q(err.q)
        assert abs(c[s.robot.coordinate_index("joint_1")]) < 1e-12  # where the rows meet
        assert err.sigma[-1] < 1e-12
    with pytest.raises(ConstraintRankError):
        plan(problem, PlannerOptions(**PLAIN, steps=4))


def test_input_choice_turning_singular_along_the_path():
    """Joint inputs (eq. 44) driven to φ = (2π/3, 0, −2π/3) at t = T: the links are parallel."""
    s = system("trident_snake_joint")
    basis = TrigBasis(1.0, 3, 0, normalized=False)  # u = λ, constant
    lam = np.array([2 * math.pi / 3, 0.0, -2 * math.pi / 3])
    with pytest.raises(SingularInputError) as info:
        Rollout(s, basis, s.c0(), 10).evaluate(lam)
    err = info.value
    c = s.robot.coordinates_from_q(err.q)
    phi = c[[s.robot.coordinate_index(f"joint_{i}") for i in (1, 2, 3)]]
    np.testing.assert_allclose(phi, [2 * math.pi / 3, 0.0, -2 * math.pi / 3], atol=1e-12)
    assert err.sigma_min < 1e-10


def test_singular_start_and_rank_change_on_the_command_line(capfd, tmp_path):
    for data, words in ((diff_drive(), "singular Jacobian at iteration 0"),
                        (parallel_rows(), "rank of the constraints A(q) is 1, expected 2")):
        model = write_model(tmp_path, data, f"{data['name']}.toml")
        out = tmp_path / "out"
        args = plan_args(str(model), out, "--steps", "10", "--restarts", "0",
                         "--rest-perturbation", "0")
        assert main(args) == EXIT_PLANNING_FAILED
        line = one_error_line(capfd, "dcji-pin: planning failed: ")
        assert words in line and line.endswith("no result written")
        assert not out.exists()


# ============================================================ divergence, iteration limit
def test_divergence_raises_diverged_with_the_partial_history():
    problem = Problem.from_system(system("trident_snake_body"))
    opts = PlannerOptions(**PLAIN, scheme="euler", gamma_dtheta=5.0, divergence_factor=2.0,
                          steps=10)
    with pytest.raises(Diverged) as info:
        plan(problem, opts)
    err = info.value
    history = err.result["history"]
    e0 = history[0].error
    assert err.iteration == 1 and err.error > 2.0 * max(e0, 1.0)
    assert math.isfinite(err.error) and "grew beyond 2" in str(err)


def test_an_overflowing_rollout_is_diverged_without_warnings(capfd, tmp_path):
    """γΔθ = 1000 throws λ so far that the rollout overflows: Diverged, with the error NaN
    and no RuntimeWarning printed (the CLI's one line stays one line)."""
    problem = Problem.from_system(system("trident_snake_body"))
    with pytest.raises(Diverged) as info:
        plan(problem, PlannerOptions(**PLAIN, scheme="euler", gamma_dtheta=1e3))
    assert info.value.iteration == 1 and math.isnan(info.value.error)
    assert "non-finite" in str(info.value)
    assert capfd.readouterr().err == ""
    out = tmp_path / "out"
    args = plan_args("trident_snake_body", out, "--scheme", "euler", "--gamma-dtheta", "1000")
    assert main(args) == EXIT_PLANNING_FAILED
    assert "diverged at iteration 1" in one_error_line(capfd, "dcji-pin: planning failed: ")
    assert not out.exists()


def test_iteration_limit_of_the_homotopy_keeps_the_history():
    """Euler's: tests/planning/test_planner.py::test_iteration_limit_keeps_the_history; the CLI's:
    tests/cli/test_cli_plan.py::test_planner_failure_exits_1_with_one_line_and_writes_nothing."""
    problem = Problem.from_system(system("trident_snake_body"))
    with pytest.raises(IterationLimit) as info:
        plan(problem, PlannerOptions(**PLAIN, max_iterations=3, steps=10))
    err = info.value
    history = err.result["history"]
    assert err.iterations == 3 and err.tol == 1e-9 and err.error > err.tol
    assert [h.iteration for h in history] == [0, 1, 2, 3]
    assert all(math.isfinite(h.error) for h in history)


# ================================================================ NaN is never a success
@functools.cache
def small_plan() -> PlanResult:
    return plan(Problem.from_system(system("trident_snake_body")),
                PlannerOptions(**PLAIN, steps=10))


def test_a_result_with_nan_is_never_a_success():
    result = small_plan()
    assert result.success
    nan_lam = result.lam.copy()
    nan_lam[3] = math.nan
    for changes in ({"final_error": math.nan}, {"final_error": math.inf},
                    {"final_error": -math.inf}, {"lam": nan_lam},
                    {"final_error": result.options.tol}):
        assert not dataclasses.replace(result, **changes).success, changes
    assert result.to_dict()["success"] is True
    assert dataclasses.replace(result, lam=nan_lam).to_dict()["success"] is False
    spoiled = dataclasses.replace(result.certificate, continuous_error=math.nan)
    assert not dataclasses.replace(result, certificate=spoiled).success


def test_plan_refuses_a_non_finite_continuous_motion(monkeypatch):
    """If the accurate integration of the returned controls came out non-finite, plan raises
    IntegrationError instead of returning a result."""
    import dcji_pin.planning.certify as certify_module

    integrate = certify_module.integrate

    def spoiled(*args, **kwargs):
        motion = integrate(*args, **kwargs)
        return dataclasses.replace(motion, y_T=np.full_like(motion.y_T, math.nan))

    monkeypatch.setattr(certify_module, "integrate", spoiled)
    with pytest.raises(IntegrationError) as info:
        plan(Problem.from_system(system("trident_snake_body")), PlannerOptions(steps=10))
    assert "not finite" in str(info.value) and info.value.steps == 10


# ============================================================================ Ctrl-C
def test_keyboard_interrupt_in_the_progress_callback_propagates():
    seen = []

    def progress(rec):
        seen.append(rec.iteration)
        if rec.iteration == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        plan(Problem.from_system(system("trident_snake_body")), PlannerOptions(steps=10),
             progress)
    assert seen == [0, 1, 2]


def test_ctrl_c_during_plan_exits_130_and_writes_nothing(capfd, tmp_path, monkeypatch):
    from dcji_pin.cli import plan as cli_plan

    def interrupt(rec):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_plan, "_progress_line", interrupt)
    out = tmp_path / "out"
    args = ["plan", "trident_snake_body", "--no-plots", "--steps", "10", "--out", str(out)]
    assert main(args) == EXIT_INTERRUPTED
    line = one_error_line(capfd, "dcji-pin: interrupted")
    assert "no result written" in line
    assert not out.exists()
    no_leftovers(tmp_path)


# ============================================================== atomic files and folders
def test_atomic_directory_leaves_no_folder_on_error(tmp_path):
    target = tmp_path / "result"
    for exc in (RuntimeError("boom"), KeyboardInterrupt()):
        with pytest.raises(type(exc)), dio.atomic_directory(target) as tmp:
            (tmp / "half.csv").write_text("t,x\n0,")
            assert tmp.parent == tmp_path and tmp != target
            raise exc
        assert not target.exists()
        no_leftovers(tmp_path)


def test_atomic_directory_keeps_the_old_folder_on_error_and_replaces_it_on_success(tmp_path):
    target = tmp_path / "result"
    target.mkdir()
    (target / "results.json").write_text('{"old": true}')
    (target / "sub").mkdir()
    (target / "sub" / "kept.txt").write_text("old")
    for exc in (RuntimeError("boom"), KeyboardInterrupt()):
        with pytest.raises(type(exc)), dio.atomic_directory(target) as tmp:
            (tmp / "results.json").write_text('{"new": true}')
            raise exc
        assert (target / "results.json").read_text() == '{"old": true}'
        assert (target / "sub" / "kept.txt").read_text() == "old"
        no_leftovers(tmp_path)
    with dio.atomic_directory(target) as tmp:
        (tmp / "results.json").write_text('{"new": true}')
        assert (target / "results.json").read_text() == '{"old": true}'  # not yet
    assert sorted(p.name for p in target.iterdir()) == ["results.json"]
    assert (target / "results.json").read_text() == '{"new": true}'
    no_leftovers(tmp_path)


def test_atomic_write_text_never_leaves_half_a_file(tmp_path, monkeypatch):
    target = tmp_path / "results.json"
    target.write_text("old")
    text = "x" * 100_000

    # 1. interrupted in the middle of writing: half the bytes went to the temporary file
    real_fdopen = os.fdopen

    class Half:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()

        def write(self, data):
            self.fh.write(data[:len(data) // 2])
            raise KeyboardInterrupt

    monkeypatch.setattr(os, "fdopen", lambda fd, mode: Half(real_fdopen(fd, mode)))
    with pytest.raises(KeyboardInterrupt):
        dio.atomic_write_text(target, text)
    monkeypatch.setattr(os, "fdopen", real_fdopen)
    assert target.read_text() == "old"
    no_leftovers(tmp_path)

    # 2. the disk fails at fsync, and at the rename
    def fail(*args):
        raise OSError(28, "No space left on device")

    for name in ("fsync", "replace"):
        monkeypatch.setattr(os, name, fail)
        with pytest.raises(OSError):
            dio.atomic_write_text(target, text)
        monkeypatch.undo()
        assert target.read_text() == "old"
        no_leftovers(tmp_path)
    assert not (tmp_path / "new.json").exists()
    with pytest.raises(KeyboardInterrupt):
        monkeypatch.setattr(os, "fdopen", lambda fd, mode: Half(real_fdopen(fd, mode)))
        dio.atomic_write_text(tmp_path / "new.json", text)
    monkeypatch.undo()
    assert not (tmp_path / "new.json").exists()
    no_leftovers(tmp_path)

    # 3. the rename happens once the whole text is on disk, while the target is still old
    real_replace = os.replace
    seen = {}

    def watching(src, dst):
        seen["src"], seen["dst"] = Path(src).read_text(), Path(dst).read_text()
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", watching)
    dio.atomic_write_text(target, text)
    assert seen == {"src": text, "dst": "old"}
    assert target.read_text() == text
    no_leftovers(tmp_path)


# ==================================================================== bit for bit
def _fingerprint(result: PlanResult) -> dict:
    return {"lam": result.lam.tobytes(), "final_error": result.final_error,
            "metrics": result.metrics, "iterations": result.iterations,
            "rollouts": result.rollouts, "events": result.events,
            "errors": [h.error for h in result.history],
            "history_lam": [h.lam.tobytes() for h in result.history],
            "c": result.trajectory.c.tobytes(), "u": result.trajectory.u.tobytes()}


@pytest.mark.parametrize(("model", "kwargs", "options"), [
    ("trident_snake_body", {}, {"steps": 10}),
    ("trident_snake_joint", {}, {"steps": 10, "inverse": "mp"}),
    ("diff_drive", {"lam0": "zero", "goal": [0.3, 0.3, 0.0]},
     {"steps": 10, "on_singular": "damp"}),
])
def test_a_rerun_gives_the_same_numbers_bit_for_bit(model, kwargs, options):
    runs = [_fingerprint(plan(Problem.from_system(dcji_pin.load(model), **kwargs),
                              PlannerOptions(**options))) for _ in range(2)]
    assert runs[0] == runs[1]


def test_a_rerun_in_another_process_gives_the_same_numbers():
    code = ("import sys, json; import dcji_pin; "
            "from dcji_pin.planning.planner import Problem, PlannerOptions, plan; "
            "r = plan(Problem.from_system(dcji_pin.load('trident_snake_body')), "
            "PlannerOptions(steps=10)); "
            "json.dump({'lam': [x.hex() for x in r.lam], 'metrics': {k: v.hex() for k, v in "
            "r.metrics.items()}, 'error': r.final_error.hex()}, sys.stdout)")
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True, timeout=120).stdout
    here = small_plan()
    assert json.loads(out) == {"lam": [float(x).hex() for x in here.lam],
                               "metrics": {k: float(v).hex() for k, v in here.metrics.items()},
                               "error": here.final_error.hex()}


def test_the_cli_writes_the_same_result_twice(capfd, tmp_path):
    folders = [tmp_path / "a", tmp_path / "b"]
    for out in folders:
        assert main(plan_args("trident_snake_body", out, "--steps", "10")) == 0
    capfd.readouterr()
    a, b = ((f / "trajectory.csv").read_bytes() for f in folders)
    assert a == b
    ja, jb = (json.loads((f / "results.json").read_text()) for f in folders)
    for data in (ja, jb):  # wall-clock times are the only difference allowed
        data.pop("seconds")
        for h in data["history"]:
            h.pop("time")
    assert ja == jb
