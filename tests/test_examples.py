"""The example scripts run headless (``--quick``) and write what they say they write."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
PNG = b"\x89PNG\r\n\x1a\n"


def run_example(name: str, out: Path) -> str:
    proc = subprocess.run([sys.executable, str(SCRIPTS / f"example_{name}.py"), "--quick",
                           "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[-1] == f"wrote {out}"
    return proc.stdout


def check_result_folder(folder: Path, inverse: str, goal=None) -> dict:
    data = json.loads((folder / "results.json").read_text())
    assert data["success"] is True and data["final_error"] < 1e-9
    assert data["inverse"] == inverse
    if goal is not None:
        last = np.loadtxt(folder / "trajectory.csv", delimiter=",", skiprows=1)[-1]
        np.testing.assert_allclose(last[1:4], goal, atol=1e-6)    # x, y, theta
    assert (folder / "error.png").read_bytes()[:8] == PNG
    return data


def check_figure(stem: Path) -> None:
    assert stem.with_suffix(".png").read_bytes()[:8] == PNG
    assert b"<svg" in stem.with_suffix(".svg").read_bytes()[:2000]


def check_page(path: Path) -> None:
    html = path.read_text()
    assert html.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in html
    assert html.count('fetch("data:application/octet-binary;base64,') > 10


def test_trident_snake(tmp_path):
    out = run_example("trident_snake", tmp_path)
    for inverse in ("dc", "mp"):
        check_result_folder(tmp_path / f"plan_{inverse}", inverse, [0.5, 0.5, np.pi])
        assert f"{inverse}: |e| = " in out
    check_figure(tmp_path / "xy")
    check_page(tmp_path / "view.html")


def test_diff_drive(tmp_path):
    run_example("diff_drive", tmp_path)
    check_result_folder(tmp_path / "plan", "dc", [0.0, 0.3, 0.0])
    check_figure(tmp_path / "xy")
    check_figure(tmp_path / "controls")
    check_page(tmp_path / "view.html")


def test_tiago(tmp_path):
    out = run_example("tiago", tmp_path)
    data = check_result_folder(tmp_path / "plan", "mp")
    assert data["output"] == ["arm_tool_link.x", "arm_tool_link.y", "arm_tool_link.z"]
    assert data["goal"] == pytest.approx([1.05, 0.18, 0.88])
    assert "tool at [1.05 0.18 0.88] m" in out          # the script's own forward kinematics
    check_figure(tmp_path / "coordinates")
    check_page(tmp_path / "view.html")


def test_rolling_ball(tmp_path):
    out = run_example("rolling_ball", tmp_path)
    assert "move: |e|" in out and "turn: |e|" in out
    check_result_folder(tmp_path / "move", "dc", [0.3, 0.2, 0.0])  # x, y, rx
    check_result_folder(tmp_path / "turn", "dc")
    check_figure(tmp_path / "xy")
    check_page(tmp_path / "move.html")
    check_page(tmp_path / "turn.html")
