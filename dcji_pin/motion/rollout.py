"""One rollout of ċ = G(q(c)) P(t) λ over [0, T]: K(λ), J(λ), R(λ) together (paper, sec. 4).

The state is the vector of named coordinates c ∈ R^nv, q(c) = integrate(q_neutral, c) (see
:mod:`dcji_pin.robot.model`): with abelian joints ċ = v and tangent derivatives are derivatives in
c; a spherical joint's coordinates are its rotation vector, ċ = T(c) v, and Ξ is carried in c
and handed out in the tangent space (:mod:`dcji_pin.robot.chart`). The scheme is the classical
fixed-step Runge–Kutta 4 with ``steps`` steps of h = T/steps.

What one :meth:`Rollout.evaluate` returns (an :class:`Endogenous`):

* K(λ) = k(q(c_N)) (r,) — the parametric kinematics K̃_{q0,T}(λ);
* J(λ) = C(T) Ξ_N (r, s) — Ξ = ∂c/∂λ propagated through the *same* RK4 steps (the discrete
  variational equation, eqs. 8–11): J is the exact derivative of the K the code computes;
* R(λ) = ∫ Pᵀ F(q(t)) P dt (s, s) — the metric of the DCJI, by composite Simpson on the step
  nodes (trapezoid when ``steps`` is odd), F = Gᵀ M G at every node;
* the trajectory (t, c, ċ, u) on the step nodes.

The mobility matrix J Jᵀ and the DC mobility matrix D = J R⁻¹ Jᵀ follow from J and R.

How it is computed: the RK4 loop in Python runs only what the state needs, v = G(q) P(t) λ
at the four stages of every step, recorded on a :class:`~dcji_pin.motion.tape.StageTape`; after
the loop the tape forms G and ∂(G u)/∂q at all 4N + 1 stages at once. Since each RK4 step
is linear in Ξ, Ξ_{n+1} = Φ_n Ξ_n + Γ_n with Φ_n (nv, nv) and Γ_n (nv, s) built from the
stages' ∂(G u)/∂q and G P; all Φ_n, Γ_n are formed at once (batched matrix products) and
composed pairwise (log₂ N batched products). Likewise M(q) and F = Gᵀ M G at the nodes, and
R as one (m², N+1) × (N+1, k²) product.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ProblemError
from .kernel import CompiledRollout, compiled_system
from .tape import NodeStages, StageTape
from .trajectory import Trajectory

if TYPE_CHECKING:
    from ..robot.system import System
    from .basis import Basis

__all__ = ["DEFAULT_STEPS", "Endogenous", "NodeStages", "Rollout"]

DEFAULT_STEPS = 100
"""RK4 steps of a rollout unless asked otherwise (the planner's and ``dcji-pin paper``'s default;
the reason: docs, "Design")."""


@dataclass
class Endogenous:
    """The endogenous map at λ.

    Attributes:
        lam: λ (s,).
        K: K(λ) = k(q(T)), (r,).
        J: ∂K/∂λ, (r, s), or None when not asked for.
        R: ∫ Pᵀ F P dt, (s, s), or None.
        trajectory: the motion on the step nodes, or None.
        c_T: final named coordinates (nv,).
        speed_max: max over the RK4 stages of ‖G(q)u‖ (nan if the motion diverged).
        Xi: Ξ_n = ∂c_n/∂λ at every step node, (N+1, nv, s), Ξ_0 = 0 (∂q_n/∂λ in the tangent
            space, J_r(c_n) Ξ_n, with spherical joints), or None when not asked for
            (``evaluate(sensitivities=True)``; the running costs of :mod:`dcji_pin.motion.costs`
            use it).
        nodes: the stages at the step nodes (:class:`NodeStages`), with the trajectory.
    """

    lam: np.ndarray
    K: np.ndarray
    J: np.ndarray | None
    R: np.ndarray | None
    trajectory: Trajectory | None
    c_T: np.ndarray
    speed_max: float = float("nan")
    Xi: np.ndarray | None = None
    nodes: NodeStages | None = None

    @property
    def mobility(self) -> np.ndarray:
        """The mobility matrix J Jᵀ (r, r) (eq. 15, parametric)."""
        return self.J @ self.J.T

    @property
    def mobility_dc(self) -> np.ndarray:
        """The DC mobility matrix D = J R⁻¹ Jᵀ (r, r) (eq. 40)."""
        return self.J @ np.linalg.solve(self.R, self.J.T)


def _identity(c: np.ndarray) -> np.ndarray:
    return c


def _compose_steps(Phi: np.ndarray, Gam: np.ndarray) -> np.ndarray:
    """Ξ_N of Ξ_{n+1} = Φ_n Ξ_n + Γ_n, Ξ_0 = 0, for Φ (N, nv, nv), Γ (N, nv, s): (nv, s).

    Pairs of consecutive steps are composed, (Φ_b, Γ_b) ∘ (Φ_a, Γ_a) = (Φ_b Φ_a, Φ_b Γ_a + Γ_b),
    level by level: ⌈log₂ N⌉ batched products instead of N small ones.
    """
    while len(Phi) > 1:
        n = len(Phi)
        even = n - n % 2
        Pa, Pb = Phi[0:even:2], Phi[1:even:2]
        Ga, Gb = Gam[0:even:2], Gam[1:even:2]
        P_new, G_new = Pb @ Pa, Pb @ Ga + Gb
        if n % 2:
            P_new = np.concatenate([P_new, Phi[-1:]])
            G_new = np.concatenate([G_new, Gam[-1:]])
        Phi, Gam = P_new, G_new
    return Gam[0]


def _prefix_steps(Phi: np.ndarray, Gam: np.ndarray) -> np.ndarray:
    """Ξ_n at every node, (N+1, nv, s), of Ξ_{n+1} = Φ_n Ξ_n + Γ_n, Ξ_0 = 0 (a sequential scan)."""
    N = len(Phi)
    Xi = np.zeros((N + 1, *Gam.shape[1:]))
    for n in range(N):
        Xi[n + 1] = Phi[n] @ Xi[n] + Gam[n]
    return Xi


def _simpson_weights(n_steps: int, h: float) -> np.ndarray:
    """Quadrature weights on n_steps + 1 equally spaced nodes (Simpson if even)."""
    w = np.full(n_steps + 1, h)
    if n_steps % 2 == 0:
        w[1:-1:2] = 4.0 * h / 3.0
        w[2:-1:2] = 2.0 * h / 3.0
        w[0] = w[-1] = h / 3.0
    else:
        w[0] = w[-1] = h / 2.0
    return w


class Rollout:
    """The endogenous map λ ↦ (K, J, R) of a system, basis, initial configuration and grid.

    Args:
        system: the driftless system.
        basis: the control basis (its m must equal system.m).
        c0: initial named coordinates (nv,); q0 = robot.q_from_coordinates(c0).
        steps: RK4 steps on [0, T].
        kernel: ``"auto"`` (the compiled kernel when it can run the system), ``"compiled"`` or
            ``"python"`` (the reference path); see :mod:`dcji_pin.motion.kernel`.

    Attributes:
        count: how many rollouts were run (for the planners' bookkeeping).
        metric_resolved: whether the quadrature grid resolves the basis, so that R(λ) is
            positive definite (``evaluate(metric=True)`` raises ProblemError otherwise).
    """

    def __init__(self, system: System, basis: Basis, c0: np.ndarray,
                 steps: int = DEFAULT_STEPS, kernel: str | None = "auto"):
        if basis.m != system.m:
            raise ProblemError("basis", basis.m, f"the basis has {basis.m} inputs, the system "
                                                 f"{system.m}")
        c0 = np.asarray(c0, dtype=float)
        if c0.shape != (system.nv,):
            raise ProblemError("q0", c0.tolist(), f"expected {system.nv} coordinates "
                                                  f"({', '.join(system.robot.coordinate_names)})")
        if not np.all(np.isfinite(c0)):
            raise ProblemError("q0", c0.tolist(), "must be finite")
        if not (isinstance(steps, (int, np.integer)) and steps >= 1):
            raise ProblemError("steps", steps, "must be an integer >= 1")
        self.system = system
        self.basis = basis
        self.c0 = c0
        self.steps = int(steps)
        self.h = basis.T / self.steps
        self.t = np.linspace(0.0, basis.T, self.steps + 1)
        h = self.h
        # basis values at nodes and at midpoints (RK4 stages 2, 3)
        self._f_node = basis.functions(self.t)  # (N+1, k)
        self._f_mid = basis.functions(self.t[:-1] + 0.5 * h)  # (N, k)
        self._w = _simpson_weights(self.steps, h)
        # R = Σ w_n P_nᵀ F_n P_n is positive definite iff the k basis functions stay
        # independent on the quadrature nodes (F > 0): a trig basis needs steps >= k, since
        # f(0) = f(T); Legendre needs steps + 1 >= k. Fewer steps give a singular R.
        gram = self._f_node.T @ (self._w[:, None] * self._f_node)  # (k, k)
        eig = np.linalg.eigvalsh(gram)
        self.metric_resolved = bool(eig[0] > 1e-10 * eig[-1])
        self.count = 0
        self._tape = StageTape(system, 4 * self.steps + 1)
        k = basis.k
        # f at the four RK4 stages of every step, (N, 4, k); w_n f_n ⊗ f_n, (N+1, k²)
        self._f_stage = np.stack([self._f_node[:-1], self._f_mid, self._f_mid,
                                  self._f_node[1:]], axis=1)
        self._wff = (self._w[:, None, None] * self._f_node[:, :, None]
                     * self._f_node[:, None, :]).reshape(self.steps + 1, k * k)
        robot = system.robot
        if robot.nq == robot.nv and not np.any(robot.q_neutral):
            self._q_of = _identity  # prismatic and revolute joints only: q(c) = c exactly
        else:
            self._q_of = robot.q_map()  # q(c), (nq,): integrate(q_neutral, c), or a chart's
        compiled = compiled_system(system, kernel)
        self._compiled = (None if compiled is None
                          else CompiledRollout(compiled, self.steps, k * basis.m))
        self._last_compiled = False

    @property
    def s(self) -> int:
        """Dimension of λ."""
        return self.basis.s

    @property
    def tape(self) -> StageTape:
        """The stages of the last rollout (q, v, N = [A; S] at each; overwritten by the next)."""
        return self._compiled.tape if self._last_compiled else self._tape

    @property
    def compiled(self) -> bool:
        """Whether this rollout runs on the compiled kernel (:mod:`dcji_pin.motion.kernel`)."""
        return self._compiled is not None

    def _check_lam(self, lam) -> np.ndarray:
        lam = np.asarray(lam, dtype=float)
        if lam.shape != (self.s,):
            raise ProblemError("lam", lam.shape, f"expected shape ({self.s},)")
        if not np.all(np.isfinite(lam)):
            raise ProblemError("lam", lam.tolist(), "must be finite")
        return lam

    def evaluate(self, lam: np.ndarray, jacobian: bool = True, metric: bool = True,
                 trajectory: bool = False, sensitivities: bool = False) -> Endogenous:
        """Run one rollout at λ (s,) and return K and, as asked, J, R and the trajectory.

        ``sensitivities`` (needs ``jacobian``) adds Ξ_n at every node (:attr:`Endogenous.Xi`)
        from the same per-step Φ_n, Γ_n that J is composed of; J itself is unchanged.

        A motion that overflows is not an error here: K (and J) come out non-finite, with no
        RuntimeWarning printed, and the planner reports it (Diverged).

        Raises:
            SingularInputError / ConstraintRankError: the system is singular along the path.
            ProblemError: λ has the wrong shape or is not finite; or the metric is asked for
                but the grid is too coarse for the basis (see :attr:`metric_resolved`).
        """
        with np.errstate(over="ignore", invalid="ignore"):
            return self._evaluate(lam, jacobian, metric, trajectory, sensitivities)

    def _evaluate(self, lam, jacobian: bool, metric: bool, trajectory: bool,
                  sensitivities: bool = False) -> Endogenous:
        lam = self._check_lam(lam)
        if metric and not self.metric_resolved:
            raise ProblemError("steps", self.steps,
                               f"the metric R(λ) would be singular: {self.steps} rollout steps "
                               f"cannot resolve the basis's {self.basis.k} functions per input; "
                               f"use steps >= {self.basis.k}")
        sysm = self.system
        robot = sysm.robot
        nv, m, k = sysm.nv, sysm.m, self.basis.k
        s = m * k
        h = self.h
        hh, h6 = 0.5 * h, h / 6.0
        N = self.steps
        Lam = lam.reshape(m, k)
        U_node = self._f_node @ Lam.T  # (N+1, m)
        U_mid = self._f_mid @ Lam.T  # (N, m)
        if self._compiled is not None:
            parts = self._compiled.evaluate(self, lam, U_node, U_mid, jacobian, metric,
                                            trajectory, sensitivities)
            if parts is not None:  # else a stage failed: the Python path runs it and raises
                self.count += 1
                self._last_compiled = True
                return Endogenous(lam.copy(), *parts)
        self._last_compiled = False
        tape = self._tape
        tape.reset()
        stage = tape.velocity
        q_of = self._q_of
        isfinite, total = math.isfinite, np.add.reduce

        c = self.c0.copy()
        C_hist = np.empty((N + 1, nv)) if trajectory else None
        chart = robot.chart
        done = 0
        if chart is not None:  # spherical joints: ċ = T(c) v (dcji_pin.robot.chart)
            c, done, C_stage, wraps = self._chart_steps(chart, c, U_node, U_mid, C_hist)
        for n in range(N if chart is None else 0):
            k1 = stage(q_of(c), U_node[n])
            k2 = stage(q_of(c + hh * k1), U_mid[n])
            k3 = stage(q_of(c + hh * k2), U_mid[n])
            k4 = stage(q_of(c + h * k3), U_node[n + 1])
            if trajectory:
                C_hist[n] = c
            c = c + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if not isfinite(total(c)):  # (sum finite => every entry finite)
                break  # reported through K below; the planner treats non-finite K as failure
            done = n + 1
        self.count += 1

        finite = done == N
        q_T = q_of(c)
        if finite and (trajectory or metric):
            stage(q_T, U_node[N])  # the last node's G and v
        # G and ∂(G u)/∂q at every stage; raises on the first singular one, also when the
        # motion diverged after it
        _, G_all, D_all = tape.finish(derivatives=jacobian and finite)
        K = sysm.output_map.value(q_T)
        J = None
        Xi_nodes = None
        if jacobian:
            if finite:
                G_c, D_c = G_all[:4 * N], D_all[:4 * N]
                if chart is not None:  # ∂ċ/∂u and ∂ċ/∂c at every stage
                    G_c, D_c = chart.in_coordinates(C_stage[:4 * N], tape.v[:4 * N], G_c, D_c)
                Xi = self._xi(G_c.reshape(N, 4, nv, m), D_c.reshape(N, 4, nv, nv), s,
                              sensitivities, wraps if chart is not None else None)
                if sensitivities:
                    Xi, Xi_nodes = Xi
                if chart is not None:  # ∂c/∂λ → ∂q/∂λ in the tangent space
                    Xi = chart.Jr(c)[0] @ Xi
                    if sensitivities:
                        Xi_nodes = chart.Jr(C_stage[0:4 * N + 1:4]) @ Xi_nodes
                J = sysm.output_map.jacobian(q_T) @ Xi
            else:
                J = np.full((sysm.r, s), np.nan)
                if sensitivities:
                    Xi_nodes = np.full((N + 1, nv, s), np.nan)
        R = None
        traj = None
        at_nodes = None
        if (trajectory or metric) and finite:
            nodes = np.r_[0:4 * N:4, 4 * N]  # stage 1 of every step, then the final node
            G_nodes, q_nodes = G_all[nodes], tape.q[nodes]  # (N+1, nv, m), (N+1, nq)
            M = sysm.M_batch(q_nodes) if metric else None  # (N+1, nv, nv)
            if trajectory:
                C_hist[N] = c
                v_nodes = tape.v[nodes]
                traj = Trajectory(self.t.copy(), C_hist, U_node.copy(),
                                  tuple(robot.coordinate_names), tuple(sysm.input_labels),
                                  v_nodes)
                at_nodes = NodeStages(q_nodes, v_nodes, G_nodes,
                                      D_all[nodes] if D_all is not None else None, M)
            if metric:
                F = np.swapaxes(G_nodes, 1, 2) @ (M @ G_nodes)  # (N+1, m, m)
                R = F.reshape(N + 1, m * m).T @ self._wff  # (m·m, k·k): Σ_n w_n F_n ⊗ f_n f_nᵀ
                R = R.reshape(m, m, k, k).transpose(0, 2, 1, 3).reshape(s, s)
                R = 0.5 * (R + R.T)
        speed = float(np.sqrt((tape.v ** 2).sum(axis=1)).max()) if finite else float("nan")
        return Endogenous(lam.copy(), K, J, R, traj, c.copy(), speed, Xi_nodes, at_nodes)

    def _chart_steps(self, chart, c, U_node, U_mid, C_hist):
        """The RK4 loop of ċ = T(c) G(q(c)) u: (c_N, steps done, c at every stage (4N+1, nv),
        the steps' re-centrings {step n: ∂c'/∂c (nv, nv)}).

        The same steps as the abelian loop, with each stage's v = G(q)u turned into ċ by the
        chart; the stages' c are kept for their derivatives. After a step whose rotation
        vector left |φ| ≤ 3π/2 it is re-centred (:meth:`~dcji_pin.robot.chart.Chart.recentre`:
        the same rotation, away from the chart's singularity at 2π).
        """
        N, h = self.steps, self.h
        hh, h6 = 0.5 * h, h / 6.0
        stage, q_of, rate = self._tape.velocity, self._q_of, chart.rate
        C_stage = np.full((4 * N + 1, self.system.nv), np.nan)
        wraps: dict[int, np.ndarray] = {}
        done = 0
        for n in range(N):
            c2 = c + hh * (k1 := rate(c, stage(q_of(c), U_node[n])))
            c3 = c + hh * (k2 := rate(c2, stage(q_of(c2), U_mid[n])))
            c4 = c + h * (k3 := rate(c3, stage(q_of(c3), U_mid[n])))
            k4 = rate(c4, stage(q_of(c4), U_node[n + 1]))
            C_stage[4 * n:4 * n + 4] = (c, c2, c3, c4)
            if C_hist is not None:
                C_hist[n] = c
            c = c + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if not math.isfinite(float(np.add.reduce(c))):
                break
            moved = chart.recentre(c)
            if moved is not None:
                c, wraps[n] = moved
            done = n + 1
        C_stage[4 * N] = c
        return c, done, C_stage, wraps

    def _xi(self, G: np.ndarray, D: np.ndarray, s: int, nodes: bool = False,
            wraps: dict | None = None):
        """Ξ_N = ∂c_N/∂λ (nv, s) from the stages' G (N, 4, nv, m) and ∂(G u)/∂q (N, 4, nv, nv).

        With d_i = D_i (Ξ + a_i h d_{i−1}) + G_i P(t_i) (a = 0, ½, ½, 1) and
        Ξ_{n+1} = Ξ_n + h/6 (d_1 + 2 d_2 + 2 d_3 + d_4): each d_i = P_i Ξ_n + Q_i, and the step
        is Ξ_{n+1} = Φ_n Ξ_n + Γ_n, Φ_n = I + h/6 (P_1 + 2P_2 + 2P_3 + P_4), Γ_n likewise.
        With ``nodes``: (Ξ_N, Ξ at every node (N+1, nv, s)).
        """
        N, _, nv, _ = G.shape
        h = self.h
        B = (G[..., None] * self._f_stage[:, :, None, None, :]).reshape(N, 4, nv, s)  # G P
        A1, A2, A3, A4 = D[:, 0], D[:, 1], D[:, 2], D[:, 3]
        P1, Q1 = A1, B[:, 0]
        P2, Q2 = A2 + (0.5 * h) * (A2 @ P1), B[:, 1] + (0.5 * h) * (A2 @ Q1)
        P3, Q3 = A3 + (0.5 * h) * (A3 @ P2), B[:, 2] + (0.5 * h) * (A3 @ Q2)
        P4, Q4 = A4 + h * (A4 @ P3), B[:, 3] + h * (A4 @ Q3)
        Phi = np.eye(nv) + (h / 6.0) * (P1 + 2.0 * P2 + 2.0 * P3 + P4)
        Gam = (h / 6.0) * (Q1 + 2.0 * Q2 + 2.0 * Q3 + Q4)
        for n, W in (wraps or {}).items():  # a re-centred chart: Ξ_{n+1} in the new chart
            Phi[n], Gam[n] = W @ Phi[n], W @ Gam[n]
        if nodes:
            return _compose_steps(Phi, Gam), _prefix_steps(Phi, Gam)
        return _compose_steps(Phi, Gam)

    def K(self, lam: np.ndarray) -> np.ndarray:
        """K(λ) alone (r,) — no Jacobian, no metric."""
        return self.evaluate(lam, jacobian=False, metric=False).K

    def resolution(self) -> dict:
        """The grid of this rollout, for reports."""
        return {"steps": self.steps, "h": self.h, "method": "rk4",
                "quadrature": "simpson" if self.steps % 2 == 0 else "trapezoid",
                "T": self.basis.T, "dt_output": self.h, "s": self.s,
                "harmonics_or_degree": getattr(self.basis, "harmonics",
                                               getattr(self.basis, "degree", None)),
                "nodes": self.steps + 1, "sqrt_eps": math.sqrt(np.finfo(float).eps)}
