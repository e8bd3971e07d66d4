"""The wheel ships every subpackage and the robot files: pyproject's and CMakeLists' lists."""

from __future__ import annotations

import re
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_the_whole_package_and_the_robot_folders_are_installed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert config["build-system"]["build-backend"] == "scikit_build_core.build"
    assert config["tool"]["scikit-build"]["wheel"]["packages"] == ["dcji_pin"]  # all of it
    cmake = (ROOT / "CMakeLists.txt").read_text()
    for folder in ("urdf", "models"):
        assert (ROOT / folder).is_dir()
        assert re.search(rf"install\(DIRECTORY {folder}/ DESTINATION dcji_pin/{folder}\b",
                         cmake), folder


def test_the_kernel_source_is_in_the_sdist():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    excluded = config["tool"]["scikit-build"]["sdist"]["exclude"]
    # anchored at the root: a bare "results" would drop the dcji_pin/results package too
    assert all(p.startswith("/") for p in excluded), excluded
    assert not {p.strip("/") for p in excluded} & {"src", "CMakeLists.txt", "urdf", "models",
                                                    "dcji_pin"}
    assert "src/kernel.cpp" in (ROOT / "CMakeLists.txt").read_text()
