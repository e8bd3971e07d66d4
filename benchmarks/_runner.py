"""What the studies of ``benchmarks/`` share: the machine, timing, problems, goals, tables.

A study is a module ``benchmarks/bench_<name>.py`` with ``run(quick: bool) -> Study``; a
:class:`Study` holds its title, its blocks (paragraphs and :class:`Table` s, in page order)
and its records (JSON-ready). ``python -m benchmarks`` runs them all and writes one page
(:func:`page`); each study also runs alone (:func:`main_for`).

Timing: ``time.perf_counter``; a compared pair is timed side by side (:func:`interleaved`,
best of its repetitions), since the machine may be shared; the load average at the start
and the end of a run is recorded with the machine (:func:`machine`).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import timeit
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import scipy

import dcji_pin
from dcji_pin.errors import DcjiError
from dcji_pin.planning.planner import PlannerOptions, PlanResult, Problem, plan
from dcji_pin.robot.system import System, load
from dcji_pin.studies.paper import GOAL, MODELS

ROOT = Path(__file__).resolve().parents[1]
CELLS = (("body", "MP"), ("body", "DC"), ("joint", "MP"), ("joint", "DC"))
"""The four cells of the paper's section 5: inputs (body | joint) × inverse (MP | DC)."""
GOAL_SEED = 20261216
"""The seed of the random goals (one generator per model, the same goals for DC and MP)."""
BASE_BOX = (0.6, 0.6, math.pi)
"""Random base-pose goals: |x| ≤ 0.6 m, |y| ≤ 0.6 m, |θ| ≤ π rad."""
TOOL_BOX = 0.3
"""Random tool-position goals: within ±0.3 m per axis of the tool's start."""


# ----------------------------------------------------------------------------- tables
@dataclass
class Table:
    """A table: a header and rows of already formatted cells."""

    header: list[str]
    rows: list[list[str]]

    def markdown(self) -> str:
        """The table in Markdown (a "|" inside a cell escaped)."""
        def line(cells) -> str:
            return "| " + " | ".join(str(x).replace("|", "\\|") for x in cells) + " |"
        out = [line(self.header), "|" + "|".join(" --- " for _ in self.header) + "|"]
        out += [line(row) for row in self.rows]
        return "\n".join(out)

    def text(self) -> str:
        """The table as aligned plain text."""
        cols = [self.header, *[[str(x) for x in r] for r in self.rows]]
        width = [max(len(r[i]) for r in cols) for i in range(len(self.header))]
        lines = ["  ".join(c.ljust(w) for c, w in zip(r, width, strict=True)).rstrip()
                 for r in cols]
        lines.insert(1, "  ".join("-" * w for w in width))
        return "\n".join(lines)


@dataclass
class Study:
    """One study's output: a title, paragraphs and tables in page order, the records.

    A block that is a ``str`` is a paragraph (Markdown); a line starting with "### " is a
    sub-heading.
    """

    name: str
    title: str
    blocks: list[str | Table] = field(default_factory=list)
    records: dict = field(default_factory=dict)
    seconds: float = 0.0
    targets: list[dict] = field(default_factory=list)

    def add(self, *blocks: str | Table) -> None:
        """Append paragraphs and tables."""
        self.blocks.extend(blocks)

    def target(self, target: str, met: bool, result: str) -> str:
        """Record a target and return its verdict line: "Target: <target>: met (<result>)."."""
        self.targets.append({"target": target, "met": bool(met), "result": result})
        return f"Target: {target}: {verdict(met)} ({result})."

    def markdown(self) -> str:
        """The study as a Markdown section (## title)."""
        parts = [f"## {self.title}"]
        parts += [b.markdown() if isinstance(b, Table) else b for b in self.blocks]
        parts.append(f"*This study took {self.seconds:.0f} s.*")
        return "\n\n".join(parts)

    def text(self) -> str:
        """The study as plain text."""
        parts = [self.title, "=" * len(self.title)]
        parts += [b.text() if isinstance(b, Table) else b for b in self.blocks]
        return "\n\n".join(parts)


def verdict(met: bool) -> str:
    """The word a verdict line uses."""
    return "met" if met else "**not met**"


def e(x: float) -> str:
    """A number in ``%.1e`` (errors, relative differences), "—" when not finite."""
    return f"{x:.1e}" if math.isfinite(x) else "—"


def num(x: float, fmt: str = ".2f") -> str:
    """A number in ``fmt``, "—" when not finite (a median of no values)."""
    return format(x, fmt) if math.isfinite(x) else "—"


def signed(x: float) -> str:
    """A relative difference, signed."""
    return f"{x:+.1e}" if math.isfinite(x) else "—"


# ----------------------------------------------------------------------------- machine
def _git_commit() -> str:
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    return ""


def machine() -> dict:
    """Processor, cores, versions, date, load: what the timings were measured on."""
    cpu = platform.processor() or ""
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "pinocchio": pin.__version__,
            "dcji_pin": dcji_pin.__version__, "commit": _git_commit(),
            "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
            "loadavg_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else []}


def machine_line(m: dict) -> str:
    """The machine as one Markdown paragraph."""
    load = lambda key: ", ".join(f"{x:.2f}" for x in m.get(key) or [])  # noqa: E731
    return (f"Measured on {m['date']}: **{m['cpu']}** (`lscpu` model name), **{m['cores']} "
            f"cores**, {m['platform']}; Python {m['python']}, numpy {m['numpy']}, scipy "
            f"{m['scipy']}, pinocchio {m['pinocchio']}, dcji-pin {m['dcji_pin']} (commit "
            f"{m['commit'] or '?'} with the work tree of that moment). The machine is shared: "
            f"load average {load('loadavg_start')} at the start, {load('loadavg_end')} at the "
            f"end. Absolute times move with the load; ratios of times measured side by side "
            f"in the same run do much less.")


# ----------------------------------------------------------------------------- timing
def best_of(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    """(min seconds, last value) of ``repeats`` calls of fn()."""
    best, value = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t0)
    return best, value


def interleaved(fns: Sequence[Callable[[], object]], repeats: int) -> list[float]:
    """Min seconds of each function, called in turn ``repeats`` times (side by side)."""
    best = [math.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


def per_call(fn: Callable[[], object], number: int, repeats: int = 5) -> float:
    """Seconds per call of fn(): min over ``repeats`` of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeats)) / number


def median(xs: Sequence[float]) -> float:
    """The median, nan for no values."""
    return float(statistics.median(xs)) if len(xs) else float("nan")


# ----------------------------------------------------------------------------- problems
_SYSTEMS: dict[str, System] = {}


def system(name: str) -> System:
    """A bundled model, loaded once per process."""
    if name not in _SYSTEMS:
        _SYSTEMS[name] = load(name)
    return _SYSTEMS[name]


def paper_problem(inputs: str, harmonics: int = 2) -> Problem:
    """The paper's problem for ``inputs`` ("body" | "joint"), as ``dcji-pin paper`` builds it:
    raw trig basis with ``harmonics`` harmonics (s = 15 for 2), c0 = 0, λ0 = 0, y_d =
    (0.5, 0.5, π), T = 2 s."""
    s = system(MODELS[inputs])
    return Problem.from_system(s, goal=GOAL, T=2.0, harmonics=harmonics, family="trig",
                               normalized=False, c0=np.zeros(s.nv), lam0="zero")


def seeded_lam(s: int, seed: int = 2017, scale: float = 0.3) -> np.ndarray:
    """A reproducible λ (s,)."""
    return scale * np.random.default_rng(seed).standard_normal(s)


def random_goals(name: str, n: int, seed: int = GOAL_SEED) -> list[np.ndarray]:
    """The first ``n`` seeded random goals of a bundled model (the same for any n ≥ them).

    A base-pose output samples |x|, |y| ≤ 0.6 m, |θ| ≤ π (:data:`BASE_BOX`); a frame
    position samples the tool's start ± 0.3 m per axis (:data:`TOOL_BOX`).
    """
    s = system(name)
    rng = np.random.default_rng([seed, sum(name.encode())])
    if s.output_map.spec.type == "base_pose":
        hi = np.array(BASE_BOX)
        return [rng.uniform(-hi, hi) for _ in range(n)]
    start = s.output(s.q0())
    return [start + rng.uniform(-TOOL_BOX, TOOL_BOX, s.r) for _ in range(n)]


@dataclass
class GoalRun:
    """One plan of a random goal (success or a typed failure).

    Attributes:
        model, inverse, index, goal: what was planned (goal in output units).
        success: the plan returned and certified (continuous error ≤ tol_continuous).
        failure: the exception's class name ("" on success); message its text (shortened).
        seconds: wall time of :func:`plan` (success or failure).
        rollouts, steps, continuous_error, length: of the result (nan/0 on failure).
        first_grid_seconds, first_grid_rollouts: the part of the plan on the first RK4 grid.
        refined: the final grid is finer than the first.
    """

    model: str
    inverse: str
    index: int
    goal: list[float]
    success: bool
    failure: str = ""
    message: str = ""
    seconds: float = float("nan")
    rollouts: int = 0
    steps: int = 0
    continuous_error: float = float("nan")
    length: float = float("nan")
    first_grid_seconds: float = float("nan")
    first_grid_rollouts: int = 0
    refined: bool = False


def run_goal(name: str, inverse: str, index: int, goal: np.ndarray,
             options: PlannerOptions) -> tuple[GoalRun, PlanResult | None]:
    """Plan one goal; a :class:`~dcji_pin.errors.DcjiError` is recorded, not raised."""
    problem = Problem.from_system(system(name), goal=goal)
    t0 = time.perf_counter()
    try:
        res = plan(problem, options)
    except DcjiError as exc:
        return GoalRun(name, inverse, index, [float(x) for x in goal], False,
                       type(exc).__name__, str(exc)[:160], time.perf_counter() - t0), None
    seconds = time.perf_counter() - t0
    first = [h for h in res.history if h.steps == options.steps]
    return GoalRun(name, inverse, index, [float(x) for x in goal], res.success,
                   "" if res.success else "NotCertified", "", seconds, res.rollouts,
                   res.steps, res.continuous_error, res.metrics.get("length", float("nan")),
                   first[-1].time if first else float("nan"),
                   first[-1].rollouts if first else 0, res.steps > options.steps), res


_GOAL_RUNS: dict[tuple, list[GoalRun]] = {}


def goal_runs(name: str, inverse: str, n: int,
              options: PlannerOptions | None = None) -> list[GoalRun]:
    """The plans of the first ``n`` random goals of ``name`` with ``inverse`` (default
    options otherwise), computed once per process (the studies share them)."""
    options = options or PlannerOptions(inverse=inverse)
    key = (name, inverse, n, repr(options))
    if key not in _GOAL_RUNS:
        _GOAL_RUNS[key] = [run_goal(name, inverse, i, g, options)[0]
                           for i, g in enumerate(random_goals(name, n))]
    return _GOAL_RUNS[key]


_PAPER: dict[int, list] = {}


def paper_runs(repeats: int) -> list:
    """``repeats`` runs of ``dcji-pin paper``'s four cells (:func:`dcji_pin.studies.paper.run_paper`,
    no variants): a list of :class:`~dcji_pin.studies.paper.PaperReport`, computed once per process."""
    if repeats not in _PAPER:
        from dcji_pin.studies.paper import run_paper

        _PAPER[repeats] = [run_paper(variants=False) for _ in range(repeats)]
    return _PAPER[repeats]


# ----------------------------------------------------------------------------- output
def progress(text: str) -> None:
    """A progress line on stderr."""
    print(f"benchmarks: {text}", file=sys.stderr, flush=True)


def timed(study_fn: Callable[[bool], Study], quick: bool) -> Study:
    """Run a study and record its seconds."""
    t0 = time.perf_counter()
    progress(f"{study_fn.__module__} ...")
    study = study_fn(quick)
    study.seconds = time.perf_counter() - t0
    progress(f"{study.name} done in {study.seconds:.1f} s")
    return study


def page(studies: Sequence[Study], m: dict, command: str, quick: bool,
         seconds: float) -> str:
    """The whole performance page (Markdown)."""
    took = f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"
    head = ["# Performance",
            f"This page is generated by the benchmark: `{command}` wrote it in {took}. Do "
            f"not edit it by hand; run the command again."
            + (" **Quick run: tiny sizes, the numbers are a smoke test.**" if quick else ""),
            machine_line(m),
            "Each study is a file of `benchmarks/` and runs alone too "
            "(`python -m benchmarks.bench_certified --markdown out.md`); `--quick` runs "
            "every study on tiny sizes, `--json` keeps every record. The targets, each "
            "measured in its study below:",
            Table(["study", "target", "verdict", "measured"],
                  [[s.title.split(":")[0], t["target"], verdict(t["met"]), t["result"]]
                   for s in studies for t in s.targets]).markdown()]
    return "\n\n".join(head + [s.markdown() for s in studies]) + "\n"


def records(studies: Sequence[Study], m: dict, quick: bool) -> dict:
    """Every study's records, JSON-ready (non-finite floats as null)."""
    def clean(x):
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, GoalRun):
            return clean(asdict(x))
        if isinstance(x, (np.floating, float)):
            return float(x) if math.isfinite(x) else None
        if isinstance(x, np.integer):
            return int(x)
        if isinstance(x, np.bool_):
            return bool(x)
        if isinstance(x, np.ndarray):
            return clean(x.tolist())
        return x
    return clean({"machine": m, "quick": quick,
                  "studies": {s.name: {"title": s.title, "seconds": s.seconds,
                                       "targets": s.targets, **s.records}
                              for s in studies}})


def main(study_fns: Sequence[Callable[[bool], Study]], argv: Sequence[str] | None,
         prog: str) -> int:
    """Run studies; print them as text, write ``--markdown`` (the page) and ``--json``."""
    parser = argparse.ArgumentParser(prog=prog, description="dcji-pin benchmarks")
    parser.add_argument("--quick", action="store_true",
                        help="every study on tiny sizes (a smoke test, well under a minute)")
    parser.add_argument("--markdown", type=Path, help="write the performance page here")
    parser.add_argument("--json", type=Path, help="write every record here")
    args = parser.parse_args(argv)
    command = " ".join(["python -m", prog, *(sys.argv[1:] if argv is None else argv)])
    t0 = time.perf_counter()
    m = machine()
    studies = [timed(fn, args.quick) for fn in study_fns]
    m["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else []
    seconds = time.perf_counter() - t0
    for s in studies:
        print(s.text() + "\n")
    if args.markdown:
        args.markdown.write_text(page(studies, m, command, args.quick, seconds))
    if args.json:
        args.json.write_text(json.dumps(records(studies, m, args.quick), indent=1) + "\n")
    return 0


def main_for(study_fn: Callable[[bool], Study], module: str) -> None:
    """``python -m benchmarks.<module>``: this study alone."""
    sys.exit(main([study_fn], None, f"benchmarks.{module}"))
