"""The README's commands and code stay true: its Python example runs, its quick start matches CI."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_python_api_example_runs(tmp_path):
    section = README[README.index("### The Python API in ten lines"):]
    code = section.split("```python", 1)[1].split("```", 1)[0]
    (tmp_path / "out").mkdir()
    (tmp_path / "example.py").write_text(code, encoding="utf-8")
    proc = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out" / "plan" / "results.json").is_file()
    assert (tmp_path / "out" / "view.html").stat().st_size > 10_000
    final_error = float(proc.stdout.strip().splitlines()[-1].split()[0])
    assert final_error < 1e-9


def test_quick_start_commands_are_the_ones_ci_runs():
    quick = README[README.index("## Quick start"):README.index("## What it does")]
    blocks = [b.split("```", 1)[0].strip() for b in quick.split("```bash")[1:]]
    assert len(blocks) == 2
    assert blocks[0].endswith("pip install . && dcji-pin paper --out paper-results")
    assert blocks[1].endswith('pip install ".[test]" && pytest -q')
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert 'pip install -q ".[test]" && pytest -q' in ci
