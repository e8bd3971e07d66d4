"""Print the errata table of the trident snake's inertia matrix M(q), as markdown.

For every entry m_ij of the upper triangle: the form printed in section 5 of Ratajczak &
Tchoń (2017), its largest deviation from CRBA on ``urdf/trident_snake.urdf`` over random
configurations, and the corrected closed form with its own deviation (it should be at
rounding level). The claims of :data:`dcji_pin.studies.reference.trident_snake.INERTIA_ENTRIES`
are checked against the measurement: the exit code is 1 if one of them is contradicted.

Usage::

    python scripts/errata_table.py [--samples N] [--seed S]
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from dcji_pin.model_file import data_dir
from dcji_pin.robot.model import load_robot
from dcji_pin.studies.reference import trident_snake as ts

AGREE_TOL = 1e-12
"""An entry agrees with CRBA when its largest absolute deviation is below this."""


def sample_configurations(rng: np.random.Generator, n: int) -> np.ndarray:
    """n random paper configurations (x, y, θ, φ1, φ2, φ3), (n, 6); θ spans ±3π."""
    q = np.empty((n, 6))
    q[:, :2] = rng.uniform(-2.0, 2.0, (n, 2))
    q[:, 2] = rng.uniform(-3.0 * math.pi, 3.0 * math.pi, n)
    q[:, 3:] = rng.uniform(-math.pi, math.pi, (n, 3))
    return q


def deviations(qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest |M_printed − M_CRBA| and |M_corrected − M_CRBA| per entry, each (6, 6)."""
    robot = load_robot(data_dir("urdf") / "trident_snake.urdf")
    dev_printed = np.zeros((6, 6))
    dev_corrected = np.zeros((6, 6))
    for q in qs:
        M = ts.paper_M_from_robot(robot, q)
        dev_printed = np.maximum(dev_printed, np.abs(ts.M_printed(q) - M))
        dev_corrected = np.maximum(dev_corrected, np.abs(ts.M_corrected(q) - M))
    return dev_printed, dev_corrected


def _unit(i: int, j: int) -> str:
    translational = (i <= 2) + (j <= 2)
    return {2: "kg", 1: "kg·m", 0: "kg·m²"}[translational]


def _dev(x: float) -> str:
    return "0" if x == 0.0 else f"{x:.1e}"


def table(dev_printed: np.ndarray, dev_corrected: np.ndarray) -> tuple[str, list[str]]:
    """The markdown table and the list of contradicted claims (empty when all hold)."""
    lines = [
        "| entry | printed (short) | printed vs CRBA, max abs dev. | agrees | "
        "corrected | corrected vs CRBA |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    contradicted: list[str] = []
    notes: list[str] = []
    for e in ts.INERTIA_ENTRIES:
        dp = float(dev_printed[e.i - 1, e.j - 1])
        dc = float(dev_corrected[e.i - 1, e.j - 1])
        agrees = dp < AGREE_TOL
        if agrees != e.printed_agrees:
            contradicted.append(f"{e.name}: claimed {'agrees' if e.printed_agrees else 'wrong'}, "
                                f"measured deviation {dp:.3e}")
        if dc >= AGREE_TOL:
            contradicted.append(f"{e.name}: corrected form deviates by {dc:.3e}")
        mark = ""
        if e.note:
            notes.append(f"{len(notes) + 1}. {e.name}: {e.note}.")
            mark = f" [{len(notes)}]"
        unit = _unit(e.i, e.j)
        corrected = "as printed" if e.corrected == e.printed else e.corrected
        lines.append(f"| {e.name}{mark} | {e.printed} | {_dev(dp)} {unit} | "
                     f"{'yes' if agrees else '**no**'} | {corrected} | {_dev(dc)} {unit} |")
    text = "\n".join(lines)
    if notes:
        text += "\n\nNotes:\n\n" + "\n".join(notes)
    return text, contradicted


def main(argv: list[str] | None = None) -> int:
    """Print the table; 1 if a claim of INERTIA_ENTRIES is contradicted, else 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200, help="random configurations")
    parser.add_argument("--seed", type=int, default=2017, help="seed of the generator")
    args = parser.parse_args(argv)
    if args.samples < 1:
        parser.error("--samples must be >= 1")
    qs = sample_configurations(np.random.default_rng(args.seed), args.samples)
    text, contradicted = table(*deviations(qs))
    print(f"Over {args.samples} random configurations (seed {args.seed}; θ in ±3π, φi in ±π); "
          f"γi = θ + αi + φi, βi = θ + αi, Σ over i = 1..3; agreement: max abs dev. < "
          f"{AGREE_TOL:.0e}.\n")
    print(text)
    for c in contradicted:
        print(f"errata_table: claim contradicted: {c}", file=sys.stderr)
    return 1 if contradicted else 0


if __name__ == "__main__":
    sys.exit(main())
