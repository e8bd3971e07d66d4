"""The NLP peer of ``bench_energy``: IPOPT (through CasADi) on the paper's minimum-energy problem.

The problem, as :mod:`benchmarks.bench_energy` states it: minimise E = ∫ uᵀ F(q) u dt
(Simpson on the RK4 nodes) subject to K(λ) = y_d, for the trident snake with body (eq. 43) or
joint (eq. 44) inputs, the physical M, a raw trig basis and ``STEPS`` RK4 steps. IPOPT sees it
in one of two forms:

* "symbolic" (:func:`transcription`): the trident snake transcribed by hand in CasADi — the
  closed forms G43, G44 and M_corrected of :mod:`dcji_pin.studies.reference.trident_snake`, the same
  basis values, RK4 steps and Simpson weights as :class:`~dcji_pin.motion.rollout.Rollout` (single
  shooting in λ); IPOPT with the exact Hessian by automatic differentiation, or L-BFGS. IPOPT
  at its best: compiled expression graphs and second derivatives, a transcription written by
  hand per robot. :func:`fairness` checks it against our rollout (K and E to ~1e-15).
* "callback" (:func:`callbacks`): IPOPT given *our* K, J, E and ∇E (one rollout of
  :mod:`dcji_pin.motion.costs` per point, cached) through ``casadi.Callback``, L-BFGS: the same
  information and cost per evaluation as our method, for any model file.

:func:`solve` runs one of them from a start and times the solve apart from the set-up
(building the graph and ``nlpsol``). casadi is optional (``pip install "dcji-pin[bench]"``):
without it :data:`ca` is None and nothing here runs.
"""

from __future__ import annotations

import math
import time

import numpy as np

from dcji_pin.motion.costs import Energy, evaluate
from dcji_pin.motion.rollout import Rollout, _simpson_weights
from dcji_pin.studies.reference.trident_snake import PARAMS

try:
    import casadi as ca
except ImportError:  # the optional peer: pip install "dcji-pin[bench]"
    ca = None

__all__ = ["HOWS", "IPOPT_OPTIONS", "STEPS", "ca", "callbacks", "fairness", "solve",
           "transcription"]

STEPS = 100
"""RK4 steps of the transcription (the planner's default grid)."""
IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-10,
                 "ipopt.constr_viol_tol": 1e-10, "ipopt.sb": "yes"}
HOWS = {"exact": "IPOPT symbolic, exact Hessian", "limited-memory": "IPOPT symbolic, L-BFGS",
        "callback": "IPOPT on our K, J, E, ∇E, L-BFGS"}
"""The forms of the peer (:func:`solve`'s ``how``) and their labels."""


def _G43(q):
    th, phi, p = q[2], q[3:6], PARAMS
    G = ca.SX.zeros(6, 3)
    G[0, 0], G[0, 1], G[1, 0], G[1, 1], G[2, 2] = (ca.cos(th), -ca.sin(th), ca.sin(th),
                                                   ca.cos(th), 1)
    for i in range(3):
        G[3 + i, 0] = ca.sin(phi[i] + p.alpha[i]) / p.l
        G[3 + i, 1] = -ca.cos(phi[i] + p.alpha[i]) / p.l
        G[3 + i, 2] = -(p.l + p.r * ca.cos(phi[i])) / p.l
    return G


def _G44(q):
    th, phi, p = q[2], q[3:6], PARAMS
    al, l = p.alpha, p.l  # noqa: E741
    L = [l + p.r * ca.cos(phi[i]) for i in range(3)]
    third = 2 * math.pi / 3
    a = (L[0] * ca.sin(phi[2] - phi[1] + third) + L[1] * ca.sin(phi[0] - phi[2] + third)
         + L[2] * ca.sin(phi[1] - phi[0] + third)) / l ** 3
    G = ca.SX.zeros(6, 3)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        f = (L[k] * ca.cos(phi[j] + al[j] + th) - L[j] * ca.cos(phi[k] + al[k] + th)) / l ** 2
        g = (L[k] * ca.sin(phi[j] + al[j] + th) - L[j] * ca.sin(phi[k] + al[k] + th)) / l ** 2
        h = -ca.sin(phi[j] - phi[k] + al[j] - al[k]) / l ** 2
        G[0, i], G[1, i], G[2, i], G[3 + i, i] = -f / a, -g / a, -h / a, 1
    return G


def _M(q):
    """M_corrected (the physical M, equal to CRBA on the URDF) in CasADi."""
    th, phi, p = q[2], q[3:6], PARAMS
    beta = [th + p.alpha[i] for i in range(3)]
    gam = [beta[i] + phi[i] for i in range(3)]
    r, l, mw, ml, mm = p.r, p.l, p.mw, p.ml, p.mm  # noqa: E741
    k, mu = l * (mw + ml / 2), mw + ml + mm
    cos_phi = sum(ca.cos(phi[i]) for i in range(3))
    M = ca.SX.zeros(6, 6)
    M[0, 0] = M[1, 1] = p.mc
    M[0, 2] = -k * sum(ca.sin(g) for g in gam) - r * mu * sum(ca.sin(b) for b in beta)
    M[1, 2] = k * sum(ca.cos(g) for g in gam) + r * mu * sum(ca.cos(b) for b in beta)
    for i in range(3):
        M[0, 3 + i], M[1, 3 + i] = -k * ca.sin(gam[i]), k * ca.cos(gam[i])
        M[2, 3 + i] = (p.I0w + mw * l * (l + r * ca.cos(phi[i]))
                       + ml * l * (2 * l + 3 * r * ca.cos(phi[i])) / 6)
        M[3 + i, 3 + i] = p.I0w + mw * l ** 2 + ml * l ** 2 / 3
    M[2, 2] = (p.I0 + 3 * p.I0w + 3 * mw * (r ** 2 + l ** 2) + 2 * mw * r * l * cos_phi
               + ml * (l ** 2 + 3 * r ** 2 + r * l * cos_phi) + 3 * mm * r ** 2)
    return ca.triu(M) + ca.triu(M, False).T


def transcription(inputs: str, problem, steps: int = STEPS):
    """(λ (MX), E(λ), K(λ) − y_d, Function λ ↦ (K, E)) of the paper's problem in CasADi:
    the same RK4 steps, basis values and Simpson weights as :class:`~dcji_pin.motion.rollout.Rollout`
    (the model's coordinates are the paper's here: x, y, θ, φ1, φ2, φ3)."""
    G_of = _G43 if inputs == "body" else _G44
    basis = problem.basis
    q, u = ca.SX.sym("q", 6), ca.SX.sym("u", 3)
    f = ca.Function("f", [q, u], [G_of(q) @ u])
    h = basis.T / steps
    u1, um, u2 = ca.SX.sym("u1", 3), ca.SX.sym("um", 3), ca.SX.sym("u2", 3)
    k1 = f(q, u1)
    k2 = f(q + h / 2 * k1, um)
    k3 = f(q + h / 2 * k2, um)
    k4 = f(q + h * k3, u2)
    step = ca.Function("step", [q, u1, um, u2], [q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    v = G_of(q) @ u
    ell = ca.Function("ell", [q, u], [ca.dot(v, _M(q) @ v)])
    t = np.linspace(0.0, basis.T, steps + 1)
    w = _simpson_weights(steps, h)
    lam = ca.MX.sym("lam", basis.s)
    Lam = ca.reshape(lam, basis.k, basis.m)  # column i: λ_i (k,), λ laid out input by input
    Un = ca.DM(basis.functions(t)) @ Lam  # (N+1, m)
    Um = ca.DM(basis.functions(t[:-1] + h / 2)) @ Lam
    qn, E = ca.MX.zeros(6), 0
    for n in range(steps):
        E = E + w[n] * ell(qn, Un[n, :].T)
        qn = step(qn, Un[n, :].T, Um[n, :].T, Un[n + 1, :].T)
    E = E + w[steps] * ell(qn, Un[steps, :].T)
    return lam, E, qn[0:3] - ca.DM(problem.goal), ca.Function("KE", [lam], [qn[0:3], E])


class Ours:
    """K − y_d, J, E, ∇E of one of our rollouts, cached at the last λ (the callback peer)."""

    def __init__(self, rollout, goal):
        self.rollout, self.goal, self.key, self.rollouts = rollout, np.asarray(goal), None, 0
        self.energy = Energy()

    def at(self, x):
        x = np.asarray(x, dtype=float).ravel()
        if self.key is None or not np.array_equal(self.key, x):
            cv = evaluate(self.rollout, x, [self.energy])
            self.key, self.rollouts = x.copy(), self.rollouts + 1
            self.value = (cv.values[0], cv.endogenous.K - self.goal, cv.gradient[0],
                          cv.endogenous.J)
        return self.value


def callbacks(ours: Ours, s: int, r: int):
    """casadi.Callback λ ↦ (E, K − y_d) with its Jacobian callback ((1, s), (r, s))."""
    sizes_out = [ca.Sparsity.dense(1, 1), ca.Sparsity.dense(r, 1)]

    class Jac(ca.Callback):
        def __init__(self, name, opts):
            ca.Callback.__init__(self)
            self.construct(name, opts)

        def get_n_in(self):
            return 3

        def get_n_out(self):
            return 2

        def get_sparsity_in(self, i):
            return [ca.Sparsity.dense(s, 1), *sizes_out][i]

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(1, s) if i == 0 else ca.Sparsity.dense(r, s)

        def eval(self, arg):
            _, _, grad, J = ours.at(arg[0])
            return [grad.reshape(1, -1), J]

    class FG(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("fg", {"enable_fd": False})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 2

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(s, 1)

        def get_sparsity_out(self, i):
            return sizes_out[i]

        def eval(self, arg):
            E, g, _, _ = ours.at(arg[0])
            return [E, g]

        def has_jacobian(self):
            return True

        def get_jacobian(self, name, inames, onames, opts):
            self._jac = Jac(name, opts)  # kept alive with its parent
            return self._jac

    return FG()


def solve(problem, inputs: str, how: str, x0: np.ndarray, max_iter: int = 3000) -> dict:
    """IPOPT from ``x0`` on the symbolic transcription (``how`` = "exact" | "limited-memory":
    its Hessian) or on our callbacks ("callback", L-BFGS).

    Returns:
        {"lam" (s,) (nan when IPOPT raised), "status", "iterations", "seconds" (the solve),
        "seconds_setup" (graph and ``nlpsol``), "rollouts" (ours, for "callback"; else None)}.
    """
    t0 = time.perf_counter()
    extra = {"ipopt.max_iter": max_iter}
    counter = None
    if how == "callback":
        counter = Ours(Rollout(problem.system, problem.basis, problem.c0, STEPS), problem.goal)
        fg = callbacks(counter, problem.basis.s, problem.system.r)
        lam = ca.MX.sym("lam", problem.basis.s)
        E, g = fg(lam)
        extra["ipopt.hessian_approximation"] = "limited-memory"
    else:
        lam, E, g, _ = transcription(inputs, problem)
        extra["ipopt.hessian_approximation"] = how
    solver = ca.nlpsol("ipopt", "ipopt", {"x": lam, "f": E, "g": g}, {**IPOPT_OPTIONS, **extra})
    t_setup = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        sol = solver(x0=x0, lbg=0, ubg=0)
        x = np.array(sol["x"]).ravel()
        status = solver.stats()["return_status"]
        iters = solver.stats()["iter_count"]
    except RuntimeError as exc:  # a callback raised: our rollout met a singular configuration
        x, status, iters = np.full(problem.basis.s, np.nan), f"error: {str(exc)[-80:]}", -1
    return {"lam": x, "status": status, "iterations": iters,
            "seconds": time.perf_counter() - t1, "seconds_setup": t_setup,
            "rollouts": counter.rollouts if counter else None}


def fairness(inputs: str, problem) -> float:
    """max(|ΔK|, |ΔE|/E) of the transcription against our rollout at a seeded λ."""
    x = 0.3 * np.random.default_rng(2017).standard_normal(problem.basis.s)
    K, E = transcription(inputs, problem)[3](x)
    cv = evaluate(Rollout(problem.system, problem.basis, problem.c0, STEPS), x, [Energy()],
                  gradient=False)
    return max(float(np.abs(np.array(K).ravel() - cv.endogenous.K).max()),
               abs(float(E) / cv.values[0] - 1.0))
