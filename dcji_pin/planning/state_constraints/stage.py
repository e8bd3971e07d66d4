"""The constraint stage: drive every penalty to zero while K(λ) = y_d is kept.

After the plain plan reached y_d, :func:`enforce` moves λ until every constraint holds on the
rollout's nodes with its margin, s_i(t_n) ≥ σ_i, and ‖K(λ) − y_d‖ < tol again.

**Extra outputs (the default, ``method = "imbalanced"``).** The constraints give an extra
output z(λ) = Σ_i z_i(λ), z_i = ∫ φ(g_i) dt ≥ 0 (:mod:`.terms`) — the state ż = Σ φ(g_i)
of Divelbiss & Wen (1997) and Janiak & Tchoń (2011) — to be driven to 0 together with
K = y_d (``rows = "each"``: one extra output z_i per constraint instead). Where the
constraints hold, z = 0 *and* ∇z = 0: the extra row of the extended ("imbalanced") Jacobian
[J; ∇zᵀ] vanishes, and the extended inverse is singular. The regularisation:

1. *drop the vanishing rows*: a row enters only while z_i > 0 (it is exactly zero, value
   and gradient, when its constraints hold at every node: φ is zero there);
2. *normalise the rest on ker J*: Z̃_i = ∇z_iᵀ / n_i, z̃_i = z_i / n_i with
   n_i² = ∇z_iᵀ (W⁻¹ − W⁻¹Jᵀ D⁻¹ J W⁻¹) ∇z_i, D = J W⁻¹ Jᵀ, the W⁻¹-norm of the part of
   the gradient that can move without moving K (W = R(λ) with the DC inverse, I with
   Moore–Penrose). z̃_i is the first-order distance in λ, along ker J, to z_i = 0. A row
   with n_i ≤ 1e-12 ‖∇z_i‖ (its gradient lies in J's row space: the task alone decides it)
   is dropped too;
3. *damp only the constraint rows*: with A = [J; Z̃] (r + a, s) and b = [e; z̃],

       Δλ = −W⁻¹ Aᵀ (A W⁻¹ Aᵀ + diag(0_r, μ I_a))⁻¹ b = Δ_e + Δ_z

   (Δ_e from [e; 0], Δ_z from [0; z̃]). The first block row reads J Δλ = −e exactly: the
   task's Newton step is not damped and ‖e‖ converges quadratically, while μ
   (``damping``) bounds the step where constraint rows are nearly dependent on each other.
   With one row, Δ_z = −(I − J#J) W⁻¹ ∇z · z / (n² + μ): the projected Newton step to
   z = 0, shortened by n²/(n² + μ).

**Null-space descent (``method = "nullspace"``).** Δλ = −J#e + ω Δ_C, Δ_C =
−α₀ (I − J#J) W⁻¹ ∇C with C = Σ_i z_i and α₀ = C / ∇Cᵀ(I − J#J)W⁻¹∇C (the projected
Newton step to C = 0): J#e comes first, the cost moves in ker J. The two differ in that
the imbalanced step keeps the linearised z fixed while correcting e (Δ_e), and in μ.
``benchmarks/bench_constraints.py`` compares them (docs, "Constraints").

**The step's multiple ω.** z has a zero of order > 1 at the boundary (φ ~ g³, over a time
window that shrinks with the violation), so a Newton step removes only a part of the
violation; the constraint part of the step is taken ω times, ω doubling after each
accepted step up to ``overshoot`` and halving on each rejected trial. A trial is accepted
when C drops (or every check passes), ‖e‖ stays below
max(``error_cap`` · max(‖e0‖, 1e-3), ‖e‖) and the smallest σ_min of N(q) = [A; S] over the
rollout's stages above ``sigma_factor`` times the plain plan's (a motion pushed toward a
singular configuration, where the RK4 map and the continuous motion part ways); each trial
is one rollout (K, J, R, the nodes' Ξ and the costs). When no trial passes and ‖e‖ ≥ tol,
the task part alone (a Newton step toward K = y_d) is taken if it halves ‖e‖: the next
constraint step starts from nearer the manifold K = y_d.

**Away from singular configurations.** When the σ guard is what stopped the stage (it
rejected a trial of the step that failed), the stage runs again from its start λ with
one more penalty (:class:`~dcji_pin.planning.state_constraints.singular.SingularityPenalty`):
σ_min(N(q(t))) kept above ``singular_keep`` times the plain plan's, so that the steps slide
along the singular set instead of into it. The trident snake with joint inputs, asked to
keep its joint limits on the paper's goal, needs it: the first pass drives σ_min from 0.015
to the guard.

**Margins.** The penalties ask for s ≥ ``factor`` · σ (capped by the start's slack, which no
λ changes), the stopping test for s ≥ σ at the nodes: since a violation of the doubled
margin shrinks geometrically, the test is met after finitely many steps, and the accurate
motion between the nodes keeps a clearance of about σ.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...errors import ConstraintViolation
from ...motion.costs import values_of
from .options import METHODS, EnforceOptions
from .report import check_feasible, worst
from .singular import SingularityPenalty
from .terms import Penalty, build

__all__ = ["METHODS", "EnforceOptions", "enforce"]

class _State:
    """λ with its rollout, penalties, checks and error (one evaluation)."""

    def __init__(self, ctx, lam, penalties, constraints, metric: bool):
        ctx.charge()
        rollout = ctx.rollout
        E = rollout.evaluate(lam, jacobian=True, metric=metric, trajectory=True,
                             sensitivities=True)
        self.lam, self.E = lam, E
        self.finite = E.trajectory is not None and bool(np.all(np.isfinite(E.K)))
        if not self.finite:
            self.err = math.inf
            return
        # σ_min of N(q) = [A; S] over the stages (the tape is the next rollout's after this)
        self.sigma = float(np.linalg.svd(rollout.tape.rows, compute_uv=False)[:, -1].min())
        self.costs(rollout, penalties)
        self.e = E.K - ctx.problem.goal
        self.err = float(np.linalg.norm(self.e))
        traj = E.trajectory
        q = np.array([ctx.problem.system.robot.q_from_coordinates(c) for c in traj.c])
        self.worst = worst(ctx.problem, constraints, traj.t, traj.c, q, traj.u)
        self.held = all(s >= con.required for (s, _), con in zip(self.worst, constraints,
                                                                  strict=True))

    def costs(self, rollout, penalties) -> None:
        """z_i (k,) and ∇z_i (k, s) of the penalties on this rollout."""
        cv = values_of(rollout, self.E, penalties)
        self.z, self.Z = cv.values, cv.gradient

    def merit(self) -> float:
        return float(np.sum(self.z)) if self.finite else math.inf


def _metric(ctx, E) -> np.ndarray:
    """W (s, s): R(λ) for an inverse with the DC metric, else I."""
    if ctx.inverse.uses_metric and E.R is not None:
        return E.R
    return np.eye(E.lam.size)


def _imbalanced_parts(st: _State, W: np.ndarray, opt: EnforceOptions):
    """(the task part Δ_e, the constraint part Δ_z) of the regularised extended step.

    Δλ = −W⁻¹ Aᵀ (A W⁻¹ Aᵀ + diag(0, μI))⁻¹ [e; z̃] is linear in the right-hand side:
    Δ_e takes [e; 0], Δ_z takes [0; z̃] (z̃ the normalised penalties).
    """
    J = st.E.J
    r = J.shape[0]
    z, Zall = (st.z, st.Z) if opt.rows == "each" else (st.z.sum(keepdims=True),
                                                          st.Z.sum(axis=0, keepdims=True))
    active = z > 0
    Winv = np.linalg.inv(W)
    rows, zt = [J], np.zeros(0)
    if active.any():
        Z = Zall[active]
        # ‖∇z_i‖ in the W⁻¹-metric, projected on ker J (the directions that keep K):
        # Z (W⁻¹ − W⁻¹Jᵀ D⁻¹ J W⁻¹) Zᵀ, D = J W⁻¹ Jᵀ
        WZ = Winv @ Z.T  # (s, a)
        JWZ = J @ WZ  # (r, a)
        D = J @ Winv @ J.T
        proj = np.einsum("si,si->i", Z.T, WZ) - np.einsum("ri,ri->i", JWZ,
                                                              np.linalg.solve(D, JWZ))
        full = np.einsum("si,si->i", Z.T, WZ)
        keep = proj > 1e-12 * full
        norms = np.sqrt(proj[keep])
        rows.append(Z[keep] / norms[:, None])
        zt = z[active][keep] / norms
    A = np.vstack(rows)
    Mtx = A @ Winv @ A.T
    Mtx[r:, r:] += opt.damping * np.eye(len(zt))
    B = np.column_stack([np.r_[st.e, np.zeros(len(zt))], np.r_[np.zeros(r), zt]])
    Y = np.linalg.solve(Mtx, B)
    D = -Winv @ (A.T @ Y)  # (s, 2)
    return D[:, 0], D[:, 1]


def _nullspace_parts(st: _State, W: np.ndarray):
    """(−J#e, −α₀ (I − J#J) W⁻¹ ∇C) in the W-metric, α₀ the projected Newton step to C = 0."""
    J = st.E.J
    Winv = np.linalg.inv(W)
    Jsharp = Winv @ J.T @ np.linalg.inv(J @ Winv @ J.T)
    task = -Jsharp @ st.e
    grad = st.Z.sum(axis=0)
    d = Winv @ grad
    d = -(d - Jsharp @ (J @ d))  # −(I − J#J) W⁻¹ ∇C
    curv = float(-grad @ d)
    alpha0 = st.merit() / curv if curv > 0 else 0.0
    return task, alpha0 * d


def enforce(ctx, lam: np.ndarray, E, options: EnforceOptions | None = None):
    """Drive every constraint penalty of ``ctx.problem`` to zero with K(λ) = y_d kept.

    The stage runs with the constraints' penalties; when it stops because its σ guard
    rejected the steps (the motion driven toward a singular configuration), it runs again
    from ``lam`` with one more penalty that keeps the motion away from the singular set
    (``singular_keep``,
    :class:`~dcji_pin.planning.state_constraints.singular.SingularityPenalty`).

    Args:
        ctx: the planner's :class:`~dcji_pin.planning.schemes.base.Continuation` (its rollout's grid
            is the one the plain plan ended on).
        lam: the plain plan's λ (s,), with ‖K(λ) − y_d‖ ≤ ``ctx.options.tol``.
        E: its rollout (unused beyond its λ; kept for the planner's calling convention).
        options: :class:`EnforceOptions` (default: the imbalanced method).

    Returns:
        (λ, its rollout :class:`~dcji_pin.motion.rollout.Endogenous` with K, J (and R with the DC
        inverse), the stage's record: ``method``, ``iterations``, ``rollouts``,
        ``seconds``, ``initial`` and ``final`` worst slack per constraint on the nodes,
        ``singular_keep``: the σ_min that the singularity penalty kept, or 0 when the stage
        did without it).

    Raises:
        ConstraintViolation: infeasible up front (:func:`check_feasible`), or the stage
            could not meet a constraint within ``max_iterations`` (the worst one named).
    """
    opt = (options or EnforceOptions()).validate()
    problem = ctx.problem
    check_feasible(problem)
    constraints = build(problem)
    t0, rollouts0 = time.perf_counter(), ctx.rollouts
    metric = bool(ctx.inverse.uses_metric)
    if not constraints:  # e.g. every input bound inf
        if E is None:
            E = ctx.rollout.evaluate(lam, jacobian=True, metric=metric)
        return lam, E, {"method": opt.method, "iterations": 0, "rollouts": 0,
                        "seconds": 0.0, "initial": {}, "final": {}, "singular_keep": 0.0}
    # the start's slack caps the required slack: no λ changes the state at t = 0
    c0, q0 = problem.c0[None, :], problem.system.robot.q_from_coordinates(problem.c0)[None, :]
    penalties = []
    for con in constraints:
        factor = opt.factor
        if (con.required > 0 and con.kind != "input_bound"
                and not getattr(con, "uses_rates", False)):  # τ(0) moves with λ
            s0 = float(con.slack(problem.system, np.zeros(1), c0, q0,
                                 np.zeros((1, problem.system.m)), derivatives=False)[0][0])
            factor = max(1.0, min(opt.factor, s0 / con.required))
        penalties.append(Penalty(con, factor))
    lam = np.asarray(lam, dtype=float)
    try:
        lam, st, accepted, initial, keep = _run(ctx, lam, penalties, constraints, opt,
                                                metric, singular=False)
    except _GuardStop as stop:
        if opt.singular_keep <= 0:
            raise stop.error from None
        ctx.events.append(f"{stop.error.reason} (worst slack {stop.error.worst:.4g}); the "
                          f"stage again from its start, keeping σ_min of [A; S] above "
                          f"{opt.singular_keep:g} × the start's")
        try:
            lam, st, accepted, initial, keep = _run(ctx, lam, penalties, constraints, opt,
                                                    metric, singular=True)
        except ConstraintViolation as again:
            raise ConstraintViolation(again.constraint, again.worst, again.t,
                                      f"{again.reason}; the first pass without the "
                                      f"singularity penalty: {stop.error.reason} (worst slack "
                                      f"{stop.error.worst:.4g})", again.result) from None
    final = [s for s, _ in st.worst]
    ctx.events.append(f"constraint stage ({opt.method}): {accepted} steps, "
                      f"{ctx.rollouts - rollouts0} rollouts; smallest slack "
                      f"{min(initial):.4g} -> {min(final):.4g}")
    record = {"method": opt.method, "iterations": accepted,
              "rollouts": ctx.rollouts - rollouts0, "seconds": time.perf_counter() - t0,
              "initial": {con.name: s for con, s in zip(constraints, initial, strict=True)},
              "final": {con.name: s for con, s in zip(constraints, final, strict=True)},
              "singular_keep": keep}
    return st.lam, st.E, record


class _GuardStop(Exception):
    """A pass of the stage stopped by its σ guard; ``error``: the ConstraintViolation."""

    def __init__(self, error: ConstraintViolation):
        super().__init__(str(error))
        self.error = error


def _run(ctx, lam, penalties, constraints, opt: EnforceOptions, metric: bool,
         singular: bool):
    """One pass of the stage from λ; returns (λ, its state, accepted steps, the initial worst
    slacks, the singularity penalty's σ_req or 0).

    Raises:
        _GuardStop: the σ guard stopped it (without the singularity penalty).
        ConstraintViolation: any other failure.
    """
    st = _State(ctx, lam, penalties, constraints, metric)
    initial = [s for s, _ in st.worst]
    sigma_floor = opt.sigma_factor * st.sigma
    keep = 0.0
    if singular and math.isfinite(st.sigma) and st.sigma > 0:
        keep = opt.singular_keep * st.sigma
        penalties = [*penalties, SingularityPenalty(keep, opt.factor)]
        st.costs(ctx.rollout, penalties)
    tol = ctx.options.tol
    e_cap = opt.error_cap * max(ctx.e0_norm if math.isfinite(ctx.e0_norm) else 1.0, 1e-3)
    iteration = ctx.next_iteration
    accepted, omega = 0, 1.0
    while not (st.held and st.err < tol):
        if accepted >= opt.max_iterations:
            _fail(ctx, st, constraints, f"not met after {opt.max_iterations} steps of the "
                                        f"constraint stage ({opt.method})")
        W = _metric(ctx, st.E)
        if opt.method == "imbalanced":
            task, dz = _imbalanced_parts(st, W, opt)
        else:
            task, dz = _nullspace_parts(st, W)
        if st.held or not np.any(st.z > 0):
            dz = np.zeros_like(dz)  # the constraints hold: only the end point to correct
        w, t_scale, guarded = min(opt.overshoot, 2.0 * omega), 1.0, False
        for _ in range(opt.backtracks + 1):
            dlam = t_scale * task + w * dz
            trial = _State(ctx, ctx.step(st.lam, dlam, iteration), penalties, constraints,
                           metric)
            singular_trial = trial.finite and trial.sigma < sigma_floor
            guarded = guarded or singular_trial
            ok = trial.finite and trial.err <= max(e_cap, st.err) and not singular_trial and (
                trial.held or trial.merit() < st.merit() or st.held)
            if ok:
                break
            w *= 0.5
            if st.held or not np.any(dz):
                t_scale *= 0.5
        else:
            trial = _restore(ctx, st, task, iteration, penalties, constraints, metric,
                             sigma_floor) if np.any(dz) and st.err >= tol else None
            if trial is None:
                reason = (f"the constraint stage ({opt.method}) found no step that lowers the "
                          f"penalties (with ‖e‖ below {max(e_cap, st.err):.1e} and σ_min of "
                          f"[A; S] above {sigma_floor:.3g}, {opt.sigma_factor:g} × the plain "
                          f"plan's)")
                if guarded and not singular:
                    try:
                        _fail(ctx, st, constraints, reason)
                    except ConstraintViolation as exc:
                        raise _GuardStop(exc) from None
                _fail(ctx, st, constraints, reason)
            w = 0.5  # the next constraint step starts again from ω = 1
        omega = w if np.any(dz) else omega
        st = trial
        accepted += 1
        ctx.record(iteration, st.err, st.lam, w, speed_max=st.E.speed_max)
        iteration += 1
    return st.lam, st, accepted, initial, keep


def _restore(ctx, st: _State, task, iteration, penalties, constraints, metric, sigma_floor):
    """The task part alone (a Newton step toward K = y_d), when no trial lowered the
    penalties: accepted when it halves ‖e‖ within the σ guard, else None."""
    trial = _State(ctx, ctx.step(st.lam, task, iteration), penalties, constraints, metric)
    if trial.finite and trial.err <= 0.5 * st.err and not trial.sigma < sigma_floor:
        return trial
    return None


def _fail(ctx, st: _State, constraints, reason: str):
    """Raise ConstraintViolation naming the constraint furthest below its margin."""
    if not st.finite:
        raise ConstraintViolation("all", float("nan"), float("nan"), reason, ctx.partial())
    deficits = [s - con.required for (s, _), con in zip(st.worst, constraints, strict=True)]
    i = int(np.argmin(deficits))
    s, at = st.worst[i]
    if deficits[i] >= 0:
        raise ConstraintViolation("end point", s, at, f"{reason}: the constraints hold but "
                                  f"‖e‖ = {st.err:.3e} >= tol", ctx.partial())
    raise ConstraintViolation(constraints[i].name, s, at, reason, ctx.partial())
