"""Fuzzing the other files a user hands over (hypothesis): sweep files (every shipped one
and the test suite's, mutated), plan result folders (results.json with keys removed,
renamed, reordered, of the wrong type, truncated; trajectory.csv truncated, its columns or
rows reordered, cells replaced) and sweep folders (sweep.json mutated, a Parquet part
truncated). Each case loads, or raises one typed DcjiError whose message is one line; on the
command line, exit 0 or one line and exit 2."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fuzzing import FUZZ, SCALAR, SWEEPS, mutated, read_toml, run_cli, toml_text
from hypothesis import given, settings
from hypothesis import strategies as st

import dcji_pin
from dcji_pin.cli import one_line
from dcji_pin.errors import DcjiError

TEST_SWEEP = {"model": "trident_snake_body", "inverse": ["dc", "mp"], "T": [2.0],
              "harmonics": [2], "batch": 2,
              "goals": {"x": [0.2, 0.5, 2], "y": 0.4, "theta": "pi/3"},
              "options": {"steps": 40, "max_iterations": [2000, 5], "time_limit": 5.0}}
RANDOM_SWEEP = {"model": "trident_snake_joint", "goals": {"random": 3, "seed": 1,
                                                          "low": [-0.5, -0.5, -2.0],
                                                          "high": [0.5, 0.5, 2.0]}}
SWEEP_DOCS = [read_toml(p) for p in SWEEPS] + [TEST_SWEEP, RANDOM_SWEEP]


def _typed(call):
    """``call()``'s value, or None after a DcjiError whose message is one line (any other
    exception propagates: a bug)."""
    try:
        return call()
    except DcjiError as exc:
        assert one_line(exc) == one_line(exc).strip() and "\n" not in one_line(exc)
        assert str(exc)
        return None


@pytest.fixture(scope="module")
def scratch_root():
    root = Path(tempfile.mkdtemp(prefix="dcji-fuzz-files-"))
    yield root
    shutil.rmtree(root, ignore_errors=True)


def _fresh(root: Path) -> Path:
    return Path(tempfile.mkdtemp(dir=root))


# ------------------------------------------------------------------ sweep files
@settings(FUZZ, max_examples=350)
@given(data=st.data())
def test_mutated_sweep_files(scratch_root, data):
    pytest.importorskip("distributed")
    from dcji_pin.studies.sweep import read_sweep

    doc, _ = data.draw(mutated(data.draw(st.sampled_from(SWEEP_DOCS))))
    duplicate = data.draw(st.one_of(st.none(), st.sampled_from(sorted(doc) or ["model"])))
    path = _fresh(scratch_root) / "sweep.toml"
    path.write_text(toml_text(doc, duplicate), encoding="utf-8")
    sweep = _typed(lambda: read_sweep(path))
    if sweep is not None:
        assert 1 <= len(sweep.tasks) <= 1_000_000
        assert len({t.id for t in sweep.tasks}) == len(sweep.tasks)


# ------------------------------------------------------------------ plan result folders
@pytest.fixture(scope="module")
def result_folder(scratch_root):
    from dcji_pin import save_plan

    problem = dcji_pin.Problem.from_system(dcji_pin.load("trident_snake_body"))
    return save_plan(dcji_pin.plan(problem), scratch_root / "result", plots=False)


def _csv_variant(draw, text: str) -> str:
    lines = text.splitlines()
    kind = draw(st.sampled_from(["truncate", "columns", "rows", "cell", "header", "empty",
                                 "extra"]))
    if kind == "truncate":
        return text[:draw(st.integers(0, len(text) - 1))]
    rows = [line.split(",") for line in lines]
    if kind == "columns":
        order = draw(st.permutations(range(len(rows[0]))))
        rows = [[r[i] for i in order if i < len(r)] for r in rows]
    elif kind == "rows":
        body = rows[1:]
        rows = [rows[0], *draw(st.permutations(body))] if len(body) < 400 else rows[::-1]
    elif kind == "cell":
        i, j = draw(st.integers(0, len(rows) - 1)), draw(st.integers(0, len(rows[0]) - 1))
        if j < len(rows[i]):
            rows[i][j] = str(draw(SCALAR)).replace(",", ";").replace("\n", " ")
    elif kind == "header":
        rows[0] = [draw(st.sampled_from(["t", "x", "u1", "", "é", "theta", "u9"]))
                   for _ in rows[0]]
    elif kind == "empty":
        return ""
    else:
        rows = [[*r, "0"] for r in rows]
    return "\n".join(",".join(r) for r in rows) + "\n"


@settings(FUZZ, max_examples=250)
@given(data=st.data())
def test_mutated_result_folders(scratch_root, result_folder, data):
    from dcji_pin import load_result

    folder = _fresh(scratch_root) / "result"
    shutil.copytree(result_folder, folder)
    saved = json.loads((folder / "results.json").read_text())
    target = data.draw(st.sampled_from(["json", "json", "truncate", "reorder", "csv"]))
    if target == "json":
        doc, _ = data.draw(mutated(saved))
        (folder / "results.json").write_text(json.dumps(doc, allow_nan=True))
    elif target == "truncate":
        text = (folder / "results.json").read_text()
        (folder / "results.json").write_text(text[:data.draw(st.integers(0, len(text) - 1))])
    elif target == "reorder":  # the same object, its keys in another order: still a result
        keys = data.draw(st.permutations(sorted(saved)))
        (folder / "results.json").write_text(json.dumps({k: saved[k] for k in keys}))
    else:
        csv = folder / "trajectory.csv"
        csv.write_text(_csv_variant(data.draw, csv.read_text()))
    result = _typed(lambda: load_result(folder))
    if target == "reorder":
        assert result is not None and np.array_equal(result.lam, saved["lam"])
    if result is not None:
        assert result.success == saved["success"] or target != "reorder"
    if data.draw(st.integers(0, 9)) == 0:  # the viewer's page of the same folder
        page = folder.parent / "page.html"
        code, _, _ = run_cli(["view", str(folder), "--html", str(page), "--fps", "5"])
        assert page.exists() == (code == 0)


# ------------------------------------------------------------------ sweep folders
@pytest.fixture(scope="module")
def sweep_folder(scratch_root):
    pytest.importorskip("distributed")
    pytest.importorskip("pyarrow")
    from distributed import Client, LocalCluster

    from dcji_pin.studies.sweep import parse_sweep, run_sweep

    sweep = parse_sweep({**TEST_SWEEP, "options": {"steps": 40}}, scratch_root / "s.toml")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        run_sweep(sweep, scratch_root / "sweep", client=client, progress=False)
    return scratch_root / "sweep"


@settings(FUZZ, max_examples=60)
@given(data=st.data())
def test_mutated_sweep_folders(scratch_root, sweep_folder, data):
    folder = _fresh(scratch_root) / "sweep"
    shutil.copytree(sweep_folder, folder)
    if data.draw(st.booleans()):
        manifest = json.loads((folder / "sweep.json").read_text())
        doc, _ = data.draw(mutated(manifest))
        (folder / "sweep.json").write_text(json.dumps(doc, allow_nan=True))
    else:
        parts = sorted(folder.rglob("*.parquet"))
        part = data.draw(st.sampled_from(parts))
        raw = part.read_bytes()
        part.write_bytes(raw[:data.draw(st.integers(0, len(raw) - 1))])
    run_cli(["sweep", "--summary", str(folder), "--no-figures"])
