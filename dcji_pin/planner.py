"""The Jacobian continuation planner (paper, eqs. 20–22 and 41).

The endogenous flow λ'(θ) = −γ J#(λ) (K(λ) − y_d) makes the error decay as
e(θ) = e0 e^{−γθ}; the plan is its limit θ → ∞. Three schemes compute it:

``euler``
    The paper's scheme: λ_{i+1} = λ_i − γΔθ J#(λ_i) e_i with a fixed γΔθ (default 0.1,
    ≈ 140 iterations to ‖e‖ < 1e-6 from the paper's problem). γΔθ = 1 is Newton's method: it
    lands on a *different* solution (not the flow's limit).
``flow``
    An accurate, adaptive integration of the flow in θ (scipy's ``solve_ivp``, DOP853) until
    ‖e‖ ≤ ``switch_error``, then Newton steps to ``tol`` (they move λ by O(‖e‖) only).
``homotopy`` (default)
    With s = 1 − e^{−γθ} the flow becomes dλ/ds = −J#(λ) e0 on s ∈ [0, 1]: the output moves
    along the straight segment from K(λ0) to y_d and s = 1 is reached in finite "time". A
    classical RK4 predictor in s with a Newton corrector (the same inverse) back onto the
    segment: RK4 for the first step, then one rollout a step (Adams–Bashforth–Moulton of
    order 3 with a linearised Newton projection, Δs ≤ 1/30, halved when the residual is
    too large), then Newton steps at s = 1. It reaches the flow's limit (path length to
    ~1e-5) in 35–39 rollouts on the paper's four problems.

Every scheme records each iteration (‖e‖, λ, time), counts rollouts, and stops with a
specific error: :class:`~dcji_pin.errors.SingularJacobian` (σ_min of the mobility matrix
below ``singular_rtol`` · σ_max), :class:`~dcji_pin.errors.Diverged` (non-finite values, or
‖e‖ > ``divergence_factor`` · ‖e0‖), :class:`~dcji_pin.errors.IterationLimit`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from .basis import Basis, make_basis
from .errors import (
    Diverged,
    IterationLimit,
    PlanningError,
    ProblemError,
    SingularJacobian,
    SingularMatrixError,
)
from .inverses import Damped, JacobianInverse, make_inverse
from .metrics import metrics as path_metrics
from .rollout import DEFAULT_STEPS, Endogenous, Rollout
from .system import System
from .trajectory import Trajectory

__all__ = ["SCHEMES", "IterationRecord", "PlanResult", "PlannerOptions", "Problem", "plan"]

SCHEMES = ("homotopy", "flow", "euler")


@dataclass(frozen=True)
class PlannerOptions:
    """Options of :func:`plan`.

    Attributes:
        inverse: "dc" (DCJI, eq. 40), "mp" (Moore–Penrose) or "damped" (DC metric, damping μ).
        scheme: "homotopy" (default), "flow" or "euler" (see the module docstring).
        tol: stop when ‖e‖ = ‖K(λ) − y_d‖ < tol [output units].
        steps: RK4 steps of every rollout.
        gamma_dtheta: Euler's step γΔθ.
        max_iterations: iteration limit (Euler/Newton iterations, homotopy steps, flow
            right-hand-side evaluations).
        damping: μ of the damped inverse (and of the fallback on singularities).
        singular_rtol: the mobility matrix counts as singular when σ_min ≤ singular_rtol · σ_max.
        on_singular: "raise" (SingularJacobian) or "damp" (switch to the damped inverse).
        divergence_factor: Diverged when ‖e‖ > divergence_factor · max(‖e0‖, 1).
        switch_error: ``flow``: integrate in θ until ‖e‖ ≤ switch_error, then Newton.
        flow_rtol: ``flow``: relative tolerance of solve_ivp.
        ds0: ``homotopy``: the first (RK4) step in s.
        ds_min: ``homotopy``: smallest step before giving up (Diverged).
        ds_max: ``homotopy``: largest step.
        corrector_tol: ``homotopy``: accept a step when the predicted point's residual
            ‖K(λ_p) − y(s)‖ ≤ corrector_tol · ‖e0‖; the step size is controlled on it.
        order: ``homotopy``: highest Adams order. The defaults (order 3, ds0 = ds_max = 1/30,
            corrector_tol = 1e-2) come from the benchmark (``scripts/bench.py``): along the
            joint-input flow ∂f/∂λ has eigenvalues up to ≈ 8, where order ≥ 4 with longer
            steps loses stability; 30 steps of order 3 reach the flow's limit to ~1e-5 in
            path length in all four paper cells with ≤ 40 rollouts.
        pece: ``homotopy``: evaluate dλ/ds again at every corrected point (two rollouts a
            step). Off by default; it helps on stiff flows, where k taken at the predicted
            point feeds the residual back and forces steps ds ≈ 1/L (TIAGo with the DCJI).
    """

    inverse: str = "dc"
    scheme: str = "homotopy"
    tol: float = 1e-9
    steps: int = DEFAULT_STEPS
    gamma_dtheta: float = 0.1
    max_iterations: int = 2000
    damping: float = 1e-3
    singular_rtol: float = 1e-12
    on_singular: str = "raise"
    divergence_factor: float = 1e3
    switch_error: float = 1e-7
    flow_rtol: float = 1e-10
    ds0: float = 1.0 / 30.0
    ds_min: float = 1e-4
    ds_max: float = 1.0 / 30.0
    corrector_tol: float = 1e-2
    order: int = 3
    pece: bool = False

    def validate(self) -> PlannerOptions:
        """Check every field; raises ProblemError naming the field."""
        if self.scheme not in SCHEMES:
            raise ProblemError("scheme", self.scheme, f"must be one of {', '.join(SCHEMES)}")
        if self.on_singular not in ("raise", "damp"):
            raise ProblemError("on_singular", self.on_singular, "must be 'raise' or 'damp'")
        for name in ("tol", "gamma_dtheta", "divergence_factor", "switch_error", "flow_rtol",
                     "ds0", "ds_min", "ds_max", "corrector_tol"):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
                raise ProblemError(name, x, "must be a finite number > 0")
        if not (isinstance(self.damping, (int, float)) and math.isfinite(self.damping)
                and self.damping >= 0):
            raise ProblemError("damping", self.damping, "must be a finite number >= 0")
        if not (isinstance(self.singular_rtol, (int, float))
                and math.isfinite(self.singular_rtol) and 0 <= self.singular_rtol < 1):
            raise ProblemError("singular_rtol", self.singular_rtol,
                               "must be a finite number, 0 <= singular_rtol < 1")
        if not (isinstance(self.steps, (int, np.integer)) and self.steps >= 1):
            raise ProblemError("steps", self.steps, "must be an integer >= 1")
        if not (isinstance(self.order, (int, np.integer)) and 1 <= self.order <= 6):
            raise ProblemError("order", self.order, "must be an integer from 1 to 6")
        if not (isinstance(self.max_iterations, (int, np.integer)) and self.max_iterations >= 1):
            raise ProblemError("max_iterations", self.max_iterations, "must be an integer >= 1")
        make_inverse(self.inverse, self.damping)
        return self


@dataclass
class Problem:
    """A planning problem: drive ``system`` from c0 to the output y_d over [0, T].

    Attributes:
        system: the driftless system.
        goal: y_d, (r,).
        basis: the control basis (m × s).
        c0: initial named coordinates (nv,).
        lam0: initial λ (s,).
        model: a name for reports (the model file).
    """

    system: System
    goal: np.ndarray
    basis: Basis
    c0: np.ndarray
    lam0: np.ndarray
    model: str = ""

    @classmethod
    def from_system(cls, system: System, goal=None, T: float | None = None,
                    harmonics: int | None = None, family: str | None = None,
                    normalized: bool | None = None, q0: dict | np.ndarray | None = None,
                    lam0=None) -> Problem:
        """The model file's default problem, with any field overridden.

        Raises:
            ProblemError: a wrong dimension, a non-finite value, T <= 0, s < r, ...
        """
        spec = system.spec.problem if system.spec is not None else None
        if spec is None and (goal is None or T is None):
            raise ProblemError("goal", goal, "the system has no default problem: give goal and T")
        goal = _floats("goal", spec.goal if goal is None else goal)
        if goal.shape != (system.r,):
            names = ", ".join(system.output_map.names)
            raise ProblemError("goal", goal.tolist(),
                               f"expected {system.r} values ({names})")
        if not np.all(np.isfinite(goal)):
            raise ProblemError("goal", goal.tolist(), "must be finite (no NaN or inf)")
        T = _floats("T", spec.T if T is None else T)
        if T.shape != () or not (math.isfinite(T) and T > 0):
            raise ProblemError("T", T.tolist(), "the horizon must be a finite number > 0")
        bspec = spec.basis if spec is not None else None
        from .spec import BasisSpec

        bspec = bspec or BasisSpec()
        T = float(T)
        if harmonics is not None and (isinstance(harmonics, bool)
                                      or not isinstance(harmonics, (int, np.integer))):
            raise ProblemError("harmonics", harmonics, "must be an integer >= 0")
        bspec = BasisSpec(family or bspec.family,
                          bspec.harmonics if harmonics is None else int(harmonics),
                          bspec.normalized if normalized is None else bool(normalized))
        basis = make_basis(bspec, T, system.m)
        if basis.s < system.r:
            raise ProblemError("basis", basis.s, f"s = {basis.s} < r = {system.r}: the basis is "
                                                 f"too small for the output")
        if q0 is None:
            c0 = system.c0()
        elif isinstance(q0, dict):
            try:
                c0 = system.robot.coordinates_from_dict(q0)
            except (TypeError, ValueError):
                raise ProblemError("q0", q0, "expected numbers") from None
        else:
            c0 = _floats("q0", q0)
        if c0.shape != (system.nv,):
            raise ProblemError("q0", np.asarray(c0).tolist(),
                               f"expected {system.nv} coordinates "
                               f"({', '.join(system.robot.coordinate_names)})")
        if not np.all(np.isfinite(c0)):
            raise ProblemError("q0", c0.tolist(), "must be finite (no NaN or inf)")
        if lam0 is None:
            lam0 = spec.lam0 if spec is not None else "zero"
        if isinstance(lam0, str):
            if lam0 != "zero":
                raise ProblemError("lam0", lam0, "must be 'zero' or s numbers")
            lam0 = np.zeros(basis.s)
        lam0 = _floats("lam0", lam0)
        if lam0.shape != (basis.s,):
            raise ProblemError("lam0", lam0.tolist(), f"expected s = {basis.s} numbers")
        if not np.all(np.isfinite(lam0)):
            raise ProblemError("lam0", lam0.tolist(), "must be finite (no NaN or inf)")
        model = str(system.spec.path) if system.spec is not None else ""
        return cls(system, goal, basis, c0, lam0, model)


@dataclass
class IterationRecord:
    """One iteration of a planner.

    Attributes:
        iteration: its index (0 = λ0).
        error: ‖e‖ = ‖K(λ) − y_d‖ at ``lam``.
        lam: λ (s,) (for ``homotopy``: the predicted point of the step; its distance to the
            goal follows the segment, ‖e‖ ≈ (1 − s) ‖e0‖).
        time: seconds since the start.
        rollouts: rollouts run so far.
        step: the step taken to get here (γΔθ, Δs, or 1 for Newton).
        sigma_min: σ_min of the mobility matrix at this λ (nan when not computed).
    """

    iteration: int
    error: float
    lam: np.ndarray
    time: float
    rollouts: int
    step: float = float("nan")
    sigma_min: float = float("nan")


@dataclass
class PlanResult:
    """What a plan produced.

    Attributes:
        problem: the problem (holds the system).
        options: the planner options.
        lam: the final λ (s,).
        final_error: ‖K(λ) − y_d‖ at the end.
        iterations: iterations run.
        rollouts: rollouts run (each rollout: one integration of the system over [0, T]).
        seconds: wall time of the planning.
        history: one :class:`IterationRecord` per iteration.
        trajectory: the planned motion on the rollout grid.
        metrics: length, area_signed, area_lobes of the XY path (when the output is the base
            pose or the robot has a planar base).
        events: notable events ("switched to the damped inverse at iteration 12", ...).
    """

    problem: Problem
    options: PlannerOptions
    lam: np.ndarray
    final_error: float
    iterations: int
    rollouts: int
    seconds: float
    history: list[IterationRecord]
    trajectory: Trajectory
    metrics: dict[str, float] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)

    @property
    def success(self) -> bool:
        """True when the final error is finite and below the tolerance, and λ is finite."""
        return bool(np.isfinite(self.final_error) and self.final_error < self.options.tol
                    and np.all(np.isfinite(self.lam)))

    @property
    def errors(self) -> np.ndarray:
        """‖e‖ per iteration."""
        return np.array([h.error for h in self.history])

    def summary(self) -> dict:
        """A JSON-ready summary (no arrays but λ)."""
        return {"model": self.problem.model, "goal": self.problem.goal.tolist(),
                "inverse": self.options.inverse, "scheme": self.options.scheme,
                "final_error": self.final_error, "iterations": self.iterations,
                "rollouts": self.rollouts, "seconds": self.seconds, "metrics": self.metrics,
                "success": self.success, "lam": self.lam.tolist(), "events": self.events,
                "options": asdict(self.options), "basis": self.problem.basis.describe(),
                "q0": self.problem.c0.tolist(), "lam0": self.problem.lam0.tolist()}


ProgressFn = Callable[[IterationRecord], None]


def _floats(field: str, value) -> np.ndarray:
    """``value`` as a float array; ProblemError naming ``field`` when it is not numbers."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(field, value, "expected numbers") from None


class _Runner:
    """State shared by the schemes: the rollout, the inverse, the history and the checks."""

    def __init__(self, problem: Problem, options: PlannerOptions, progress: ProgressFn | None):
        self.problem = problem
        self.options = options
        self.rollout = Rollout(problem.system, problem.basis, problem.c0, options.steps)
        self.inverse: JacobianInverse = make_inverse(options.inverse, options.damping)
        self.progress = progress
        self.history: list[IterationRecord] = []
        self.events: list[str] = []
        self.t0 = time.perf_counter()
        self.e0_norm = float("nan")

    # ----------------------------------------------------------------- helpers
    def evaluate(self, lam: np.ndarray, iteration: int) -> Endogenous:
        if not np.all(np.isfinite(lam)):
            raise Diverged(iteration, float("nan"), "λ became non-finite", self.partial())
        # the damped fallback keeps the metric of the inverse it replaces
        E = self.rollout.evaluate(lam, jacobian=True, metric=self.inverse.uses_metric)
        if not (np.all(np.isfinite(E.K)) and np.all(np.isfinite(E.J))
                and np.all(np.isfinite(E.c_T))):
            raise Diverged(iteration, float("nan"), "the rollout produced non-finite values",
                           self.partial())
        return E

    def error(self, E: Endogenous, target: np.ndarray | None = None) -> np.ndarray:
        return E.K - (self.problem.goal if target is None else target)

    def sharp(self, E: Endogenous, iteration: int):
        try:
            res = self.inverse.inverse(E.J, E.R)
        except SingularMatrixError as exc:  # cannot even be factored (a zero row of J)
            res = exc
        singular = isinstance(res, SingularMatrixError)
        if singular or not res.sigma_min > self.options.singular_rtol * res.sigma_max:
            if (self.options.on_singular == "damp" and not isinstance(self.inverse, Damped)
                    and self.options.damping > 0):
                metric = "dc" if self.inverse.uses_metric else "mp"
                self.inverse = Damped(self.options.damping, metric)
                self.events.append(f"mobility matrix singular at iteration {iteration} "
                                   f"(sigma_min = {res.sigma_min:.3e}); switched to the damped "
                                   f"inverse (mu = {self.options.damping:g})")
                res = self.inverse.inverse(E.J, E.R)
            elif singular or not isinstance(self.inverse, Damped):
                raise SingularJacobian(iteration, res.sigma_min,
                                       self.options.singular_rtol * res.sigma_max, self.partial())
        return res

    def record(self, iteration: int, err: float, lam: np.ndarray, step: float,
               sigma_min: float = float("nan")) -> None:
        rec = IterationRecord(iteration, float(err), lam.copy(), time.perf_counter() - self.t0,
                              self.rollout.count, float(step), float(sigma_min))
        self.history.append(rec)
        if self.progress is not None:
            self.progress(rec)

    def check(self, iteration: int, err: float) -> None:
        if not math.isfinite(err):
            raise Diverged(iteration, err, "the error is not finite", self.partial())
        if err > self.options.divergence_factor * max(self.e0_norm, 1.0):
            raise Diverged(iteration, err, f"‖e‖ grew beyond {self.options.divergence_factor:g}"
                                           f" × max(‖e0‖, 1)", self.partial())

    def partial(self):
        return {"history": list(self.history), "events": list(self.events)}

    def start(self) -> tuple[np.ndarray, Endogenous, np.ndarray]:
        """Evaluate λ0, record iteration 0 and set ‖e0‖; returns (λ0, its rollout, e0)."""
        lam = self.problem.lam0.copy()
        E = self.evaluate(lam, 0)
        e0 = self.error(E)
        self.e0_norm = float(np.linalg.norm(e0))
        self.record(0, self.e0_norm, lam, 0.0)
        return lam, E, e0

    def newton(self, lam: np.ndarray, E: Endogenous, iteration: int, budget: int):
        """Newton steps λ ← λ − J#(λ) e until ‖e‖ < tol."""
        e = self.error(E)
        err = float(np.linalg.norm(e))
        while err >= self.options.tol:
            if iteration >= budget:
                raise IterationLimit(budget, err, self.options.tol, self.partial())
            res = self.sharp(E, iteration)
            lam = lam - res.Jsharp @ e
            iteration += 1
            E = self.evaluate(lam, iteration)
            e = self.error(E)
            new = float(np.linalg.norm(e))
            self.check(iteration, new)
            self.record(iteration, new, lam, 1.0, res.sigma_min)
            err = new
        return lam, E, iteration


# ---------------------------------------------------------------------- schemes
def _euler(run: _Runner):
    opt = run.options
    lam, E, e = run.start()
    err = run.e0_norm
    it = 0
    while err >= opt.tol:
        if it >= opt.max_iterations:
            raise IterationLimit(opt.max_iterations, err, opt.tol, run.partial())
        res = run.sharp(E, it)
        lam = lam - opt.gamma_dtheta * (res.Jsharp @ e)
        it += 1
        E = run.evaluate(lam, it)
        e = run.error(E)
        err = float(np.linalg.norm(e))
        run.check(it, err)
        run.record(it, err, lam, opt.gamma_dtheta, res.sigma_min)
    return lam, E, it


def _flow(run: _Runner):
    from scipy.integrate import solve_ivp

    opt = run.options
    lam0, E0, _ = run.start()
    if run.e0_norm < opt.tol:
        return lam0, E0, 0
    theta_end = math.log(max(run.e0_norm / opt.switch_error, 1.0))
    counter = {"n": 0, "error": run.e0_norm}

    def rhs(_theta, lam):
        counter["n"] += 1
        if counter["n"] > opt.max_iterations:
            raise IterationLimit(opt.max_iterations, counter["error"], opt.tol, run.partial())
        E = run.evaluate(lam, counter["n"])
        e = run.error(E)
        counter["error"] = float(np.linalg.norm(e))
        run.check(counter["n"], counter["error"])
        return -(run.sharp(E, counter["n"]).Jsharp @ e)

    sol = solve_ivp(rhs, (0.0, theta_end), lam0, method="DOP853", rtol=opt.flow_rtol,
                    atol=opt.flow_rtol * max(1.0, float(np.abs(lam0).max())))
    if not sol.success:
        raise Diverged(counter["n"], float("nan"), f"solve_ivp failed: {sol.message}",
                       run.partial())
    lam = sol.y[:, -1]
    it = 1
    E = run.evaluate(lam, it)
    err = float(np.linalg.norm(run.error(E)))
    run.record(it, err, lam, theta_end)
    return run.newton(lam, E, it, opt.max_iterations)


def _adams_weights(nodes: np.ndarray, a: float, b: float) -> np.ndarray:
    """Weights w with ∫_a^b p(s) ds = Σ_j w_j p(nodes_j) for polynomials of degree < len(nodes)."""
    scale = max(abs(b - a), 1e-300)
    x = (nodes - a) / scale  # local variable: a ↦ 0, b ↦ ±1
    n = len(nodes)
    V = np.vander(x, n, increasing=True)  # V[j, i] = x_j^i
    top = (b - a) / scale
    moments = np.array([top ** (i + 1) / (i + 1) for i in range(n)]) * scale
    return np.linalg.solve(V.T, moments)


def _homotopy(run: _Runner):
    """Predictor–corrector along s ∈ [0, 1] of dλ/ds = −J#(λ) e0 (see the module docstring).

    Start: one RK4 step of ``ds0`` (4 rollouts). Then each step costs one rollout: a
    variable-step Adams–Bashforth predictor (order ≤ ``order``) from the stored k_j = dλ/ds,
    one rollout at the predicted λ_p (K, J, R), the Adams–Moulton corrector with the new
    k = −J#(λ_p) e0, and a Newton projection onto K = y(s) linearised at λ_p:
    λ ← λ_AM − J#(λ_p) (K(λ_p) + J(λ_p)(λ_AM − λ_p) − y(s)). A step is accepted when the
    predicted point's residual ‖K(λ_p) − y(s)‖ ≤ ``corrector_tol`` · ‖e0‖, and the next step
    is scaled by (limit / residual)^(1/(p+1)). (A Milne estimate ‖λ_AM − λ_p‖ was tried: with
    k taken at λ_p it is dominated by the residual's own feedback and forces tiny steps.)
    """
    opt = run.options
    lam, E, e0 = run.start()
    goal = run.problem.goal
    if run.e0_norm < opt.tol:
        return lam, E, 0
    res = run.sharp(E, 0)
    k1 = -(res.Jsharp @ e0)
    it = 0
    # ---- start: RK4 over [0, ds0]
    ds = min(opt.ds0, 1.0)
    while True:
        E2 = run.evaluate(lam + 0.5 * ds * k1, it)
        k2 = -(run.sharp(E2, it).Jsharp @ e0)
        E3 = run.evaluate(lam + 0.5 * ds * k2, it)
        k3 = -(run.sharp(E3, it).Jsharp @ e0)
        E4 = run.evaluate(lam + ds * k3, it)
        k4 = -(run.sharp(E4, it).Jsharp @ e0)
        lam_p = lam + (ds / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        Ep = run.evaluate(lam_p, it)
        r = run.error(Ep, goal + (1.0 - ds) * e0)
        rnorm = float(np.linalg.norm(r))
        if math.isfinite(rnorm) and rnorm <= opt.corrector_tol * run.e0_norm:
            break
        ds *= 0.5
        if ds < opt.ds_min:
            raise Diverged(it, rnorm, f"homotopy step fell below ds_min = {opt.ds_min:g}",
                           run.partial())
    resp = run.sharp(Ep, it)
    lam = lam_p - resp.Jsharp @ r
    it += 1
    s_now = ds
    run.record(it, float(np.linalg.norm(Ep.K - goal)), lam_p, ds, resp.sigma_min)
    nodes = [0.0, s_now]
    ks = [k1, -(resp.Jsharp @ e0)]
    # ---- Adams predictor-corrector, one rollout a step
    while s_now < 1.0 - 1e-15:
        if it >= opt.max_iterations:
            raise IterationLimit(opt.max_iterations, float(np.linalg.norm(run.error(Ep))),
                                 opt.tol, run.partial())
        ds = min(ds, opt.ds_max, 1.0 - s_now)
        s_new = s_now + ds
        p = min(opt.order, len(nodes))
        hist_s = np.array(nodes[-p:])
        hist_k = np.array(ks[-p:])  # (p, s)
        lam_p = lam + _adams_weights(hist_s, s_now, s_new) @ hist_k
        Ep = run.evaluate(lam_p, it)
        target = goal + (1.0 - s_new) * e0
        r = run.error(Ep, target)
        rnorm = float(np.linalg.norm(r))
        limit = opt.corrector_tol * run.e0_norm
        factor = (limit / max(rnorm, 1e-300)) ** (1.0 / (p + 1)) if math.isfinite(rnorm) else 0
        if not (math.isfinite(rnorm) and rnorm <= limit):
            ds *= float(np.clip(0.8 * factor, 0.2, 0.5))
            if ds < opt.ds_min:
                raise Diverged(it, rnorm, f"homotopy step fell below ds_min = {opt.ds_min:g}",
                               run.partial())
            continue
        resp = run.sharp(Ep, it)
        k_new = -(resp.Jsharp @ e0)
        q = min(opt.order, len(nodes) + 1)
        am_s = np.array([*nodes[-(q - 1):], s_new]) if q > 1 else np.array([s_new])
        am_k = np.array([*ks[-(q - 1):], k_new]) if q > 1 else np.array([k_new])
        lam_am = lam + _adams_weights(am_s, s_now, s_new) @ am_k
        # Newton projection onto K = y(s), linearised at λ_p
        lam = lam_am - resp.Jsharp @ (r + Ep.J @ (lam_am - lam_p))
        it += 1
        s_now = s_new
        run.check(it, rnorm)
        run.record(it, float(np.linalg.norm(Ep.K - goal)), lam_p, ds, resp.sigma_min)
        if opt.pece:
            # evaluate at the corrected point: k there, not at λ_p (2 rollouts a step)
            Ep = run.evaluate(lam, it)
            k_new = -(run.sharp(Ep, it).Jsharp @ e0)
        nodes.append(s_now)
        ks.append(k_new)
        ds *= float(np.clip(0.9 * factor, 0.5, 2.0))
    E = run.evaluate(lam, it)
    return run.newton(lam, E, it, opt.max_iterations)


_SCHEME_FN = {"euler": _euler, "flow": _flow, "homotopy": _homotopy}


def plan(problem: Problem, options: PlannerOptions | None = None,
         progress: ProgressFn | None = None) -> PlanResult:
    """Plan a motion: find λ with K(λ) = y_d by the continuation method.

    Args:
        problem: the :class:`Problem`.
        options: the :class:`PlannerOptions` (defaults: DCJI, homotopy, tol 1e-9).
        progress: called with each :class:`IterationRecord` as it is made.

    Raises:
        SingularJacobian, Diverged, IterationLimit: see the module docstring; each keeps the
            partial history in ``error.result``.
        SingularInputError, ConstraintRankError: the system is singular along the motion.
    """
    options = (options or PlannerOptions()).validate()
    run = _Runner(problem, options, progress)
    lam, E, iterations = _SCHEME_FN[options.scheme](run)
    seconds = time.perf_counter() - run.t0
    final = run.rollout.evaluate(lam, jacobian=False, metric=False, trajectory=True)
    final_error = float(np.linalg.norm(final.K - problem.goal))
    if not math.isfinite(final_error) or final.trajectory is None:
        raise Diverged(iterations, final_error, "the final rollout is not finite", run.partial())
    traj = final.trajectory
    mets = path_metrics(traj) if "x" in traj.coordinate_names else {}
    return PlanResult(problem, options, lam, final_error, iterations, run.rollout.count - 1,
                      seconds, run.history, traj, mets, run.events)


def with_options(options: PlannerOptions, **changes) -> PlannerOptions:
    """A copy of ``options`` with fields changed (validated)."""
    return replace(options, **changes).validate()


__all__ += ["PlanningError", "with_options"]
