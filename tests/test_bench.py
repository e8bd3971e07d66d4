"""``scripts/bench.py --quick`` runs and writes a JSON whose records are complete and consistent.

No timing thresholds: the numbers are checked for being finite and for agreeing with each other
(a ratio is its quotient, a relative difference is its quotient minus one, a converged plan is
below its tolerance, the closed-form rollout agrees with the generic one, the recommended step
count follows from the accuracy table).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from dcji_pin.rollout import DEFAULT_STEPS

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench.py"
SECTIONS = {"machine", "settings", "schemes", "targets", "homotopy_settings", "rollout_cost",
            "stage_cost", "profile", "steps_accuracy", "experiment", "baseline",
            "same_steps_as_baseline", "scaling"}


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "x.json"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--json", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text()), proc.stdout


def finite(*values) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def test_sections_and_tables(bench):
    data, stdout = bench
    assert SECTIONS <= set(data)
    assert data["settings"]["quick"] is True
    assert data["machine"]["cores"] >= 1 and data["machine"]["cpu"]
    for title in ("### Schemes", "### One rollout", "### Accuracy against the step count",
                  "### Whole experiment", "### Scaling of one rollout"):
        assert title in stdout


def test_scheme_records(bench):
    data, _ = bench
    records = data["schemes"]
    cells = {tuple(c) for c in data["settings"]["cells"]}
    assert cells and {(r["inputs"], r["inverse"]) for r in records} == cells
    for cell in cells:
        mine = [r for r in records if (r["inputs"], r["inverse"]) == cell]
        assert sorted(r["scheme"] for r in mine) == ["euler", "flow", "flow_limit", "homotopy"]
        by = {r["scheme"]: r for r in mine}
        assert by["flow_limit"]["length_rel_diff"] == 0.0
        assert by["flow_limit"]["options"]["flow_rtol"] == data["settings"]["flow_limit_rtol"]
        assert by["euler"]["options"]["gamma_dtheta"] == 0.1
        # the flow at its default tolerance reaches the same limit; Euler's γΔθ = 0.1 does not
        assert abs(by["flow"]["length_rel_diff"]) < 1e-6
        assert abs(by["euler"]["length_rel_diff"]) > 10 * abs(by["flow"]["length_rel_diff"])
        assert by["homotopy"]["rollouts"] < by["flow"]["rollouts"]
    for r in records:
        assert finite(r["seconds"], r["final_error"], r["length"], r["area"],
                      r["length_flow_limit"], r["length_rel_diff"], r["area_rel_diff"])
        assert r["seconds"] > 0 and r["rollouts"] >= 1 and r["steps"] == data["settings"]["steps"]
        assert r["converged"] == (r["final_error"] < r["tol"])
        assert r["converged"]  # every scheme converges on the paper's problem
        assert r["length_rel_diff"] == pytest.approx(r["length"] / r["length_flow_limit"] - 1,
                                                     rel=1e-12, abs=1e-15)
        assert r["area_rel_diff"] == pytest.approx(r["area"] / r["area_flow_limit"] - 1,
                                                   rel=1e-12, abs=1e-15)


def test_targets_follow_the_homotopy_records(bench):
    data, _ = bench
    homotopy = {(r["inputs"], r["inverse"]): r for r in data["schemes"]
                if r["scheme"] == "homotopy"}
    assert len(data["targets"]) == len(homotopy)
    for t in data["targets"]:
        r = homotopy[(t["inputs"], t["inverse"])]
        assert t["rollouts"] == r["rollouts"] and t["final_error"] == r["final_error"]
        assert t["rollouts_ok"] == (r["rollouts"] <= 40)
        assert t["length_ok"] == (abs(r["length_rel_diff"]) <= 1e-4)
        assert t["error_ok"] == (r["final_error"] < 1e-9)
        assert t["met"] == (t["rollouts_ok"] and t["length_ok"] and t["error_ok"])


def test_homotopy_settings(bench):
    data, _ = bench
    homotopy = {(r["inputs"], r["inverse"]): r for r in data["schemes"]
                if r["scheme"] == "homotopy"}
    settings = data["homotopy_settings"]
    assert len({json.dumps(r["options"], sort_keys=True) for r in settings}) >= 2
    for r in settings:
        assert finite(r["length"], r["length_rel_diff"], r["final_error"])
        assert r["length_rel_diff"] == pytest.approx(r["length"] / r["length_flow_limit"] - 1,
                                                     rel=1e-12, abs=1e-15)
        if not r["options"]:  # the defaults: the same plan as the scheme table's (deterministic)
            h = homotopy[(r["inputs"], r["inverse"])]
            assert (r["rollouts"], r["length"]) == (h["rollouts"], h["length"])


def test_rollout_cost_and_agreement_with_the_closed_forms(bench):
    data, stdout = bench
    records = data["rollout_cost"]
    assert {r["robot"] for r in records} == {"trident_snake_body", "trident_snake_joint"}
    for r in records:
        assert finite(r["seconds_generic"], r["seconds_closed_form"], r["ratio"])
        assert r["seconds_generic"] > 0 and r["seconds_closed_form"] > 0
        assert r["ratio"] == pytest.approx(r["seconds_generic"] / r["seconds_closed_form"],
                                           rel=1e-12)
        assert r["s"] == 15 and r["steps"] == data["settings"]["steps"]
        agree = r["agreement"]
        assert agree["K_abs"] < 1e-10 and agree["J_rel"] < 1e-10
        assert agree["R_rel"] < 1e-10 and agree["c_abs"] < 1e-10
    for r in data["stage_cost"]:
        values = [v for k, v in r.items() if k.startswith("us_")]
        assert len(values) == 7 and finite(*values) and min(values) > 0
        # the Pinocchio calls are a part of the loop's stage (a quarter of it, so this holds
        # however noisy the machine)
        assert r["us_pinocchio_calls"] < r["us_stage_loop"]
    target = data["rollout_cost_target"]
    assert target["ratio_worst"] == max(r["ratio"] for r in records)
    assert target["met"] == (target["ratio_worst"] <= target["ratio_max"] == 1.0)
    verdict = "met" if target["met"] else "NOT met"
    assert f"Target ratio ≤ 1 for both input choices: {verdict}" in stdout
    profile = "\n".join(data["profile"])
    assert "ncalls" in profile and "rollout.py" in profile and "system.py" in profile


def test_steps_accuracy_and_the_recommendation(bench):
    data, _ = bench
    sa = data["steps_accuracy"]
    assert sa["default"] == DEFAULT_STEPS and sa["reference_steps"] == sa["steps"][-1]
    cells = {tuple(c) for c in data["settings"]["cells"]}
    assert len(sa["records"]) == len(cells) * len(sa["steps"])
    worst = {}
    for r in sa["records"]:
        assert finite(r["length"], r["area"], r["length_rel_diff"], r["area_rel_diff"])
        assert r["final_error"] < 1e-9
        if r["steps"] == sa["reference_steps"]:
            assert r["length_rel_diff"] == 0.0 and r["area_rel_diff"] == 0.0
        dev = max(abs(r["length_rel_diff"]), abs(r["area_rel_diff"]))
        worst[r["steps"]] = max(worst.get(r["steps"], 0.0), dev)
    # RK4 converges: the coarsest grid is the furthest from the finest
    assert worst[sa["steps"][0]] > worst[sa["steps"][1]] > 0
    ok = [n for n in sa["steps"][:-1] if worst[n] <= sa["rtol"]]
    assert sa["recommended"] == (min(ok) if ok else sa["reference_steps"])


def test_experiment_and_scaling(bench):
    data, _ = bench
    ex = data["experiment"]
    planning = [r["planning_seconds"] for r in ex["runs"]]
    assert len(planning) == ex["repetitions"] and finite(*planning)
    assert ex["planning_seconds_min"] == min(planning)
    assert ex["met"] == (ex["planning_seconds_median"] <= ex["target_seconds"])
    assert all(len(r["rollouts"]) == 4 for r in ex["runs"])
    sc = data["scaling"]
    for r in sc["s"]:
        assert r["s"] == 3 * (2 * r["harmonics"] + 1)
    for r in sc["s"] + sc["steps"] + sc["robots"]:
        assert finite(r["seconds"], r["seconds_K_only"], r["us_per_stage"])
        assert 0 < r["seconds_K_only"] < r["seconds"]
        assert r["us_per_stage"] == pytest.approx(1e6 * r["seconds"] / (4 * r["steps"]))
    robots = {r["robot"]: r for r in sc["robots"]}
    assert robots["trident_snake_body"]["nv"] == 6 and robots["diff_drive"]["nv"] == 5
    assert robots["diff_drive"]["nq"] == 7 and robots["diff_drive"]["m"] == 2
