"""The continuous motion of controls u(t) = P(t) λ: ċ = G(q(c)) P(t) λ integrated accurately.

A rollout (:mod:`dcji_pin.motion.rollout`) is a fixed-step RK4 map; its end point K_N(λ) is exact
for that discretisation only. This module integrates the same controls on the *continuous*
system with an independent, error-controlled integrator (scipy's DOP853, an explicit
Runge–Kutta pair of order 8(5,3) with step-size control and a dense output of order 7), so
that the planner can measure, not estimate, how far the returned controls land from the
goal on the real robot: the continuous error ‖k(q(T)) − y_d‖ that
:func:`dcji_pin.planning.planner.plan` certifies.

The state is the named coordinates c (nv,), q(c) = integrate(q_neutral, c) (every joint is
abelian, :mod:`dcji_pin.robot.model`), and the right-hand side is v = G(q) u, one LU of
N(q) = [A; S] per call (:class:`~dcji_pin.motion.tape.StageTape`'s velocity kernel; the stage is
not kept). Only the integration differs from a rollout's: adaptive steps under an error control
instead of a fixed RK4 grid. The trajectory it samples (:meth:`ContinuousMotion.sample`) checks the
condition of N(q) at every sample (:meth:`StageTape.finish <dcji_pin.motion.tape.StageTape.finish>`,
the test of :meth:`System.G <dcji_pin.robot.system.System.G>`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import IntegrationError, TimeLimit
from .deadline import CHECK_EVERY
from .kernel import choose, stages_function, velocity_function
from .tape import StageTape
from .trajectory import Trajectory

if TYPE_CHECKING:
    from ..robot.system import System
    from .basis import Basis
    from .deadline import Deadline

__all__ = ["ATOL", "RTOL", "ContinuousMotion", "continuous_error", "integrate"]

RTOL = 1e-11
"""Relative tolerance of the continuous integration (DOP853)."""
ATOL = 1e-12
"""Absolute tolerance of the continuous integration [m, rad]."""
MAX_EVALUATIONS = 200_000
"""Right-hand-side evaluations after which an integration counts as failed (a motion that
nears a singular configuration makes DOP853's steps shrink without end)."""


class _Budget(Exception):
    """The integration ran out of evaluations."""


class _Late(Exception):
    """The integration's deadline passed."""


@dataclass(frozen=True)
class ContinuousMotion:
    """The accurate motion of one λ.

    Attributes:
        lam: λ (s,).
        c_T: the final named coordinates c(T), (nv,).
        y_T: the output k(q(T)), (r,).
        evaluations: right-hand-side evaluations the integrator used.
        rtol: the integrator's relative tolerance; atol likewise.
        dense: the dense output c(t) of the integrator (scipy ``OdeSolution``).
        kernel: the kernel choice it was integrated with (``"python"``: :meth:`sample` runs in
            Python too).
    """

    lam: np.ndarray
    c_T: np.ndarray
    y_T: np.ndarray
    evaluations: int
    rtol: float
    atol: float
    dense: object
    kernel: str = "auto"

    def sample(self, system: System, basis: Basis, t: np.ndarray) -> Trajectory:
        """The motion at the times t (n,): c(t) from the dense output, u(t), ċ = G(q(c)) u.

        The last sample of a grid that ends at T is the integrator's own end point c(T).
        """
        t = np.asarray(t, dtype=float)
        c = np.asarray(self.dense(t)).T.copy()  # (n, nv)
        if t.size and t[-1] == basis.T:
            c[-1] = self.c_T
        u = basis.functions(t) @ self.lam.reshape(system.m, basis.k).T  # (n, m)
        q_of = _q_of(system)
        kernel = "python" if self.kernel == "python" else "auto"
        compiled = (stages_function(system, kernel) if system.robot.chart is None and len(t)
                    else None)
        GD = compiled(np.array([q_of(ci) for ci in c]), u) if compiled is not None else None
        if GD is None:  # the Python tape (also for a sample the kernel finds singular)
            tape = StageTape(system, len(t))  # v = G(q)u at every sample, then N's condition
            for ci, ui in zip(c, u, strict=True):
                tape.velocity(q_of(ci), ui)
            tape.finish(derivatives=False)  # raises at a singular sample, as System.G
            cdot = tape.v.copy()
        else:
            cdot = np.einsum("nij,nj->ni", GD[0], u)
        return Trajectory(t, c, u, tuple(system.robot.coordinate_names),
                          tuple(system.input_labels), cdot)


def _q_of(system: System):
    robot = system.robot
    if robot.nq == robot.nv and not np.any(robot.q_neutral):
        return lambda c: c
    return robot.q_map()


def integrate(system: System, basis: Basis, c0: np.ndarray, lam: np.ndarray,
              rtol: float = RTOL, atol: float = ATOL,
              max_evaluations: int = MAX_EVALUATIONS, kernel: str | None = "auto",
              deadline: Deadline | None = None) -> ContinuousMotion:
    """Integrate ċ = G(q(c)) P(t) λ from c0 (nv,) over [0, T] with DOP853 (ċ = T(c) G u with
    spherical joints: :mod:`dcji_pin.robot.chart`).

    Args:
        system: the driftless system.
        basis: the control basis (its T is the horizon) [s].
        c0: initial named coordinates (nv,).
        lam: λ (s,).
        rtol, atol: the integrator's tolerances (the error it controls is local; with the
            defaults the end point is accurate to ~1e-10 on the shipped models, far below the
            planner's default ``tol_continuous`` = 1e-6).
        max_evaluations: the evaluation budget (:data:`MAX_EVALUATIONS`).
        kernel: where v = G(q) u is evaluated (:mod:`dcji_pin.motion.kernel`: "auto", "compiled",
            "python"); the integrator is scipy's either way.
        deadline: a :class:`~dcji_pin.motion.deadline.Deadline` looked at every
            :data:`~dcji_pin.motion.deadline.CHECK_EVERY` evaluations, or None.

    Raises:
        IntegrationError: the integrator failed (its step fell below the machine's
            resolution, it used up ``max_evaluations``, or the motion became non-finite).
        SingularInputError / ConstraintRankError: the motion reaches a singular
            configuration of the system.
        TimeLimit: the deadline passed.
    """
    lam = np.asarray(lam, dtype=float)
    m, k = system.m, basis.k
    Lam = lam.reshape(m, k)
    q_of = _q_of(system)
    tape = StageTape(system, 1)  # v = G(q)u by one LU of N(q), as a rollout's stage
    velocity, functions = tape.velocity, basis.functions
    chart = system.robot.chart
    # v = G(q(c)) u in C++, or None (and always None with a chart: spherical joints)
    compiled = velocity_function(system, kernel) if chart is None else None

    count = [0]

    def rhs(t, c):
        count[0] += 1
        if count[0] > max_evaluations:
            raise _Budget
        if deadline is not None and count[0] % CHECK_EVERY == 0 and deadline.expired():
            raise _Late
        if compiled is not None:
            return compiled(c, functions(t) @ Lam.T)
        tape.reset()
        v = velocity(q_of(c), functions(t) @ Lam.T)
        return v if chart is None else chart.rate(c, v)   # ċ = T(c) v (dcji_pin.robot.chart)

    try:
        with np.errstate(over="ignore", invalid="ignore"):
            if chart is None:
                sol = solve_ivp(rhs, (0.0, basis.T), np.asarray(c0, dtype=float),
                                method="DOP853", rtol=rtol, atol=atol, dense_output=True)
            else:
                sol = _recentred(rhs, chart, basis.T, np.asarray(c0, dtype=float), rtol, atol)
    except _Late:
        raise TimeLimit(deadline.elapsed, deadline.limit, float("nan"),
                        "in the accurate integration") from None
    except _Budget:
        raise IntegrationError(float("nan"), float("nan"), 0,
                               f"the continuous integration used up its {max_evaluations} "
                               f"evaluations: the motion nears a singular configuration of "
                               f"the system") from None
    c_T = sol.y[:, -1].copy()
    if not sol.success or not np.all(np.isfinite(c_T)):
        raise IntegrationError(float("nan"), float("nan"), 0,
                               f"the continuous integration failed: {sol.message}")
    y_T = system.output(q_of(c_T))
    return ContinuousMotion(lam.copy(), c_T, y_T, int(sol.nfev), rtol, atol, sol.sol,
                            choose(kernel))


class _Pieces:
    """The dense output of an integration in pieces: c(t) from the piece that holds t."""

    def __init__(self, pieces: list):
        self.pieces = pieces  # (t_end, OdeSolution), in order

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        ends = np.array([end for end, _ in self.pieces])
        which = np.minimum(np.searchsorted(ends, t, side="left"), len(ends) - 1)
        if t.ndim == 0:
            return self.pieces[int(which)][1](t)
        out = np.empty((self.pieces[0][1](t[:1]).shape[0], t.size))
        for k in np.unique(which):
            sel = which == k
            out[:, sel] = self.pieces[int(k)][1](t[sel])
        return out


class _Solution:
    """What :func:`integrate` reads of solve_ivp's result, over the pieces."""

    def __init__(self, y_T, nfev, success, message, pieces):
        self.y = y_T[:, None]
        self.nfev, self.success, self.message = nfev, success, message
        self.sol = _Pieces(pieces)


def _recentred(rhs, chart, T: float, c0: np.ndarray, rtol: float, atol: float) -> _Solution:
    """DOP853 on ċ = T(c) v, stopped (an event) where a rotation vector reaches
    :data:`~dcji_pin.robot.chart.RECENTRE` and started again from the same rotation re-centred
    (:meth:`~dcji_pin.robot.chart.Chart.recentre`), as the rollout re-centres between steps."""
    from ..robot.chart import RECENTRE

    def far(t, c):
        return max(float(np.linalg.norm(c[b:b + 3])) for b in chart.blocks) - RECENTRE

    far.terminal, far.direction = True, 1.0
    t0, c, nfev, pieces = 0.0, c0, 0, []
    while True:
        sol = solve_ivp(rhs, (t0, T), c, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True, events=far)
        nfev += int(sol.nfev)
        pieces.append((float(sol.t[-1]), sol.sol))
        if sol.status != 1 or not sol.success:
            return _Solution(sol.y[:, -1], nfev, sol.success, sol.message, pieces)
        t0 = float(sol.t[-1])
        moved = chart.recentre(sol.y[:, -1] * (1.0 + 1e-12))  # just beyond: it re-centres
        c = moved[0] if moved is not None else sol.y[:, -1]
        if t0 >= T:
            return _Solution(c, nfev, True, sol.message, pieces)


def continuous_error(motion: ContinuousMotion, goal: np.ndarray) -> float:
    """‖k(q(T)) − y_d‖ of the accurate motion [output units] (nan if it is not finite)."""
    return float(np.linalg.norm(motion.y_T - np.asarray(goal, dtype=float)))
