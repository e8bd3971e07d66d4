"""A normal (non-editable) install ships the URDF and the model files inside the package.

The source tree is copied to a temporary folder (so that the build leaves nothing in the
checkout), installed with pip into a target folder (offline: no index, no build isolation,
no dependencies), and a fresh interpreter with only that folder added to its path loads a
bundled model from there.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import json, sys
import dcji_pin, dcji_pin.spec
system = dcji_pin.load("trident_snake_body")
print(json.dumps({
    "file": dcji_pin.__file__,
    "models": {k: str(v) for k, v in dcji_pin.spec.bundled_models().items()},
    "urdf": str(system.robot.urdf),
    "nv": system.nv,
    "mass": system.robot.total_mass,
}))
"""


def _wheel_builder_missing() -> str | None:
    """Why setuptools cannot build a wheel here (None when it can)."""
    if importlib.util.find_spec("setuptools") is None:
        return "setuptools is not installed"
    if (importlib.util.find_spec("setuptools.command.bdist_wheel") is None
            and importlib.util.find_spec("wheel") is None):
        return "setuptools < 70.1 without the 'wheel' package cannot build a wheel"
    return None


def test_non_editable_install_finds_bundled_files(tmp_path):
    missing = _wheel_builder_missing()
    if missing:
        pytest.fail(f"{missing}: the test environment needs setuptools>=70.1 "
                    f"(pip install 'setuptools>=70.1')")
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis",
        ".venv", "paper-results", "results", "out", "tests"))
    target = tmp_path / "site"
    pip = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
         "--no-index", "--disable-pip-version-check", "-q", "--target", str(target), str(src)],
        capture_output=True, text=True, timeout=120)
    assert pip.returncode == 0, pip.stdout + pip.stderr
    for rel in ("urdf/trident_snake.urdf", "models/trident_snake_body.toml",
                "models/trident_snake_joint.toml", "reference/trident_snake.py",
                "cli/model.py"):
        assert (target / "dcji_pin" / rel).is_file(), rel

    env = dict(os.environ, PYTHONPATH=str(target))
    run = subprocess.run([sys.executable, "-c", PROBE], cwd=target, env=env,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    info = json.loads(run.stdout.strip().splitlines()[-1])
    inside = target.resolve()
    assert Path(info["file"]).resolve().is_relative_to(inside), info["file"]
    assert {"trident_snake_body", "trident_snake_joint"} <= set(info["models"])
    for path in info["models"].values():
        assert Path(path).resolve().is_relative_to(inside), path
    assert Path(info["urdf"]).resolve() == inside / "dcji_pin" / "urdf" / "trident_snake.urdf"
    assert info["nv"] == 6
    assert info["mass"] == pytest.approx(0.985)
