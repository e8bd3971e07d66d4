"""Result folders of a plan: save a :class:`~dcji_pin.planner.PlanResult`, load it back.

A result folder holds::

    results.json        the summary: model, goal, inverse, scheme, final error, λ, λ0, q0,
                        T, basis, options, metrics, events, history (one entry per iteration)
    trajectory.csv      t, the model's named coordinates (x, y, theta, ... — θ continuous),
                        u1..um (:meth:`Trajectory.to_csv <dcji_pin.trajectory.Trajectory.to_csv>`)
    xy.png              the base's XY path with the robot drawn along it (planar base only)
    error.png           ‖e‖ and σ_min of the mobility matrix per iteration (log scale)
    controls.png        u(t)
    coordinates.png     the joint coordinates and θ against t
    (each figure also as .svg with ``svg=True``, ``dcji-pin plan --svg``)

:func:`save_plan` builds the folder under a temporary name and renames it into place
(:func:`dcji_pin.io.atomic_directory`): an error or Ctrl-C leaves either the old folder or the
new one, never a partial one. It refuses to replace a folder that is not a result folder.

:func:`load_result` reads it back as a :class:`LoadedResult`: λ (bit-identical: JSON keeps
every float's shortest round-trip repr), the metrics, the trajectory, the history, and
:meth:`LoadedResult.problem`, which loads the model and rebuilds the
:class:`~dcji_pin.planner.Problem` with the saved goal, T, basis, q0 and λ0.

The ``model`` field is the bundled model's name (``"trident_snake_body"``) when the model file
is one of the bundled ones, otherwise the model file's absolute path, so that
``dcji-pin view`` and :meth:`LoadedResult.problem` find it from any working directory.

Every problem with a folder (missing, not JSON, a missing or mistyped field, a CSV that does
not match) raises :class:`ResultError` (one class with :mod:`dcji_pin.viewer`'s) naming the
file and the field.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ResultError
from .io import atomic_directory, atomic_write_text
from .plan_result import FORMAT, PlanResult
from .planner import IterationRecord, PlannerOptions, Problem
from .problem import model_reference
from .trajectory import Trajectory

__all__ = [
    "FORMAT",
    "RESULTS_FILE",
    "TRAJECTORY_FILE",
    "LoadedResult",
    "ResultError",
    "check_output_folder",
    "load_result",
    "model_reference",
    "save_plan",
]

RESULTS_FILE = "results.json"
TRAJECTORY_FILE = "trajectory.csv"
PLOTS = ("xy", "error", "controls", "coordinates")
"""The plot stems a result folder may hold (each as .png and .svg)."""
LABELS = {"dc": "DCJI", "mp": "MPJI", "damped": "damped"}
"""Legend labels of the inverses in the plots."""


# ----------------------------------------------------------------------------- helpers
def _jsonable(x: Any) -> Any:
    """x with numpy scalars/arrays made plain and non-finite floats made ``None`` (JSON null)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def check_output_folder(out_dir: str | os.PathLike) -> Path:
    """Check that ``out_dir`` may be (re)placed by a result folder; returns it, absolute.

    It may be missing, an empty folder, or a result folder (it holds results.json). Anything
    else — a file, a folder with other contents, the working directory or one of its parents —
    is refused, since saving replaces the whole folder.

    Raises:
        ResultError: the folder would not be safe to replace.
    """
    target = Path(out_dir).expanduser().resolve()
    if not target.exists():
        return target
    if not target.is_dir():
        raise ResultError(target, "exists and is not a folder; not replacing it")
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents:
        raise ResultError(target, "is the working directory or one of its parents; "
                                  "choose another output folder")
    if any(target.iterdir()) and not (target / RESULTS_FILE).is_file():
        raise ResultError(target, f"exists and is not a result folder (no {RESULTS_FILE}); "
                                  f"not replacing it")
    return target


def _write_plots(result: PlanResult, folder: Path, formats: tuple[str, ...]) -> list[str]:
    """The figures of a plan into ``folder`` in ``formats``; returns the file names written."""
    from . import plots  # matplotlib only when plots are asked for

    problem = result.problem
    system = problem.system
    traj = result.trajectory
    label = LABELS.get(result.options.inverse, result.options.inverse)
    stems: list[str] = []
    if system.robot.has_planar_base and {"x", "y"} <= set(traj.coordinate_names):
        # the goal marks the XY plot when the output starts with the base pose (x, y, θ)
        names = list(system.output_map.names)
        goal = problem.goal[:3] if names[:3] == ["x", "y", "theta"] else None
        plots.plot_xy({label: traj}, system, folder / "xy", goal=goal, formats=formats)
        stems.append("xy")
    plots.plot_convergence(result.errors, [h.sigma_min for h in result.history],
                           folder / "error", label=label, formats=formats)
    plots.plot_controls(traj, folder / "controls", formats=formats)
    plots.plot_coordinates(traj, folder / "coordinates", formats=formats)
    stems += ["error", "controls", "coordinates"]
    return [f"{stem}.{ext}" for stem in stems for ext in formats]


def save_plan(result: PlanResult, out_dir: str | os.PathLike, plots: bool = True,
              model: str | None = None, svg: bool = False) -> Path:
    """Write a plan's result folder (results.json, trajectory.csv, plots), atomically.

    Args:
        result: what :func:`~dcji_pin.planner.plan` returned.
        out_dir: the result folder; created, or replaced if it is already a result folder.
        plots: also write the figures (PNG; see the module docstring).
        svg: write every figure as SVG too.
        model: what to record as ``model`` (default: :func:`model_reference` of the
            problem's model file).

    Returns:
        The folder's absolute path.

    Raises:
        ResultError: ``out_dir`` is not safe to replace (:func:`check_output_folder`), the
            problem names no model file, or the folder cannot be written.
    """
    target = check_output_folder(out_dir)
    if model is None:
        if not result.problem.model:
            raise ResultError(target, "the problem has no model file to record; pass model=")
        model = model_reference(result.problem.model)
    summary = result.to_dict(model)
    try:
        with atomic_directory(target) as tmp:
            result.trajectory.to_csv(tmp / TRAJECTORY_FILE)
            formats = ("png", "svg") if svg else ("png",)
            summary["plots"] = _write_plots(result, tmp, formats) if plots else []
            text = json.dumps(_jsonable(summary), indent=2, allow_nan=False)
            atomic_write_text(tmp / RESULTS_FILE, text + "\n")
    except OSError as exc:
        raise ResultError(target, f"cannot write the result folder: "
                                  f"{exc.strerror or exc}") from None
    return target


# ----------------------------------------------------------------------------- loading
@dataclass
class LoadedResult:
    """A result folder read back by :func:`load_result`.

    Attributes:
        folder: the result folder (absolute).
        model: the model as recorded (a bundled name or an absolute path).
        model_name: the model's ``name``.
        output: the output's component names, (r,).
        goal: y_d, (r,).
        inverse: "dc", "mp" or "damped".
        scheme: "homotopy", "flow" or "euler".
        success: the final error was below the tolerance.
        final_error: ‖K(λ) − y_d‖ at the end [output units].
        tol: the tolerance.
        iterations: iterations run.
        rollouts: rollouts run.
        seconds: planning wall time [s].
        metrics: length [m], area_signed, area_lobes [m²] of the XY path (may be empty).
        lam: the final λ, (s,).
        lam0: the initial λ, (s,).
        coordinates: the model's coordinate names, (nv,).
        q0: the initial named coordinates {name: value} [m, rad].
        inputs: the input labels, (m,).
        T: the horizon [s].
        basis: the basis description (family, T, m, k, s, normalized, harmonics | degree).
        options: the planner options as saved (field → value).
        events: notable events of the plan.
        history: one :class:`~dcji_pin.schemes.base.IterationRecord` per iteration.
        continuous_error: ‖k(q(T)) − y_d‖ of the controls on the continuous system.
        steps: the RK4 step count of the final (certified) grid.
        certification: the grids tried, the integrator and its tolerances.
        conditioning: σ_min of the mobility matrix and of N(q), max ‖G(q)u‖.
        trajectory: the planned motion (t (N,), c (N, nv), u (N, m); no ċ).
        data: the whole results.json.
    """

    folder: Path
    model: str
    model_name: str
    output: list[str]
    goal: np.ndarray
    inverse: str
    scheme: str
    success: bool
    final_error: float
    tol: float
    iterations: int
    rollouts: int
    seconds: float
    metrics: dict[str, float]
    lam: np.ndarray
    lam0: np.ndarray
    coordinates: list[str]
    q0: dict[str, float]
    inputs: list[str]
    T: float
    basis: dict[str, Any]
    options: dict[str, Any]
    events: list[str]
    history: list[IterationRecord]
    trajectory: Trajectory
    continuous_error: float
    steps: int
    certification: dict[str, Any]
    conditioning: dict[str, float]
    data: dict[str, Any] = field(repr=False, default_factory=dict)

    @property
    def errors(self) -> np.ndarray:
        """‖e‖ per iteration, (iterations + 1,)."""
        return np.array([h.error for h in self.history])

    def model_path(self) -> str:
        """The model to load: as recorded if absolute, else relative to the folder if such a
        file exists, else as recorded (relative to the working directory, or a bundled name)."""
        given = Path(self.model)
        if not given.is_absolute() and (self.folder / given).is_file():
            return str(self.folder / given)
        return self.model

    def system(self):
        """Load the model (:func:`dcji_pin.load`); returns the :class:`~dcji_pin.System`.

        Raises:
            ModelError and subclasses: the model cannot be loaded.
            ResultError: its coordinates differ from the saved ones.
        """
        from .system import load

        system = load(self.model_path())
        names = list(system.robot.coordinate_names)
        if names != self.coordinates:
            raise ResultError(self.folder / RESULTS_FILE,
                              f"the model's coordinates ({', '.join(names)}) differ from the "
                              f"saved ones ({', '.join(self.coordinates)})")
        return system

    def problem(self, system=None) -> Problem:
        """The saved problem, rebuilt: the model (or ``system``) with the saved goal, T, basis,
        q0 and λ0. Planning it with :meth:`planner_options` repeats the plan.

        Raises:
            ModelError and subclasses: the model cannot be loaded.
            ResultError: the saved problem does not fit the model (coordinates, basis size).
            ProblemError: a saved value is out of range for the model.
        """
        system = system if system is not None else self.system()
        b = self.basis
        size = b.get("harmonics", b.get("degree"))
        if not isinstance(size, int) or isinstance(size, bool):
            raise ResultError(self.folder / RESULTS_FILE,
                              "'basis' needs an integer 'harmonics' (trig) or 'degree' (legendre)")
        problem = Problem.from_system(system, goal=self.goal, T=self.T, harmonics=size,
                                      family=b.get("family"), normalized=b.get("normalized"),
                                      c0=self.q0, lam0=self.lam0)
        rebuilt = problem.basis.describe()
        if any(rebuilt.get(k) != b.get(k) for k in ("family", "m", "k", "s")):
            raise ResultError(self.folder / RESULTS_FILE,
                              f"the saved basis {b} does not fit the model (rebuilt: {rebuilt})")
        return problem

    def planner_options(self) -> PlannerOptions:
        """The saved planner options as :class:`~dcji_pin.planner.PlannerOptions` (fields this
        version does not know are left out).

        Raises:
            ProblemError: a saved option is out of range.
        """
        known = {f.name for f in fields(PlannerOptions)}
        return PlannerOptions(**{k: v for k, v in self.options.items() if k in known}).validate()


class _Fields:
    """Reads results.json's fields with their types, naming the file and key on failure."""

    def __init__(self, path: Path, data: dict):
        self.path = path
        self.data = data

    def fail(self, key: str, reason: str) -> ResultError:
        return ResultError(self.path, f"'{key}' {reason}")

    def get(self, key: str, kind, required: bool = True, default=None):
        if key not in self.data:
            if required:
                raise self.fail(key, "is missing")
            return default
        value = self.data[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
            want = " or ".join(k.__name__ for k in kinds)
            raise self.fail(key, f"must be {want}, got {type(value).__name__}")
        return value

    def number(self, key: str, finite: bool = True, required: bool = True) -> float:
        value = self.get(key, (int, float, type(None)), required, None)
        x = float("nan") if value is None else float(value)
        if finite and not math.isfinite(x):
            raise self.fail(key, f"must be a finite number, got {value!r}")
        return x

    def vector(self, key: str, size: int | None = None) -> np.ndarray:
        value = self.get(key, list)
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise self.fail(key, "must be a list of numbers")
        x = np.array(value, dtype=float)
        if size is not None and x.shape != (size,):
            raise self.fail(key, f"must have {size} values, got {x.size}")
        if not np.all(np.isfinite(x)):
            raise self.fail(key, "must be finite")
        return x

    def strings(self, key: str) -> list[str]:
        value = self.get(key, list)
        if not all(isinstance(v, str) for v in value):
            raise self.fail(key, "must be a list of strings")
        return list(value)


def _history(fl: _Fields) -> list[IterationRecord]:
    out = []
    for i, h in enumerate(fl.get("history", list)):
        if not isinstance(h, dict):
            raise fl.fail(f"history[{i}]", "must be an object")
        hf = _Fields(fl.path, h)
        try:
            out.append(IterationRecord(hf.get("iteration", int), hf.number("error", False),
                                       hf.vector("lam"), hf.number("time", False),
                                       hf.get("rollouts", int), hf.number("step", False, False),
                                       hf.number("sigma_min", False, False),
                                       hf.number("speed_max", False, False),
                                       hf.get("steps", int)))
        except ResultError as exc:
            raise fl.fail(f"history[{i}]", exc.reason) from None
    return out


def read_results_json(folder: str | os.PathLike) -> tuple[Path, Path, dict]:
    """Read ``folder/results.json``: returns (folder, its path, the JSON object).

    Raises:
        ResultError: the folder or the file is missing, unreadable, not JSON, or not an object.
    """
    folder = Path(folder).expanduser().resolve()
    if not folder.is_dir():
        raise ResultError(folder, "no such result folder")
    path = folder / RESULTS_FILE
    if not path.is_file():
        raise ResultError(path, "no such file (a result folder holds results.json)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ResultError(path, f"not valid JSON: {exc.msg} (line {exc.lineno}, "
                                f"column {exc.colno})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ResultError(path, f"cannot be read: {exc}") from None
    if not isinstance(data, dict):
        raise ResultError(path, f"must hold a JSON object, got {type(data).__name__}")
    return folder, path, data


def load_result(folder: str | os.PathLike) -> LoadedResult:
    """Read a result folder written by :func:`save_plan`.

    Args:
        folder: the result folder (holds results.json and trajectory.csv).

    Raises:
        ResultError: the folder or a file is missing, results.json is not JSON or lacks a
            field (or has one of the wrong type or size), or the CSV does not match it.
    """
    folder, path, data = read_results_json(folder)
    if "cases" in data:
        raise ResultError(path, "this is a paper result (it has 'cases'), not a plan result")
    fl = _Fields(path, data)
    model = fl.get("model", str)
    if not model:
        raise fl.fail("model", "must be a non-empty string")
    output = fl.strings("output")
    goal = fl.vector("goal", len(output))
    lam = fl.vector("lam")
    lam0 = fl.vector("lam0", lam.size)
    coordinates = fl.strings("coordinates")
    q0_raw = fl.get("q0", dict)
    if list(q0_raw) != coordinates or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in q0_raw.values()):
        raise fl.fail("q0", "must map each of 'coordinates' to a finite number, in order")
    inputs = fl.strings("inputs")
    basis = fl.get("basis", dict)
    if basis.get("s") != lam.size:
        raise fl.fail("basis", f"has s = {basis.get('s')!r}, but 'lam' has {lam.size} values")
    metrics = fl.get("metrics", dict)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in metrics.values()):
        raise fl.fail("metrics", "must map names to numbers")
    events = fl.strings("events")

    csv_name = fl.get("trajectory", str)
    csv = folder / csv_name
    if not csv.is_file():
        raise ResultError(csv, f"no such trajectory file (named by {path})")
    try:
        traj = Trajectory.from_csv(csv, input_names=tuple(inputs))
    except (ValueError, OSError, IndexError) as exc:
        raise ResultError(csv, f"not a trajectory CSV: {exc}") from None
    if list(traj.coordinate_names) != coordinates or traj.u.shape[1] != len(inputs):
        raise ResultError(csv, f"columns {', '.join(traj.header)} do not match results.json "
                               f"(coordinates {', '.join(coordinates)}; {len(inputs)} inputs)")

    return LoadedResult(
        folder=folder, model=model, model_name=fl.get("model_name", str, False, ""),
        output=output, goal=goal, inverse=fl.get("inverse", str), scheme=fl.get("scheme", str),
        success=fl.get("success", bool), final_error=fl.number("final_error", False),
        tol=fl.number("tol"), iterations=fl.get("iterations", int),
        rollouts=fl.get("rollouts", int), seconds=fl.number("seconds"),
        metrics={k: float(v) for k, v in metrics.items()}, lam=lam, lam0=lam0,
        coordinates=coordinates, q0={k: float(v) for k, v in q0_raw.items()}, inputs=inputs,
        T=fl.number("T"), basis=dict(basis), options=dict(fl.get("options", dict)),
        events=events, history=_history(fl), trajectory=traj,
        continuous_error=fl.number("continuous_error"), steps=fl.get("steps", int),
        certification=dict(fl.get("certification", dict)),
        conditioning={k: float("nan") if v is None else float(v)
                      for k, v in fl.get("conditioning", dict).items()}, data=data)
