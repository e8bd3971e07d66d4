"""``dcji-pin paper``: reproduce section 5 of the paper (Tables 1 and 2, Figures 2 and 3)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``paper`` subcommand."""
    from ..motion.rollout import DEFAULT_STEPS

    p = sub.add_parser(
        "paper", help="reproduce the trident snake experiment of the paper (Tables 1 and 2)",
        description="Plan the four cells of section 5 (body/joint inputs x MP/DC inverse) "
                    "through the generic URDF path, print them beside the paper's Tables 1 "
                    "and 2, and write results.json, one CSV per case and Figures 2 and 3.")
    p.add_argument("--out", type=Path, default=Path("paper-results"),
                   help="output folder (default: paper-results)")
    p.add_argument("--steps", type=int, default=DEFAULT_STEPS,
                   help=f"RK4 steps per rollout (default {DEFAULT_STEPS})")
    p.add_argument("--scheme", choices=("homotopy", "flow", "euler"), default="homotopy",
                   help="planner scheme of the table cells (default homotopy: the flow's limit)")
    p.add_argument("--no-variants", action="store_true",
                   help="skip the variants (orthonormal basis for MP, printed M(q) for DC)")
    p.add_argument("--euler", action="store_true",
                   help="also run the paper's Euler scheme, gamma*dtheta = 0.1 (slower)")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    p.add_argument("--quiet", action="store_true", help="print the table only")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ..errors import ProblemError
    from ..studies.paper import run_paper

    if args.steps < 1:
        raise ProblemError("steps", args.steps, "must be an integer >= 1")

    def progress(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    report = run_paper(steps=args.steps, scheme=args.scheme, variants=not args.no_variants,
                       euler=args.euler, progress=progress)
    out = report.write(args.out, figures=not args.no_figures)
    print(report.table())
    print(f"\nwrote {out}/results.json, CSV trajectories"
          + ("" if args.no_figures else ", figure2.png, figure3.png") + ", table.txt")
    return 0 if all(report.checks().values()) else 1
