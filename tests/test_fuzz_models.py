"""Fuzzing every shipped model file and the URDFs they name (hypothesis): keys removed,
renamed, duplicated; values of the wrong type, empty, huge, negative, NaN, unicode; arrays
of the wrong length; a URDF path to a missing, empty, binary or malformed file; a URDF with a
floating, spherical or looping joint. Every case ends in a success or one typed line with
exit 2 (exit 1 for a planner failure), never a traceback, and writes no result folder."""

from __future__ import annotations

import re
import shutil
import tempfile
from pathlib import Path

import pytest
from fuzzing import FUZZ, MODELS, URDFS, mutated, read_toml, run_cli, toml_text
from hypothesis import given, settings
from hypothesis import strategies as st

DOCS = {p.stem: read_toml(p) for p in MODELS}
"""The shipped model files as documents, their URDF paths made absolute."""
for _name, _doc in DOCS.items():
    _robot = _doc.get("robot", {})
    if "urdf" in _robot:
        _robot["urdf"] = str((MODELS[0].parent / _robot["urdf"]).resolve())
URDF_TEXT = {p.name: p.read_text() for p in URDFS}
WITH_URDF = sorted(n for n, d in DOCS.items() if "urdf" in d.get("robot", {}))


@pytest.fixture
def scratch():
    """A fresh folder per hypothesis example (the tmp_path fixture is per test)."""
    folders = []

    def make() -> Path:
        folders.append(Path(tempfile.mkdtemp(prefix="dcji-fuzz-")))
        return folders[-1]

    yield make
    for f in folders:
        shutil.rmtree(f, ignore_errors=True)


def _refused_or_sized(folder: Path, model: Path) -> None:
    """``plan MODEL --memory-limit 1``: every model file the planner accepts ends at the
    memory check (exit 2, MemoryLimit), every other one at its own typed error (exit 2);
    nothing is written either way."""
    out = folder / "out"
    run_cli(["plan", str(model), "--memory-limit", "1", "--out", str(out), "--quiet"],
            codes=(2,))
    assert not out.exists()
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        p.name for p in folder.iterdir() if not p.name.startswith((".out", "out")))


@settings(FUZZ, max_examples=700)
@given(data=st.data())
def test_mutated_model_files(scratch, data):
    name = data.draw(st.sampled_from(sorted(DOCS)))
    doc, _ = data.draw(mutated(DOCS[name]))
    duplicate = data.draw(st.one_of(st.none(), st.sampled_from(sorted(DOCS[name]))))
    folder = scratch()
    path = folder / "model.toml"
    path.write_text(toml_text(doc, duplicate if duplicate in doc else None), encoding="utf-8")
    _refused_or_sized(folder, path)


@settings(FUZZ, max_examples=60)
@given(data=st.data())
def test_the_model_report_of_mutated_model_files(scratch, data):
    """``dcji-pin model FILE`` (the report: joints, frames, M, A, S, G, F at q0)."""
    name = data.draw(st.sampled_from(sorted(DOCS)))
    doc, _ = data.draw(mutated(DOCS[name], count=2))
    path = scratch() / "model.toml"
    path.write_text(toml_text(doc), encoding="utf-8")
    run_cli(["model", str(path)])


def _joint_types(text: str, kind: str, k: int) -> str:
    """The k-th movable joint of a URDF turned into ``kind``."""
    found = list(re.finditer(r'type="(revolute|continuous|prismatic)"', text))
    if not found:
        return text
    m = found[k % len(found)]
    return text[:m.start()] + f'type="{kind}"' + text[m.end():]


def _loop(text: str) -> str:
    """A second joint into the first link that already has a parent: a closed chain."""
    child = re.search(r'<child link="([^"]+)"', text)
    parent = re.findall(r'<parent link="([^"]+)"', text)
    if child is None or not parent:
        return text
    joint = (f'<joint name="loop_joint" type="revolute"><parent link="{parent[-1]}"/>'
             f'<child link="{child.group(1)}"/><axis xyz="0 0 1"/>'
             f'<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    return text.replace("</robot>", joint + "</robot>")


NUMBER_ATTR = re.compile(r'(value|ixx|iyy|izz|ixy|ixz|iyz|xyz|rpy|lower|upper|radius|size)='
                         r'"([^"]*)"')


@st.composite
def urdf_variants(draw, text: str):
    """A URDF's bytes: missing (None), empty, binary, truncated, a floating / spherical /
    planar joint, a loop, or numbers replaced by bad ones (NaN, negative masses, words)."""
    kind = draw(st.sampled_from(["missing", "empty", "binary", "truncated", "floating",
                                 "spherical", "planar", "loop", "numbers", "numbers"]))
    if kind == "missing":
        return None
    if kind == "empty":
        return b""
    if kind == "binary":
        return draw(st.binary(min_size=1, max_size=200))
    if kind == "truncated":
        return text[:draw(st.integers(0, len(text) - 1))].encode()
    if kind in ("floating", "spherical", "planar"):
        return _joint_types(text, kind, draw(st.integers(0, 20))).encode()
    if kind == "loop":
        return _loop(text).encode()
    attrs = list(NUMBER_ATTR.finditer(text))
    for _ in range(draw(st.integers(1, 4))):
        m = draw(st.sampled_from(attrs))
        bad = draw(st.sampled_from(["nan", "-1", "0", "1e400", "abc", "", "1 2", "-0.52",
                                    "inf", "1e-300"]))
        text = text[:m.start(2)] + bad + text[m.end(2):]
        attrs = list(NUMBER_ATTR.finditer(text))
    return text.encode()


@settings(FUZZ, max_examples=200)
@given(data=st.data())
def test_model_files_naming_bad_urdfs(scratch, data):
    name = data.draw(st.sampled_from(WITH_URDF))
    doc = DOCS[name]
    urdf = Path(doc["robot"]["urdf"])
    content = data.draw(urdf_variants(URDF_TEXT[urdf.name]))
    folder = scratch()
    target = folder / "robot.urdf"
    if content is not None:
        target.write_bytes(content)
    path = folder / "model.toml"
    path.write_text(toml_text({**doc, "robot": {**doc["robot"], "urdf": str(target)}}),
                    encoding="utf-8")
    _refused_or_sized(folder, path)
    if content is not None and data.draw(st.booleans()):
        run_cli(["model", str(target)])  # the URDF alone, on the planar base


@settings(FUZZ, max_examples=20)
@given(data=st.data())
def test_short_plans_on_models_with_mutated_numbers(scratch, data):
    """A real (short, time-limited) plan on a model file whose [problem] numbers changed:
    success, a typed planner failure (exit 1), or a typed refusal (exit 2)."""
    name = data.draw(st.sampled_from(["trident_snake_body", "car", "diff_drive"]))
    doc = DOCS[name]
    problem = dict(doc.get("problem", {}))
    key = data.draw(st.sampled_from(["goal", "T", "q0", "lam0", "basis"]))
    if key == "goal":
        problem["goal"] = data.draw(st.lists(st.floats(-1e3, 1e3) | st.sampled_from(
            [0.0, 1e9, -1e-9]), min_size=len(problem.get("goal", [0, 0, 0])),
            max_size=len(problem.get("goal", [0, 0, 0]))))
    elif key == "T":
        problem["T"] = data.draw(st.floats(1e-4, 1e4) | st.sampled_from([1e-120, 1e150]))
    elif key == "q0":
        problem["q0"] = {k: data.draw(st.floats(-10, 10)) for k in problem.get("q0", {})}
    elif key == "lam0":
        problem["lam0"] = data.draw(st.sampled_from(["zero", [0.0], [1e6] * 3]))
    else:
        problem["basis"] = {"family": data.draw(st.sampled_from(["trig", "legendre"])),
                            "harmonics": data.draw(st.integers(0, 6))}
    folder = scratch()
    path = folder / "model.toml"
    path.write_text(toml_text({**doc, "problem": problem}), encoding="utf-8")
    out = folder / "out"
    code, _, _ = run_cli(["plan", str(path), "--max-iterations", "40", "--restarts", "0",
                          "--steps-max", "400", "--time-limit", "1", "--no-plots", "--quiet",
                          "--out", str(out)], codes=(0, 1, 2))
    assert out.exists() == (code == 0)
    if code == 0:
        assert sorted(p.name for p in out.iterdir()) == ["results.json", "trajectory.csv"]
