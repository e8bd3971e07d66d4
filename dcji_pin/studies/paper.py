"""Section 5 of Ratajczak & Tchoń (2017): the trident snake experiment, Tables 1 and 2.

Four cells — inputs "body" (eq. 43) or "joint" (eq. 44) × inverse "MP" or "DC" — each a plan
from q0 = 0 to y_d = (0.5, 0.5, π) over T = 2 with the trigonometric basis of a constant and
2 harmonics per input (s = 15), all through the generic URDF path (the closed forms of
:mod:`dcji_pin.studies.reference` are only test references).

Choices the paper leaves open, and what this runner does (see the docs' "Reproducing the
paper"):

* λ0 = 0; the plan is the limit of the continuous flow (default scheme "homotopy"; the
  paper's Euler scheme with γΔθ = 0.1 lands within ~0.5 % of it and is reported as a variant).
* The basis: Table 1's MP column is reproduced with the *raw* trigonometric functions
  (1, sin ωt, cos ωt, ...), not the orthonormal ones the text mentions; the DCJI does not
  depend on the normalisation. Both are run; the raw basis is the default for the cells.
* M(q): the physical one (CRBA) is the default; the printed closed form (with its errata) is
  run as a variant of the DC cells.
* "area": the sum of the absolute lobe areas between the path and the start–goal segment
  (the region's area); the signed area is reported too.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..motion.rollout import DEFAULT_STEPS
from ..planning.planner import PlannerOptions, PlanResult, Problem, plan
from ..results.io import atomic_directory
from ..robot.system import System, load

__all__ = ["PAPER_TABLES", "PaperCase", "PaperReport", "run_paper"]

PAPER_TABLES = {
    ("body", "MP"): {"length": 0.872867, "area": 0.105765},
    ("body", "DC"): {"length": 0.778952, "area": 0.0467873},
    ("joint", "MP"): {"length": 1.01162, "area": 0.148061},
    ("joint", "DC"): {"length": 0.766437, "area": 0.0450832},
}
"""The paper's Table 1 (body velocities) and Table 2 (joint velocities)."""

MODELS = {"body": "trident_snake_body", "joint": "trident_snake_joint"}
GOAL = (0.5, 0.5, math.pi)
PAPER_CSV_COLUMNS = ["x", "y", "theta", "phi1", "phi2", "phi3"]


@dataclass
class PaperCase:
    """One planned cell (or variant) of the experiment.

    Attributes:
        inputs: "body" | "joint".
        inverse: "MP" | "DC".
        variant: "" for a table cell, else what differs ("orthonormal basis", "printed M",
            "euler γΔθ=0.1").
        result: the plan.
    """

    inputs: str
    inverse: str
    variant: str
    result: PlanResult
    normalized: bool
    inertia: str
    scheme: str

    @property
    def name(self) -> str:
        """A file-friendly name, e.g. body_DC or body_DC_printed-M."""
        tail = f"_{self.variant.replace(' ', '-').replace('=', '')}" if self.variant else ""
        return f"{self.inputs}_{self.inverse}{tail}".replace("γΔθ", "gdt")

    @property
    def length(self) -> float:
        """Curve length of the XY path [m]."""
        return self.result.metrics["length"]

    @property
    def area(self) -> float:
        """Area between path and segment (sum of |lobes|) [m²]."""
        return self.result.metrics["area_lobes"]

    def record(self) -> dict:
        """The results.json entry."""
        paper = PAPER_TABLES[(self.inputs, self.inverse)]
        r = self.result
        return {
            "name": self.name, "model": MODELS[self.inputs], "inputs": self.inputs,
            "inverse": self.inverse, "variant": self.variant, "scheme": self.scheme,
            "basis_normalized": self.normalized, "inertia": self.inertia,
            "length": self.length, "area": self.area,
            "area_signed": r.metrics["area_signed"],
            "paper_length": paper["length"], "paper_area": paper["area"],
            "length_rel_diff": self.length / paper["length"] - 1.0,
            "area_rel_diff": self.area / paper["area"] - 1.0,
            "final_error": r.final_error, "continuous_error": r.continuous_error,
            "steps": r.steps, "certification": r.certificate.to_dict(),
            "conditioning": dict(r.conditioning),
            "iterations": r.iterations, "rollouts": r.rollouts,
            "seconds": r.seconds, "trajectory": f"{self.name}.csv", "lam": r.lam.tolist(),
        }


@dataclass
class PaperReport:
    """All cells and variants of a run."""

    cases: list[PaperCase]
    variants: list[PaperCase] = field(default_factory=list)
    steps: int = DEFAULT_STEPS
    seconds: float = 0.0

    def cell(self, inputs: str, inverse: str) -> PaperCase:
        """The table cell (inputs, inverse)."""
        return next(c for c in self.cases if c.inputs == inputs and c.inverse == inverse)

    def checks(self) -> dict[str, bool]:
        """The fidelity targets, each True/False."""
        out = {}
        for inputs in ("body", "joint"):
            mp, dc = self.cell(inputs, "MP"), self.cell(inputs, "DC")
            out[f"{inputs}: DC shorter than MP"] = dc.length < mp.length
            out[f"{inputs}: MP/DC area ratio >= 2"] = mp.area / dc.area >= 2.0
        for c in self.cases:
            p = PAPER_TABLES[(c.inputs, c.inverse)]
            out[f"{c.inputs} {c.inverse}: length within 1 %"] = abs(c.length / p["length"] - 1) <= 0.01
            out[f"{c.inputs} {c.inverse}: area within 15 %"] = abs(c.area / p["area"] - 1) <= 0.15
            out[f"{c.inputs} {c.inverse}: ‖e‖ < 1e-6"] = c.result.final_error < 1e-6
            out[f"{c.inputs} {c.inverse}: continuous ‖e‖ <= 1e-6"] = (
                c.result.continuous_error <= 1e-6)
        return out

    def table(self) -> str:
        """The comparison with the paper's Tables 1 and 2, as text."""
        lines = []
        titles = {"body": "Table 1 - position and orientation control (inputs: body velocities, eq. 43)",
                  "joint": "Table 2 - joint angle control (inputs: joint velocities, eq. 44)"}
        for inputs in ("body", "joint"):
            lines.append(titles[inputs])
            lines.append(f"  {'':22s}{'paper':>11s}{'dcji-pin':>12s}{'rel. diff':>11s}"
                         f"{'iters':>7s}{'rollouts':>10s}{'‖e‖':>10s}{'‖e‖ cont.':>11s}"
                         f"{'steps':>7s}{'time [s]':>10s}")
            for inverse in ("MP", "DC"):
                c = self.cell(inputs, inverse)
                p = PAPER_TABLES[(inputs, inverse)]
                r = c.result
                for key, label in (("length", "curve length"), ("area", "area")):
                    ours = getattr(c, key)
                    extra = (f"{r.iterations:7d}{r.rollouts:10d}{r.final_error:10.1e}"
                             f"{r.continuous_error:11.1e}{r.steps:7d}"
                             f"{r.seconds:10.2f}") if key == "length" else ""
                    lines.append(f"  J#{inverse} {label:17s}{p[key]:11.6f}{ours:12.6f}"
                                 f"{ours / p[key] - 1:+11.2%}{extra}")
            mp, dc = self.cell(inputs, "MP"), self.cell(inputs, "DC")
            lines.append(f"  MP/DC area ratio: paper {PAPER_TABLES[(inputs, 'MP')]['area'] / PAPER_TABLES[(inputs, 'DC')]['area']:.2f}, "
                         f"dcji-pin {mp.area / dc.area:.2f}")
            lines.append("")
        if self.variants:
            lines.append("Variants (same problem, one choice changed)")
            lines.append(f"  {'case':36s}{'length':>10s}{'paper':>10s}{'diff':>9s}"
                         f"{'area':>10s}{'paper':>10s}{'diff':>9s}{'rollouts':>10s}")
            for c in self.variants:
                p = PAPER_TABLES[(c.inputs, c.inverse)]
                lines.append(f"  {c.inputs + ' ' + c.inverse + ', ' + c.variant:36s}"
                             f"{c.length:10.6f}{p['length']:10.6f}{c.length / p['length'] - 1:+9.2%}"
                             f"{c.area:10.6f}{p['area']:10.6f}{c.area / p['area'] - 1:+9.2%}"
                             f"{c.result.rollouts:10d}")
            lines.append("")
        checks = self.checks()
        lines.append(f"Fidelity targets: {sum(checks.values())}/{len(checks)} met"
                     + ("" if all(checks.values()) else "; not met: "
                        + ", ".join(k for k, v in checks.items() if not v)))
        lines.append(f"Planning time, four cells: {sum(c.result.seconds for c in self.cases):.2f} s "
                     f"(RK4, {self.steps} steps per rollout); whole run {self.seconds:.1f} s")
        return "\n".join(lines)

    def to_json(self) -> dict:
        """The results.json content."""
        return {"paper": "Ratajczak & Tchoń, Archives of Control Sciences 27(4), 2017, sec. 5",
                "problem": {"q0": [0.0] * 6, "goal": list(GOAL), "T": 2.0, "s": 15,
                            "basis": "trig, constant + 2 harmonics per input"},
                "steps": self.steps, "cases": [c.record() for c in self.cases],
                "variants": [c.record() for c in self.variants],
                "checks": self.checks()}

    def write(self, out_dir: str | Path, figures: bool = True) -> Path:
        """Write results.json, one CSV per case, Figures 2 and 3 (PNG + SVG), table.txt."""
        out_dir = Path(out_dir)
        with atomic_directory(out_dir) as tmp:
            for c in [*self.cases, *self.variants]:
                c.result.trajectory.to_csv(tmp / f"{c.name}.csv", PAPER_CSV_COLUMNS)
            (tmp / "results.json").write_text(json.dumps(self.to_json(), indent=2) + "\n")
            (tmp / "table.txt").write_text(self.table() + "\n")
            if figures:
                self._figures(tmp)
        return out_dir

    def _figures(self, folder: Path) -> None:
        from ..display.plots import plot_error, plot_xy, save_figure

        for number, inputs in ((2, "body"), (3, "joint")):
            mp, dc = self.cell(inputs, "MP"), self.cell(inputs, "DC")
            robot = dc.result.problem.system.robot
            fig = plot_xy({"J#MP (Moore-Penrose)": mp.result.trajectory,
                           "J#DC (dynamically consistent)": dc.result.trajectory},
                          robot, instants=5, goal=GOAL)
            fig.axes[0].set_title(f"Figure {number}: plan of motion - "
                                  + ("position and orientation control" if inputs == "body"
                                     else "joint angle control"))
            save_figure(fig, folder / f"figure{number}")
        fig = plot_error({f"{c.inputs} {c.inverse}": c.result.errors for c in self.cases})
        save_figure(fig, folder / "errors")


def _printed_inertia(system: System) -> Callable[[np.ndarray], np.ndarray]:
    from .reference.trident_snake import M_printed, paper_q_from_model

    robot = system.robot
    return lambda q: M_printed(paper_q_from_model(robot, q))


def run_paper(steps: int = DEFAULT_STEPS, scheme: str = "homotopy", variants: bool = True,
              euler: bool = False, tol: float = 1e-9,
              progress: Callable[[str], None] | None = None) -> PaperReport:
    """Run the four cells (and, if asked, the variants) of section 5.

    Args:
        steps: RK4 steps per rollout.
        scheme: the planner scheme of the cells.
        variants: also run MP with the orthonormal basis and DC with the printed M(q).
        euler: also run the paper's Euler scheme (γΔθ = 0.1) for every cell (≈ 200
            rollouts each).
        tol: the planners' tolerance on ‖e‖.
        progress: called with a line of text before each plan.
    """
    t0 = time.perf_counter()
    systems = {k: load(v) for k, v in MODELS.items()}
    options = PlannerOptions(scheme=scheme, tol=tol, steps=steps)
    cases: list[PaperCase] = []
    extra: list[PaperCase] = []

    def run(inputs, inverse, normalized, inertia, opts, variant):
        system = systems[inputs]
        if inertia == "printed":
            system = system.with_inertia(_printed_inertia(system))
        if progress is not None:
            progress(f"planning {inputs} {inverse}" + (f" ({variant})" if variant else ""))
        problem = Problem.from_system(system, goal=GOAL, T=2.0, harmonics=2,
                                      family="trig", normalized=normalized,
                                      c0=np.zeros(system.nv), lam0="zero")
        result = plan(problem, PlannerOptions(**{**opts.__dict__, "inverse": inverse.lower()}))
        return PaperCase(inputs, inverse, variant, result, normalized, inertia, opts.scheme)

    for inputs in ("body", "joint"):
        for inverse in ("MP", "DC"):
            cases.append(run(inputs, inverse, False, "physical", options, ""))
    if variants:
        for inputs in ("body", "joint"):
            extra.append(run(inputs, "MP", True, "physical", options, "orthonormal basis"))
            extra.append(run(inputs, "DC", False, "printed", options, "printed M"))
    if euler:
        eopts = PlannerOptions(scheme="euler", gamma_dtheta=0.1, tol=min(tol, 1e-7), steps=steps)
        for inputs in ("body", "joint"):
            for inverse in ("MP", "DC"):
                extra.append(run(inputs, inverse, False, "physical", eopts, "euler γΔθ=0.1"))
    return PaperReport(cases, extra, steps, time.perf_counter() - t0)
