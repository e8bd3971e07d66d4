"""The README stays true: its Python example runs, its model file is the bundled one, its
quick start is what CI runs."""

import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

import dcji_pin

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _section(title: str) -> str:
    start = README.index(f"\n## {title}\n")
    end = README.find("\n## ", start + 1)
    return README[start:end if end >= 0 else None]


def _blocks(text: str, lang: str) -> list[str]:
    return [b.split("```", 1)[0].strip("\n") for b in text.split(f"```{lang}\n")[1:]]


def test_python_api_example_runs_in_ten_lines(tmp_path):
    (code,) = _blocks(_section("The Python API in ten lines"), "python")
    assert len([line for line in code.splitlines() if line.strip()]) <= 10
    (tmp_path / "example.py").write_text(code, encoding="utf-8")
    proc = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "out" / "plan" / "results.json").read_text())
    loaded, planned = (float(x) for x in proc.stdout.strip().splitlines()[-1].split())
    # what was saved reads back bit for bit, and it is the plan's own final error
    assert loaded == planned == summary["final_error"]
    assert planned < 1e-9
    assert summary["goal"] == [0.5, 0.5, 3.14159]


def test_readme_model_file_is_the_bundled_diff_drive(tmp_path):
    (toml,) = _blocks(_section("A model file"), "toml")
    (tmp_path / "models").mkdir()
    shutil.copytree(ROOT / "urdf", tmp_path / "urdf")
    (tmp_path / "models" / "readme.toml").write_text(toml, encoding="utf-8")
    ours = dcji_pin.load(tmp_path / "models" / "readme.toml")
    shipped = dcji_pin.load("diff_drive")
    assert (ours.nq, ours.nv, ours.l, ours.m, ours.r) == (shipped.nq, shipped.nv, 3, 2, 3)
    p, q = (dcji_pin.Problem.from_system(s) for s in (ours, shipped))
    for name in ("goal", "c0", "lam0"):
        np.testing.assert_array_equal(getattr(p, name), getattr(q, name))
    assert (p.basis.family, p.basis.T, p.basis.s, p.basis.normalized) == \
        (q.basis.family, q.basis.T, q.basis.s, q.basis.normalized)
    rng = np.random.default_rng(7)
    for _ in range(5):
        c = rng.uniform(-2.0, 2.0, ours.nv)
        qa, qb = ours.robot.q_from_coordinates(c), shipped.robot.q_from_coordinates(c)
        for matrix in ("A", "G", "M"):
            np.testing.assert_allclose(getattr(ours, matrix)(qa), getattr(shipped, matrix)(qb),
                                       rtol=0, atol=1e-12, err_msg=matrix)


def test_quick_start_commands_are_the_ones_ci_runs():
    blocks = _blocks(_section("Quick start"), "bash")
    assert blocks == ["pip install . && dcji-pin paper --out paper-results", "bash .ci/run"]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    # what the README says the second command does
    for step in ("apt-get install -y", "chromium", "python3 -m venv", '".[test,docs,bench]"',
                 "pytest -q", "mkdocs build --strict", "python -m build",
                 "dcji-pin paper --out"):
        assert step in ci, step


def test_plan_examples_run_as_written(tmp_path):
    (block,) = _blocks(_section("`dcji-pin plan`"), "bash")
    commands = [shlex.split(line.split("#", 1)[0]) for line in block.splitlines() if line.strip()]
    assert len(commands) >= 3 and all(c[0] == "dcji-pin" for c in commands)
    shutil.copytree(ROOT / "models", tmp_path / "models")  # `models/diff_drive.toml` ...
    shutil.copytree(ROOT / "urdf", tmp_path / "urdf")      # ... names ../urdf/
    for command in commands:
        extra = ["--quiet", "--no-plots"] if command[1] == "plan" else []
        proc = subprocess.run([sys.executable, "-m", "dcji_pin", *command[1:], *extra],
                              cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, f"{command}: {proc.stderr}"
    assert (tmp_path / "parking" / "results.json").is_file()
    assert (tmp_path / "plan.html").stat().st_size > 10_000


def test_paper_table_is_what_dcji_pin_paper_computes(tmp_path):
    rows = [line.strip("|").split("|") for line in _section("The paper").splitlines()
            if line.startswith("| body") or line.startswith("| joint")]
    assert len(rows) == 4
    proc = subprocess.run([sys.executable, "-m", "dcji_pin", "paper", "--no-variants",
                           "--out", str(tmp_path / "paper")], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    cases = json.loads((tmp_path / "paper" / "results.json").read_text())["cases"]
    got = {(c["inputs"], c["inverse"]): c for c in cases if not c["variant"]}
    for inputs, inverse, paper_length, length, paper_area, area, rollouts in rows:
        case = got[(inputs.split()[0], inverse.strip())]
        assert float(paper_length) == round(case["paper_length"], 6)
        assert float(paper_area) == round(case["paper_area"], 6)
        assert float(length) == round(case["length"], 6)
        assert float(area) == round(case["area"], 6)
        assert int(rollouts) == case["rollouts"]


def _table_rows(text: str, header_start: str) -> list[list[str]]:
    """The body rows of the first Markdown table in ``text`` whose header row starts with
    ``header_start``, each as its stripped cells."""
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith(header_start))
    rows = []
    for line in lines[i + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split(" | ")])
    return rows


def test_success_table_is_the_performance_pages():
    """The README's success table is the one python -m benchmarks generated (the
    performance page), for every model the benchmark plans; so is TIAGo's rollout count."""
    page = (ROOT / "docs" / "performance.md").read_text(encoding="utf-8")
    generated = {(r[0], r[2]): r[3] for r in _table_rows(page, "| model | goal region | inverse")}
    ours = _table_rows(_section("Success on random goals"), "| model | goal region | DC | MP")
    assert {r[0].strip("`") for r in ours} == {m for m, _ in generated}
    for row in ours:
        model = row[0].strip("`")
        assert (row[2], row[3]) == (generated[model, "DC"], generated[model, "MP"]), model
    tiago = next(line for line in page.splitlines()
                 if line.startswith("| Robustness | TIAGo DC ≤ 60 rollouts"))
    rollouts = tiago.rstrip(" |").rsplit("|", 1)[1].strip()        # "47 rollouts"
    assert f"in {rollouts}" in _section("Success on random goals")


def test_the_energy_claim_is_the_generated_pages():
    """The README's minimum-energy claim (IPOPT's optimum, in less time than its set-up and
    solve from λ = 0) is what python -m benchmarks.bench_energy measured: the targets of
    docs/optimization.md's generated block, for the body inputs (where IPOPT converges)."""
    section = _section("Obstacles, limits, bounds, minimum energy")
    assert "in less time than IPOPT's set-up and solve from λ = 0" in " ".join(section.split())
    page = (ROOT / "docs" / "optimization.md").read_text(encoding="utf-8")
    block = page.split("<!-- bench_energy:begin -->")[1].split("<!-- bench_energy:end -->")[0]
    for target in ("body: E within 1 % of IPOPT's optimum",
                   'body: plan(optimize="energy") in less time than IPOPT symbolic, exact '
                   "Hessian from λ = 0, set-up + solve",
                   "body: end point exact (grid ≤ 1e-9, continuous ≤ 1e-6)"):
        line = next(x for x in block.splitlines() if x.startswith(f"Target: {target}:"))
        assert line.startswith(f"Target: {target}: met ("), line
