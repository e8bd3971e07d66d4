"""Minimum energy on the paper's problem (issue #13): null-space SQP against IPOPT.

The problem: the paper's four-cell setting (:mod:`dcji_pin.paper`): trident snake, body (eq. 43)
or joint (eq. 44) inputs, physical M (CRBA), raw trig basis with 2 harmonics (s = 15),
q0 = 0, y_d = (0.5, 0.5, π), T = 2 s, 100 RK4 steps; minimise E = ∫ uᵀ F(q) u dt (Simpson on
the RK4 nodes) subject to K(λ) = y_d.

* ours: ``plan`` (DCJI, homotopy, certified), then :func:`dcji_pin.optimize.minimize` with
  :class:`~dcji_pin.functional.Energy`, each method of :data:`dcji_pin.optimize.METHODS`; the
  time is the plan's plus the optimisation's plus one accurate integration of the result
  (the end point on the continuous system, :func:`dcji_pin.continuous.integrate`);
* IPOPT (CasADi), from λ = 0, two ways:
  - "symbolic": the trident snake transcribed by hand in CasADi (the closed forms G43, G44 and
    M_corrected of :mod:`dcji_pin.reference.trident_snake`, the same basis values, the same
    RK4 steps and Simpson weights: single shooting in λ), exact Hessian by automatic
    differentiation, or L-BFGS. This is IPOPT at its best: compiled expression graphs and
    second derivatives, what the issue calls a transcription written by hand per robot;
  - "callback": IPOPT given *our* K, J, E and ∇E (one rollout of :mod:`dcji_pin.functional`
    per point, cached) through ``casadi.Callback``, L-BFGS: the same information and the same
    cost per evaluation as our method, for any model file.
  The transcription is checked against our rollout at a seeded λ (K and E to ~1e-15), so both
  solve the same discrete problem. IPOPT runs with tol = constr_viol_tol = 1e-10.
* IPOPT warm-started at the DCJI plan (symbolic, exact Hessian): the reference optimum when
  IPOPT from λ = 0 does not converge.

Times: the least of 3 runs (1 for the slow rows and with ``--quick``); IPOPT's is its solve
alone, its set-up (building the expression graph and ``nlpsol``) in a column of its own, so
that the comparison is the one least favourable to us.

    python -m benchmarks.bench_energy [--quick] [--page docs/optimization.md] [--json out.json]

``--page`` rewrites the block between the markers ``<!-- bench_energy:begin -->`` and
``<!-- bench_energy:end -->`` of that page. Without casadi (``pip install "dcji-pin[bench]"``)
only our rows are measured.
"""

from __future__ import annotations

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_energy.py
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks._runner import Study, Table, e, machine, machine_line, paper_problem, records
from benchmarks._runner import timed as timed_study
from dcji_pin.continuous import integrate
from dcji_pin.errors import DcjiError
from dcji_pin.functional import Energy, evaluate
from dcji_pin.optimize import METHODS, OptimizeOptions, minimize
from dcji_pin.planner import PlannerOptions, plan
from dcji_pin.reference.trident_snake import PARAMS
from dcji_pin.rollout import Rollout, _simpson_weights
from dcji_pin.schemes.base import Continuation

try:
    import casadi as ca
except ImportError:  # the optional peer: pip install "dcji-pin[bench]"
    ca = None

STEPS = 100
IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-10,
                 "ipopt.constr_viol_tol": 1e-10, "ipopt.sb": "yes"}
BEGIN, END = "<!-- bench_energy:begin -->", "<!-- bench_energy:end -->"


# ----------------------------------------------------------------------------- CasADi model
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
    the same RK4 steps, basis values and Simpson weights as :class:`~dcji_pin.rollout.Rollout`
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


class _Ours:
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


def _callbacks(ours: _Ours, s: int, r: int):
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


# ----------------------------------------------------------------------------- runs
def _check(problem, lam, steps: int = STEPS):
    """(E, grid ‖e‖, continuous ‖e‖) of λ by our rollout and our accurate integration."""
    if not np.all(np.isfinite(lam)) or np.abs(lam).max() > 1e3:
        return math.nan, math.nan, math.nan
    try:
        r = Rollout(problem.system, problem.basis, problem.c0, steps)
        cv = evaluate(r, lam, [Energy()], gradient=False)
        grid = float(np.linalg.norm(cv.endogenous.K - problem.goal))
        motion = integrate(problem.system, problem.basis, problem.c0, lam)
        cont = float(np.linalg.norm(motion.y_T - problem.goal))
        return float(cv.values[0]), grid, cont
    except DcjiError:
        return math.nan, math.nan, math.nan


def ours(problem, method: str, max_iterations: int = 200, inner_tol: float = 0.0) -> dict:
    """plan → minimize → one accurate integration, timed together."""
    options = PlannerOptions()
    t0 = time.perf_counter()
    result = plan(problem, options)
    t_plan = time.perf_counter() - t0
    ctx = Continuation(problem, options, None)
    ctx.use_grid(result.steps)
    E = ctx.evaluate(result.lam, 0)
    lam, _, report = minimize(ctx, result.lam, E, Energy(),
                              options=OptimizeOptions(method=method,
                                                      max_iterations=max_iterations,
                                                      inner_tol=inner_tol))
    motion = integrate(problem.system, problem.basis, problem.c0, lam)
    seconds = time.perf_counter() - t0
    energy, grid, _ = _check(problem, lam, result.steps)
    label = method + (f", inner_tol {inner_tol:g}" if inner_tol else "")
    return {"solver": f"plan + minimize ({label})", "start": "λ = 0 (plan)", "E": energy,
            "E_plan": report["before"], "grid_error": grid,
            "continuous_error": float(np.linalg.norm(motion.y_T - problem.goal)),
            "seconds": seconds, "seconds_plan": t_plan, "seconds_setup": 0.0,
            "rollouts": result.rollouts + report["rollouts"],
            "iterations": report["iterations"], "status": report["stopped"],
            "lam": lam.tolist()}


def ipopt(problem, inputs: str, how: str, x0, start: str, max_iter: int = 3000) -> dict:
    """IPOPT on the symbolic transcription ("exact" | "limited-memory") or our callbacks."""
    t0 = time.perf_counter()
    extra = {"ipopt.max_iter": max_iter}
    counter = None
    if how == "callback":
        counter = _Ours(Rollout(problem.system, problem.basis, problem.c0, STEPS), problem.goal)
        fg = _callbacks(counter, problem.basis.s, problem.system.r)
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
    seconds = time.perf_counter() - t1
    energy, grid, cont = _check(problem, x)
    label = {"exact": "IPOPT symbolic, exact Hessian", "limited-memory":
             "IPOPT symbolic, L-BFGS", "callback": "IPOPT on our K, J, E, ∇E, L-BFGS"}[how]
    return {"solver": label, "start": start, "E": energy, "grid_error": grid,
            "continuous_error": cont, "seconds": seconds, "seconds_setup": t_setup,
            "rollouts": counter.rollouts if counter else None, "iterations": iters,
            "status": status, "lam": x.tolist()}


def fairness(inputs: str, problem) -> float:
    """max(|ΔK|, |ΔE|/E) of the transcription against our rollout at a seeded λ."""
    x = 0.3 * np.random.default_rng(2017).standard_normal(problem.basis.s)
    K, E = transcription(inputs, problem)[3](x)
    cv = evaluate(Rollout(problem.system, problem.basis, problem.c0, STEPS), x, [Energy()],
                  gradient=False)
    return max(float(np.abs(np.array(K).ravel() - cv.endogenous.K).max()),
               abs(float(E) / cv.values[0] - 1.0))


def best(fn, repeats: int) -> dict:
    """The row of ``fn()`` with the least seconds over ``repeats`` calls."""
    rows = [fn() for _ in range(repeats)]
    return min(rows, key=lambda r: r["seconds"])


def _converged(row: dict, tol: float = 1e-8) -> bool:
    return math.isfinite(row["E"]) and row["grid_error"] <= tol


def run(quick: bool = False) -> Study:
    """The study (``quick``: the body inputs, the default method and IPOPT's best only)."""
    study = Study("energy", "Minimum energy: null-space SQP against IPOPT")
    cells = ("body",) if quick else ("body", "joint")
    repeats = 1 if quick else 3
    all_rows: dict[str, list[dict]] = {}
    for inputs in cells:
        problem = paper_problem(inputs)
        rows = [best(lambda problem=problem: ours(problem, "sqp"), repeats)]
        if not quick:
            rows.append(best(lambda problem=problem: ours(problem, "sqp", inner_tol=1e-6),
                             repeats))
            rows += [ours(problem, m) for m in METHODS if m != "sqp"]
        if ca is not None:
            hows = ("exact",) if quick else ("exact", "limited-memory", "callback")
            for how in hows:
                n = repeats if how != "callback" else 1

                def peer(how=how, problem=problem, inputs=inputs):
                    return ipopt(problem, inputs, how, np.zeros(problem.basis.s), "λ = 0",
                                 max_iter=3000 if how != "callback" else 300)
                rows.append(best(peer, n))
            plan_lam = np.array(rows[0]["lam"]) if quick else None
            if not quick:  # warm start at the DCJI plan: the reference optimum
                plan_lam = plan(problem, PlannerOptions()).lam
                rows.append(ipopt(problem, inputs, "exact", plan_lam, "the DCJI plan"))
            study.records[f"{inputs}_fairness"] = fairness(inputs, problem)
        all_rows[inputs] = rows
    study.records["rows"] = all_rows
    _report(study, all_rows)
    return study


def _report(study: Study, all_rows: dict[str, list[dict]]) -> None:
    if ca is None:
        study.add("casadi is not installed (`pip install \"dcji-pin[bench]\"`): IPOPT not run.")
    for inputs, rows in all_rows.items():
        ipopt_ok = [r for r in rows if r["solver"].startswith("IPOPT") and _converged(r)]
        E_ref = min((r["E"] for r in ipopt_ok), default=math.nan)
        study.add(f"### {inputs} inputs")
        table = Table(["solver", "start", "E", "vs IPOPT's optimum", "‖e‖ grid",
                       "‖e‖ continuous", "rollouts", "iterations", "seconds",
                       "+ setup [s]", "status"], [])
        for r in rows:
            table.rows.append([r["solver"], r["start"], f"{r['E']:.5f}" if math.isfinite(
                r["E"]) else "—", f"{r['E'] / E_ref - 1:+.2%}" if math.isfinite(
                r["E"] / E_ref) else "—", e(r["grid_error"]), e(r["continuous_error"]),
                "—" if r["rollouts"] is None else str(r["rollouts"]), str(r["iterations"]),
                f"{r['seconds']:.3f}", f"{r['seconds_setup']:.3f}" if r["seconds_setup"]
                else "", r["status"]])
        study.add(table)
        if rows[0].get("E_plan") is not None:
            study.add(f"Plain DCJI plan: E = {rows[0]['E_plan']:.5f}; ours (sqp) spends "
                      f"{rows[0]['seconds_plan']:.2f} s of its time in the plan.")
        top = rows[0]
        if math.isfinite(E_ref):
            study.add(study.target(f"{inputs}: E within 1 % of IPOPT's optimum",
                                   top["E"] <= 1.01 * E_ref,
                                   f"{top['E']:.5f} vs {E_ref:.5f}"))
        study.add(study.target(f"{inputs}: end point exact (grid ≤ 1e-9, continuous ≤ 1e-6)",
                               top["grid_error"] <= 1e-9 and top["continuous_error"] <= 1e-6,
                               f"{e(top['grid_error'])}, {e(top['continuous_error'])}"))
        zero = [r for r in rows if r["solver"].startswith("IPOPT") and r["start"] == "λ = 0"]
        for r in zero:
            ok = _converged(r) and math.isfinite(E_ref) and r["E"] <= 1.01 * E_ref
            faster = top["seconds"] < r["seconds"] or not ok
            why = (f"{top['seconds']:.3f} s vs {r['seconds']:.3f} s (its solve alone)" if ok else
                   f"IPOPT did not reach the optimum from λ = 0 ({r['status']})")
            study.add(study.target(f"{inputs}: less time than {r['solver']} from λ = 0",
                                   faster, why))
        key = f"{inputs}_fairness"
        if key in study.records:
            study.add(f"The transcription against our rollout at a seeded λ: max |ΔK|, "
                      f"|ΔE|/E = {study.records[key]:.1e}.")


def write_page(path: Path, study: Study, m: dict, command: str) -> None:
    """Replace the block between the markers of ``path`` by the study's Markdown."""
    text = path.read_text(encoding="utf-8")
    body = "\n\n".join([f"Generated by `{command}`; do not edit by hand.", machine_line(m),
                        *[b.markdown() if isinstance(b, Table) else b for b in study.blocks],
                        f"*This study took {study.seconds:.0f} s.*"])
    pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise SystemExit(f"{path}: no {BEGIN} ... {END} block")
    path.write_text(pattern.sub(lambda _: f"{BEGIN}\n{body}\n{END}", text), encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="benchmarks.bench_energy", description=__doc__.split(
        "\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--page", type=Path, help="rewrite the marked block of this page")
    parser.add_argument("--json", type=Path, help="write every record here")
    args = parser.parse_args(argv)
    command = " ".join(["python -m benchmarks.bench_energy",
                        *(sys.argv[1:] if argv is None else argv)])
    m = machine()
    study = timed_study(run, args.quick)
    import os
    m["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else []
    print(study.text())
    if args.page:
        write_page(args.page, study, m, command)
    if args.json:
        args.json.write_text(json.dumps(records([study], m, args.quick), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
