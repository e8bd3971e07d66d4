"""The wheel holds the whole package and its robot files, and works outside the checkout.

The source tree is copied to a temporary folder (so that the build leaves nothing in the
checkout) and built into a wheel offline (no index, no build isolation, no dependencies).
Its file list is compared with the source tree: every module of ``dcji_pin/``, every URDF
file and every model file. The wheel is then unpacked and a fresh interpreter with only that
folder added to its path loads a bundled model from there. (CI also installs the wheel with
its dependencies into a fresh virtual environment and runs ``dcji-pin paper``: `.ci/run`.)
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
IGNORE = (".git", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis", ".venv", "*.pyc")
TOP_IGNORE = {"build", "dist", "site", "paper-results", "results", "out", "tests"}
"""Left out of the copy at the top of the checkout only (``dcji_pin/results`` is a package)."""


def _ignore(folder: str, names: list[str]) -> set[str]:
    skipped = set(shutil.ignore_patterns(*IGNORE)(folder, names))
    if Path(folder).resolve() == ROOT:
        skipped |= TOP_IGNORE & set(names)
    return skipped

PROBE = """
import json, sys
import dcji_pin, dcji_pin.model_file
system = dcji_pin.load("trident_snake_body")
print(json.dumps({
    "file": dcji_pin.__file__,
    "models": {k: str(v) for k, v in dcji_pin.model_file.bundled_models().items()},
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


def _files(folder: Path, pattern: str) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob(pattern)
            if p.is_file() and "__pycache__" not in p.parts}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> tuple[Path, Path]:
    """(the source copy, the wheel built from it)."""
    missing = _wheel_builder_missing()
    if missing:
        pytest.fail(f"{missing}: the test environment needs setuptools>=70.1 "
                    f"(pip install 'setuptools>=70.1')")
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=_ignore)
    pip = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
         "--no-index", "--disable-pip-version-check", "-q", "-w", str(tmp / "dist"), str(src)],
        capture_output=True, text=True, timeout=180)
    assert pip.returncode == 0, pip.stdout + pip.stderr
    (whl,) = (tmp / "dist").glob("dcji_pin-*.whl")
    return src, whl


def test_the_wheel_holds_every_module_urdf_and_model_file(wheel):
    src, whl = wheel
    names = set(zipfile.ZipFile(whl).namelist())
    expected = {f"dcji_pin/{p}" for p in _files(src / "dcji_pin", "*.py")}
    expected |= {f"dcji_pin/urdf/{p}" for p in _files(src / "urdf", "*")}
    expected |= {f"dcji_pin/models/{p}" for p in _files(src / "models", "*")}
    assert {"dcji_pin/__init__.py", "dcji_pin/urdf/trident_snake.urdf",
            "dcji_pin/models/trident_snake_body.toml"} <= expected
    assert sorted(expected - names) == []
    (entry_points,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    text = zipfile.ZipFile(whl).read(entry_points).decode()
    assert "dcji-pin = dcji_pin.cli:main" in text


def test_the_unpacked_wheel_finds_its_bundled_files(wheel, tmp_path):
    _, whl = wheel
    target = tmp_path / "site"
    zipfile.ZipFile(whl).extractall(target)
    env = dict(os.environ, PYTHONPATH=str(target))
    run = subprocess.run([sys.executable, "-c", PROBE], cwd=tmp_path, env=env,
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
