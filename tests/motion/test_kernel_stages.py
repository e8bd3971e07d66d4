"""The kernel's stages at given samples (``Kernel.stages``, dcji_pin.motion.kernel.stages_function)
against the Python tape, and the dynamics along a motion on both paths.

On every shipped model the kernel runs, at seeded random configurations and inputs: G(q) and
∂(G u)/∂q agree with :class:`~dcji_pin.motion.tape.StageTape` to 1e-12 relative; τ, ω, λ_c and
the energies of :meth:`~dcji_pin.motion.dynamics.ReducedDynamics.along` agree between
``DCJI_PIN_KERNEL=compiled`` and ``python``; a singular sample raises the Python path's error.
"""

from __future__ import annotations

import numpy as np
import pytest
import test_kernel  # its check that the kernel is built (DCJI_PIN_REQUIRE_KERNEL) and rel

from dcji_pin.errors import SingularInputError
from dcji_pin.motion import kernel
from dcji_pin.motion.basis import TrigBasis
from dcji_pin.motion.dynamics import ReducedDynamics
from dcji_pin.motion.tape import StageTape
from dcji_pin.robot.actuators import actuators_of
from dcji_pin.robot.system import load

RTOL = test_kernel.RTOL
KERNEL_RUNS = [n for n in test_kernel.SHIPPED if n not in test_kernel.SPHERICAL]
pytestmark = getattr(test_kernel, "pytestmark", [])
rel = test_kernel.rel


def samples(system, n: int, seed: int):
    rng = np.random.default_rng(seed)
    C = system.c0() + 0.3 * rng.standard_normal((n, system.nv))
    Q = np.array([system.robot.q_from_coordinates(c) for c in C])
    return Q, rng.standard_normal((n, system.m))


@pytest.mark.parametrize("name", KERNEL_RUNS)
def test_stages_match_the_python_tape(name):
    system = load(name)
    Q, U = samples(system, 30, 17)
    stages = kernel.stages_function(system, "compiled")
    G, D = stages(Q, U)
    tape = StageTape(system, len(Q))
    for q, u in zip(Q, U, strict=True):
        tape.velocity(q, u)
    n, G_ref, D_ref = tape.finish()
    assert n == len(Q)
    assert rel(G, G_ref) <= RTOL
    assert rel(D, D_ref) <= RTOL


@pytest.mark.parametrize("name", [n for n in KERNEL_RUNS if actuators_of(load(n)).n])
def test_dynamics_along_on_both_paths(name):
    system = load(name)
    T = 2.0
    basis = TrigBasis(T, system.m, 2)
    lam = 0.3 * np.random.default_rng(5).standard_normal(basis.s)
    t = np.linspace(0.0, T, 20)
    Q, _ = samples(system, len(t), 23)
    out = {}
    for path, stages in (("compiled", kernel.stages_function(system, "compiled")),
                         ("python", None)):
        out[path] = ReducedDynamics(system).along(t, Q, basis.u(lam, t), basis.u_rate(lam, t),
                                                  stages)
    for key in ("tau", "omega", "traction", "kinetic", "potential"):
        a, b = getattr(out["compiled"], key), getattr(out["python"], key)
        assert rel(a, b) <= 1e-10, (key, rel(a, b))


def test_a_singular_sample_raises_the_python_paths_error():
    """The trident snake's links parallel (φ = (2π/3, 0, −2π/3)): the kernel reports the
    stage, the Python tape raises."""
    system = load("trident_snake_joint")
    q = system.robot.q_from_coordinates(system.c0())
    names = list(system.robot.coordinate_names)
    c = system.c0().copy()
    for name, value in zip(names[-3:], (2 * np.pi / 3, 0.0, -2 * np.pi / 3), strict=True):
        c[names.index(name)] = value
    q = system.robot.q_from_coordinates(c)
    stages = kernel.stages_function(system, "compiled")
    assert stages(q[None], np.ones((1, system.m))) is None
    dyn = ReducedDynamics(system)
    with pytest.raises(SingularInputError):
        dyn._h(q[None], np.ones((1, system.m)), np.zeros((1, system.m)))


def test_the_python_path_keeps_its_samples_in_python(monkeypatch):
    """``kernel="python"`` (PlannerOptions.kernel): the accurate motion remembers it, and its
    samples and the dynamics along them ask for the Python tape."""
    import dcji_pin.motion.continuous as continuous
    import dcji_pin.planning.torques as torques
    from dcji_pin.planning.planner import Problem

    system = load("diff_drive")
    problem = Problem.from_system(system)
    basis = problem.basis
    lam = problem.lam0 + 0.1
    asked = []

    def spy(sysm, kernel_="auto"):
        asked.append(kernel_)
        return None  # the Python tape

    monkeypatch.setattr(continuous, "stages_function", spy)
    monkeypatch.setattr(torques, "stages_function", spy)
    motion = continuous.integrate(system, basis, problem.c0, lam, kernel="python")
    assert motion.kernel == "python"
    traj = motion.sample(system, basis, np.linspace(0.0, basis.T, 5))
    torques.dynamics_of_motion(problem, lam, traj, kernel="python")
    assert asked == ["python", "python"]


@pytest.mark.parametrize("name", KERNEL_RUNS)
def test_the_tapes_smallest_singular_values_agree(name):
    """σ_min of every stage's N = [A; S] (the plan's conditioning report): the kernel's row
    rotations against numpy's SVD of the same rows, and against the Python tape's."""
    from dcji_pin.motion.rollout import Rollout
    from dcji_pin.planning.planner import Problem

    system = load(name)
    problem = Problem.from_system(system)
    sigma = {}
    for path in ("compiled", "python"):
        ro = Rollout(system, problem.basis, problem.c0, 30, kernel=path)
        ro.evaluate(problem.lam0, jacobian=False, metric=False)
        sigma[path] = ro.tape.sigma_min()
        if path == "compiled":
            ref = np.linalg.svd(ro.tape.rows, compute_uv=False)[:, -1]
            assert np.abs(sigma[path] - ref).max() <= 1e-13 * np.abs(ro.tape.rows).max()
    assert rel(sigma["compiled"], sigma["python"]) <= 1e-10
