r"""The check that a plan's torques drive the robot: the full constrained Lagrangian dynamics.

The plan's τ(t) (:mod:`dcji_pin.motion.dynamics`, from its accurate motion) is applied open loop to

    M(q) q̈ + N(q, q̇) = B(q) τ(t) + Aᵀ(q) λ_c,     A(q) q̇ = 0,

from (q0, G(q0) u(0)), by Pinocchio's constrained forward dynamics
(``pin.forwardDynamics(model, data, q, v, τ_q, J, γ)``: the KKT system of M, J = A(q) and the
constraint drift γ = Ȧ q̇, which Pinocchio solves for J q̈ = −γ), integrated by scipy's
DOP853 with tight tolerances. The drift of the velocity constraint is stabilised by
Baumgarte's term: the acceleration constraint is A q̈ = −Ȧ q̇ − β A q̇, so a violation
A q̇ ≠ 0 decays as e^{−βt} instead of growing (there is no position-level constraint to
stabilise: the constraints are non-holonomic). Ȧ q̇ is formed from the frames' accelerations
at q̈ = 0 (``forwardKinematics(q, v, 0)``): for a LOCAL row the frame's spatial acceleration
in LOCAL (the derivative of its LOCAL twist), for a LOCAL_WORLD_ALIGNED row its classical
acceleration in LOCAL_WORLD_ALIGNED.

The state is the named coordinates and the velocity (c, v), ċ = v for abelian joints and
ċ = T(c) v with a spherical joint's rotation vector (:mod:`dcji_pin.robot.chart`); the report
compares c_sim(t) with the plan's accurate motion c(t).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from ..errors import IntegrationError, ProblemError
from ..robot.actuators import actuators_of
from .continuous import integrate
from .dynamics import ReducedDynamics

__all__ = ["BAUMGARTE", "Simulation", "constraint_drift", "simulate", "simulate_result"]

BAUMGARTE = 10.0
"""β [1/s] of the velocity constraint's stabilisation A q̈ = −Ȧ q̇ − β A q̇."""
RTOL, ATOL = 1e-11, 1e-12


@dataclass(frozen=True)
class Simulation:
    """The simulated motion against the planned one.

    Attributes:
        t: the times [s], (n,).
        c_sim: the simulated named coordinates, (n, nv).
        c_plan: the plan's (its accurate motion), (n, nv).
        deviation: max over t of ‖c_sim − c_plan‖ [m, rad].
        end_error: ‖c_sim(T) − c_plan(T)‖.
        constraint_residual: max over t of ‖A_raw(q) q̇‖ of the simulation [m/s].
        evaluations: right-hand-side evaluations of the integrator.
        baumgarte: the stabilisation's β [1/s].
        segments: the open-loop segments (1: one open-loop run over [0, T]).
    """

    t: np.ndarray
    c_sim: np.ndarray
    c_plan: np.ndarray
    deviation: float
    end_error: float
    constraint_residual: float
    evaluations: int
    baumgarte: float
    segments: int = 1

    def to_dict(self) -> dict:
        """A JSON-ready summary."""
        return {"deviation": self.deviation, "end_error": self.end_error,
                "constraint_residual": self.constraint_residual,
                "evaluations": self.evaluations, "baumgarte": self.baumgarte,
                "segments": self.segments,
                "integrator": "DOP853", "rtol": RTOL, "atol": ATOL}


def constraint_drift(system, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A_raw(q) (l_raw, nv), Ȧ_raw q̇ (l_raw,)) at (q, v): the rows and their drift at q̈ = 0."""
    model, data = system.robot.model, system.robot.data
    rows = system.constraints.raw
    pin.forwardKinematics(model, data, q, v, np.zeros(system.nv))
    pin.computeJointJacobians(model, data, q)
    A_raw = rows.matrix(model, data, q)
    acc = np.zeros(6 * len(rows.keys))
    for k, (fid, ref) in enumerate(rows.keys):
        if ref == "LOCAL":
            a = pin.getFrameAcceleration(model, data, fid, pin.LOCAL)
        else:
            a = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        acc[6 * k:6 * k + 6] = a.vector
    drift = rows.combination @ acc if rows.keys else np.zeros(rows.n)
    for first, obj in rows.python:
        drift[first:first + obj.n] += obj.dAv(q, v) @ v
    return A_raw, drift


def simulate(problem, lam: np.ndarray, motion=None, baumgarte: float = BAUMGARTE,
             samples: int = 201, segments: int = 1) -> Simulation:
    """Simulate the plan λ of ``problem`` under its own torques, open loop (module docstring).

    With ``segments`` > 1 the simulation restarts from the plan's state (c(t_k), G u(t_k))
    at t_k = k T / segments (multiple shooting): each segment is open loop, and the
    deviation is the largest within a segment. An open-loop motion that is unstable (an arm
    held up against gravity) amplifies any error exponentially over the whole horizon; over
    a short segment the amplification stays bounded and a wrong τ still shows.

    Args:
        problem: the :class:`~dcji_pin.planning.problem.Problem` (its system needs actuators).
        lam: the plan's λ (s,).
        motion: its accurate motion (:class:`~dcji_pin.motion.continuous.ContinuousMotion`;
            default: integrated here).
        baumgarte: β [1/s] of the stabilisation.
        samples: the times compared, evenly over [0, T].
        segments: the open-loop segments (1: the whole horizon open loop).

    Raises:
        ProblemError: the system has no actuators, or segments < 1.
        SingularActuation: S(q) loses rank along the plan.
        IntegrationError: the simulation failed.
    """
    if isinstance(segments, bool) or not isinstance(segments, int) or segments < 1:
        raise ProblemError("segments", segments, "must be an integer >= 1")
    system, basis = problem.system, problem.basis
    dyn = ReducedDynamics(system)
    act = actuators_of(system)
    robot = system.robot
    model, data = robot.model, robot.data
    lam = np.asarray(lam, dtype=float)
    if motion is None:
        motion = integrate(system, basis, problem.c0, lam)
    constraints = system.constraints
    chart = robot.chart   # spherical joints: ċ = T(c) v (dcji_pin.robot.chart), else ċ = v

    def q_of(c):
        return robot.q_from_coordinates(c)

    tau_at = dyn.tau_function()

    def tau_of(t: float) -> np.ndarray:
        c = np.asarray(motion.dense(t), dtype=float)
        return tau_at(q_of(c), basis.u(lam, t), basis.u_rate(lam, t))

    count = [0]

    def rhs(t, x):
        count[0] += 1
        c, v = x[:system.nv], x[system.nv:]
        q = q_of(c)
        A_raw, drift = constraint_drift(system, q, v)
        A, W = constraints.reduce(A_raw, q)
        gamma = drift if W is None else W @ drift
        gamma = gamma + baumgarte * (A @ v)
        force = act.B(q) @ tau_of(float(t))
        a = pin.forwardDynamics(model, data, q, v, force, A, gamma)
        return np.concatenate([v if chart is None else chart.rate(c, v), a])

    t = np.linspace(0.0, basis.T, samples)
    edges = np.linspace(0.0, basis.T, int(segments) + 1)
    X = np.empty((samples, 2 * system.nv))
    evaluations = 0
    for k in range(int(segments)):
        t_a, t_b = float(edges[k]), float(edges[k + 1])
        c_a = problem.c0 if k == 0 else np.asarray(motion.dense(t_a), dtype=float)
        x0 = np.concatenate([c_a, system.G(q_of(c_a)) @ basis.u(lam, t_a)])
        sol = solve_ivp(rhs, (t_a, t_b), x0, method="DOP853", rtol=RTOL, atol=ATOL,
                        dense_output=True)
        if not sol.success:
            raise IntegrationError(float("nan"), float("nan"), 0,
                                   f"the simulation of the plan's torques failed: "
                                   f"{sol.message}")
        evaluations += int(sol.nfev)
        inside = (t >= t_a) & ((t < t_b) if k < segments - 1 else (t <= t_b))
        X[inside] = np.asarray(sol.sol(t[inside])).T
        if k == segments - 1:
            X[-1] = sol.y[:, -1]
    c_sim = X[:, :system.nv]
    c_plan = np.asarray(motion.dense(t)).T
    c_plan[-1] = motion.c_T
    dev = np.linalg.norm(c_sim - c_plan, axis=1)
    residual = max(float(np.linalg.norm(constraints.raw_matrix(q_of(x[:system.nv]))
                                        @ x[system.nv:])) for x in X)
    return Simulation(t, c_sim, c_plan, float(dev.max()), float(dev[-1]), residual,
                      evaluations, float(baumgarte), int(segments))


def simulate_result(result, baumgarte: float = BAUMGARTE, segments: int = 1) -> Simulation:
    """:func:`simulate` of a :class:`~dcji_pin.planning.result.PlanResult` (planned, or loaded
    by :func:`~dcji_pin.results.folder.load_result`)."""
    cert = result.certificate
    motion = cert.motion if cert is not None else None
    return simulate(result.problem, result.lam, motion, baumgarte, segments=segments)
