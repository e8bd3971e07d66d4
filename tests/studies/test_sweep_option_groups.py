"""A sweep file's [options.<group>] sub-tables: axes of a group's fields, the task's options."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from dcji_pin.errors import SweepError
from dcji_pin.planning.optimize import OptimizeOptions
from dcji_pin.planning.state_constraints import EnforceOptions
from dcji_pin.studies.sweep import parse_sweep
from dcji_pin.studies.sweep.tasks import options_of

DOC = {"model": "trident_snake_body", "goals": {"x": 0.1, "y": 0.0, "theta": 0.0}}


def test_group_tables_are_axes_of_the_tasks_options():
    sweep = parse_sweep({**DOC, "options": {"steps": 60,
                                            "minimize": {"max_iterations": [50, 100]},
                                            "enforce": {"method": "nullspace"}}})
    assert len(sweep.tasks) == 2
    got = [options_of(t.params) for t in sweep.tasks]
    assert [o.minimize for o in got] == [OptimizeOptions(max_iterations=50),
                                         OptimizeOptions(max_iterations=100)]
    assert all(o.enforce == EnforceOptions(method="nullspace") and o.steps == 60 for o in got)


def test_a_flat_groups_table_is_its_flat_keys():
    flat = parse_sweep({**DOC, "options": {"tol_continuous": 1e-7, "steps": 60}})
    table = parse_sweep({**DOC, "options": {"certification": {"tol_continuous": 1e-7},
                                            "continuation": {"steps": 60}}})
    assert [t.id for t in table.tasks] == [t.id for t in flat.tasks]   # the same identity
    assert options_of(table.tasks[0].params).tol_continuous == 1e-7


@pytest.mark.parametrize("options, key", [
    ({"minimize": {"iterations": 5}}, "options.minimize.iterations"),
    ({"certification": {"tol": 1e-9}}, "options.certification.tol"),
    ({"tol": 1e-9, "continuation": {"tol": 1e-8}}, "options.tol"),
    ({"minimize": {"max_iterations": []}}, "options.minimize.max_iterations"),
])
def test_bad_group_keys_are_named(options, key):
    with pytest.raises(SweepError) as exc:
        parse_sweep({**DOC, "options": options})
    assert exc.value.key == key


def test_a_bad_group_value_is_an_options_error():
    with pytest.raises(SweepError, match=r"enforce\.method"):
        parse_sweep({**DOC, "options": {"enforce": {"method": "penalty"}}})
    with pytest.raises(SweepError, match=r"enforce\.factor"):
        parse_sweep({**DOC, "options": {"enforce": {"factor": "two"}}})


def test_a_task_with_a_group_table_runs_and_its_row_names_the_group():
    from dcji_pin.studies.sweep.store import _flat_options
    from dcji_pin.studies.sweep.tasks import run_task

    sweep = parse_sweep({**DOC, "options": {"steps": 40, "optimize": "energy",
                                            "minimize": {"max_iterations": 30}}})
    task = sweep.tasks[0]
    row = run_task({"index": task.index, "id": task.id, "params": task.params})
    assert row["success"], row["error_message"]
    assert _flat_options(json.loads(row["options"])) == {
        "minimize.max_iterations": 30, "optimize": "energy", "steps": 40}
