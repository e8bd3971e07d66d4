"""A sweep's output folder: Parquet parts, the ``sweep.json`` manifest, resuming.

Layout of ``DIR``::

    sweep.json              the manifest: the sweep file's text, its id, counts, runs, status
    parts/part-RRR-NNNNN.parquet   one part per batch of finished tasks (run RRR, batch NNNNN)
    summary.md, summary.json, figures/   written by :mod:`.summary`

Every file is written to a temporary name in the same folder and moved into place with
``os.replace``, so a part is either complete or absent, whatever stops the sweep. A task is
finished when its ``task_id`` is in some part; a rerun skips those.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Sized
from pathlib import Path
from typing import Protocol

import pyarrow as pa
import pyarrow.parquet as pq

from ...errors import SweepError
from .columns import ROW_FIELDS

__all__ = ["MANIFEST", "SCHEMA", "Store", "SweepFile", "code_fingerprint", "load",
           "read_manifest"]


class SweepFile(Protocol):
    """What a store keeps of its sweep (a :class:`dcji_pin.studies.sweep.spec.Sweep`)."""

    @property
    def path(self) -> Path: ...

    @property
    def name(self) -> str: ...

    @property
    def tasks(self) -> Sized: ...

    @property
    def output_names(self) -> tuple[str, ...]: ...

    @property
    def text(self) -> str: ...

    @property
    def id(self) -> str: ...

MANIFEST = "sweep.json"
FORMAT = "dcji-pin sweep"
_f64, _i64, _str = pa.float64(), pa.int64(), pa.string()
SCHEMA = pa.schema([
    ("index", _i64), ("task_id", _str), ("model", _str), ("inverse", _str),
    ("goal", pa.list_(_f64)), ("output_names", _str), ("T", _f64), ("harmonics", _i64),
    ("s", _i64), ("options", _str), ("success", pa.bool_()), ("error_type", _str),
    ("error_message", _str), ("final_error", _f64), ("continuous_error", _f64),
    ("steps", _i64), ("length", _f64), ("area_signed", _f64), ("area_lobes", _f64),
    ("energy", _f64), ("rollouts", _i64), ("iterations", _i64), ("seconds", _f64),
    ("task_seconds", _f64), ("lam", pa.list_(_f64)), ("worker", _str),
])
"""The table's columns (:data:`.columns.ROW_FIELDS`, typed)."""
assert tuple(SCHEMA.names) == ROW_FIELDS


def _write_atomic(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def code_fingerprint() -> str:
    """The first 16 hex digits of the SHA-256 of the dcji_pin package's Python sources (their
    paths and bytes, in path order): two runs with the same fingerprint ran the same planner."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def read_manifest(folder: str | Path) -> dict:
    """The manifest of a sweep folder.

    Raises:
        SweepError: no manifest, or not a sweep's.
    """
    path = Path(folder) / MANIFEST
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError(folder, "", f"not a sweep folder (no {MANIFEST})") from None
    except (OSError, ValueError) as exc:
        raise SweepError(path, "", f"unreadable manifest: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise SweepError(path, "format", f"not a sweep manifest (expected format {FORMAT!r})")
    for key, kind, required in _MANIFEST_FIELDS:
        value = doc.get(key)
        if (value is None and required) or (value is not None and (
                not isinstance(value, kind) or isinstance(value, bool)
                or (kind is list and key == "runs" and not all(isinstance(r, dict)
                                                                for r in value))
                or (kind is list and key == "output_names"
                    and not all(isinstance(n, str) for n in value)))):
            raise SweepError(path, key, f"expected {kind.__name__}"
                                        f"{' of tables' if key == 'runs' else ''}"
                                        f"{' of names' if key == 'output_names' else ''}, "
                                        f"got {value!r:.80}")
    return doc


_MANIFEST_FIELDS = (("name", str, True), ("sweep_id", str, True), ("tasks", int, True),
                    ("runs", list, True), ("output_names", list, False),
                    ("sweep_file", str, False), ("dcji_pin_version", str, False),
                    ("code", str, False))
"""The manifest's fields that the store and the summary read: (key, type, required)."""


class Store:
    """The output folder of one sweep.

    Args:
        folder: the folder (created by :meth:`create`, not before).
        sweep: the sweep it holds.

    Raises:
        SweepError: the folder exists and holds something else (another sweep, or files
            that are not a sweep's).
    """

    def __init__(self, folder: str | Path, sweep: SweepFile, allow_code_change: bool = False):
        self.folder = Path(folder)
        self.sweep = sweep
        self.parts = self.folder / "parts"
        self.manifest: dict | None = None
        if self.folder.exists():
            if not self.folder.is_dir():
                raise SweepError(self.folder, "", "exists and is not a folder")
            if (self.folder / MANIFEST).exists():
                doc = read_manifest(self.folder)
                if doc.get("sweep_id") != sweep.id:
                    raise SweepError(self.folder, "sweep_id",
                                     f"holds another sweep ({doc.get('sweep_file')}, "
                                     f"{doc.get('tasks')} tasks); choose another --out")
                code, now = doc.get("code"), code_fingerprint()
                if code is not None and code != now and not allow_code_change:
                    raise SweepError(self.folder, "code",
                                     f"was planned by other dcji-pin code (fingerprint {code}, "
                                     f"now {now}): resuming would mix two planners' rows; "
                                     f"choose another --out, or pass --allow-code-change")
                self.manifest = doc
            elif any(self.folder.iterdir()):
                raise SweepError(self.folder, "", f"exists, is not empty and is not a sweep "
                                                  f"folder (no {MANIFEST}); choose another --out")
        self.run_number = 1 + len(self.manifest["runs"]) if self.manifest else 1
        self._seq = 0

    # ----------------------------------------------------------------- state
    def part_files(self) -> list[Path]:
        """The finished part files, in name order."""
        return sorted(self.parts.glob("part-*.parquet")) if self.parts.is_dir() else []

    def finished(self) -> dict[str, bool]:
        """The tasks already on disk: task id → success (reads only those two columns)."""
        done: dict[str, bool] = {}
        for part in self.part_files():
            t = pq.read_table(part, columns=["task_id", "success"])
            done.update(zip(t.column(0).to_pylist(), t.column(1).to_pylist(), strict=True))
        return done

    # ----------------------------------------------------------------- writing
    def create(self, run_info: dict) -> None:
        """Create the folder (or reopen it) and record the start of a run in the manifest."""
        self.parts.mkdir(parents=True, exist_ok=True)
        now = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        if self.manifest is None:
            from ..._version import __version__

            sw = self.sweep
            self.manifest = {
                "format": FORMAT, "version": 1, "name": sw.name, "sweep_id": sw.id,
                "sweep_file": str(sw.path), "sweep_text": sw.text, "tasks": len(sw.tasks),
                "output_names": list(sw.output_names), "dcji_pin_version": __version__,
                "code": code_fingerprint(), "created": now, "runs": [],
            }
        self.manifest["runs"].append({"run": self.run_number, "started": now,
                                      "code": code_fingerprint(), **run_info})
        self.update(status="running")

    def update(self, **fields) -> None:
        """Update the manifest (atomically) with ``fields`` and the current run's."""
        assert self.manifest is not None
        run = {k: fields.pop(k) for k in list(fields) if k.startswith("run_")}
        self.manifest["runs"][-1].update({k[4:]: v for k, v in run.items()})
        self.manifest.update(fields)
        self.manifest["updated"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        text = json.dumps(self.manifest, indent=2)
        _write_atomic(self.folder / MANIFEST, lambda p: p.write_text(text))

    def write_part(self, rows: list[dict]) -> Path:
        """Write one batch of rows as a Parquet part (atomically); returns its path."""
        self._seq += 1
        path = self.parts / f"part-{self.run_number:03d}-{self._seq:05d}.parquet"
        table = pa.Table.from_pylist(rows, schema=SCHEMA)
        _write_atomic(path, lambda p: pq.write_table(table, p))
        return path


def load(folder: str | Path):
    """The table of a sweep folder as a pandas DataFrame, one row per finished task.

    Rows are sorted by ``index`` (the sweep's enumeration order). Besides the stored columns
    (see :data:`SCHEMA`: ``goal`` and ``lam`` are list columns) it has one column
    ``goal_<name>`` per output coordinate (``goal_x``, ``goal_y``, ``goal_theta``) and one
    ``opt_<name>`` per planner option that the sweep sets.

    Raises:
        SweepError: the folder is not a sweep folder, or a part cannot be read.
    """

    folder = Path(folder)
    manifest = read_manifest(folder)
    parts = sorted((folder / "parts").glob("part-*.parquet"))
    tables = []
    for p in parts:
        try:
            tables.append(pq.read_table(p, schema=SCHEMA))
        except (pa.ArrowException, OSError) as exc:
            raise SweepError(p, "", f"not a Parquet part of a sweep (truncated or corrupt): "
                                    f"{exc}") from None
    table = pa.concat_tables(tables) if tables else SCHEMA.empty_table()
    df = table.to_pandas()
    # a task finished twice (a worker lost after reporting) keeps its first row
    df = df.drop_duplicates("task_id", keep="first").sort_values("index")
    df = df.reset_index(drop=True)
    names = manifest.get("output_names") or []
    goals = df["goal"].tolist()
    for i, name in enumerate(names):
        df[f"goal_{name}"] = [g[i] if g is not None and len(g) > i else float("nan")
                              for g in goals]
    options = [_flat_options(json.loads(o)) if o else {} for o in df["options"]]
    for key in sorted({k for o in options for k in o}):
        df[f"opt_{key}"] = [o.get(key) for o in options]
    return df


def _flat_options(options: dict) -> dict:
    """A task's options with a group's table as ``group.field`` keys ({"minimize":
    {"mu": 1.0}} -> {"minimize.mu": 1.0})."""
    out = {}
    for key, value in options.items():
        if isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out
