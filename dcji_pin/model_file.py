"""Model files: a TOML description of a wheeled robot, read and validated.

A model file names the URDF, the planar base, the wheel constraints, the inputs, the output
map and a default planning problem. The format is documented in ``docs/model-files.md``;
every key is checked: unknown keys, wrong types and missing fields raise
:class:`~dcji_pin.errors.ModelFileError` naming the key. What it is read into: the values of
:mod:`dcji_pin.spec`.

This module only reads text: it knows nothing of Pinocchio.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

from .errors import ModelFileError
from .fields import FieldReader, parse_number
from .model_problem import read_global, read_problem
from .spec import (
    AXES,
    FRAME_AXES,
    FRAME_COMPONENTS,
    ROOTS,
    WRENCH_COMPONENTS,
    ActuatorSpec,
    ConstraintSpec,
    InputSpec,
    ModelSpec,
    OutputSpec,
    RobotSpec,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "OUTPUT_TYPES",
    "bundled_models",
    "data_dir",
    "find_robot_data",
    "parse_number",
    "read_global",
    "read_model_file",
    "resolve_model_path",
]


class _Reader(FieldReader):
    """Walks a model file's TOML tables (:class:`~dcji_pin.fields.FieldReader` raising
    :class:`~dcji_pin.errors.ModelFileError` with the file and the key)."""

    def __init__(self, path: Path):
        super().__init__(path, lambda key, reason: ModelFileError(str(path), key, reason))


def _example_robot_data_dirs() -> list[Path]:
    """Candidate data directories of the installed example-robot-data package."""
    dirs: list[Path] = []
    for entry in sys.path:
        base = Path(entry)
        for candidate in (base / "cmeel.prefix" / "share" / "example-robot-data" / "robots",
                          base / "share" / "example-robot-data" / "robots"):
            if candidate.is_dir() and candidate not in dirs:
                dirs.append(candidate)
    prefix = Path(sys.prefix) / "share" / "example-robot-data" / "robots"
    if prefix.is_dir() and prefix not in dirs:
        dirs.append(prefix)
    return dirs


def find_robot_data(relpath: str) -> tuple[Path, tuple[Path, ...]]:
    """Locate a URDF of example-robot-data; returns (urdf path, package directories).

    example-robot-data 6.x installs only robot files (no Python loader), under
    ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``. Its URDFs name meshes
    ``package://example-robot-data/robots/...``, so the ``share`` directory two levels up is
    among the package directories returned.

    Raises:
        RobotDataMissing: the package or the file is not installed.
    """
    from .errors import RobotDataMissing

    dirs = _example_robot_data_dirs()
    for d in dirs:
        candidate = d / relpath
        if candidate.is_file():
            return candidate, (d, d.parent, d.parent.parent)
    raise RobotDataMissing("example-robot-data", relpath, [str(d) for d in dirs])


def data_dir(kind: str) -> Path:
    """The folder of bundled files, ``kind`` = "models" or "urdf".

    Installed, they live in the package (``dcji_pin/models``, ``dcji_pin/urdf``); in a source
    checkout, at the top level beside ``dcji_pin/``.
    """
    here = Path(__file__).resolve().parent
    for candidate in (here / kind, here.parent / kind):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"bundled folder '{kind}' not found beside {here}")


def bundled_models() -> dict[str, Path]:
    """The model files shipped with dcji-pin: name (file stem) → path."""
    try:
        root = data_dir("models")
    except FileNotFoundError:  # pragma: no cover - broken install
        return {}
    return {p.stem: p for p in sorted(root.glob("*.toml"))}


def resolve_model_path(name_or_path: str | Path) -> Path:
    """A model file path from a path or the name of a bundled model ("trident_snake_body").

    Raises:
        ModelFileError: neither an existing file nor a bundled model name.
    """
    path = Path(name_or_path)
    try:
        if path.is_file():
            return path.resolve()
    except OSError as exc:  # a name too long, a folder we may not read
        raise ModelFileError(str(name_or_path), "", f"cannot be read: {exc.strerror}") from None
    models = bundled_models()
    stem = path.name[:-5] if path.name.endswith(".toml") else path.name
    if stem in models and (len(path.parts) == 1 or path.parts[-2] == "models"):
        return models[stem]
    raise ModelFileError(str(name_or_path), "",
                         f"no such file, and not a bundled model (bundled: {', '.join(models)})")


def read_model_file(name_or_path: str | Path) -> ModelSpec:
    """Read and validate a model file (or a bundled model by name).

    Raises:
        ModelFileError: the file is missing, is not TOML, or fails validation.
    """
    path = resolve_model_path(name_or_path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(str(path), "", f"not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ModelFileError(str(path), "", f"not valid TOML: not UTF-8 text ({exc.reason} at "
                                            f"byte {exc.start})") from None
    except OSError as exc:
        raise ModelFileError(str(path), "", f"cannot be read: {exc.strerror}") from None
    rd = _Reader(path)
    top = rd.table(data, "", {"name", "description", "robot", "constraints", "inputs", "output",
                              "problem", "actuators"},
                   {"robot", "constraints", "inputs", "output"})
    name = rd.typed(top, "", "name", str, path.stem)
    description = rd.typed(top, "", "description", str, "")
    robot = _read_robot(rd, top["robot"])
    constraints_raw = rd.typed(top, "", "constraints", list)
    if not constraints_raw:
        raise rd.fail("constraints", "at least one constraint is needed")
    constraints = tuple(_read_constraint(rd, c, f"constraints[{i}]")
                        for i, c in enumerate(constraints_raw))
    inputs_raw = rd.typed(top, "", "inputs", list)
    if not inputs_raw:
        raise rd.fail("inputs", "at least one input is needed")
    inputs = tuple(_read_input(rd, c, f"inputs[{i}]") for i, c in enumerate(inputs_raw))
    labels = [s.label for s in inputs]
    for i, label in enumerate(labels):
        if label in labels[:i]:
            raise rd.fail(f"inputs[{i}].name" if inputs[i].name else f"inputs[{i}]",
                          f"two inputs are called {label!r}: give them different names")
    output = _read_output(rd, top["output"])
    problem = read_problem(rd, top.get("problem", {}))
    actuators = read_actuators(rd, top.get("actuators", []))
    return ModelSpec(path, name, description, robot, constraints, inputs, output, problem,
                     actuators)


def _path(rd: _Reader, key: str, text: str) -> str:
    """``text`` as a path, or the key's error when no file system can hold it (a NUL)."""
    if "\x00" in text:
        raise rd.fail(key, f"a path cannot contain a NUL character, got {text!r}")
    return text


def _read_robot(rd: _Reader, data: Any) -> RobotSpec:
    t = rd.table(data, "robot", {"urdf", "example_robot_data", "root", "lock_joints",
                                 "lock_values", "package_dirs", "root_height"})
    has_urdf, has_erd = "urdf" in t, "example_robot_data" in t
    if has_urdf == has_erd:
        raise rd.fail("robot", "give exactly one of 'urdf' (a path relative to the model file) "
                               "or 'example_robot_data' (a path inside that package)")
    package_dirs: list[Path] = []
    if has_urdf:
        urdf = (rd.path.parent / _path(rd, "robot.urdf",
                                       rd.typed(t, "robot", "urdf", str))).resolve()
        package_dirs.append(urdf.parent)
    else:
        rel = _path(rd, "robot.example_robot_data",
                    rd.typed(t, "robot", "example_robot_data", str))
        urdf, dirs = find_robot_data(rel)
        package_dirs.extend(dirs)
    for i, p in enumerate(rd.typed(t, "robot", "package_dirs", list, [])):
        if not isinstance(p, str):
            raise rd.fail(f"robot.package_dirs[{i}]", "expected a string path")
        package_dirs.append((rd.path.parent / _path(rd, f"robot.package_dirs[{i}]", p))
                            .resolve())
    root = rd.choice(t, "robot", "root", ROOTS, "planar")
    locks = rd.typed(t, "robot", "lock_joints", list, [])
    for i, j in enumerate(locks):
        if not isinstance(j, str):
            raise rd.fail(f"robot.lock_joints[{i}]", f"expected a joint name, got {j!r}")
    values_raw = rd.typed(t, "robot", "lock_values", dict, {})
    values = {k: rd.number(values_raw, "robot.lock_values", k) for k in values_raw}
    height = rd.number(t, "robot", "root_height", 0.0)
    if height != 0.0 and root != "xy_spherical":
        raise rd.fail("robot.root_height", "only with root = \"xy_spherical\" (a planar root "
                                           "joint's <origin> places the planar base)")
    return RobotSpec(urdf, tuple(package_dirs), root, tuple(locks), values, height)


_CONSTRAINT_KEYS = {"no_slip": {"type", "frame", "axis"}, "rolling": {"type", "joint", "radius"},
                    "angular": {"type", "frame", "axis", "axes"},
                    "python": {"type", "object", "params"}}
_REFERENCE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*"
                        r":[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


def _read_python(rd: _Reader, t: dict, key: str) -> tuple[str, tuple[tuple[str, Any], ...]]:
    """The ``object = "module:attribute"`` and ``params`` table of a ``type = "python"`` table."""
    ref = rd.typed(t, key, "object", str)
    if not _REFERENCE.fullmatch(ref):
        raise rd.fail(f"{key}.object", f"expected \"module:attribute\" (a module beside the "
                                       f"model file, e.g. \"my_rows:NoSpin\"), got {ref!r}")
    params = rd.typed(t, key, "params", dict, {})
    return ref, tuple(params.items())


def _read_constraint(rd: _Reader, data: Any, key: str) -> ConstraintSpec:
    if not isinstance(data, dict):
        raise rd.fail(key, f"expected a table, got {type(data).__name__}")
    if "type" not in data:
        raise rd.fail(key, f"missing required key(s) type (one of {', '.join(_CONSTRAINT_KEYS)})")
    kind = rd.choice(data, key, "type", tuple(_CONSTRAINT_KEYS))
    t = data  # the keys are checked for the type given, below
    if kind == "no_slip":
        rd.table(t, key, {"type", "frame", "axis"}, {"frame"})
        return ConstraintSpec("no_slip", frame=rd.typed(t, key, "frame", str),
                              axis=rd.choice(t, key, "axis", AXES, "y"))
    if kind == "angular":
        rd.table(t, key, _CONSTRAINT_KEYS["angular"], {"type", "frame", "axis"})
        return ConstraintSpec("angular", frame=rd.typed(t, key, "frame", str),
                              axis=rd.choice(t, key, "axis", AXES),
                              axes=rd.choice(t, key, "axes", FRAME_AXES, "local"))
    if kind == "python":
        rd.table(t, key, _CONSTRAINT_KEYS["python"], {"type", "object"})
        ref, params = _read_python(rd, t, key)
        return ConstraintSpec("python", object=ref, params=params, folder=rd.path.parent)
    rd.table(t, key, {"type", "joint", "radius"}, {"joint", "radius"})
    radius = rd.number(t, key, "radius")
    if radius <= 0:
        raise rd.fail(f"{key}.radius", f"must be > 0, got {radius}")
    return ConstraintSpec("rolling", joint=rd.typed(t, key, "joint", str), radius=radius)


def read_actuators(rd: Any, raw: Any) -> tuple[ActuatorSpec, ...]:
    """The ``[[actuators]]`` array of a model file (``rd``: the file's field reader).

    Raises:
        ModelFileError: not an array of tables, an unknown key, a missing or mistyped field,
            a component not in :data:`WRENCH_COMPONENTS`, a bad or repeated name.
    """
    if not isinstance(raw, list):
        raise rd.fail("actuators", f"expected an array of tables ([[actuators]]), got "
                                   f"{type(raw).__name__}")
    out: list[ActuatorSpec] = []
    for i, data in enumerate(raw):
        key = f"actuators[{i}]"
        t = rd.table(data, key, {"joint", "frame", "component", "name"})
        name = rd.typed(t, key, "name", str)
        if name is not None and not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            raise rd.fail(f"{key}.name", f"must be a name of letters, digits and _ not starting "
                                         f"with a digit (it heads the CSV column tau_<name>), "
                                         f"got {name!r}")
        if ("joint" in t) == ("frame" in t):
            raise rd.fail(key, "give exactly one of 'joint' (a 1-dof joint's force or torque) "
                               "or 'frame' with 'component' (one of "
                               f"{', '.join(WRENCH_COMPONENTS)}, in the frame's LOCAL axes)")
        if "joint" in t:
            rd.table(t, key, {"joint", "name"})
            spec = ActuatorSpec(joint=rd.typed(t, key, "joint", str), name=name)
        else:
            rd.table(t, key, {"frame", "component", "name"}, {"frame", "component"})
            spec = ActuatorSpec(frame=rd.typed(t, key, "frame", str),
                                component=rd.choice(t, key, "component", WRENCH_COMPONENTS),
                                name=name)
        if spec.column in [a.column for a in out]:
            raise rd.fail(f"{key}.name" if name else key,
                          f"two actuators are called {spec.label!r} (CSV column "
                          f"{spec.column}): give them different names")
        out.append(spec)
    return tuple(out)


def _read_input(rd: _Reader, data: Any, key: str) -> InputSpec:
    python = isinstance(data, dict) and "type" in data
    t = rd.table(data, key, {"type", "object", "params", "name"} if python
                 else {"joint", "frame", "component", "name", "axes"})
    name = rd.typed(t, key, "name", str)
    if name is not None and not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise rd.fail(f"{key}.name", f"must be a name of letters, digits and _ not starting "
                                     f"with a digit (it heads a CSV column), got {name!r}")
    if python:  # a row of S(q) written in Python (dcji_pin.robot.python_objects)
        rd.choice(t, key, "type", ("python",))
        rd.table(t, key, {"type", "object", "params", "name"}, {"type", "object"})
        ref, params = _read_python(rd, t, key)
        return InputSpec(name=name, object=ref, params=params, folder=rd.path.parent)
    if "joint" in t:
        rd.table(t, key, {"joint", "name"})
        return InputSpec(joint=rd.typed(t, key, "joint", str), name=name)
    rd.table(t, key, {"frame", "component", "name", "axes"}, {"frame", "component"})
    return InputSpec(frame=rd.typed(t, key, "frame", str),
                     component=rd.choice(t, key, "component", FRAME_COMPONENTS), name=name,
                     axes=rd.choice(t, key, "axes", FRAME_AXES, "local"))


OUTPUT_TYPES = ("base_pose", "frame_position", "frame_pose", "coordinates", "frame_orientation",
                "frame_placement", "python")
_OUTPUT_KEYS = {"base_pose": ({"type"}, {"type"}),
                "frame_position": ({"type", "frame"}, {"type", "frame"}),
                "frame_pose": ({"type", "frame"}, {"type", "frame"}),
                "coordinates": ({"type", "names"}, {"type", "names"}),
                "frame_orientation": ({"type", "frame", "reference"}, {"type", "frame"}),
                "frame_placement": ({"type", "frame", "reference", "position"},
                                    {"type", "frame"}),
                "python": ({"type", "object", "params"}, {"type", "object"})}


def _read_output(rd: _Reader, data: Any) -> OutputSpec:
    if not isinstance(data, dict):
        raise rd.fail("output", f"expected a table, got {type(data).__name__}")
    if "type" not in data:
        raise rd.fail("output", f"missing required key(s) type (one of {', '.join(OUTPUT_TYPES)})")
    kind = rd.choice(data, "output", "type", OUTPUT_TYPES)
    allowed, required = _OUTPUT_KEYS[kind]
    t = rd.table(data, "output", allowed, required)
    if kind == "coordinates":
        names = rd.typed(t, "output", "names", list)
        if not names:
            raise rd.fail("output.names", "at least one coordinate name is needed")
        for i, n in enumerate(names):
            if not isinstance(n, str):
                raise rd.fail(f"output.names[{i}]", f"expected a coordinate name, got {n!r}")
        if len(set(names)) != len(names):
            raise rd.fail("output.names", f"names a coordinate twice: {names}")
        return OutputSpec(kind, names=tuple(names))
    if kind in ("frame_orientation", "frame_placement"):
        reference = rd.vector(t, "output", "reference", 3, required=False)
        position = rd.typed(t, "output", "position", list, list(AXES))
        if not position or any(a not in AXES for a in position) \
                or len(set(position)) != len(position):
            raise rd.fail("output.position", f"expected distinct world axes of {list(AXES)}, "
                                             f"got {position!r}")
        return OutputSpec(kind, rd.typed(t, "output", "frame", str),
                          names=tuple(position) if kind == "frame_placement" else (),
                          reference=None if reference is None else tuple(reference.tolist()))
    if kind == "python":
        ref, params = _read_python(rd, t, "output")
        return OutputSpec(kind, object=ref, params=params, folder=rd.path.parent)
    return OutputSpec(kind, rd.typed(t, "output", "frame", str))
