"""The sweep file (axes, grid, random goals, task identity) and the CLI's bad-input path:
one line on stderr, exit code 2, nothing written."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from dcji_pin.cli import main
from dcji_pin.errors import SweepError
from dcji_pin.studies.sweep import parse_sweep, read_sweep, task_id

GOOD = """
model = "trident_snake_body"
inverse = ["dc", "mp"]
harmonics = [1, 2]
[goals]
x = [-0.6, 0.6, 3]
y = [0.0, 0.5, 2]
theta = "pi/2"
[options]
steps = [40, 60]
"""


def _write(tmp_path, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_grid_is_the_product_of_the_axes(tmp_path):
    sweep = read_sweep(_write(tmp_path, GOOD))
    assert sweep.output_names == ("x", "y", "theta")
    assert len(sweep.tasks) == 3 * 2 * 1 * 2 * 2 * 2
    goals = {tuple(t.params["goal"]) for t in sweep.tasks}
    assert goals == {(x, y, math.pi / 2) for x in (-0.6, 0.0, 0.6) for y in (0.0, 0.5)}
    # the inverse varies fastest: DC and MP of one goal are neighbours
    assert [t.params["inverse"] for t in sweep.tasks[:4]] == ["dc", "mp", "dc", "mp"]
    assert {t.params["harmonics"] for t in sweep.tasks} == {1, 2}
    assert {t.params["options"]["steps"] for t in sweep.tasks} == {40, 60}
    assert [t.index for t in sweep.tasks] == list(range(len(sweep.tasks)))
    assert len({t.id for t in sweep.tasks}) == len(sweep.tasks)


def test_random_goals_are_seeded_and_in_the_box():
    doc = {"model": "trident_snake_body",
           "goals": {"random": 200, "seed": 7, "low": [-0.6, -0.6, "-pi"],
                     "high": [0.6, 0.6, "pi"]}}
    a, b = parse_sweep(doc), parse_sweep(doc)
    goals = np.array([t.params["goal"] for t in a.tasks])
    assert goals.shape == (200, 3)
    assert np.array_equal(goals, np.array([t.params["goal"] for t in b.tasks]))
    assert np.all(np.abs(goals[:, :2]) <= 0.6) and np.all(np.abs(goals[:, 2]) <= math.pi)
    assert goals[:, 2].min() < -2.5 and goals[:, 2].max() > 2.5  # spread over the box
    other = parse_sweep({**doc, "goals": {**doc["goals"], "seed": 8}})
    assert other.id != a.id


def test_task_id_is_a_hash_of_the_canonical_parameters():
    params = {"model": "m", "goal": [0.1, 0.2], "T": None, "harmonics": 2, "inverse": "dc",
              "options": {"steps": 40}}
    canonical = ('{"T":null,"goal":[0.1,0.2],"harmonics":2,"inverse":"dc","model":"m",'
                 '"options":{"steps":40}}')
    assert task_id(params) == hashlib.sha256(canonical.encode()).hexdigest()[:16]
    assert task_id(dict(reversed(list(params.items())))) == task_id(params)
    assert task_id({**params, "goal": [0.1, 0.2 + 1e-16 * 2]}) != task_id(params)
    assert json.loads(canonical) == params


@pytest.mark.parametrize("text, key", [
    ("speed = [1, 2]\n" + GOOD, "speed"),  # unknown axis
    (GOOD + "speed = 1\n", "options.speed"),  # unknown planner option (in [options])
    (GOOD.replace('theta = "pi/2"', 'theta = "pi/2"\nz = [0, 1, 2]'), "goals.z"),
    (GOOD.replace("x = [-0.6, 0.6, 3]", "x = [-0.6, 0.6, 0]"), "goals.x"),  # empty grid
    (GOOD.replace('theta = "pi/2"', ""), "goals.theta"),  # a grid names every coordinate
    (GOOD.replace('inverse = ["dc", "mp"]', "inverse = []"), "inverse"),
    (GOOD.replace('inverse = ["dc", "mp"]', 'inverse = ["dc", "pinv"]'), "inverse"),
    (GOOD.replace("harmonics = [1, 2]", "T = [2.0, -1.0]"), "T"),
    (GOOD.replace("steps = [40, 60]", "steps = [40, 0]"), "options"),
    (GOOD.replace('model = "trident_snake_body"', 'model = "no_such_robot"'), "model"),
    ("model = 'trident_snake_body'\n[goals]\nrandom = 0\nlow = [0,0,0]\nhigh = [1,1,1]\n",
     "goals.random"),
    ("not toml = = 1", ""),
])
def test_bad_sweep_file_one_line_exit_2_nothing_written(tmp_path, capsys, text, key):
    path = _write(tmp_path, text)
    with pytest.raises(SweepError) as info:
        read_sweep(path)
    assert info.value.key == key
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dcji-pin: error: ")
    assert not out.exists()


@pytest.mark.parametrize("address", ["localhost:8786", "tcp://127.0.0.1:9"])
def test_bad_scheduler_one_line_exit_2_nothing_written(tmp_path, capsys, address):
    path = _write(tmp_path, GOOD)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and address in err and "scheduler" in err
    assert not out.exists()


def test_output_folder_of_something_else_is_refused(tmp_path, capsys):
    path = _write(tmp_path, GOOD)
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 2
    assert "not a sweep folder" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["mine.txt"]
    assert main(["sweep", "--summary", str(out)]) == 2
