"""Concurrent writers of one output folder: two ``dcji-pin plan --out DIR`` or two
``dcji-pin sweep --out DIR`` at once, as real processes; the lock of
:mod:`dcji_pin.results.lock`."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dcji_pin.errors import FolderLocked
from dcji_pin.results.lock import folder_lock, lock_path

ROOT = Path(__file__).resolve().parents[1]


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dcji_pin", *args], cwd=cwd, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen, timeout: float = 600) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def test_the_lock_names_its_holder_and_is_reentrant(tmp_path):
    folder = tmp_path / "out"
    with folder_lock(folder) as path:
        assert path == lock_path(folder) and path.is_file()
        assert path.read_text().split("\n")[0] == str(os.getpid())
        with folder_lock(folder):  # the CLI's lock, then save_plan's
            assert path.is_file()
        assert path.is_file()
        holder = subprocess.run(
            [sys.executable, "-c", "from dcji_pin.results.lock import folder_lock\n"
             f"with folder_lock({str(folder)!r}): pass"],
            env=_env(), capture_output=True, text=True, timeout=120)
        assert holder.returncode != 0 and "FolderLocked" in holder.stderr
        assert f"pid {os.getpid()}" in holder.stderr
    assert not lock_path(folder).exists() and list(tmp_path.iterdir()) == []


def test_a_stale_lock_file_of_a_killed_run_is_taken_over(tmp_path):
    """A writer killed with SIGKILL leaves its lock file; the kernel has released its lock,
    so the next writer takes it over."""
    folder = tmp_path / "out"
    code = ("import sys, time\nfrom dcji_pin.results.lock import folder_lock\n"
            f"with folder_lock({str(folder)!r}):\n    print('held', flush=True)\n"
            "    time.sleep(600)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], env=_env(), stdout=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(FolderLocked) as info:
            with folder_lock(folder):
                pass
        assert info.value.pid == proc.pid
    finally:
        proc.kill()
        proc.wait(timeout=60)
    assert lock_path(folder).is_file()  # left behind by the killed process
    with folder_lock(folder) as path:
        assert path.read_text().split("\n")[0] == str(os.getpid())
    assert not path.exists()


def test_two_plans_into_one_folder_at_once(tmp_path):
    """Both start together: the second is refused at once (exit 2, the holder's pid), or,
    should the first finish before the second starts, both succeed; the folder is one
    complete result either way."""
    out = tmp_path / "res"
    args = ["plan", "trident_snake_body", "--out", str(out), "--quiet", "--no-plots"]
    first = _start([*args, "--goal", "0.3", "0.2", "0.5"], tmp_path)
    second = _start([*args, "--goal", "-0.3", "0.2", "0.5"], tmp_path)
    results = [_finish(first), _finish(second)]
    codes = sorted(r[0] for r in results)
    assert codes in ([0, 0], [0, 2]), results
    for code, _, err in results:
        if code == 2:
            assert err.count("\n") == 1 and "another dcji-pin run is writing it" in err
            assert "pid " in err and "Traceback" not in err
    data = json.loads((out / "results.json").read_text())
    winner = [r for r in results if r[0] == 0][-1]
    assert winner[1].strip().splitlines()[-1] == str(out)
    rows = (out / "trajectory.csv").read_text().strip().splitlines()
    assert len(rows) == data["steps"] + 2  # the header and every node of the final grid
    assert sorted(p.name for p in out.iterdir()) == ["results.json", "trajectory.csv"]
    assert [p.name for p in tmp_path.iterdir()] == ["res"]  # no lock, no temporary folder


def test_two_sweeps_into_one_folder_at_once(tmp_path):
    pytest.importorskip("distributed")
    pytest.importorskip("pyarrow")
    sweep = tmp_path / "s.toml"
    sweep.write_text('model = "trident_snake_body"\ninverse = ["dc", "mp"]\n[goals]\n'
                     'x = [0.2, 0.4, 2]\ny = 0.1\ntheta = 0.3\n[options]\nsteps = 40\n')
    out = tmp_path / "sw"
    args = ["sweep", str(sweep), "--out", str(out), "--workers", "1", "--quiet",
            "--no-figures"]
    first = _start(args, tmp_path)
    deadline = time.time() + 120
    while not lock_path(out).exists() and first.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    second = _start(args, tmp_path)
    code2, _, err2 = _finish(second)
    code1, _, err1 = _finish(first)
    assert code1 == 0, err1
    if code2 != 0:  # refused while the first ran
        assert code2 == 2 and "another dcji-pin run is writing it" in err2, err2
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["status"] == "complete" and manifest["done"] == 4
    from dcji_pin.studies.sweep import load

    table = load(out)
    assert len(table) == 4 and table["task_id"].is_unique
    assert not lock_path(out).exists()
