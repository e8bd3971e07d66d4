"""``python -m benchmarks --quick`` runs every study and writes a consistent page and JSON.

A smoke test, no speed thresholds: the tables are well-formed, the numbers agree with each
other (a count is at most its total, a ratio is its quotient, a relative difference is its
quotient minus one, a median lies between the extremes, a verdict line says what its numbers
say), the random goals lie in the documented regions, and the closed-form rollout agrees with
the generic one.
"""

from __future__ import annotations

import json
import math
import re
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import dcji_pin
from dcji_pin import errors
from dcji_pin.motion.rollout import DEFAULT_STEPS

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ("certified", "robustness", "schemes", "steps", "rollout")
TITLES = ("## Certified end point", "## Robustness", "## Schemes", "## The step count",
          "## One rollout")


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    proc = subprocess.run([sys.executable, "-m", "benchmarks", "--quick", "--json",
                           str(out / "b.json"), "--markdown", str(out / "b.md")],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((out / "b.json").read_text())
    return data, (out / "b.md").read_text(), data["studies"]


def finite(*values) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def verdict(met: bool) -> str:
    return "met" if met else "**not met**"


def cells(line: str) -> list[str]:
    """The cells of a Markdown table row ("\\|" is a "|" inside a cell)."""
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def test_the_page_names_its_command_machine_and_studies(bench):
    data, page, studies = bench
    assert tuple(studies) == STUDIES and data["quick"] is True
    assert page.startswith("# Performance\n")
    assert "`python -m benchmarks --quick --json" in page and "Quick run" in page
    m = data["machine"]
    assert m["cores"] >= 1 and m["cpu"] and m["date"].endswith("UTC")
    assert f"**{m['cores']} cores**" in page and f"pinocchio {m['pinocchio']}" in page
    assert m["numpy"] == np.__version__ and m["dcji_pin"] == dcji_pin.__version__
    positions = [page.index(t) for t in TITLES]
    assert positions == sorted(positions)


def test_every_table_is_well_formed(bench):
    _, page, _ = bench
    lines = page.splitlines()
    tables = 0
    for i, line in enumerate(lines):
        if line.startswith("|") and (i == 0 or not lines[i - 1].startswith("|")):
            tables += 1
            width = len(cells(line))
            assert re.fullmatch(r"\|( --- \|)+", lines[i + 1]), lines[i + 1]
            j = i + 2
            while j < len(lines) and lines[j].startswith("|"):
                assert len(cells(lines[j])) == width, lines[j]
                assert "nan" not in cells(lines[j]), lines[j]
                j += 1
            assert j > i + 2, f"a table without rows: {line}"
    assert tables >= 12


def test_the_verdicts_agree_with_the_targets_table_and_the_lines(bench):
    _, page, studies = bench
    summary = [cells(ln) for ln in page.split("## Certified end point")[0].splitlines()
               if ln.startswith("| ") and not ln.startswith(("| study", "| ---"))]
    targets = [t for s in studies.values() for t in s["targets"]]
    assert len(summary) == len(targets) >= 7
    for row, t in zip(summary, targets, strict=True):
        assert row[1].replace("\\|", "|") == t["target"]
        assert row[2] == verdict(t["met"])
        assert f"Target: {t['target']}: {verdict(t['met'])} ({t['result']})." in page


def test_certified_paper_cells(bench):
    *_, studies = bench
    p = studies["certified"]["paper"]
    assert [c["cell"] for c in p["cells"]] == ["body MP", "body DC", "joint MP", "joint DC"]
    for c in p["cells"]:
        assert c["continuous_error"] <= 1e-6 and c["final_error"] < 1e-9
        assert c["grids"][0] == DEFAULT_STEPS and c["grids"][-1] == c["steps"]
        assert c["grids"] == sorted(c["grids"]) and c["seconds_min"] <= c["seconds"]
    assert p["planning_seconds_median"] == statistics.median(p["planning_seconds"])
    assert p["worst_continuous_error"] == max(c["continuous_error"] for c in p["cells"])
    assert p["met"] == (p["planning_seconds_median"] <= 2.0
                        and p["worst_continuous_error"] <= 1e-6)
    rollouts = studies["robustness"]["paper_rollouts"]["cells"]
    assert rollouts == {c["cell"]: c["rollouts"] for c in p["cells"]}
    assert studies["robustness"]["paper_rollouts"]["met"] == all(
        v <= 40 for v in rollouts.values())


def check_summary(s: dict, runs: list[dict]) -> None:
    ok = [r for r in runs if r["success"]]
    assert s["total"] == len(runs) and s["successes"] == len(ok) <= s["total"]
    assert s["successes"] + sum(s["failures"].values()) == s["total"]
    assert s["refined"] == sum(r["refined"] for r in ok) <= s["successes"]
    if ok:
        seconds = [r["seconds"] for r in ok]
        assert min(seconds) <= s["median_seconds"] <= s["max_seconds"] == max(seconds)
        shares = [1 - r["first_grid_seconds"] / r["seconds"] for r in ok]
        assert min(shares) <= s["median_certification_share"] <= max(shares)
        assert s["max_rollouts"] == max(r["rollouts"] for r in ok)
        assert s["max_steps"] == max(r["steps"] for r in ok)


def test_certified_random_goals_and_the_replans(bench):
    *_, studies = bench
    goals = studies["certified"]["goals"]
    runs = goals["runs"]
    assert len(goals["summaries"]) == 4 and len(runs) == 4 * goals["n"]
    for s in goals["summaries"]:
        check_summary(s, [r for r in runs if (r["model"], r["inverse"]) == (s["model"],
                                                                              s["inverse"])])
    for r in runs:
        if r["success"]:
            assert r["continuous_error"] <= 1e-6 and r["steps"] >= DEFAULT_STEPS
            assert r["refined"] == (r["steps"] > DEFAULT_STEPS)
            assert r["first_grid_rollouts"] <= r["rollouts"]
            assert r["first_grid_seconds"] <= r["seconds"]
        else:  # a typed error of the package, never a success above tolerance
            assert issubclass(getattr(errors, r["failure"]), errors.DcjiError)
    replan = studies["certified"]["replan"]
    refined = [r for r in runs if r["success"] and r["refined"]]
    assert len(replan["rows"]) == min(1, len(refined))  # quick: the first refined goal
    for x in replan["rows"]:
        assert (x["model"], x["inverse"], x["index"]) == (
            x["auto"]["model"], x["auto"]["inverse"], x["auto"]["index"])
        assert x["replan"]["goal"] == x["auto"]["goal"]
        if x["replan"]["success"]:
            assert x["length_rel_diff"] == pytest.approx(
                x["auto"]["length"] / x["replan"]["length"] - 1, rel=1e-12, abs=1e-15)


def test_robustness_counts_regions_and_tiago(bench):
    *_, studies = bench
    rb = studies["robustness"]["success"]
    shipped = {p.stem for p in (Path(__file__).resolve().parents[1] / "models").glob("*.toml")}
    assert {(s["model"], s["inverse"]) for s in rb["summaries"]} == {
        (m, i) for m in shipped for i in ("dc", "mp")}
    for s in rb["summaries"]:
        assert s["met"] == (s["successes"] >= s["target"])
        assert sum(s["failures"].values()) == s["total"] - s["successes"]
    assert rb["met"] == all(s["met"] for s in rb["summaries"])
    # the goals lie in the documented regions (the same goals for DC and MP)
    runs = studies["certified"]["goals"]["runs"] + rb["failures"]
    for r in runs:
        if r["model"].startswith("trident"):
            x, y, th = r["goal"]
            assert abs(x) <= 0.6 and abs(y) <= 0.6 and abs(th) <= math.pi
    tiago = dcji_pin.load("tiago")
    from benchmarks._runner import random_goals  # the study's own sampler, checked here

    start = tiago.output(tiago.q0())
    for g in random_goals("tiago", 3):
        assert np.all(np.abs(g - start) <= 0.3)
    for name in ("diff_drive", "trident_snake_joint"):
        goals = np.array(random_goals(name, 20))
        assert np.all(np.abs(goals) <= [0.6, 0.6, math.pi]) and len(np.unique(goals)) == 60
    t = studies["robustness"]["tiago"]
    assert [r["inverse"] for r in t["rows"]] == ["dc", "mp"]
    dc = t["rows"][0]
    assert t["met"] == (dc["success"] and dc["rollouts"] <= 60)
    for r in t["rows"]:
        assert not r["success"] or r["continuous_error"] <= 1e-6


def test_schemes_against_the_flow_limit(bench):
    *_, studies = bench
    sc = studies["schemes"]
    for cell in sc["cells"]:
        mine = {r["scheme"]: r for r in sc["records"] if [r["inputs"], r["inverse"]] == cell}
        assert sorted(mine) == ["euler", "flow", "flow_limit", "homotopy"]
        assert mine["flow_limit"]["length_rel_diff"] == 0.0
        assert mine["flow_limit"]["options"]["refine"] == "replan"
        # the flow at its default tolerance reaches the same limit; Euler's γΔθ = 0.1 does not
        assert abs(mine["flow"]["length_rel_diff"]) < 1e-6
        assert abs(mine["euler"]["length_rel_diff"]) > 10 * abs(mine["flow"]["length_rel_diff"])
        assert mine["homotopy"]["rollouts"] < mine["flow"]["rollouts"]
    for r in sc["records"]:
        assert r["success"] and r["continuous_error"] <= 1e-6 and r["seconds"] > 0
        assert r["length_rel_diff"] == pytest.approx(r["length"] / r["length_flow_limit"] - 1,
                                                     rel=1e-12, abs=1e-15)
        assert r["area_rel_diff"] == pytest.approx(r["area"] / r["area_flow_limit"] - 1,
                                                   rel=1e-12, abs=1e-15)
    homotopy = {(r["inputs"], r["inverse"]): r for r in sc["records"]
                if r["scheme"] == "homotopy"}
    for t in sc["homotopy_targets"]:
        r = homotopy[tuple(t["cell"].split())]
        assert t["met"] == (r["rollouts"] <= 40 and abs(r["length_rel_diff"]) <= 1e-4
                            and r["continuous_error"] <= 1e-6)
    for r in sc["settings"]:
        if not r["options"]:  # the defaults: the same plan as the scheme table's
            h = homotopy[(r["inputs"], r["inverse"])]
            assert (r["rollouts"], r["length"]) == (h["rollouts"], h["length"])


def test_step_count_table_and_its_recommendation(bench):
    *_, studies = bench
    st = studies["steps"]
    worst = {}
    for r in st["records"]:
        assert r["final_steps"] == r["steps"]  # kept on its grid: no refinement
        if r["steps"] == st["steps"][-1]:
            assert r["length_rel_diff"] == 0.0 and r["area_rel_diff"] == 0.0
        dev = max(abs(r["length_rel_diff"]), abs(r["area_rel_diff"]))
        worst[r["steps"]] = max(worst.get(r["steps"], 0.0), dev)
    assert {int(k): v for k, v in st["worst"].items()} == worst
    n = st["steps"]
    assert worst[n[0]] > worst[n[1]] > 0  # RK4 converges: the coarsest grid is furthest
    for cell in st["cells"]:  # and its continuous error falls with the step count
        ec = [r["continuous_error"] for r in st["records"] if [r["inputs"], r["inverse"]] == cell]
        assert ec[0] > ec[-1]
    ok = [k for k in n[:-1] if worst[k] <= st["rtol"]]
    assert st["recommended"] == (min(ok) if ok else n[-1])


def test_rollout_cost_agreement_and_scaling(bench):
    *_, studies = bench
    ro = studies["rollout"]
    for r in ro["rollout_cost"]:
        assert r["ratio"] == pytest.approx(r["seconds_generic"] / r["seconds_closed_form"],
                                           rel=1e-12)
        a = r["agreement"]
        assert max(a["K_abs"], a["J_rel"], a["R_rel"], a["c_abs"]) < 1e-10
    assert ro["target"]["ratio_worst"] == max(r["ratio"] for r in ro["rollout_cost"])
    assert ro["target"]["met"] == (ro["target"]["ratio_worst"] <= 1.0)
    for r in ro["stage_cost"]:
        values = [v for k, v in r.items() if k.startswith("us_")]
        assert len(values) == 7 and finite(*values) and min(values) > 0
    sc = ro["scaling"]
    for r in sc["s"]:
        assert r["s"] == 3 * (2 * r["harmonics"] + 1)
    for r in sc["s"] + sc["steps"] + sc["robots"]:
        assert r["seconds_K_only"] > 0 and r["seconds"] > 0
        assert r["us_per_stage"] == pytest.approx(1e6 * r["seconds"] / (4 * r["steps"]))
    robots = {r["robot"]: r for r in sc["robots"]}
    assert robots["diff_drive"]["nq"] == 7 and robots["diff_drive"]["nv"] == 5


def test_a_study_runs_alone_as_a_file(tmp_path):
    out = tmp_path / "steps.md"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_steps.py"),
                           "--quick", "--markdown", str(out)],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    assert "## The step count" in text and "python -m benchmarks.bench_steps --quick" in text


def test_nothing_refers_to_the_old_script():
    hits = [str(p.relative_to(ROOT)) for d in ("dcji_pin", "docs", "tests")
            for p in (ROOT / d).rglob("*") if p.suffix in (".py", ".md")
            and p.name != "test_bench.py" and "scripts/bench.py" in p.read_text()]
    hits += ["README.md"] * ("scripts/bench.py" in (ROOT / "README.md").read_text())
    assert not hits
    assert not (ROOT / "scripts" / "bench.py").exists()
