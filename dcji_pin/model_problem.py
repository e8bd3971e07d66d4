"""The ``[problem]`` table of a model file, read and validated: the default planning
problem (:class:`~dcji_pin.spec.ProblemSpec`) with its state constraints and its
``[problem.global]`` table (:class:`~dcji_pin.spec.GlobalOptions`).

The tables are walked by the model file's reader (:func:`dcji_pin.model_file.read_model_file`
passes its :class:`~dcji_pin.fields.FieldReader`); errors name the file and the key. The
problem's start, ``problem.q0``, as named coordinates c0 and as q0: :func:`start_coordinates`,
:func:`start_configuration`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

from .errors import DcjiError, ProblemError
from .fields import FieldReader, parse_number
from .obstacles import OBSTACLE_TYPES, ClearanceFrame, obstacle_from_dict
from .spec import GLOBAL_KEYS, BasisSpec, GlobalOptions, ModelSpec, ProblemSpec

if TYPE_CHECKING:
    import numpy as np

__all__ = ["NamedCoordinates", "read_global", "read_problem", "start_configuration",
           "start_coordinates"]


class NamedCoordinates(Protocol):
    """A robot's named coordinates c (nv,) and configuration q (nq,)
    (:class:`dcji_pin.robot.model.RobotModel`)."""

    def coordinates_from_dict(self, values: dict[str, float]) -> np.ndarray: ...

    def q_from_coordinates(self, c: np.ndarray) -> np.ndarray: ...


def start_coordinates(spec: ModelSpec | None, robot: NamedCoordinates) -> np.ndarray:
    """The problem's start c0 (nv,): the model file's ``problem.q0`` (named coordinates,
    the others 0; all 0 without a model file)."""
    return robot.coordinates_from_dict(spec.problem.q0 if spec is not None else {})


def start_configuration(spec: ModelSpec | None, robot: NamedCoordinates) -> np.ndarray:
    """The problem's start q0 (nq,): :func:`start_coordinates` as a configuration."""
    return robot.q_from_coordinates(start_coordinates(spec, robot))


def read_problem(rd: FieldReader, data: Any) -> ProblemSpec:
    """The ``[problem]`` table (``rd``: the model file's field reader).

    Raises:
        ModelFileError: an unknown key, a wrong type or value (the key is named).
    """
    t = rd.table(data, "problem", {"q0", "goal", "T", "basis", "lam0", "obstacles",
                                   "clearance_frames", "margin", "joint_limits", "u_max",
                                   "rest", "effort_limits", "effort_max", "global",
                                   "input_scale"})
    q0_raw = rd.typed(t, "problem", "q0", dict, {})
    q0 = {k: rd.number(q0_raw, "problem.q0", k) for k in q0_raw}
    goal_raw = rd.typed(t, "problem", "goal", list, [])
    goal = []
    for i, g in enumerate(goal_raw):
        try:
            goal.append(parse_number(g, f"problem.goal[{i}]"))
        except ValueError as exc:
            raise rd.fail(f"problem.goal[{i}]", str(exc)) from None
        if not math.isfinite(goal[-1]):
            raise rd.fail(f"problem.goal[{i}]", f"must be finite, got {goal[-1]}")
    T = rd.number(t, "problem", "T", 1.0)
    if T <= 0:
        raise rd.fail("problem.T", f"must be > 0, got {T}")
    b = rd.table(t.get("basis", {}), "problem.basis", {"family", "harmonics", "normalized"})
    basis = BasisSpec(
        family=rd.choice(b, "problem.basis", "family", ("trig", "legendre"), "trig"),
        harmonics=rd.typed(b, "problem.basis", "harmonics", int, 2),
        normalized=rd.typed(b, "problem.basis", "normalized", bool, True),
    )
    if basis.harmonics < 0:
        raise rd.fail("problem.basis.harmonics", f"must be >= 0, got {basis.harmonics}")
    lam0: str | tuple[float, ...] = "zero"
    if "lam0" in t:
        raw = t["lam0"]
        if raw == "zero":
            lam0 = "zero"
        elif isinstance(raw, list):
            lam0 = tuple(rd.number({f"lam0[{i}]": x}, "problem", f"lam0[{i}]")
                         for i, x in enumerate(raw))
        else:
            raise rd.fail("problem.lam0", f"expected \"zero\" or a list of numbers, got {raw!r}")
    rest = rd.choice(t, "problem", "rest", ("none", "start", "end", "both"), "none")
    effort_limits = rd.typed(t, "problem", "effort_limits", bool, False)
    effort_max = None
    if "effort_max" in t:
        raw = t["effort_max"] if isinstance(t["effort_max"], list) else [t["effort_max"]]
        effort_max = tuple(rd.number({f"effort_max[{i}]": x}, "problem", f"effort_max[{i}]",
                                     finite=False) for i, x in enumerate(raw))
        for i, x in enumerate(effort_max):
            if not x > 0:
                raise rd.fail(f"problem.effort_max[{i}]", f"must be > 0 (inf: no bound), "
                                                          f"got {x}")
    global_route = (read_global(t["global"], "problem.global", rd.fail) if "global" in t
                    else None)

    scale = None
    if "input_scale" in t:
        raw = t["input_scale"] if isinstance(t["input_scale"], list) else [t["input_scale"]]
        scale = tuple(rd.number({f"input_scale[{i}]": x}, "problem", f"input_scale[{i}]")
                      for i, x in enumerate(raw))
        for i, x in enumerate(scale):
            if not x > 0:
                raise rd.fail(f"problem.input_scale[{i}]", f"must be > 0, got {x}")
    return ProblemSpec(q0, tuple(goal), T, basis, lam0, *_read_state_constraints(rd, t),
                       rest=rest, effort_limits=effort_limits, effort_max=effort_max,
                       global_route=global_route, input_scale=scale)


def _read_state_constraints(rd: FieldReader, t: dict):
    """(obstacles, clearance_frames, margin, joint_limits, u_max) of the ``[problem]`` table."""
    obstacles = []
    for i, o in enumerate(rd.typed(t, "problem", "obstacles", list, [])):
        key = f"problem.obstacles[{i}]"
        if not isinstance(o, dict):
            raise rd.fail(key, f"expected a table with a type ({', '.join(OBSTACLE_TYPES)}), "
                               f"got {type(o).__name__} {o!r}")
        if o.get("type") not in OBSTACLE_TYPES:
            got = f"got {o['type']!r}" if "type" in o else "but it is missing"
            raise rd.fail(f"{key}.type", f"must be one of {', '.join(OBSTACLE_TYPES)}, {got}")
        rd.table(o, key, {"type", *OBSTACLE_TYPES[o["type"]]}, {"type", *OBSTACLE_TYPES[o["type"]]})
        numbers = dict(o)
        if o["type"] == "circle":
            numbers["radius"] = rd.number(o, key, "radius")
            numbers["center"] = rd.vector(o, key, "center", 2).tolist()
        else:
            raw = rd.typed(o, key, "vertices", list)
            verts = []
            for j, v in enumerate(raw):
                if not isinstance(v, list):
                    raise rd.fail(f"{key}.vertices[{j}]", f"expected [x, y], got {v!r}")
                verts.append(rd.vector({j: v}, f"{key}.vertices", j, 2).tolist())
            numbers["vertices"] = verts
        try:
            obstacles.append(obstacle_from_dict(numbers))
        except ProblemError as exc:  # the circle's radius or the polygon's vertices
            field = "radius" if o["type"] == "circle" else "vertices"
            raise rd.fail(f"{key}.{field}", f"{exc.reason}, got {exc.value!r}") from None
    frames = []
    for i, f in enumerate(rd.typed(t, "problem", "clearance_frames", list, [])):
        key = f"problem.clearance_frames[{i}]"
        rd.table(f, key, {"frame", "radius", "offset"}, {"frame"})
        offset = rd.vector(f, key, "offset", 3, required=False)
        frame = rd.typed(f, key, "frame", str)
        if not frame:
            raise rd.fail(f"{key}.frame", "expected a frame name, got ''")
        radius = rd.number(f, key, "radius", 0.0)
        if radius < 0:
            raise rd.fail(f"{key}.radius", f"must be >= 0 [m], got {radius}")
        frames.append(ClearanceFrame(frame, radius,
                                     (0.0, 0.0, 0.0) if offset is None else tuple(offset)))
    margin = rd.number(t, "problem", "margin")
    if margin is not None and margin < 0:
        raise rd.fail("problem.margin", f"must be >= 0, got {margin}")
    joint_limits = rd.typed(t, "problem", "joint_limits", bool, False)
    u_max = None
    if "u_max" in t:
        raw = t["u_max"]
        raw = raw if isinstance(raw, list) else [raw]
        u_max = tuple(rd.number({f"u_max[{i}]": x}, "problem", f"u_max[{i}]", finite=False)
                      for i, x in enumerate(raw))
        for i, x in enumerate(u_max):
            if not x > 0:
                raise rd.fail(f"problem.u_max[{i}]", f"must be > 0 (inf: no bound), got {x}")
    return tuple(obstacles), tuple(frames), margin, joint_limits, u_max


def read_global(table: object, key: str, fail: Callable[[str, str], DcjiError]
                ) -> GlobalOptions:
    """:class:`GlobalOptions` from a ``[problem.global]`` table of a file.

    Args:
        table: the parsed table.
        key: its dotted name in the file ("problem.global").
        fail: makes the file's error for a (dotted key, reason) pair.

    Raises:
        what ``fail`` makes: not a table, an unknown key, a value of the wrong type or range.
    """
    if not isinstance(table, dict):
        raise fail(key, f"expected a table, got {type(table).__name__}")
    unknown = sorted(set(table) - set(GLOBAL_KEYS))
    if unknown:
        raise fail(key, f"unknown key(s) {', '.join(unknown)}; allowed: "
                        f"{', '.join(GLOBAL_KEYS)}")
    try:
        return GlobalOptions(**table)
    except ProblemError as exc:
        name = exc.field.split(".", 1)[1]
        raise fail(f"{key}.{name}", f"{exc.reason}, got {exc.value!r}") from None
    except TypeError as exc:  # pragma: no cover - every key is checked above
        raise fail(key, str(exc)) from None
