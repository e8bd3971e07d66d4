"""``dcji-pin sweep SWEEP.toml --out DIR``: run a sweep of plans on a Dask cluster.

The sweep file names the model(s), the goals (a grid or seeded random samples) and the
further axes (T, harmonics, inverse, planner options); see :mod:`dcji_pin.studies.sweep.spec`. The
tasks run on the Dask scheduler at ``--scheduler`` (or ``DASK_SCHEDULER_ADDRESS``), else on
a LocalCluster with one single-threaded worker process per core. A progress bar goes to
stderr (``--quiet``: none); rows stream into DIR as Parquet parts with a ``sweep.json``
manifest; rerunning the same command resumes. At the end the summary is written into DIR
(``summary.md``, ``summary.json``, ``figures/``) and printed. ``dcji-pin sweep --summary
DIR`` writes the summary of a folder again (``--docs PAGE.md``: into a docs page).

Exit codes: 0 every task finished (failed plans are results); 1 some task raised an
unexpected exception (a bug: no row, rerun to retry); 2 bad input (a bad sweep file, an
output folder that holds something else, an unreachable scheduler) — nothing written;
130 Ctrl-C or SIGTERM (the finished tasks are on disk; rerun to resume).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from ..errors import SweepError
from ..results.lock import folder_lock

__all__ = ["register", "run"]

EXIT_CRASHED = 1
EXIT_INTERRUPTED = 130


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` subcommand."""
    p = subparsers.add_parser(
        "sweep", help="run thousands of plans on a Dask cluster into a Parquet table",
        description="Run the plans of a sweep file on a Dask cluster (a LocalCluster by "
                    "default) and stream the results into DIR (Parquet parts + sweep.json); "
                    "rerunning resumes. Or, with --summary DIR, summarize a sweep folder.")
    p.add_argument("sweep", metavar="SWEEP.toml", nargs="?", help="the sweep file")
    p.add_argument("--out", metavar="DIR",
                   help="output folder (default: results/<sweep name>)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, tcp://HOST:PORT (default: "
                        "$DASK_SCHEDULER_ADDRESS, else a LocalCluster)")
    p.add_argument("--workers", metavar="N", type=int,
                   help="LocalCluster worker processes (default: one per core)")
    p.add_argument("--batch", metavar="N", type=int,
                   help="rows per Parquet part (default: the sweep file's batch, or 100)")
    p.add_argument("--summary", metavar="DIR",
                   help="summarize the sweep folder DIR (no tasks are run)")
    p.add_argument("--docs", metavar="PAGE.md",
                   help="with --summary: write the summary into PAGE.md between "
                        "<!-- sweep-summary:begin/end --> and its figures into images/")
    p.add_argument("--no-summary", action="store_true",
                   help="do not write the summary at the end of the sweep")
    p.add_argument("--no-figures", action="store_true", help="a summary without figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.add_argument("--allow-code-change", action="store_true",
                   help="resume a folder whose rows other dcji-pin code planned (refused "
                        "by default: the table would mix two planners)")
    p.set_defaults(func=run)


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt


def _summary(folder, docs, figures: bool) -> None:
    from ..studies.sweep import summarize

    summarize(folder, docs=docs, figures=figures)
    print((Path(folder) / "summary.md").read_text(), end="")


def run(args: argparse.Namespace) -> int:
    """Run ``dcji-pin sweep``; returns the exit code (bad input raises DcjiError → 2)."""
    if args.summary is not None:
        if args.sweep is not None:
            raise SweepError(args.sweep, "", "give either SWEEP.toml or --summary DIR")
        _summary(args.summary, args.docs, not args.no_figures)
        return 0
    if args.sweep is None:
        raise SweepError("dcji-pin sweep", "", "give a sweep file (SWEEP.toml) or --summary DIR")
    if args.docs is not None:
        raise SweepError(args.docs, "docs", "--docs goes with --summary DIR")
    for name in ("workers", "batch"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise SweepError(str(value), name, "must be an integer >= 1")
    from ..studies.sweep import read_sweep, run_sweep

    sweep = read_sweep(args.sweep)
    out = Path(args.out) if args.out is not None else Path("results") / sweep.name
    with folder_lock(out):  # the sweep and its summary: one writer of the folder at a time
        previous = signal.signal(signal.SIGTERM, _terminate)  # a batch system's stop: Ctrl-C
        try:
            report = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers,
                               batch=args.batch, progress=not args.quiet,
                               allow_code_change=args.allow_code_change)
        except KeyboardInterrupt:
            print(f"dcji-pin: interrupted; the finished tasks are in {out} (rerun the same "
                  f"command to resume)", file=sys.stderr)
            return EXIT_INTERRUPTED
        finally:
            signal.signal(signal.SIGTERM, previous)
        if not args.no_summary:
            _summary(out, None, not args.no_figures)
    print(f"{report.ran} tasks run ({report.failed} failed plans), {report.skipped} found on "
          f"disk, {report.seconds:.1f} s on {report.workers} worker threads: {report.status}")
    print(out)
    if report.crashed:
        print(f"dcji-pin: {report.crashed} tasks raised an unexpected exception (no row "
              f"written; rerun to retry); the first: {report.first_crash}", file=sys.stderr)
        return EXIT_CRASHED
    return 0
