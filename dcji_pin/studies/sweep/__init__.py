"""Sweeps: thousands of plans on a Dask cluster, streamed into a Parquet table.

The way through the package::

    from dcji_pin.studies import sweep
    s = sweep.read_sweep("sweeps/trident_dc_vs_mp.toml")   # the sweep file → tasks
    report = sweep.run_sweep(s, "results/trident")         # LocalCluster, or scheduler=...
    df = sweep.load("results/trident")                     # one row per task (pandas)
    sweep.summarize("results/trident")                     # summary.md, figures/

``dask[distributed]``, ``pyarrow`` and ``pandas`` are needed (``pip install dcji-pin[sweep]``).
"""

from __future__ import annotations

try:
    import distributed  # noqa: F401
    import pandas  # noqa: F401
    import pyarrow  # noqa: F401
except ModuleNotFoundError as exc:  # pragma: no cover - the extra is not installed
    raise ModuleNotFoundError(
        f"dcji_pin.studies.sweep needs '{exc.name}': install the sweep extra with "
        f"pip install 'dcji-pin[sweep]'", name=exc.name) from None

from .run import Progress, SweepReport, connect, run_sweep
from .spec import Sweep, Task, parse_sweep, read_sweep, task_id
from .store import load, read_manifest
from .summary import summarize
from .tasks import run_task

__all__ = [
    "Progress",
    "Sweep",
    "SweepReport",
    "Task",
    "connect",
    "load",
    "parse_sweep",
    "read_manifest",
    "read_sweep",
    "run_sweep",
    "run_task",
    "summarize",
    "task_id",
]
