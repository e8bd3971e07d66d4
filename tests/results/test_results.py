"""Result folders: save_plan → load_result round trips, the rebuilt problem, atomic writes and
the errors of malformed folders."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import dcji_pin
from dcji_pin.display import plots
from dcji_pin.planning.planner import PlannerOptions, PlanResult, Problem, plan
from dcji_pin.results.folder import RESULTS_FILE, TRAJECTORY_FILE, ResultError, _jsonable, load_result, model_reference
from dcji_pin.display.result_plots import save_plan
from dcji_pin.motion.rollout import Rollout
from dcji_pin.motion.trajectory import Trajectory
from dcji_pin.display.viewer import ResultError as ViewerResultError

ROOT = Path(__file__).resolve().parents[2]
TOL = 1e-8
OPTIONS = PlannerOptions(steps=60, tol=TOL)
PLOT_FILES = {f"{s}.png" for s in ("xy", "error", "controls", "coordinates")}
"""A result folder's figures: PNG unless SVG is asked for (``save_plan(svg=True)``)."""


@pytest.fixture(scope="module")
def planned():
    """A DCJI plan of the trident snake's default problem, (0, 0, 0) → (0.5, 0.5, π)."""
    system = dcji_pin.load("trident_snake_body")
    return plan(Problem.from_system(system), OPTIONS)


@pytest.fixture(scope="module")
def saved(planned, tmp_path_factory) -> Path:
    return save_plan(planned, tmp_path_factory.mktemp("saved") / "plan")


def leftovers(parent: Path) -> list[str]:
    """Hidden temporary entries that an atomic write would leave behind."""
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


# ---------------------------------------------------------------------- the folder
def test_svg_only_when_asked(planned, tmp_path):
    folder = save_plan(planned, tmp_path / "svg", svg=True)
    svgs = {p.name for p in folder.glob("*.svg")}
    assert svgs == {n.replace(".png", ".svg") for n in PLOT_FILES}
    for svg in folder.glob("*.svg"):
        assert b"<svg" in svg.read_bytes()[:2000]
    assert set(json.loads((folder / RESULTS_FILE).read_text())["plots"]) == (
        PLOT_FILES | svgs)


def test_folder_holds_json_csv_and_plots(saved, planned):
    names = {p.name for p in saved.iterdir()}
    assert names == {RESULTS_FILE, TRAJECTORY_FILE} | PLOT_FILES
    for png in saved.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for svg in saved.glob("*.svg"):
        assert b"<svg" in svg.read_bytes()[:2000]
    # strict JSON: NaN (sigma_min at iteration 0) is written as null, never as NaN
    data = json.loads((saved / RESULTS_FILE).read_text(),
                      parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert data["model"] == "trident_snake_body"       # bundled: by name, loadable anywhere
    assert data["trajectory"] == TRAJECTORY_FILE
    assert data["inverse"] == "dc" and data["scheme"] == "homotopy"
    assert data["success"] is True and data["final_error"] < TOL
    assert data["iterations"] == planned.iterations and data["rollouts"] == planned.rollouts
    assert data["goal"] == [0.5, 0.5, np.pi]
    assert data["T"] == 2.0
    assert data["basis"] == {"family": "trig", "T": 2.0, "m": 3, "k": 5, "s": 15,
                             "normalized": planned.problem.basis.normalized, "harmonics": 2}
    assert data["q0"] == dict.fromkeys(("x", "y", "theta", "joint_1", "joint_2", "joint_3"),
                                       0.0)
    assert data["options"]["steps"] == 60 and data["options"]["tol"] == TOL
    assert set(data["metrics"]) == {"length", "area_signed", "area_lobes"}
    assert len(data["history"]) == len(planned.history)
    assert set(data["history"][0]) == {"iteration", "error", "lam", "time", "rollouts", "step",
                                       "sigma_min", "speed_max", "steps"}
    assert data["history"][0]["sigma_min"] is None
    assert sorted(data["plots"]) == sorted(PLOT_FILES)


def test_csv_reaches_the_goal(saved):
    header = (saved / TRAJECTORY_FILE).read_text().splitlines()[0].split(",")
    assert header == ["t", "x", "y", "theta", "joint_1", "joint_2", "joint_3", "u1", "u2", "u3"]
    table = np.loadtxt(saved / TRAJECTORY_FILE, delimiter=",", skiprows=1)
    assert table.shape == (61, 10)
    assert table[0, 0] == 0.0 and table[-1, 0] == 2.0
    np.testing.assert_allclose(table[-1, 1:4], [0.5, 0.5, np.pi], atol=1e-6)
    np.testing.assert_array_equal(table[0, 1:7], 0.0)


def test_the_view_command_reads_the_folder(saved, tmp_path, monkeypatch):
    from dcji_pin.cli.view import read_result

    monkeypatch.chdir(tmp_path)   # the model must be found from any working directory
    target = read_result(saved)
    assert target.model == "trident_snake_body"
    assert target.trajectory == saved / TRAJECTORY_FILE


# ---------------------------------------------------------------------- round trip
def test_round_trip_is_exact(saved, planned):
    loaded = load_result(saved)
    assert isinstance(loaded, PlanResult)
    assert loaded.lam.dtype == planned.lam.dtype
    assert loaded.lam.tobytes() == planned.lam.tobytes()          # bit-identical
    assert loaded.problem.lam0.tobytes() == planned.problem.lam0.tobytes()
    tr, tl = planned.trajectory, loaded.trajectory
    np.testing.assert_array_equal(tl.t, tr.t)
    np.testing.assert_array_equal(tl.c, tr.c)
    np.testing.assert_array_equal(tl.u, tr.u)
    assert tl.coordinate_names == tr.coordinate_names
    assert tl.input_names == ("base_link.vx", "base_link.vy", "base_link.wz")
    assert loaded.metrics == planned.metrics
    assert loaded.final_error == planned.final_error
    assert (loaded.iterations, loaded.rollouts, loaded.seconds) == \
        (planned.iterations, planned.rollouts, planned.seconds)
    assert loaded.success is True
    assert loaded.events == planned.events
    assert loaded.problem.goal.tobytes() == planned.problem.goal.tobytes()
    assert list(loaded.problem.system.output_map.names) == ["x", "y", "theta"]
    assert [h.iteration for h in loaded.history] == [h.iteration for h in planned.history]
    np.testing.assert_array_equal(loaded.errors, planned.errors)
    np.testing.assert_array_equal([h.sigma_min for h in loaded.history],
                                  [h.sigma_min for h in planned.history])   # nan == nan here
    np.testing.assert_array_equal([h.step for h in loaded.history],
                                  [h.step for h in planned.history])
    assert [h.rollouts for h in loaded.history] == [h.rollouts for h in planned.history]
    assert loaded.options == planned.options
    assert loaded.certificate.to_dict() == planned.certificate.to_dict()
    assert loaded.certificate.motion is None
    assert loaded.strategy == planned.strategy and loaded.conditioning == planned.conditioning


def test_one_schema_to_dict_of_the_loaded_result_is_the_saved_object(saved):
    """load_result is PlanResult.from_dict: its to_dict is results.json again, field for field."""
    data = json.loads((saved / RESULTS_FILE).read_text())
    again = json.loads(json.dumps(_jsonable(load_result(saved).to_dict(data["model"]))))
    data.pop("plots")
    assert again == data


def test_a_loaded_result_whose_success_disagrees_with_its_errors_is_refused(saved, tmp_path):
    folder = tmp_path / "r"
    shutil.copytree(saved, folder)
    edit_json(folder, lambda d: d.update(continuous_error=1.0))    # beyond tol_continuous
    with pytest.raises(ResultError, match="'continuous_error' is 1.0, but certification"):
        load_result(folder)
    edit_json(folder, lambda d: d["certification"].update(continuous_error=1.0))
    with pytest.raises(ResultError, match="'success' is True, but the saved errors say False"):
        load_result(folder)


def test_problem_is_rebuilt(saved, planned):
    loaded = load_result(saved)
    problem = loaded.problem
    orig = planned.problem
    assert problem.goal.tobytes() == orig.goal.tobytes()
    assert problem.basis.describe() == orig.basis.describe()
    assert problem.c0.tobytes() == orig.c0.tobytes()
    assert problem.lam0.tobytes() == orig.lam0.tobytes()
    # the saved λ solves the rebuilt problem, as it solved the original one
    rollout = Rollout(problem.system, problem.basis, problem.c0, loaded.options.steps)
    K = rollout.K(loaded.lam)
    assert np.linalg.norm(K - problem.goal) == pytest.approx(planned.final_error, abs=1e-14)
    assert np.linalg.norm(K - problem.goal) < TOL


def test_overrides_survive_the_round_trip(tmp_path):
    """A non-default problem (legendre, raw, other goal, T, q0, λ0) is rebuilt as planned."""
    system = dcji_pin.load("trident_snake_body")
    problem = Problem.from_system(system, goal=[0.2, -0.1, -np.pi / 2], T=1.5, harmonics=2,
                                  family="legendre", normalized=False,
                                  c0={"joint_1": 0.3, "x": 0.05},
                                  lam0=np.full(9, 0.01))
    result = plan(problem, PlannerOptions(inverse="mp", steps=40, tol=TOL))
    loaded = load_result(save_plan(result, tmp_path / "r", plots=False))
    assert not any(tmp_path.joinpath("r").glob("*.png"))
    rebuilt = loaded.problem
    assert rebuilt.basis.describe() == {"family": "legendre", "T": 1.5, "m": 3, "k": 3, "s": 9,
                                        "normalized": False, "degree": 2}
    assert rebuilt.c0.tolist() == [0.05, 0.0, 0.0, 0.3, 0.0, 0.0]
    assert rebuilt.lam0.tolist() == [0.01] * 9
    assert rebuilt.goal.tolist() == [0.2, -0.1, -np.pi / 2]
    assert loaded.options.inverse == "mp"
    np.testing.assert_allclose(loaded.trajectory.c[-1, :3], [0.2, -0.1, -np.pi / 2], atol=1e-6)


def test_a_model_file_outside_the_package_is_recorded_by_absolute_path(tmp_path, monkeypatch):
    text = (ROOT / "models" / "trident_snake_body.toml").read_text()
    urdf = (ROOT / "urdf" / "trident_snake.urdf").resolve()
    text = text.replace('urdf = "../urdf/trident_snake.urdf"', f'urdf = "{urdf}"')
    text = text.replace('name = "trident_snake_body"', 'name = "my_snake"')
    (tmp_path / "models").mkdir()
    model_file = tmp_path / "models" / "my_snake.toml"
    model_file.write_text(text)
    monkeypatch.chdir(tmp_path)
    system = dcji_pin.load("models/my_snake.toml")        # relative to the working directory
    assert model_reference(system.spec.path) == str(model_file.resolve())
    result = plan(Problem.from_system(system, goal=[0.1, 0.0, 0.0]), OPTIONS)
    folder = save_plan(result, "out", plots=False)
    assert json.loads((folder / RESULTS_FILE).read_text())["model"] == str(model_file)
    monkeypatch.chdir(tmp_path / "models")                # elsewhere: still found
    loaded = load_result(folder)
    assert loaded.problem.system.spec.name == "my_snake"
    assert loaded.problem.goal.tolist() == [0.1, 0.0, 0.0]


def test_folder_modes_follow_the_umask(saved):
    umask = os.umask(0)
    os.umask(umask)
    assert saved.stat().st_mode & 0o777 == 0o777 & ~umask
    for p in saved.iterdir():
        assert p.stat().st_mode & 0o777 == 0o666 & ~umask, p.name


# ---------------------------------------------------------------------- atomic writes
def test_replaces_a_result_folder(saved, planned, tmp_path):
    target = tmp_path / "plan"
    shutil.copytree(saved, target)
    (target / "stale.txt").write_text("from an older run")
    save_plan(planned, target, plots=False)
    assert {p.name for p in target.iterdir()} == {RESULTS_FILE, TRAJECTORY_FILE}
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("exists", [False, True])
def test_an_interrupted_save_leaves_no_partial_folder(saved, planned, tmp_path, monkeypatch,
                                                      exists):
    target = tmp_path / "plan"
    if exists:
        shutil.copytree(saved, target)
    before = {p.name: p.read_bytes() for p in target.iterdir()} if exists else None

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # Ctrl-C while the plots are written

    monkeypatch.setattr(plots, "plot_coordinates", interrupted)
    with pytest.raises(KeyboardInterrupt):
        save_plan(planned, target)
    if exists:
        assert {p.name: p.read_bytes() for p in target.iterdir()} == before
    else:
        assert not target.exists()
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("kind", ["file", "other folder", "working directory"])
def test_refuses_to_replace_what_is_not_a_result_folder(planned, tmp_path, monkeypatch, kind):
    if kind == "file":
        target = tmp_path / "notes.txt"
        target.write_text("keep me")
        keep = {target: "keep me"}
    elif kind == "other folder":
        target = tmp_path / "thesis"
        target.mkdir()
        (target / "chapter1.tex").write_text("keep me")
        keep = {target / "chapter1.tex": "keep me"}
    else:
        target = tmp_path / "work"
        target.mkdir()
        (target / RESULTS_FILE).write_text("{}")
        monkeypatch.chdir(target)
        keep = {target / RESULTS_FILE: "{}"}
    with pytest.raises(ResultError) as info:
        save_plan(planned, target)
    assert info.value.path == str(target)
    for path, text in keep.items():
        assert path.read_text() == text
    assert leftovers(tmp_path) == []


def test_an_empty_folder_is_used(planned, tmp_path):
    (tmp_path / "empty").mkdir()
    save_plan(planned, tmp_path / "empty", plots=False)
    assert (tmp_path / "empty" / RESULTS_FILE).is_file()


# ---------------------------------------------------------------------- malformed folders
def test_one_result_error_class():
    assert ResultError is ViewerResultError
    assert issubclass(ResultError, dcji_pin.errors.DcjiError)


def edit_json(folder: Path, change) -> None:
    path = folder / RESULTS_FILE
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


@pytest.mark.parametrize(("case", "needle"), [
    ("no folder", "no such result folder"),
    ("no json", "no such file"),
    ("bad json", "not valid JSON"),
    ("json list", "JSON object"),
    ("paper layout", "paper result"),
    ("no lam", "'lam' is missing"),
    ("lam of strings", "'lam' expected a list of numbers"),
    ("lam wrong size", "'basis' has s = 15"),
    ("goal wrong size", "'goal' expected 3 values"),
    ("goal null", "'goal' expected a list of numbers"),
    ("goal NaN", "'goal' must be finite"),
    ("iterations float", "'iterations' expected int"),
    ("success string", "'success' expected bool"),
    ("q0 wrong names", "'q0'"),
    ("history entry", "'history[1].rollouts' is missing"),
    ("no csv", "no such trajectory file"),
    ("csv columns", "do not match results.json"),
    ("csv garbage", "not a trajectory CSV"),
])
def test_malformed_folders_raise_result_error(saved, tmp_path, case, needle):
    folder = tmp_path / "r"
    shutil.copytree(saved, folder)
    if case == "no folder":
        shutil.rmtree(folder)
    elif case == "no json":
        (folder / RESULTS_FILE).unlink()
    elif case == "bad json":
        (folder / RESULTS_FILE).write_text('{"model": ')
    elif case == "json list":
        (folder / RESULTS_FILE).write_text("[1, 2]")
    elif case == "paper layout":
        (folder / RESULTS_FILE).write_text(json.dumps({"cases": []}))
    elif case == "no lam":
        edit_json(folder, lambda d: d.pop("lam"))
    elif case == "lam of strings":
        edit_json(folder, lambda d: d.update(lam=["a"] * 15))
    elif case == "lam wrong size":
        edit_json(folder, lambda d: d.update(lam=d["lam"][:-1], lam0=d["lam0"][:-1]))
    elif case == "goal wrong size":
        edit_json(folder, lambda d: d.update(goal=[0.5, 0.5]))
    elif case == "goal null":
        edit_json(folder, lambda d: d.update(goal=[0.5, None, 0.0]))
    elif case == "goal NaN":  # Python's json reads the non-standard NaN token
        path = folder / RESULTS_FILE
        path.write_text(path.read_text().replace("3.141592653589793", "NaN", 1))
    elif case == "iterations float":
        edit_json(folder, lambda d: d.update(iterations=3.5))
    elif case == "success string":
        edit_json(folder, lambda d: d.update(success="yes"))
    elif case == "q0 wrong names":
        edit_json(folder, lambda d: d.update(q0={"x": 0.0}))
    elif case == "history entry":
        edit_json(folder, lambda d: d["history"][1].pop("rollouts"))
    elif case == "no csv":
        (folder / TRAJECTORY_FILE).unlink()
    elif case == "csv columns":
        traj = Trajectory.from_csv(saved / TRAJECTORY_FILE)
        traj.to_csv(folder / TRAJECTORY_FILE, coordinate_names=["a", "b", "c", "d", "e", "f"])
    elif case == "csv garbage":
        (folder / TRAJECTORY_FILE).write_text("t,x,u1\n0,zero,1\n")
    with pytest.raises(ResultError) as info:
        load_result(folder)
    assert needle in str(info.value)


def test_a_model_with_other_coordinates_is_refused(saved, tmp_path):
    folder = tmp_path / "r"
    shutil.copytree(saved, folder)
    edit_json(folder, lambda d: d.update(model="diff_drive"))
    with pytest.raises(ResultError, match="coordinates"):
        load_result(folder)                  # diff_drive is not the robot it planned
