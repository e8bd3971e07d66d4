"""``dcji-pin view DIR --html FILE`` on hand-written result folders, and its user errors."""

from __future__ import annotations

import base64
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import umsgpack

import dcji_pin
from dcji_pin.cli import main
from dcji_pin.display import viewer
from dcji_pin.motion.trajectory import Trajectory

MODELS = Path(__file__).resolve().parents[2] / "models"


@pytest.fixture(scope="module")
def robot():
    return dcji_pin.load("trident_snake_body").robot


def line_trajectory(robot, end_xy, n: int = 21, names=None) -> Trajectory:
    """A straight move from (0, 0) to end_xy in 1 s, joints waving."""
    t = np.linspace(0.0, 1.0, n)
    c = np.zeros((n, robot.nv))
    c[:, 0], c[:, 1] = end_xy[0] * t, end_xy[1] * t
    c[:, 3] = 0.3 * np.sin(2 * np.pi * t)
    return Trajectory(t=t, c=c, u=np.zeros((n, 3)),
                      coordinate_names=tuple(names or robot.coordinate_names),
                      input_names=("u1", "u2", "u3"))


def page_commands(html: str) -> list[dict]:
    """The meshcat commands of a page (base64 data: URLs), decoded."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def final_base_position(html: str, k: int = 0) -> np.ndarray:
    """(x, y) of motion k's body plate at its last keyframe in a page's animation."""
    (anim,) = [c for c in page_commands(html) if c["type"] == "set_animation"]
    clip = next(a["clip"] for a in anim["animations"]  # the plate, on the body axis
                if a["path"] == f"/meshcat/motions/{k}/robot/visuals/body_3")
    track = next(t for t in clip["tracks"] if t["name"] == ".position")
    return np.array(track["keys"][-1]["value"][:2])


def motion_count(html: str) -> int:
    paths = {c["path"] for c in page_commands(html) if c["type"] == "set_object"}
    return len({p.split("/")[3] for p in paths if p.startswith("/meshcat/motions/")})


def goal_arrows(html: str) -> list[np.ndarray]:
    """(x, y, heading) of each base-pose goal marker in a page."""
    out = []
    for c in page_commands(html):
        if c["type"] == "set_transform" and c["path"].endswith("/arrow"):
            M = np.array(c["matrix"]).reshape(4, 4).T
            out.append(np.array([M[0, 3], M[1, 3], np.arctan2(M[1, 0], M[0, 0])]))
    return out


def plan_folder(tmp_path: Path, robot, model: str, end=(0.3, 0.1)) -> Path:
    folder = tmp_path / "plan"
    folder.mkdir()
    line_trajectory(robot, end).to_csv(folder / "trajectory.csv")
    (folder / "results.json").write_text(json.dumps(
        {"model": model, "trajectory": "trajectory.csv", "iterations": 7,
         "goal": [end[0], end[1], 0.0]}))
    return folder


def paper_folder(tmp_path: Path, robot) -> Path:
    folder = tmp_path / "paper"
    folder.mkdir()
    line_trajectory(robot, (0.5, 0.0)).to_csv(folder / "body_DC.csv")
    line_trajectory(robot, (0.0, 0.4)).to_csv(folder / "joint_DC.csv")
    cases = [{"name": "body-DC", "model": "trident_snake_body", "inputs": "body",
              "inverse": "DC", "trajectory": "body_DC.csv"},
             {"name": "joint-DC", "model": "trident_snake_joint", "inputs": "joint",
              "inverse": "DC", "trajectory": "joint_DC.csv"}]
    (folder / "results.json").write_text(json.dumps({"problem": {"goal": [0.5, 0.4, 1.0]},
                                                     "cases": cases}))
    return folder


def run_view(args: list[str], capsys) -> tuple[int, str, str]:
    code = main(["view", *args])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code: int, err: str, *fragments: str) -> None:
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dcji-pin: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


# ----------------------------------------------------------------------------- --html
@pytest.mark.parametrize("model", ["absolute", "bundled", "next-to-results"])
def test_plan_result_writes_the_page(robot, tmp_path, capsys, model):
    if model == "absolute":
        name = str(MODELS / "trident_snake_body.toml")
    elif model == "bundled":
        name = "trident_snake_body"
    else:
        name = "../model_copy/body.toml"  # relative to the result folder, not the cwd
        copy = tmp_path / "model_copy"
        copy.mkdir()
        text = (MODELS / "trident_snake_body.toml").read_text()
        urdf = (MODELS.parent / "urdf" / "trident_snake.urdf").as_posix()
        (copy / "body.toml").write_text(text.replace('"../urdf/trident_snake.urdf"', f'"{urdf}"'))
    folder = plan_folder(tmp_path, robot, name, end=(0.3, 0.1))
    out_file = tmp_path / "out" / "view.html"
    out_file.parent.mkdir()
    code, out, err = run_view([str(folder), "--html", str(out_file), "--fps", "10"], capsys)
    assert code == 0, err
    assert out.strip() == str(out_file)
    html = out_file.read_text()
    assert html.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in html
    np.testing.assert_allclose(final_base_position(html), [0.3, 0.1], atol=1e-9)
    assert [p.name for p in out_file.parent.iterdir()] == ["view.html"]  # no temp file left


def test_paper_result_picks_a_case(robot, tmp_path, capsys):
    folder = paper_folder(tmp_path, robot)
    first, second = tmp_path / "first.html", tmp_path / "second.html"
    assert run_view([str(folder), "--html", str(first)], capsys)[0] == 0
    assert run_view([str(folder), "--case", "joint-DC", "--html", str(second)], capsys)[0] == 0
    np.testing.assert_allclose(final_base_position(first.read_text()), [0.5, 0.0], atol=1e-9)
    np.testing.assert_allclose(final_base_position(second.read_text()), [0.0, 0.4], atol=1e-9)
    assert motion_count(first.read_text()) == motion_count(second.read_text()) == 1
    np.testing.assert_allclose(goal_arrows(first.read_text()), [[0.5, 0.4, 1.0]], atol=1e-12)


def test_several_cases_and_folders_share_one_scene(robot, tmp_path, capsys):
    paper = paper_folder(tmp_path, robot)
    both = tmp_path / "both.html"
    code, _, err = run_view([str(paper), "--case", "joint-DC", "--case", "body-DC",
                             "--html", str(both)], capsys)
    assert code == 0, err
    html = both.read_text()
    assert motion_count(html) == 2
    # in the order asked for, one goal marker for the shared goal
    np.testing.assert_allclose(final_base_position(html, 0), [0.0, 0.4], atol=1e-9)
    np.testing.assert_allclose(final_base_position(html, 1), [0.5, 0.0], atol=1e-9)
    assert len(goal_arrows(html)) == 1
    # a plan folder and a paper folder together: the plan's motion and the paper's cases
    plan = plan_folder(tmp_path, robot, "trident_snake_body", end=(0.3, 0.1))
    mixed = tmp_path / "mixed.html"
    code, _, err = run_view([str(plan), str(paper), "--case", "body-DC", "--html", str(mixed)],
                            capsys)
    assert code == 0, err
    html = mixed.read_text()
    assert motion_count(html) == 2
    np.testing.assert_allclose(final_base_position(html, 0), [0.3, 0.1], atol=1e-9)
    np.testing.assert_allclose(final_base_position(html, 1), [0.5, 0.0], atol=1e-9)
    np.testing.assert_allclose(sorted(map(tuple, goal_arrows(html))),
                               [[0.3, 0.1, 0.0], [0.5, 0.4, 1.0]], atol=1e-12)
    assert "dcji-pin: plan, paper/body-DC" in html  # the page's title names them


def test_columns_named_otherwise_are_taken_in_order_with_a_note(robot, tmp_path, capsys):
    folder = tmp_path / "renamed"
    folder.mkdir()
    names = ["x", "y", "theta", "phi1", "phi2", "phi3"]
    line_trajectory(robot, (0.2, 0.2)).to_csv(folder / "t.csv", coordinate_names=names)
    (folder / "results.json").write_text(json.dumps({"model": "trident_snake_body",
                                                     "trajectory": "t.csv"}))
    code, _, err = run_view([str(folder), "--html", str(tmp_path / "v.html")], capsys)
    assert code == 0 and "note: columns" in err and "phi1" in err


# ----------------------------------------------------------------------------- user errors
def test_unknown_case_lists_the_valid_ones(robot, tmp_path, capsys):
    folder = paper_folder(tmp_path, robot)
    code, _, err = run_view([str(folder), "--case", "nope", "--html", str(tmp_path / "x.html")],
                            capsys)
    assert_one_line_error(code, err, "no case 'nope'", "body-DC, joint-DC")
    assert not (tmp_path / "x.html").exists()


def test_missing_folder_results_file_and_bad_json(robot, tmp_path, capsys):
    html = str(tmp_path / "x.html")
    code, _, err = run_view([str(tmp_path / "nowhere"), "--html", html], capsys)
    assert_one_line_error(code, err, "nowhere", "no such result folder")

    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = run_view([str(empty), "--html", html], capsys)
    assert_one_line_error(code, err, "results.json", "no such file")

    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "results.json").write_text('{"model": "trident_snake_body",')
    code, _, err = run_view([str(bad), "--html", html], capsys)
    assert_one_line_error(code, err, "results.json", "not valid JSON", "line 1")

    (bad / "results.json").write_text('["a list"]')
    code, _, err = run_view([str(bad), "--html", html], capsys)
    assert_one_line_error(code, err, "must hold a JSON object")

    (bad / "results.json").write_text('{"iterations": 3}')
    code, _, err = run_view([str(bad), "--html", html], capsys)
    assert_one_line_error(code, err, "neither a plan result")
    assert not Path(html).exists()


def test_missing_csv_unknown_model_and_wrong_columns(robot, tmp_path, capsys):
    html = str(tmp_path / "x.html")
    folder = plan_folder(tmp_path, robot, "trident_snake_body")
    (folder / "trajectory.csv").unlink()
    code, _, err = run_view([str(folder), "--html", html], capsys)
    assert_one_line_error(code, err, "trajectory.csv", "no such trajectory file")

    line_trajectory(robot, (0.1, 0.1)).to_csv(folder / "trajectory.csv")
    (folder / "results.json").write_text(json.dumps({"model": "no_such_model",
                                                     "trajectory": "trajectory.csv"}))
    code, _, err = run_view([str(folder), "--html", html], capsys)
    assert_one_line_error(code, err, "no_such_model")

    (folder / "results.json").write_text(json.dumps({"model": "trident_snake_body"}))
    code, _, err = run_view([str(folder), "--html", html], capsys)
    assert_one_line_error(code, err, "'trajectory' must be a non-empty string")

    (folder / "results.json").write_text(json.dumps({"model": "trident_snake_body",
                                                     "trajectory": "trajectory.csv",
                                                     "goal": "north"}))
    code, _, err = run_view([str(folder), "--html", html], capsys)
    assert_one_line_error(code, err, "'goal' must be a list of numbers")

    (folder / "results.json").write_text(json.dumps({"model": "trident_snake_body",
                                                     "trajectory": "trajectory.csv",
                                                     "goal": [1.0, 2.0]}))
    code, _, err = run_view([str(folder), "--html", html], capsys)
    assert_one_line_error(code, err, "the goal has 2 values")

    short = Trajectory(t=np.array([0.0, 1.0]), c=np.zeros((2, 3)), u=np.zeros((2, 3)),
                       coordinate_names=("x", "y", "theta"), input_names=("u1", "u2", "u3"))
    short.to_csv(folder / "trajectory.csv")
    (folder / "results.json").write_text(json.dumps({"model": "trident_snake_body",
                                                     "trajectory": "trajectory.csv"}))
    code, _, err = run_view([str(folder), "--html", html], capsys)
    assert_one_line_error(code, err, "3 coordinate columns", "the model has 6")
    assert not Path(html).exists()


def test_unwritable_output_and_bad_fps(robot, tmp_path, capsys):
    folder = plan_folder(tmp_path, robot, "trident_snake_body")
    code, _, err = run_view([str(folder), "--html", str(tmp_path / "no" / "dir" / "v.html")],
                            capsys)
    assert_one_line_error(code, err, "cannot write")
    with pytest.raises(SystemExit) as info:
        main(["view", str(folder), "--fps", "0", "--html", str(tmp_path / "v.html")])
    assert info.value.code == 2
    assert "--fps" in capsys.readouterr().err


def test_missing_meshcat_says_how_to_install(robot, tmp_path, capsys, monkeypatch):
    folder = plan_folder(tmp_path, robot, "trident_snake_body")
    monkeypatch.setitem(sys.modules, "meshcat", None)
    code, _, err = run_view([str(folder), "--html", str(tmp_path / "v.html")], capsys)
    assert_one_line_error(code, err, "meshcat", "pip install meshcat")
    assert not (tmp_path / "v.html").exists()


def test_a_car_result_with_a_four_value_goal_is_shown(tmp_path):
    """The car's output is (x, y, theta, steering): its goal marker is the pose part."""
    folder = tmp_path / "car"
    assert main(["plan", "car", "--quiet", "--no-plots", "--out", str(folder)]) == 0
    page = tmp_path / "car.html"
    assert main(["view", str(folder), "--html", str(page)]) == 0
    assert page.read_text().startswith("<!DOCTYPE html>")
    system = dcji_pin.load("car")
    goal = viewer.Goal.of_output(system, [0.6, 0.35, 0.1, 0.2])
    assert goal.kind == "base_pose" and goal.value == (0.6, 0.35, 0.1)
    tiago = dcji_pin.load("tiago")
    assert viewer.Goal.of_output(tiago, [1.0, 0.2, 0.9]).kind == "frame_position"
