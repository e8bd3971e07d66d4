"""``dcji-pin plan``: it reaches the goal, writes a result folder, shows progress, and turns bad
input into one line on stderr, exit code 2 and no folder."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dcji_pin.cli import EXIT_INTERRUPTED, EXIT_USER_ERROR, main
from dcji_pin.cli.plan import EXIT_PLANNING_FAILED

FAST = ["--steps", "60", "--tol", "1e-8"]
PROGRESS = re.compile(r"^iteration +(\d+)  \|e\| = (\S+)  step \S+  rollouts +(\d+) +[\d.]+ s$")


def run(*argv: str) -> tuple[int, str, str]:
    """main(argv) in this process; returns (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def last_row(folder: Path) -> dict[str, float]:
    lines = (folder / "trajectory.csv").read_text().splitlines()
    return dict(zip(lines[0].split(","), map(float, lines[-1].split(",")), strict=True))


@pytest.fixture(scope="module")
def default_plan(tmp_path_factory):
    """The trident snake's default problem, (0, 0, 0) → (0.5, 0.5, π), planned once."""
    folder = tmp_path_factory.mktemp("cli") / "plan"
    code, out, err = run("plan", "trident_snake_body", *FAST, "--out", str(folder))
    return code, out, err, folder


def test_plan_reaches_the_goal(default_plan):
    code, _, _, folder = default_plan
    assert code == 0
    data = json.loads((folder / "results.json").read_text())
    assert data["success"] is True
    assert data["final_error"] < 1e-8
    assert data["goal"] == [0.5, 0.5, math.pi]
    row = last_row(folder)
    np.testing.assert_allclose([row["x"], row["y"], row["theta"]], [0.5, 0.5, math.pi],
                               atol=1e-6)
    assert row["t"] == 2.0
    for stem in ("xy", "error", "controls", "coordinates"):
        assert (folder / f"{stem}.png").stat().st_size > 1000
        assert not (folder / f"{stem}.svg").exists()  # SVG only with --svg


def test_summary_and_path_on_stdout(default_plan):
    _, out, _, folder = default_plan
    data = json.loads((folder / "results.json").read_text())
    lines = out.splitlines()
    assert lines[-1] == str(folder)                          # the path comes last
    summary = "\n".join(lines[:-1])
    assert f"final error  {data['final_error']:.3e}" in summary
    assert f"iterations   {data['iterations']}" in summary
    assert f"rollouts     {data['rollouts']}" in summary
    assert re.search(r"^seconds +\d+\.\d+$", summary, re.M)
    assert f"length = {data['metrics']['length']:.6g} m" in summary
    assert "area_lobes = " in summary


def test_one_progress_line_per_iteration(default_plan):
    _, _, err, folder = default_plan
    history = json.loads((folder / "results.json").read_text())["history"]
    lines = err.splitlines()
    assert len(lines) == len(history) >= 2
    for line, h in zip(lines, history, strict=True):
        match = PROGRESS.match(line)
        assert match, line
        assert int(match[1]) == h["iteration"]
        assert float(match[2]) == pytest.approx(h["error"], rel=1e-3)
        assert int(match[3]) == h["rollouts"]


def test_quiet_no_plots(tmp_path):
    folder = tmp_path / "q"
    code, out, err = run("plan", "trident_snake_body", *FAST, "--out", str(folder), "--quiet",
                         "--no-plots")
    assert code == 0
    assert err == ""
    assert out.splitlines()[-1] == str(folder)
    assert {p.name for p in folder.iterdir()} == {"results.json", "trajectory.csv"}


def test_optimize_energy_from_lam0_prints_the_objective(tmp_path):
    folder = tmp_path / "e"
    code, out, _ = run("plan", "trident_snake_body", "--optimize", "energy",
                       "--optimize-start", "lam0", "--out", str(folder), "--quiet",
                       "--no-plots")
    assert code == 0
    line = next(x for x in out.splitlines() if x.startswith("objective"))
    data = json.loads((folder / "results.json").read_text())
    assert data["strategy"]["path"] == "optimize_from_start"
    assert data["options"]["optimize_start"] == "lam0"
    after = data["stages"]["objective"]["after"]
    assert f"-> {after:.6g}" in line and "λ0" in line
    assert after == pytest.approx(0.30093, abs=1e-5)               # IPOPT's optimum


def test_optimize_energy_names_the_coarse_grid_or_none(tmp_path):
    """The default optimisation starts on the coarse grid (the summary says how many of its
    rollouts ran there); --coarse-steps 0 runs it all on --steps; results.json says which."""
    outs = {}
    for label, extra in (("coarse", []), ("one", ["--coarse-steps", "0"])):
        folder = tmp_path / label
        code, out, _ = run("plan", "trident_snake_body", "--optimize", "energy", *extra,
                           "--out", str(folder), "--quiet", "--no-plots")
        assert code == 0
        outs[label] = (next(x for x in out.splitlines() if x.startswith("objective")),
                       json.loads((folder / "results.json").read_text()))
    line, data = outs["coarse"]
    record = data["stages"]["objective"]
    assert data["options"]["coarse_steps"] is None and data["strategy"]["coarse_steps"] == 26
    assert f"{record['grids'][0]['rollouts']} of them on the coarse grid of 26 steps" in line
    line, data = outs["one"]
    assert data["options"]["coarse_steps"] == 0 and "coarse_steps" not in data["strategy"]
    assert "coarse grid" not in line
    assert outs["one"][1]["stages"]["objective"]["after"] == pytest.approx(
        outs["coarse"][1]["stages"]["objective"]["after"], rel=1e-6)


def test_options_override_the_model_file(tmp_path):
    """Goal with π expressions and negative values, T, basis family and size, raw functions,
    the inverse: all reach the results, and the plan reaches that goal."""
    folder = tmp_path / "o"
    code, _, err = run("plan", "trident_snake_body", "--goal", "0.2", "-1e-1", "-pi/2",
                       "--T", "1.5", "--basis", "legendre", "--harmonics", "3", "--raw-basis",
                       "--inverse", "mp", *FAST, "--out", str(folder), "--no-plots")
    assert code == 0, err
    data = json.loads((folder / "results.json").read_text())
    assert data["goal"] == [0.2, -0.1, -math.pi / 2]
    assert data["T"] == 1.5
    assert data["basis"]["family"] == "legendre" and data["basis"]["degree"] == 3
    assert data["basis"]["normalized"] is False and data["basis"]["s"] == 12
    assert data["inverse"] == "mp"
    assert data["final_error"] < 1e-8
    row = last_row(folder)
    assert row["t"] == 1.5
    np.testing.assert_allclose([row["x"], row["y"], row["theta"]], [0.2, -0.1, -math.pi / 2],
                               atol=1e-6)


def test_default_out_dir_and_replacing_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, _ = run("plan", "trident_snake_body", *FAST, "--quiet", "--no-plots")
    folder = tmp_path / "results" / "trident_snake_body"
    assert code == 0 and out.splitlines()[-1] == str(folder)
    # a second plan replaces the result folder as a whole
    code, _, _ = run("plan", "trident_snake_body", *FAST, "--quiet", "--no-plots",
                     "--goal", "0.1", "0", "0")
    assert code == 0
    assert json.loads((folder / "results.json").read_text())["goal"] == [0.1, 0.0, 0.0]
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["trident_snake_body"]


BAD = {
    "unknown model": (["no_such_model.toml"], "no_such_model.toml"),
    "goal too short": (["trident_snake_body", "--goal", "0.5", "0.5"], "goal"),
    "goal too long": (["trident_snake_body", "--goal", "1", "2", "3", "4"], "goal"),
    "goal nan": (["trident_snake_body", "--goal", "0.5", "nan", "0"], "goal"),
    "goal inf": (["trident_snake_body", "--goal", "inf", "0.5", "0"], "goal"),
    "goal -inf": (["trident_snake_body", "--goal", "0.5", "0.5", "-inf"], "goal"),
    "goal not a number": (["trident_snake_body", "--goal", "0.5", "half", "0"], "goal[1]"),
    "T zero": (["trident_snake_body", "--T", "0"], "T"),
    "T negative": (["trident_snake_body", "--T", "-2"], "T"),
    "T nan": (["trident_snake_body", "--T", "nan"], "T"),
    "harmonics negative": (["trident_snake_body", "--harmonics", "-1"], "harmonics"),
    "harmonics not an integer": (["trident_snake_body", "--harmonics", "1.5"], "harmonics"),
    "basis too small": (["diff_drive", "--harmonics", "0"], "s = 2 < r = 3"),
    "basis family": (["trident_snake_body", "--basis", "fourier"], "basis"),
    "inverse": (["trident_snake_body", "--inverse", "pinv"], "inverse"),
    "scheme": (["trident_snake_body", "--scheme", "rk45"], "scheme"),
    "on singular": (["trident_snake_body", "--on-singular", "ignore"], "on_singular"),
    "tol zero": (["trident_snake_body", "--tol", "0"], "tol"),
    "steps zero": (["trident_snake_body", "--steps", "0"], "steps"),
    "max iterations": (["trident_snake_body", "--max-iterations", "many"], "max_iterations"),
    "optimize start": (["trident_snake_body", "--optimize", "energy", "--optimize-start",
                        "zero"], "optimize_start"),
    "coarse steps": (["trident_snake_body", "--optimize", "energy", "--coarse-steps", "-2"],
                     "coarse_steps"),
    "coarse steps too few": (["trident_snake_body", "--optimize", "energy", "--coarse-steps",
                              "3"], "coarse_steps"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_one_line_exit_2_and_no_folder(case, tmp_path, monkeypatch):
    argv, needle = BAD[case]
    monkeypatch.chdir(tmp_path)
    code, out, err = run("plan", *argv, "--out", str(tmp_path / "out"))
    assert code == EXIT_USER_ERROR
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("dcji-pin: error: ") and needle in lines[0]
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []        # no folder, no temporary left over


def test_bad_input_default_out_dir_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run("plan", "trident_snake_body", "--goal", "0", "0")
    assert code == EXIT_USER_ERROR and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_an_out_dir_that_is_not_a_result_folder_is_refused_before_planning(tmp_path):
    other = tmp_path / "thesis"
    other.mkdir()
    (other / "chapter1.tex").write_text("keep me")
    code, _, err = run("plan", "trident_snake_body", *FAST, "--out", str(other))
    assert code == EXIT_USER_ERROR
    assert err.splitlines() == [f"dcji-pin: error: {other}: exists and is not a result folder "
                                f"(no results.json); not replacing it"]   # no progress: not run
    assert [p.name for p in other.iterdir()] == ["chapter1.tex"]


def test_planner_failure_exits_1_with_one_line_and_writes_nothing(tmp_path):
    code, out, err = run("plan", "trident_snake_body", *FAST, "--max-iterations", "1",
                         "--quiet", "--out", str(tmp_path / "out"))
    assert code == EXIT_PLANNING_FAILED
    assert out == ""
    (line,) = err.splitlines()
    assert line.startswith("dcji-pin: planning failed: iteration limit 1 reached")
    assert line.endswith("no result written")
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_exits_130_and_leaves_no_folder(tmp_path):
    """SIGINT while planning (a slow Euler plan), in a real process."""
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "dcji_pin", "plan", "trident_snake_body", "--scheme", "euler",
         "--gamma-dtheta", "0.001", "--steps", "60", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        # the Python path: no "runs in Python" line before the progress line, with or without
        # the compiled kernel
        env={**os.environ, "DCJI_PIN_KERNEL": "python"},
        # a child of a shell's background job would inherit SIGINT ignored: restore it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        first = proc.stderr.readline()          # planning has started
        assert PROGRESS.match(first.rstrip("\n")), first
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == EXIT_INTERRUPTED
    assert stdout == ""
    assert stderr.splitlines()[-1] == "dcji-pin: interrupted; no result written"
    assert "Traceback" not in stderr
    assert list(tmp_path.iterdir()) == []


def test_view_shows_the_plan(default_plan, tmp_path):
    """The folder is what ``dcji-pin view`` reads: its page animates the planned motion."""
    _, _, _, folder = default_plan
    page = tmp_path / "view.html"
    code, out, err = run("view", str(folder), "--html", str(page))
    assert code == 0, err
    assert out.strip() == str(page)
    assert "MeshCat.Viewer" in page.read_text()
