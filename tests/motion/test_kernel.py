"""The compiled rollout against the Python reference path (dcji_pin.motion.kernel, src/kernel.cpp).

On every shipped model and seeded random λ, K, J, R, Ξ, the trajectory, the nodes' stages and
the tape agree to 1e-12 relative; so does the accurate (DOP853) motion of the certification,
whose right-hand side the kernel evaluates. A system the kernel cannot run (rows from Python)
falls back to Python with one logged line; ``DCJI_PIN_KERNEL=python`` and
``PlannerOptions.kernel`` select the reference path; failures (a singular stage) raise the
reference path's errors.

Without a built kernel (a checkout used without ``pip install .``) the comparisons skip;
``.ci/run`` sets DCJI_PIN_REQUIRE_KERNEL=1, so there they fail instead.
"""

from __future__ import annotations

import logging
import os

import numpy as np
import pytest

from dcji_pin.errors import ProblemError, SingularInputError
from dcji_pin.model_file import bundled_models
from dcji_pin.motion import kernel
from dcji_pin.motion.basis import TrigBasis
from dcji_pin.motion.continuous import integrate
from dcji_pin.motion.rollout import Rollout
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.robot.system import System, load
from dcji_pin.robot.wheel_constraints import Constraints
from dcji_pin.studies.paper import GOAL, MODELS, _printed_inertia

RTOL = 1e-12
SHIPPED = sorted(bundled_models())

if not kernel.available():
    if os.environ.get("DCJI_PIN_REQUIRE_KERNEL") == "1":
        raise RuntimeError(f"DCJI_PIN_REQUIRE_KERNEL=1 but {kernel._MISSING}")
    pytestmark = pytest.mark.skip(reason=kernel._MISSING)


def rel(a, b) -> float:
    """max |a − b| / max |b| (0 for two zero arrays)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = float(np.abs(b).max()) if b.size else 0.0
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a).max())


def same_sign(Na: np.ndarray, Nb: np.ndarray, l: int) -> np.ndarray:  # noqa: E741
    """Na (n, nv, nv) with each of its first l rows turned to the sign of Nb's: redundant
    rows are reduced by singular vectors, whose sign is the SVD routine's choice (N⁻¹[0; I],
    G and ∂(Gu)/∂q do not depend on it)."""
    sign = np.sign(np.einsum("nij,nij->ni", Na[:, :l], Nb[:, :l]))
    out = Na.copy()
    out[:, :l] *= np.where(sign == 0, 1.0, sign)[:, :, None]
    return out


def pair(system: System, problem: Problem, steps: int = 60):
    compiled = Rollout(system, problem.basis, problem.c0, steps, kernel="compiled")
    python = Rollout(system, problem.basis, problem.c0, steps, kernel="python")
    assert compiled.compiled and not python.compiled
    return compiled, python


def assert_same(Ea, Eb) -> None:
    for name in ("K", "J", "R", "Xi", "c_T"):
        a, b = getattr(Ea, name), getattr(Eb, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert rel(a, b) <= RTOL, (name, rel(a, b))
    assert Ea.speed_max == pytest.approx(Eb.speed_max, rel=RTOL)
    if Eb.trajectory is not None:
        ta, tb = Ea.trajectory, Eb.trajectory
        for name in ("t", "c", "u", "cdot"):
            assert rel(getattr(ta, name), getattr(tb, name)) <= RTOL, name
        for name in ("q", "v", "G", "dGu", "M"):
            a, b = getattr(Ea.nodes, name), getattr(Eb.nodes, name)
            assert (a is None) == (b is None), name
            if a is not None:
                assert rel(a, b) <= RTOL, (name, rel(a, b))


SPHERICAL = {"rolling_ball"}
"""The shipped models with a spherical joint: the kernel lacks it, they run in Python."""


@pytest.mark.parametrize("name", sorted(SPHERICAL))
def test_spherical_models_fall_back_with_the_joint_named(name, caplog):
    system = load(name)
    problem = Problem.from_system(system)
    kernel._said.clear()
    with caplog.at_level(logging.WARNING, logger="dcji_pin.kernel"):
        ro = Rollout(system, problem.basis, problem.c0, 20)
    assert not ro.compiled
    lines = [r.getMessage() for r in caplog.records if r.name == "dcji_pin.kernel"]
    assert len(lines) == 1 and "Spherical" in lines[0] and "Python" in lines[0], lines
    with pytest.raises(ProblemError, match="Spherical"):
        Rollout(system, problem.basis, problem.c0, 20, kernel="compiled")


@pytest.mark.parametrize("name", [n for n in SHIPPED if n not in SPHERICAL])
def test_kernel_matches_the_python_path_on_every_shipped_model(name):
    system = load(name)
    problem = Problem.from_system(system)
    compiled, python = pair(system, problem)
    rng = np.random.default_rng(27)
    for _ in range(3):
        lam = problem.lam0 + 0.3 * rng.standard_normal(compiled.s)
        for kw in ({}, {"trajectory": True, "sensitivities": True},
                   {"jacobian": False, "metric": False}, {"metric": False, "trajectory": True}):
            Ea, Eb = compiled.evaluate(lam, **kw), python.evaluate(lam, **kw)
            assert compiled.tape is not python.tape
            assert_same(Ea, Eb)
            assert compiled.tape.n == python.tape.n
            # (reduced rows: two SVD routines' singular vectors agree to ~1e-12 only)
            assert rel(same_sign(compiled.tape.rows, python.tape.rows, system.l),
                       python.tape.rows) <= (1e-10 if system.constraints.redundant else RTOL)
            assert rel(compiled.tape.q, python.tape.q) <= RTOL
    assert compiled.count == python.count == 12


def paper_problem(inputs: str, printed: bool = False) -> Problem:
    """A cell of ``dcji-pin paper`` (with the paper's printed M(q) if asked)."""
    system = load(MODELS[inputs])
    if printed:
        system = system.with_inertia(_printed_inertia(system))
    return Problem.from_system(system, goal=GOAL, T=2.0, harmonics=2, family="trig",
                               normalized=False, c0=np.zeros(system.nv), lam0="zero")


@pytest.mark.parametrize("inputs", sorted(MODELS))
def test_kernel_with_the_papers_printed_inertia(inputs):
    """The printed-M variant of ``dcji-pin paper`` has M(q) as a Python function: the kernel
    takes M at the nodes from there."""
    problem = paper_problem(inputs, printed=True)
    assert problem.system.inertia is not None
    compiled, python = pair(problem.system, problem, steps=100)
    lam = problem.lam0 + 0.2 * np.random.default_rng(3).standard_normal(compiled.s)
    assert_same(compiled.evaluate(lam, trajectory=True, sensitivities=True),
                python.evaluate(lam, trajectory=True, sensitivities=True))


@pytest.mark.parametrize("name", ["trident_snake_joint", "diff_drive", "tiago"])
def test_the_accurate_motion_agrees(name):
    system = load(name)
    problem = Problem.from_system(system)
    lam = problem.lam0 + 0.2 * np.random.default_rng(8).standard_normal(problem.basis.s)
    a = integrate(system, problem.basis, problem.c0, lam, kernel="compiled")
    b = integrate(system, problem.basis, problem.c0, lam, kernel="python")
    assert a.evaluations == b.evaluations
    assert rel(a.c_T, b.c_T) <= RTOL and rel(a.y_T, b.y_T) <= RTOL
    t = np.linspace(0.0, problem.basis.T, 9)
    assert rel(a.dense(t), b.dense(t)) <= RTOL


def test_a_plan_is_the_same_on_both_paths():
    problem = paper_problem("body")
    runs = [plan(problem, PlannerOptions(kernel=k)) for k in ("compiled", "python")]
    assert runs[0].rollouts == runs[1].rollouts
    assert rel(runs[0].lam, runs[1].lam) <= 1e-9
    assert runs[0].continuous_error <= 1e-6 and runs[1].continuous_error <= 1e-6


def test_rows_from_python_fall_back_with_one_line(caplog, tmp_path):
    """The knife-edge sled of tests/robot/test_wheel_constraints.py: its row is a PfaffianRows."""
    from robot.test_wheel_constraints import A_, ALPHA, B_, SLED, KnifeEdge

    from dcji_pin.robot.model import load_robot
    from dcji_pin.robot.outputs import Output
    from dcji_pin.spec import InputSpec, OutputSpec

    path = tmp_path / "sled.urdf"
    path.write_text(SLED)
    robot = load_robot(path)
    cons = Constraints(robot, rows=[KnifeEdge(robot, A_, B_, ALPHA)])
    inputs = (InputSpec(frame="base_link", component="vx", name="v"),
              InputSpec(frame="base_link", component="wz", name="omega"))
    system = System(robot, cons, inputs, Output(robot, OutputSpec("base_pose")))
    basis = TrigBasis(2.0, system.m, 1)
    kernel._said.clear()
    with caplog.at_level(logging.WARNING, logger="dcji_pin.kernel"):
        ro = Rollout(system, basis, system.c0(), 20)
        Rollout(system, basis, system.c0(), 20)
    assert not ro.compiled
    lines = [r.getMessage() for r in caplog.records if r.name == "dcji_pin.kernel"]
    assert len(lines) == 1 and "KnifeEdge" in lines[0] and "Python" in lines[0], lines
    with pytest.raises(ProblemError, match="PfaffianRows"):
        Rollout(system, basis, system.c0(), 20, kernel="compiled")
    assert np.all(np.isfinite(ro.evaluate(0.1 * np.ones(basis.s)).K))


def test_the_environment_and_the_option_select_the_python_path(monkeypatch):
    system = load("trident_snake_body")
    problem = Problem.from_system(system)
    assert Rollout(system, problem.basis, problem.c0, 10).compiled
    monkeypatch.setenv(kernel.ENV, "python")
    assert not Rollout(system, problem.basis, problem.c0, 10).compiled
    assert Rollout(system, problem.basis, problem.c0, 10, kernel="compiled").compiled
    monkeypatch.setenv(kernel.ENV, "bogus")
    with pytest.raises(ProblemError, match=kernel.ENV):
        Rollout(system, problem.basis, problem.c0, 10)
    with pytest.raises(ProblemError, match="kernel"):
        PlannerOptions(kernel="fortran").validate()


def test_a_singular_stage_raises_the_python_paths_error():
    """Joint inputs (eq. 44) driven at constant rates to φ = (2π/3, 0, −2π/3) at t = T: the
    links are parallel there, the kernel hands the rollout to Python, which raises."""
    system = load("trident_snake_joint")
    basis = TrigBasis(1.0, 3, 0, normalized=False)  # u = λ, constant
    lam = np.array([2 * np.pi / 3, 0.0, -2 * np.pi / 3])
    errors = []
    for k in ("compiled", "python"):
        ro = Rollout(system, basis, system.c0(), 10, kernel=k)
        with pytest.raises(SingularInputError) as info:
            ro.evaluate(lam)
        errors.append((str(info.value), info.value.q.tolist()))
    assert errors[0] == errors[1]
