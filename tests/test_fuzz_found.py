"""The failing examples the fuzz tests (tests/test_fuzz_*.py) found, kept as regular tests."""

from __future__ import annotations

import pytest
from fuzzing import MODELS, read_toml, run_cli, toml_text

from dcji_pin.errors import ModelFileError, SweepError

LONG = "9" * 300
"""A file name longer than the system allows (ENAMETOOLONG: Path.is_file raises)."""


@pytest.mark.parametrize("argv", [
    ["plan", LONG], ["model", LONG + ".urdf"], ["view", LONG], ["model", LONG],
    ["plan", "trident_snake_body", "--out", "/tmp/" + LONG, "--quiet"],
    ["sweep", LONG + ".toml"], ["sweep", "--summary", LONG],
])
def test_a_file_name_too_long_is_one_line(argv):
    code, _, err = run_cli(argv)
    assert code == 2 and "too long" in err


def test_a_model_named_too_long_is_a_model_file_error():
    from dcji_pin.model_file import resolve_model_path

    with pytest.raises(ModelFileError, match="too long"):
        resolve_model_path(LONG)


def test_a_sweep_naming_a_model_too_long_is_a_sweep_error(tmp_path):
    pytest.importorskip("distributed")
    from dcji_pin.studies.sweep import read_sweep

    path = tmp_path / "s.toml"
    path.write_text(f'model = "{LONG}"\n[goals]\nx = 0.1\ny = 0.1\ntheta = 0.1\n')
    with pytest.raises(SweepError, match="too long"):
        read_sweep(path)


@pytest.mark.parametrize("key", ["\x1e", "a\nb", "\u2028", "tab\there", "\x00"])
def test_a_key_with_control_characters_is_named_on_one_line(tmp_path, key):
    doc = {**read_toml(MODELS[0]), key: 1}
    path = tmp_path / "model.toml"
    path.write_text(toml_text(doc), encoding="utf-8")
    code, _, err = run_cli(["plan", str(path), "--quiet", "--out", str(tmp_path / "o")])
    assert code == 2 and err.count("\n") == 1 and "unknown key" in err
    assert repr(key)[1:-1] in err or key == "tab\there"


def _tiny_sweep_folder(tmp_path):
    pytest.importorskip("distributed")
    pytest.importorskip("pyarrow")
    from distributed import Client, LocalCluster

    from dcji_pin.studies.sweep import parse_sweep, run_sweep

    sweep = parse_sweep({"model": "trident_snake_body", "batch": 1, "options": {"steps": 40},
                         "goals": {"x": [0.2, 0.3, 2], "y": 0.1, "theta": 0.2}},
                        tmp_path / "s.toml")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        run_sweep(sweep, tmp_path / "sweep", client=client, progress=False)
    return tmp_path / "sweep"


def test_a_truncated_parquet_part_and_a_mistyped_manifest_are_sweep_errors(tmp_path):
    import json

    from dcji_pin.studies.sweep import load

    folder = _tiny_sweep_folder(tmp_path)
    assert len(load(folder)) == 2
    manifest = json.loads((folder / "sweep.json").read_text())
    for key, value in (("output_names", 3), ("runs", {}), ("tasks", "2"), ("name", None)):
        (folder / "sweep.json").write_text(json.dumps({**manifest, key: value}))
        with pytest.raises(SweepError, match=key):
            load(folder)
        code, _, err = run_cli(["sweep", "--summary", str(folder), "--no-figures"])
        assert code == 2 and key in err
    (folder / "sweep.json").write_text(json.dumps(manifest))
    part = sorted((folder / "parts").glob("*.parquet"))[0]
    part.write_bytes(part.read_bytes()[:40])
    with pytest.raises(SweepError, match="truncated or corrupt"):
        load(folder)


def test_a_trajectory_without_rows_is_one_line_without_a_warning(tmp_path, recwarn):
    import json

    from dcji_pin import load_result
    from dcji_pin.errors import ResultError

    (tmp_path / "trajectory.csv").write_text("t,x,y,theta,joint_1,joint_2,joint_3,u1,u2,u3\n")
    (tmp_path / "results.json").write_text(json.dumps(
        {"model": "trident_snake_body", "trajectory": "trajectory.csv", "inputs": ["a"] * 3}))
    with pytest.raises(ResultError):
        load_result(tmp_path)
    assert not [w for w in recwarn if issubclass(w.category, UserWarning)]


@pytest.mark.parametrize("argv", [
    ["plan", "trident_snake_body", "--harmonics", "99999999999999999999"],
    ["plan", "trident_snake_body", "--harmonics", str(2**62), "--basis", "legendre"],
])
def test_a_basis_too_big_to_allocate_is_one_line(argv, tmp_path):
    code, _, err = run_cli([*argv, "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2 and "MAX_FUNCTIONS" in err


def test_a_sweep_with_harmonics_too_big_to_allocate_is_a_sweep_error(tmp_path):
    pytest.importorskip("distributed")
    from dcji_pin.studies.sweep import read_sweep

    path = tmp_path / "s.toml"
    path.write_text(f'model = "trident_snake_body"\nharmonics = {2**63 - 1}\n[goals]\nx = 0.1\n'
                    'y = 0.1\ntheta = 0.1\n')
    with pytest.raises(SweepError, match="MAX_FUNCTIONS"):
        read_sweep(path)


@pytest.mark.parametrize("entry", [{}, {"joint": "joint_1"}, 3, "x", {"bogus": 1}])
def test_a_bad_limit_violation_in_results_json_is_a_result_error(tmp_path, entry):
    import json

    import dcji_pin
    from dcji_pin import load_result, save_plan
    from dcji_pin.errors import ResultError

    problem = dcji_pin.Problem.from_system(dcji_pin.load("trident_snake_body"))
    folder = save_plan(dcji_pin.plan(problem), tmp_path / "r", plots=False)
    data = json.loads((folder / "results.json").read_text())
    (folder / "results.json").write_text(json.dumps({**data, "limit_violations": [entry]}))
    with pytest.raises(ResultError, match=r"limit_violations\[0\]"):
        load_result(folder)


@pytest.mark.parametrize("old, new", [
    ('<mass value="0.52"/>', '<mass value="-5.2"/>'),
    ('ixx="0.0009359999999999999"', 'ixx="-1"'),
    ('<mass value="0.055"/>', '<mass value="-0.055"/>'),
])
def test_a_urdf_with_a_negative_mass_or_inertia_is_a_urdf_error(tmp_path, old, new):
    """Found by planning on a URDF whose numbers the fuzzing changed: a negative mass made
    M(q) indefinite and the plan end in scipy's 'array must not contain infs or NaNs'."""
    from fuzzing import ROOT

    text = (ROOT / "urdf" / "trident_snake.urdf").read_text()
    assert old in text
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(text.replace(old, new, 1))
    doc = read_toml(MODELS[-2])  # trident_snake_body.toml
    assert doc["name"] == "trident_snake_body"
    path = tmp_path / "model.toml"
    path.write_text(toml_text({**doc, "robot": {**doc["robot"], "urdf": str(urdf)}}))
    code, _, err = run_cli(["plan", str(path), "--quiet", "--out", str(tmp_path / "o")])
    assert code == 2 and "masses must be >= 0 and inertias positive semidefinite" in err
    code, _, err = run_cli(["model", str(urdf)])
    assert code == 2 and "positive semidefinite" in err


@pytest.mark.parametrize("key, value", [("urdf", "\u202e\x00x"),
                                        ("example_robot_data", "a\x00b.urdf"),
                                        ("package_dirs", ["\x00"])])
def test_a_robot_path_with_a_nul_character_is_a_model_file_error(tmp_path, key, value):
    """Found by the model-file fuzzing: Path.resolve raised ValueError (embedded null byte)."""
    doc = read_toml(MODELS[0])  # car.toml
    robot = dict(doc["robot"])
    if key != "package_dirs":
        robot.pop("urdf", None)
    robot[key] = value
    path = tmp_path / "model.toml"
    path.write_text(toml_text({**doc, "robot": robot}), encoding="utf-8")
    with pytest.raises(ModelFileError, match="NUL"):
        from dcji_pin.model_file import read_model_file

        read_model_file(path)
    code, _, err = run_cli(["model", str(path)])
    assert code == 2 and "NUL" in err and err.count("\n") == 1
