"""The sweep file: which plans a sweep runs, as the product of its axes.

A sweep file is TOML::

    name = "trident_dc_vs_mp"                  # optional (default: the file's stem)
    model = ["trident_snake_body", "trident_snake_joint"]   # one name/path, or a list
    inverse = ["dc", "mp"]                     # one, or a list (default "dc")
    T = [2.0, 4.0]                             # optional axis [s] (default: the model's)
    harmonics = [2, 3]                         # optional axis (default: the model's)
    batch = 100                                # rows per Parquet part (default 100)

    [goals]                                    # either seeded random samples in a box ...
    random = 1000
    seed = 4
    low = [-0.6, -0.6, "-pi"]
    high = [0.6, 0.6, "pi"]
    # ... or a grid, one key per output coordinate: [low, high, count], or one number
    # x = [-0.6, 0.6, 13]
    # y = [-0.6, 0.6, 13]
    # theta = ["-pi/2", "pi/2", 3]

    [options]                                  # PlannerOptions fields: a value or a list
    steps = 100
    tol = [1e-9, 1e-6]

    [options.minimize]                         # a group's fields (PlannerOptions.GROUPS):
    max_iterations = [100, 200]                # minimize, enforce, certification, ...

    [problem.global]                           # optional: the global stage of every task
    planner = "auto"                           # (GlobalOptions; over the model's own)
    time = 2.0

Every list is an axis; the sweep is the product goals x model x T x harmonics x options x
inverse (the inverse varies fastest, so the DC and MP plans of one goal are neighbours).
A task is identified by :func:`task_id`, a hash of its parameters, so the same task has the
same identity in every run (the basis of resuming).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import sys
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import DcjiError, MemoryLimit, ProblemError, SweepError
from ...model_file import parse_number, read_global
from ...planning.options import FLAT_FIELDS, GROUPS, PlannerOptions
from ...planning.planner import check_bounds
from ...planning.problem import Problem
from ...planning.scales import check_scales
from ...robot.system import load
from ...spec import GlobalOptions

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["AXES", "DEFAULT_BATCH", "MAX_TASKS", "Sweep", "Task", "parse_sweep", "read_sweep",
           "task_id"]

DEFAULT_BATCH = 100
MAX_TASKS = 1_000_000
"""The most tasks a sweep file may enumerate (goals x models x T x harmonics x options x
inverses): its task list is built in memory before anything runs."""
AXES = ("model", "inverse", "T", "harmonics")
"""The top-level axes; ``[goals]`` and ``[options]`` are tables."""
_TOP_KEYS = ("name", "batch", "goals", "options", "problem", *AXES)
_OPTION_FIELDS = tuple(name for name in FLAT_FIELDS if name != "inverse")
_GROUP_FIELDS = {name: tuple(f.name for f in fields(cls) if f.name != "inverse")
                 for name, cls in GROUPS.items()}
"""The keys of each [options.<group>] sub-table (:data:`~dcji_pin.planning.options.GROUPS`)."""
_TABLE_GROUPS = ("minimize", "enforce")
"""The groups a task's options hold as tables (their fields are no flat options)."""


@dataclass(frozen=True)
class Task:
    """One plan of a sweep: one row of its table.

    Attributes:
        index: its position in the sweep's enumeration (0, 1, ...).
        id: :func:`task_id` of ``params``.
        params: model (name or absolute path), goal (r floats), T [s] or None (the model's),
            harmonics or None (the model's), inverse, options (PlannerOptions overrides).
    """

    index: int
    id: str
    params: dict


@dataclass(frozen=True)
class Sweep:
    """A parsed, validated sweep file.

    Attributes:
        path: the sweep file.
        name: the sweep's name.
        tasks: every task, in enumeration order.
        batch: rows per Parquet part.
        output_names: the output coordinates' names (the goal's components).
        text: the sweep file's text (kept in the manifest).
    """

    path: Path
    name: str
    tasks: tuple[Task, ...]
    batch: int
    output_names: tuple[str, ...]
    text: str

    @property
    def id(self) -> str:
        """A hash of every task's identity: two sweeps with the same id run the same plans."""
        h = hashlib.sha256()
        for t in self.tasks:
            h.update(t.id.encode())
        return h.hexdigest()[:16]


def task_id(params: dict) -> str:
    """A stable identity of a task: the first 16 hex digits of the SHA-256 of its parameters
    as canonical JSON (sorted keys; floats written by ``repr``, which round-trips)."""
    text = json.dumps(params, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------- values
def _axis(doc: dict, key: str, default: list) -> list:
    value = doc.get(key, default)
    values = value if isinstance(value, list) else [value]
    if not values:
        raise SweepError(doc["__path__"], key, "the axis is empty")
    return values


def _number(path, key: str, value) -> float:
    try:
        x = parse_number(value, key)
    except ValueError:
        raise SweepError(path, key, f"expected a number or an expression like pi/2, got "
                                    f"{value!r}") from None
    if not math.isfinite(x):
        raise SweepError(path, key, f"must be finite, got {value!r}")
    return x


def _numbers(path, key: str, value, count: int) -> np.ndarray:
    if not isinstance(value, list) or len(value) != count:
        raise SweepError(path, key, f"expected a list of {count} numbers, got {value!r}")
    return np.array([_number(path, f"{key}[{i}]", v) for i, v in enumerate(value)])


def _grid_axis(path, key: str, value) -> np.ndarray:
    """One grid coordinate: [low, high, count] → linspace, or one number."""
    if not isinstance(value, list):
        return np.array([_number(path, key, value)])
    if len(value) != 3 or isinstance(value[2], bool) or not isinstance(value[2], int):
        raise SweepError(path, key, f"expected [low, high, count] or one number, got {value!r}")
    low, high = _number(path, f"{key}[0]", value[0]), _number(path, f"{key}[1]", value[1])
    if value[2] < 1:
        raise SweepError(path, key, f"empty grid: count = {value[2]} (must be >= 1)")
    if value[2] > MAX_TASKS:
        raise SweepError(path, key, f"a grid of {value[2]} values: more than a sweep may hold "
                                    f"(MAX_TASKS = {MAX_TASKS})")
    if value[2] > 1 and not high > low:
        raise SweepError(path, key, f"expected low < high, got {value!r}")
    return np.linspace(low, high, value[2])


def _goals(path, table, names: tuple[str, ...]) -> np.ndarray:
    """The goals y_d, (n, r): seeded random samples in a box, or a grid."""
    key = "goals"
    if not isinstance(table, dict):
        raise SweepError(path, key, "expected a table [goals]")
    r = len(names)
    if "random" in table:
        unknown = sorted(set(table) - {"random", "seed", "low", "high"})
        if unknown:
            raise SweepError(path, f"goals.{unknown[0]}", "unknown key; random goals take "
                                                          "random, seed, low, high")
        n = table["random"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise SweepError(path, "goals.random", f"expected a number of goals >= 1, got {n!r}")
        if n > MAX_TASKS:
            raise SweepError(path, "goals.random", f"{n} goals: more than a sweep may hold "
                                                   f"(MAX_TASKS = {MAX_TASKS})")
        seed = table.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise SweepError(path, "goals.seed", f"expected an integer >= 0, got {seed!r}")
        for k in ("low", "high"):
            if k not in table:
                raise SweepError(path, f"goals.{k}", f"missing: random goals need low and high "
                                                     f"({r} values: {', '.join(names)})")
        low = _numbers(path, "goals.low", table["low"], r)
        high = _numbers(path, "goals.high", table["high"], r)
        if not np.all(high > low):
            raise SweepError(path, "goals", f"expected low < high in every coordinate, got "
                                            f"low = {low.tolist()}, high = {high.tolist()}")
        return np.random.default_rng(seed).uniform(low, high, size=(n, r))
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise SweepError(path, f"goals.{unknown[0]}",
                         f"unknown axis; the goal's coordinates are {', '.join(names)} "
                         f"(or random, seed, low, high)")
    missing = [n for n in names if n not in table]
    if missing:
        raise SweepError(path, f"goals.{missing[0]}",
                         f"missing: a grid names every coordinate ({', '.join(names)})")
    axes = [_grid_axis(path, f"goals.{n}", table[n]) for n in names]
    count = math.prod(len(a) for a in axes)
    if count > MAX_TASKS:
        raise SweepError(path, "goals", f"a grid of {count} goals: more than a sweep may hold "
                                        f"(MAX_TASKS = {MAX_TASKS})")
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def _models(path, values: list) -> tuple[list[str], tuple[str, ...], dict]:
    """Model names as tasks carry them (paths resolved against the sweep file), the shared
    output names, and the loaded systems."""
    names: list[str] = []
    systems = {}
    outputs = None
    for i, v in enumerate(values):
        if not isinstance(v, str) or not v:
            raise SweepError(path, "model", f"expected a model name or path, got {v!r}")
        candidate = Path(path).parent / v
        name = str(candidate.resolve()) if v.endswith(".toml") and candidate.is_file() else v
        try:
            system = load(name)
        except DcjiError as exc:
            raise SweepError(path, f"model[{i}]" if len(values) > 1 else "model",
                             str(exc)) from None
        out = tuple(system.output_map.names)
        if outputs is not None and out != outputs:
            raise SweepError(path, "model", f"the models' outputs differ: {list(outputs)} vs "
                                            f"{list(out)} ({v})")
        outputs = out
        names.append(name)
        systems[name] = system
    return names, outputs, systems


def _option_combos(path, table) -> list[dict]:
    if not isinstance(table, dict):
        raise SweepError(path, "options", "expected a table [options]")
    axes = []
    for key, value in table.items():
        if key in GROUPS and isinstance(value, dict):   # a sub-table [options.<group>]
            for sub, v in value.items():
                if sub not in _GROUP_FIELDS[key]:
                    raise SweepError(path, f"options.{key}.{sub}",
                                     f"unknown option of {key}; valid: "
                                     f"{', '.join(_GROUP_FIELDS[key])}")
                axes.append(_option_axis(path, (key, sub) if key in _TABLE_GROUPS else (sub,),
                                         v))
            continue
        if key not in _OPTION_FIELDS:
            raise SweepError(path, f"options.{key}", f"unknown planner option; valid: "
                                                     f"{', '.join(_OPTION_FIELDS)} or a "
                                                     f"table of {', '.join(GROUPS)}")
        axes.append(_option_axis(path, (key,), value))
    keys = [a[0][0] for a in axes]
    for k in keys:
        if keys.count(k) > 1:
            raise SweepError(path, "options." + ".".join(k), "given twice")
    count = math.prod(len(a) for a in axes)
    if count > MAX_TASKS:
        raise SweepError(path, "options", f"{count} option combinations: more than a sweep "
                                          f"may hold (MAX_TASKS = {MAX_TASKS})")
    combos = []
    for c in itertools.product(*axes):
        combo: dict = {}
        for keys, v in sorted(c, key=lambda kv: kv[0]):
            if len(keys) == 1:
                combo[keys[0]] = v
            else:
                combo.setdefault(keys[0], {})[keys[1]] = v
        combos.append(combo)
    return combos


def _option_axis(path, keys: tuple[str, ...], value) -> list:
    """The values of one option axis, each with its keys (a flat option, or group and field)."""
    values = value if isinstance(value, list) else [value]
    if not values:
        raise SweepError(path, "options." + ".".join(keys), "the axis is empty")
    return [(keys, v) for v in values]


def _global(path, table) -> GlobalOptions | None:
    """``[problem.global]`` (the only key of ``[problem]``), or None."""
    if table is None:
        return None
    if not isinstance(table, dict) or set(table) - {"global"}:
        raise SweepError(path, "problem", "expected a table with only [problem.global]")
    if "global" not in table:
        return None
    return read_global(table["global"], "problem.global",
                       lambda key, reason: SweepError(path, key, reason))


# ---------------------------------------------------------------------- parsing
def parse_sweep(doc: dict, path: str | Path = "<sweep>", text: str = "") -> Sweep:
    """Validate a sweep document (the parsed TOML) and enumerate its tasks.

    Every axis value is checked here, before anything runs: the models load, the planner
    options validate, and each (model, T, harmonics) makes a problem.

    Raises:
        SweepError: the first problem found (the file, the key, the reason).
    """
    path = Path(path)
    doc = dict(doc)
    unknown = sorted(set(doc) - set(_TOP_KEYS))
    if unknown:
        raise SweepError(path, unknown[0], f"unknown axis or key; valid: {', '.join(_TOP_KEYS)}")
    doc["__path__"] = path
    if "model" not in doc:
        raise SweepError(path, "model", "missing: name the model (or a list of models)")
    if "goals" not in doc:
        raise SweepError(path, "goals", "missing: a [goals] table (random or a grid)")
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise SweepError(path, "name", f"expected a non-empty string, got {name!r}")
    batch = doc.get("batch", DEFAULT_BATCH)
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise SweepError(path, "batch", f"expected an integer >= 1, got {batch!r}")
    models, outputs, systems = _models(path, _axis(doc, "model", []))
    inverses = _axis(doc, "inverse", ["dc"])
    Ts = [None if v is None else _number(path, "T", v) for v in _axis(doc, "T", [None])]
    harmonics = _axis(doc, "harmonics", [None])
    for h in harmonics:
        if h is not None and (isinstance(h, bool) or not isinstance(h, int) or h < 0):
            raise SweepError(path, "harmonics", f"expected integers >= 0, got {h!r}")
    combos = _option_combos(path, doc.get("options", {}))
    global_route = _global(path, doc.get("problem"))
    goals = _goals(path, doc["goals"], outputs)
    for inverse, combo in itertools.product(inverses, combos):
        try:
            PlannerOptions.from_dict({**combo, "inverse": inverse}).validate()
        except (ProblemError, TypeError) as exc:
            key = "inverse" if getattr(exc, "field", "") == "inverse" else "options"
            raise SweepError(path, key, str(exc)) from None
    count = (len(goals) * len(models) * len(Ts) * len(harmonics) * len(combos)
             * len(inverses))
    if count > MAX_TASKS:
        raise SweepError(path, "", f"{count} tasks: more than a sweep may hold (MAX_TASKS = "
                                   f"{MAX_TASKS}); split it into several sweep files")
    widest = goals[int(np.argmax(np.abs(goals).max(axis=1)))] if len(goals) else None
    # the options that decide a task's sizes and scales, each combination checked once
    bounds = {(o.steps, o.steps_max, o.optimize is not None, o.memory_limit,
               o.tol_continuous): o
              for o in (PlannerOptions.from_dict(combo) for combo in combos)}
    for model, T, h in itertools.product(models, Ts, harmonics):
        try:
            problem = Problem.from_system(systems[model], goal=goals[0], T=T, harmonics=h)
            for options in bounds.values():
                # every task's sizes and scales, before a cluster starts (dcji_pin.motion.resources)
                check_bounds(problem, options, "options.memory_limit",
                             "options.tol_continuous")
                check_scales(widest, problem.c0, problem.basis.T, options.tol_continuous,
                             "options.tol_continuous")
        except MemoryLimit as exc:
            raise SweepError(path, "options.memory_limit",
                             f"{Path(model).stem}, T = {T}, harmonics = {h}: {exc}") from None
        except ProblemError as exc:
            raise SweepError(path, exc.field if exc.field in ("T", "harmonics") else "goals",
                             f"{Path(model).stem}: {exc}") from None
    tasks = []
    for goal, model, T, h, combo, inverse in itertools.product(
            goals, models, Ts, harmonics, combos, inverses):
        params = {"model": model, "goal": [float(g) for g in goal], "T": T, "harmonics": h,
                  "inverse": inverse, "options": combo}
        if global_route is not None:  # only then: the other tasks keep their identities
            params["global"] = global_route.to_dict()
        tasks.append(Task(len(tasks), task_id(params), params))
    ids = {t.id for t in tasks}
    if len(ids) != len(tasks):
        raise SweepError(path, "", f"{len(tasks) - len(ids)} tasks repeat another (the same "
                                   f"parameters twice); remove the duplicate axis values")
    return Sweep(path, name, tuple(tasks), batch, outputs, text)


def read_sweep(path: str | Path) -> Sweep:
    """Read, validate and enumerate a sweep file.

    Raises:
        SweepError: the file is missing, not TOML, or fails validation.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SweepError(path, "", f"cannot read the sweep file: {exc.strerror}") from None
    try:
        doc: dict[str, Any] = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(path, "", f"not valid TOML: {exc}") from None
    return parse_sweep(doc, path, text)
