"""A reduced `dcji-pin paper` (few RK4 steps, no variants): the fidelity targets still hold."""

import csv
import json

import pytest

from dcji_pin.cli import main
from dcji_pin.studies.paper import PAPER_TABLES, run_paper


@pytest.fixture(scope="module")
def report():
    return run_paper(steps=40, variants=False)


def test_fidelity_targets(report):
    checks = report.checks()
    assert all(checks.values()), [k for k, v in checks.items() if not v]
    for c in report.cases:
        paper = PAPER_TABLES[(c.inputs, c.inverse)]
        assert abs(c.length / paper["length"] - 1) < 0.01
        assert c.result.final_error < 1e-6


def test_dc_is_shorter_and_closer_to_the_segment(report):
    for inputs in ("body", "joint"):
        mp, dc = report.cell(inputs, "MP"), report.cell(inputs, "DC")
        assert 2 ** 0.5 / 2 < dc.length < mp.length
        assert mp.area / dc.area >= 2


def test_written_results(report, tmp_path):
    out = report.write(tmp_path / "paper", figures=True)
    data = json.loads((out / "results.json").read_text())
    assert len(data["cases"]) == 4
    for case in data["cases"]:
        assert {"inputs", "inverse", "length", "area", "final_error", "iterations", "seconds",
                "trajectory"} <= set(case)
        assert case["inputs"] in ("body", "joint") and case["inverse"] in ("MP", "DC")
        with open(out / case["trajectory"]) as fh:
            rows = list(csv.reader(fh))
        assert rows[0] == ["t", "x", "y", "theta", "phi1", "phi2", "phi3", "u1", "u2", "u3"]
        last = [float(v) for v in rows[-1]]
        assert abs(last[1] - 0.5) < 1e-6 and abs(last[2] - 0.5) < 1e-6
        assert abs(last[3] - 3.141592653589793) < 1e-6  # θ continuous: π, not −π
    for name in ("figure2.png", "figure3.png", "figure2.svg", "table.txt"):
        assert (out / name).stat().st_size > 0
    assert "Table 1" in (out / "table.txt").read_text()


def test_cli_paper_quick(tmp_path, capsys):
    code = main(["paper", "--out", str(tmp_path / "p"), "--steps", "30", "--no-variants",
                 "--no-figures", "--quiet"])
    out = capsys.readouterr().out
    assert code == 0
    assert "Table 2" in out and "Fidelity targets: 20/20 met" in out
    assert (tmp_path / "p" / "results.json").is_file()


def test_cli_paper_bad_steps(tmp_path, capsys):
    code = main(["paper", "--out", str(tmp_path / "p"), "--steps", "0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "steps" in err[0]
    assert not (tmp_path / "p").exists()
