"""``python -m benchmarks.kernel_page [--quick] [--markdown docs/kernel-performance.md]``.

The two studies of the compiled kernel in one run: the cost of one rollout (the Python path
against the kernel, per stage and per rollout, and `dcji-pin paper`'s cells on both paths) and
the peer (Crocoddyl's unicycle against diff_drive_unicycle). Both are also studies of the whole
performance page (``python -m benchmarks``).
"""

from __future__ import annotations

import sys

from benchmarks import bench_peer, bench_rollout
from benchmarks._runner import main

if __name__ == "__main__":
    sys.exit(main((bench_rollout.run, bench_peer.run), None, "benchmarks.kernel_page"))
