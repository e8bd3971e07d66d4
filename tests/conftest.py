"""Fixtures shared by the test folders, and the tests' own helpers on the import path.

The folders mirror the package: ``robot/``, ``motion/``, ``planning/``, ``results/``,
``display/``, ``studies/``, ``cli/``; the tests of the root modules (model files, obstacles)
and the themes that cross the package (robustness, properties, packaging, docs) stand here.
The helpers ``independent`` (the tests' own integration of a plan's controls),
``scenarios`` (constrained problems) and ``toml_writer`` (small model files) are imported by
name from any folder.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

import dcji_pin

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))


@pytest.fixture(scope="session")
def diff_drive() -> dcji_pin.System:
    """The bundled differential-drive robot (models/diff_drive.toml)."""
    return dcji_pin.load("diff_drive")
