"""``python -m benchmarks [--quick] [--markdown docs/performance.md] [--json out.json]``.

Runs every study, in page order: the certified end point, robustness, the schemes, the step
count, the cost of one rollout (the Python path and the compiled kernel), the peer (Crocoddyl,
the `bench` extra). The sweep and plot benchmarks (``bench_sweep.py``,
``bench_plots.py``) run on their own, and so does the minimum-energy study against IPOPT
(``bench_energy.py``, the optional ``bench`` extra; it writes its block of
docs/optimization.md: ``python -m benchmarks.bench_energy --page docs/optimization.md``).
"""

from __future__ import annotations

import sys

from benchmarks import (
    bench_certified,
    bench_peer,
    bench_robustness,
    bench_rollout,
    bench_schemes,
    bench_steps,
)
from benchmarks._runner import main

STUDIES = (bench_certified.run, bench_robustness.run, bench_schemes.run, bench_steps.run,
           bench_rollout.run, bench_peer.run)
"""Every study of the performance page, in page order."""

if __name__ == "__main__":
    sys.exit(main(STUDIES, None, "benchmarks"))
