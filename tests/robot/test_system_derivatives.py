"""The driftless system q̇ = G(q)u of every shipped model, checked against its definition.

For each model file in ``models/*.toml`` (globbed, so a new model is tested automatically), at
a few seeded random configurations near the model's q0 (named coordinates c, q = q(c); the
angles of continuous joints are drawn far beyond ±π) and random inputs u:

* A(q) G(q) = 0 (l, m), S(q) G(q) = I_m, rank G = m;
* ∂(G(q)u)/∂q (nv, nv) from :func:`dcji_pin.motion.tape.stage` against central differences of G(q(c))u in the
  named coordinates, q(c ± h e_i) = integrate(q_neutral, c ± h e_i) (the tangent space);
* C(q) = ∂k/∂q (r, nv) against central differences of the output k(q(c));
* M(q) (nv, nv) symmetric positive definite, F(q) = Gᵀ M G (m, m) symmetric positive definite.

Then the rolling constraint against the closed-form differential drive, its rank reduction
(4 raw rows, rank 3) and the rank check (ConstraintRankError when rank A(q) changes).
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import dcji_pin
from dcji_pin.errors import ConstraintRankError, SingularInputError
from dcji_pin.motion.tape import StageTape, stage
from dcji_pin.robot.model import load_robot
from dcji_pin.robot.system import Output, System
from dcji_pin.robot.wheel_constraints import RANK_RTOL, Constraints
from dcji_pin.spec import ConstraintSpec, InputSpec, OutputSpec
from dcji_pin.studies.reference.derivatives import frame_velocity_derivative, rows_derivative

ROOT = Path(__file__).resolve().parents[2]
MODEL_FILES = sorted((ROOT / "models").glob("*.toml"))
URDF = ROOT / "urdf"
SEEDS = (0, 1, 2)
H = 1e-6  # central-difference step in the named coordinates [m or rad]
RTOL_FD = 1e-7  # relative agreement asked of analytic derivatives vs central differences

# A missing models/ folder must fail loudly, not collect zero parametrised tests.
assert MODEL_FILES, f"no model files found in {ROOT / 'models'}"


@functools.cache
def system(path: str) -> System:
    """Load a model file once per test session."""
    return dcji_pin.load(path)


def random_state(sys_: System, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A seeded (c (nv,), q (nq,), u (m,)) near the model's q0.

    Every coordinate is moved by N(0, 0.3²) from c0 (near q0 the input choice is regular);
    the angle of a continuous joint (nq = 2, nv = 1) is drawn in ±[π, 3π] instead, so that the
    (cos, sin) pair wraps around.
    """
    rng = np.random.default_rng(seed)
    model = sys_.robot.model
    c = sys_.c0() + 0.3 * rng.standard_normal(sys_.nv)
    for coord in sys_.robot.coordinates:
        joint = model.joints[model.getJointId(coord.joint)]
        if joint.nq == 2 and joint.nv == 1:
            c[coord.idx_v] = rng.choice((-1.0, 1.0)) * rng.uniform(np.pi, 3 * np.pi)
    u = rng.standard_normal(sys_.m)
    return c, sys_.robot.q_from_coordinates(c), u


def central_difference(f, c: np.ndarray, h: float = H) -> np.ndarray:
    """(f(c + h e_i) − f(c − h e_i)) / 2h, column by column: (len f, nv)."""
    cols = []
    for i in range(c.size):
        e = np.zeros(c.size)
        e[i] = h
        cols.append((f(c + e) - f(c - e)) / (2 * h))
    return np.column_stack(cols)


def assert_close_relative(analytic: np.ndarray, numeric: np.ndarray, rtol: float = RTOL_FD):
    """‖analytic − numeric‖_max ≤ rtol · max(‖numeric‖_max, 1e-3): relative, with a floor."""
    scale = max(float(np.abs(numeric).max()), 1e-3)
    err = float(np.abs(analytic - numeric).max())
    assert err <= rtol * scale, f"max error {err:.3e} > {rtol:.0e} × {scale:.3e}"


def model_params():
    return [pytest.param(str(p), id=p.stem) for p in MODEL_FILES]


@pytest.fixture(params=model_params())
def sys_(request) -> System:
    return system(request.param)


def test_continuous_joints_keep_nq_and_nv_apart():
    """Sanity of the fixture: models with continuous wheels have nq = nv + #wheels."""
    for path in MODEL_FILES:
        s = system(str(path))
        model = s.robot.model
        n_continuous = sum(1 for j in model.joints[1:] if j.nq == 2 and j.nv == 1)
        assert s.nq == s.nv + n_continuous
        assert s.m == s.nv - s.l == len(s.inputs)


@pytest.mark.parametrize("seed", SEEDS)
def test_G_spans_ker_A_and_inverts_S(sys_: System, seed: int):
    _, q, _ = random_state(sys_, seed)
    A, S, G = sys_.A(q), sys_.S(q), sys_.G(q)
    assert A.shape == (sys_.l, sys_.nv)
    assert S.shape == (sys_.m, sys_.nv)
    assert G.shape == (sys_.nv, sys_.m)
    np.testing.assert_allclose(A @ G, 0.0, atol=1e-12)
    np.testing.assert_allclose(S @ G, np.eye(sys_.m), atol=1e-12)
    sigma = np.linalg.svd(G, compute_uv=False)
    assert sigma[-1] > 1e-6 * sigma[0]
    # [A; G-complement]: the columns of G span all of ker A (dim nv − l = m)
    assert np.linalg.matrix_rank(np.vstack([A, G.T]), tol=1e-9) == sys_.nv


@pytest.mark.parametrize("seed", SEEDS)
def test_dGu_matches_central_differences(sys_: System, seed: int):
    c, q, u = random_state(sys_, seed)
    D = stage(sys_, q, u).dGu
    assert D.shape == (sys_.nv, sys_.nv)
    D_fd = central_difference(lambda cc: sys_.G(sys_.robot.q_from_coordinates(cc)) @ u, c)
    assert np.abs(D_fd).max() > 1e-6  # the check is not vacuous: G(q)u does depend on q
    assert_close_relative(D, D_fd)


@pytest.mark.parametrize("seed", SEEDS)
def test_evaluate_is_consistent(sys_: System, seed: int):
    _, q, u = random_state(sys_, seed)
    ev = stage(sys_, q, u)
    np.testing.assert_allclose(ev.G, sys_.G(q), atol=1e-14)
    np.testing.assert_allclose(ev.v, sys_.G(q) @ u, atol=1e-14)
    np.testing.assert_allclose(ev.dGu, stage(sys_, q, u).dGu, atol=1e-14)


def pinocchio_dGu(sys_: System, q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """∂(G u)/∂q the long way: −N⁻¹ ∂(N v)/∂q from Pinocchio's ``getFrameVelocityDerivatives``
    (``VelocityRows.derivative`` after ``computeForwardKinematicsDerivatives`` at v = G u)."""
    model, data = sys_.robot.model, sys_.robot.data
    v = sys_.G(q) @ u
    N, W, _ = sys_._N(q)
    pin.computeForwardKinematicsDerivatives(model, data, q, v, np.zeros(sys_.nv))
    dN = rows_derivative(sys_.rows, model, data, v)  # (l_raw + m, nv)
    if W is not None:
        l_raw = sys_.constraints.raw.n
        dN = np.vstack([W @ dN[:l_raw], dN[l_raw:]])
    return -np.linalg.solve(N, dN)


@pytest.mark.parametrize("seed", SEEDS)
def test_tape_derivative_equals_pinocchios_frame_velocity_derivatives(sys_: System, seed: int):
    """The tape's batched motion cross products = Pinocchio's own derivative, to rounding."""
    _, q, u = random_state(sys_, seed)
    D_ref = pinocchio_dGu(sys_, q, u)
    assert np.abs(D_ref).max() > 1e-6
    np.testing.assert_allclose(stage(sys_, q, u).dGu, D_ref, rtol=0, atol=1e-12 * np.abs(D_ref).max())


def test_tape_batch_equals_stage_by_stage(sys_: System):
    """Stages recorded on one tape and finished together = each stage on its own."""
    states = [random_state(sys_, seed) for seed in range(6)]
    tape = StageTape(sys_, len(states))
    vs = [tape.velocity(q, u).copy() for _, q, u in states]
    n, G, D = tape.finish()
    assert n == len(states) and G.shape == (n, sys_.nv, sys_.m) and D.shape == (n, sys_.nv,
                                                                                  sys_.nv)
    np.testing.assert_array_equal(tape.q, [q for _, q, _ in states])
    for i, (_, q, u) in enumerate(states):
        ev = stage(sys_, q, u)
        np.testing.assert_allclose(vs[i], ev.v, rtol=0, atol=1e-13)
        np.testing.assert_allclose(G[i], ev.G, rtol=0, atol=1e-13)
        np.testing.assert_allclose(D[i], ev.dGu, rtol=0, atol=1e-12 * np.abs(ev.dGu).max())
    tape.reset()
    assert tape.n == 0 and tape.finish()[0] == 0


def test_tape_stops_at_the_first_non_finite_stage():
    """A diverging motion: the stage at a NaN q gives a NaN v, and finish keeps what came before."""
    s = system(str(ROOT / "models" / "trident_snake_body.toml"))
    _, q, u = random_state(s, 0)
    tape = StageTape(s, 3)
    tape.velocity(q, u)
    bad = q.copy()
    bad[0] = np.nan
    assert np.isnan(tape.velocity(bad, u)).all()
    tape.velocity(q, u)
    n, G, D = tape.finish()
    assert n == 1 and G.shape[0] == D.shape[0] == 1
    with pytest.raises(IndexError):
        tape.velocity(q, u)  # full


def test_tape_raises_for_the_first_ill_conditioned_stage():
    """Joint inputs with the links parallel (φ = (2π/3, 0, −2π/3)) are singular: the tape names
    that stage, after a regular one, from finish (LU does not break down exactly there)."""
    s = system(str(ROOT / "models" / "trident_snake_joint.toml"))
    phi = s.robot.coordinate_index
    c = s.c0()
    c_bad = c.copy()
    for name, value in (("joint_1", 2 * np.pi / 3), ("joint_2", 0.0), ("joint_3", -2 * np.pi / 3)):
        c_bad[phi(name)] = value
    tape = StageTape(s, 3)
    tape.velocity(s.robot.q_from_coordinates(c), np.ones(3))
    q_bad = s.robot.q_from_coordinates(c_bad)
    tape.velocity(q_bad, np.ones(3))
    tape.velocity(s.robot.q_from_coordinates(c), np.ones(3))
    with pytest.raises(SingularInputError) as info:
        tape.finish()
    np.testing.assert_array_equal(info.value.q, q_bad)
    assert info.value.sigma_min < 1e-10


@pytest.mark.parametrize("seed", SEEDS)
def test_output_jacobian_matches_central_differences(sys_: System, seed: int):
    c, q, _ = random_state(sys_, seed)
    C = sys_.output_jacobian(q)
    assert C.shape == (sys_.r, sys_.nv)
    C_fd = central_difference(lambda cc: sys_.output(sys_.robot.q_from_coordinates(cc)), c)
    assert_close_relative(C, C_fd)


@pytest.mark.parametrize("seed", SEEDS)
def test_inertia_and_reduced_inertia(sys_: System, seed: int):
    _, q, _ = random_state(sys_, seed)
    M = sys_.M(q)
    assert M.shape == (sys_.nv, sys_.nv)
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M)[0] > 0.0
    G = sys_.G(q)
    F = sys_.F(q)
    assert F.shape == (sys_.m, sys_.m)
    np.testing.assert_array_equal(F, F.T)
    np.testing.assert_allclose(F, G.T @ M @ G, rtol=1e-12, atol=1e-15)
    assert np.linalg.eigvalsh(F)[0] > 0.0


# ---------------------------------------------------------------- rolling, closed form
# (model, rho [m], b [m] = half the track, left and right wheel joints). rho and b are read off
# the URDFs: diff_drive.urdf (wheel cylinder radius, joints at y = ±0.13) and TIAGo's
# tiago_no_hand.urdf (collision cylinder radius 0.0985, wheel joints at y = ±0.2022).
DRIVES = [
    pytest.param("diff_drive", 0.05, 0.13, "left_wheel_joint", "right_wheel_joint",
                 id="diff_drive"),
    pytest.param("tiago", 0.0985, 0.2022, "wheel_left_joint", "wheel_right_joint", id="tiago"),
]


@pytest.mark.parametrize(("name", "rho", "b", "left", "right"), DRIVES)
@pytest.mark.parametrize("seed", SEEDS)
def test_rolling_matches_the_unicycle_closed_form(name, rho, b, left, right, seed):
    """Wheel speeds (ω_l, ω_r) move the base as (ẋ, ẏ) = ρ(ω_l + ω_r)/2 (cos θ, sin θ),
    θ̇ = ρ(ω_r − ω_l)/(2b): an independent check of the rolling rows (A G = 0 only checks
    that G agrees with A)."""
    s = system(str(ROOT / "models" / f"{name}.toml"))
    c, q, _ = random_state(s, seed)
    G = s.G(q)
    base = s.robot.base_v_indices
    cols = [s.input_labels.index(left), s.input_labels.index(right)]
    theta = c[s.robot.coordinate_index("theta")]
    expected = np.array([
        [rho / 2 * np.cos(theta), rho / 2 * np.cos(theta)],
        [rho / 2 * np.sin(theta), rho / 2 * np.sin(theta)],
        [-rho / (2 * b), rho / (2 * b)],
    ])
    np.testing.assert_allclose(G[np.ix_(base, cols)], expected, atol=1e-12)
    # the wheels' own rows: ω_l, ω_r are the inputs
    wheels = [s.robot.coordinate_index(left), s.robot.coordinate_index(right)]
    np.testing.assert_allclose(G[np.ix_(wheels, cols)], np.eye(2), atol=1e-12)


def test_unicycle_inputs_are_forward_speed_and_yaw_rate():
    s = system(str(ROOT / "models" / "diff_drive_unicycle.toml"))
    rho, b = 0.05, 0.13
    c, q, _ = random_state(s, 3)
    theta = c[s.robot.coordinate_index("theta")]
    G = s.G(q)
    expected_base = np.array([[np.cos(theta), 0.0], [np.sin(theta), 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(G[s.robot.base_v_indices], expected_base, atol=1e-12)
    wl = s.robot.coordinate_index("left_wheel_joint")
    wr = s.robot.coordinate_index("right_wheel_joint")
    np.testing.assert_allclose(G[[wl, wr]], [[1 / rho, -b / rho], [1 / rho, b / rho]],
                               atol=1e-10)


# ---------------------------------------------------------------- rank
def test_differential_drive_rank_reduction():
    s = system(str(ROOT / "models" / "diff_drive.toml"))
    con = s.constraints
    assert con.raw.n == 4
    assert con.rank == 3
    assert con.redundant
    assert (s.nv, s.l, s.m) == (5, 3, 2)
    for seed in SEEDS:
        _, q, _ = random_state(s, seed)
        A_raw = con.raw_matrix(q)
        sigma = np.linalg.svd(A_raw, compute_uv=False)
        assert sigma[2] > 1e-3 and sigma[3] <= RANK_RTOL * sigma[0]
        A = s.A(q)
        assert A.shape == (3, 5)
        assert np.linalg.matrix_rank(A) == 3
        # same row space: every raw row is a combination of the reduced ones
        coef, *_ = np.linalg.lstsq(A.T, A_raw.T, rcond=None)
        np.testing.assert_allclose(A.T @ coef, A_raw.T, atol=1e-12)


def _parallel_no_slip():
    """Two no-slip rows at the same point (trident snake vertex 1) that turn parallel.

    link_1 and motor_1 sit at joint_1's axis; their lateral (y) axes differ by the angle
    φ1 of joint_1, so the rows are independent for φ1 ∉ {0, π} and equal at φ1 = 0.
    """
    robot = load_robot(URDF / "trident_snake.urdf")
    specs = (ConstraintSpec("no_slip", frame="link_1", axis="y"),
             ConstraintSpec("no_slip", frame="motor_1", axis="y"))

    def q_at(phi1: float) -> np.ndarray:
        c = robot.coordinates_from_dict({"x": 0.2, "y": -0.1, "theta": 0.7, "joint_1": phi1})
        return robot.q_from_coordinates(c)

    return robot, specs, q_at


def test_check_rank_raises_when_rows_become_parallel():
    robot, specs, q_at = _parallel_no_slip()
    con = Constraints(robot, specs, q_at(0.5))
    assert con.rank == 2 and not con.redundant
    con.check_rank(q_at(-1.1))  # still rank 2: no error
    q_bad = q_at(0.0)
    with pytest.raises(ConstraintRankError) as info:
        con.check_rank(q_bad)
    err = info.value
    assert (err.rank, err.expected) == (1, 2)
    np.testing.assert_array_equal(err.q, q_bad)
    assert err.sigma.shape == (2,) and err.sigma[1] < 1e-12
    assert "0.7" in str(err) and "expected 2" in str(err)
    with pytest.raises(ConstraintRankError):
        con.A(q_bad)


def test_rank_change_through_the_system_is_a_rank_error():
    """G(q) at the rank drop raises ConstraintRankError, not SingularInputError."""
    robot, specs, q_at = _parallel_no_slip()
    con = Constraints(robot, specs, q_at(0.5))
    inputs = (InputSpec(joint="joint_1"), InputSpec(joint="joint_2"),
              InputSpec(joint="joint_3"), InputSpec(frame="base_link", component="wz"))
    s = System(robot, con, inputs, Output(robot, OutputSpec("base_pose")))
    s.G(q_at(0.5))
    with pytest.raises(ConstraintRankError) as info:
        s.G(q_at(0.0))
    assert info.value.rank == 1


def test_reduce_rejects_a_crafted_rank_change():
    s = system(str(ROOT / "models" / "diff_drive.toml"))
    con = s.constraints
    q = s.q0()
    rng = np.random.default_rng(7)
    low = rng.standard_normal((4, 2)) @ rng.standard_normal((2, 5))  # rank 2
    full = rng.standard_normal((4, 5))  # rank 4
    for A_raw, rank in ((low, 2), (full, 4)):
        with pytest.raises(ConstraintRankError) as info:
            con.reduce(A_raw, q)
        assert (info.value.rank, info.value.expected) == (rank, 3)
        np.testing.assert_array_equal(info.value.q, q)
    A, W = con.reduce(con.raw_matrix(q), q)
    assert A.shape == (3, 5) and W.shape == (3, 4)


# ---------------------------------------------------------------- frame velocity derivative
@pytest.mark.parametrize("ref", ["LOCAL", "LOCAL_WORLD_ALIGNED"])
def test_frame_velocity_derivative_matches_central_differences(sys_: System, ref: str):
    """∂(J_f(q) v)/∂q (6, nv) for every frame the model's rows use, and the output frame, in
    both reference frames the rows use (pin 4.1's own LOCAL_WORLD_ALIGNED derivative fails
    this)."""
    model, data = sys_.robot.model, sys_.robot.data
    c, q, _ = random_state(sys_, 11)
    v = np.random.default_rng(12).standard_normal(sys_.nv)
    frames = {fid for fid, _ in sys_.constraints.raw.keys} | {fid for fid, _ in sys_.S_rows.keys}
    if sys_.output_map.frame_id is not None:
        frames.add(sys_.output_map.frame_id)
    assert frames
    rf = getattr(pin.ReferenceFrame, ref)
    for fid in sorted(frames):
        pin.computeForwardKinematicsDerivatives(model, data, q, v, np.zeros(sys_.nv))
        D = frame_velocity_derivative(model, data, fid, ref, v)

        def Jv(cc, fid=fid):
            pin.computeJointJacobians(model, data, sys_.robot.q_from_coordinates(cc))
            return pin.getFrameJacobian(model, data, fid, rf) @ v

        assert_close_relative(D, central_difference(Jv, c))


def test_motion_cross_tensor_is_pinocchios_motion_cross():
    """The tape's bilinear form E (a ⊗ b) is Pinocchio's Motion.cross, on random motions."""
    from dcji_pin.motion.tape import _motion_cross

    E = _motion_cross()
    for seed in range(5):
        rng = np.random.default_rng(seed)
        a, b = rng.standard_normal(6), rng.standard_normal(6)
        expected = pin.Motion(a).cross(pin.Motion(b)).vector
        np.testing.assert_allclose(np.einsum("iab,a,b->i", E, a, b), expected, atol=1e-14)
