"""Python objects named by a model file: ``object = "module:attribute"``, beside the file.

A model file may name Python code where its keys cannot say enough::

    [[constraints]]
    type = "python"
    object = "ball_rows:NoSpin"      # ball_rows.py in the model file's folder
    params = { frame = "ball" }      # keyword arguments of the call (optional)

    [output]
    type = "python"
    object = "ball_rows:contact_output"

The module is the file ``<module>.py`` (dots: sub-folders, or a package's ``__init__.py``)
in the model file's folder; it is *executed* when the model file is loaded, like any
``import``: a model file that names Python code runs that code. Each file is executed once
per process (the module is kept under a name of its own, so two model folders may both
have a ``rows.py``); while it runs, the folder is first on ``sys.path``, so the module can
import its neighbours.

The attribute is called with the robot and the params, ``attribute(robot, **params)``
(a class is called the same way), and must return

* for a constraint: a :class:`~dcji_pin.robot.wheel_constraints.PfaffianRows` (any object with ``n``
  ≥ 1, ``labels`` (n,), ``A(q)`` (n, nv) and ``dAv(q, v)`` (n, nv)); checked against central
  differences by :class:`~dcji_pin.robot.wheel_constraints.Constraints`;
* for an input (``[[inputs]] type = "python"``): a one-row
  :class:`~dcji_pin.robot.wheel_constraints.PfaffianRows` (``n`` = 1, ``labels`` (1,),
  ``A(q)`` (1, nv): the row s(q) of S(q), u = s(q) v, and ``dAv(q, v)`` = ∂(s(q) v)/∂q
  (1, nv)); checked against central differences by :func:`dcji_pin.robot.system.load`;
* for an output: a :class:`~dcji_pin.robot.outputs.PythonOutput` (any object with ``r`` ≥ 1,
  ``names`` (r,), ``value(q, kinematics_done=False)`` (r,) and
  ``jacobian(q, kinematics_done=False)`` (r, nv)); C is checked against central differences
  of k here.

Anything else — no such file, an import that raises, no such attribute, a call that raises,
an object of the wrong kind — is a :class:`~dcji_pin.errors.PythonObjectError` naming the
model file, the key and the reference, on one line.
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DcjiError, PythonObjectError
from ..spec import ConstraintSpec, InputSpec, OutputSpec
from .model import check_jacobian

__all__ = ["code_record", "constraint_rows", "input_row", "module_file", "output_object",
           "resolve"]

_LOADED: dict[Path, Any] = {}


def module_file(folder: Path, module: str) -> Path | None:
    """The file of ``module`` (dotted) in ``folder``: ``a/b.py`` or ``a/b/__init__.py``."""
    base = Path(folder).joinpath(*module.split("."))
    for candidate in (base.with_name(base.name + ".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate.resolve()
    return None


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _import(path: str, key: str, ref: str, folder: Path, module: str):
    file = module_file(folder, module)
    if file is None:
        rel = module.replace(".", "/")
        raise PythonObjectError(path, key, ref, f"module '{module}' not found: no {rel}.py "
                                                f"(or {rel}/__init__.py) in {folder}")
    if file in _LOADED:
        return _LOADED[file]
    digest = hashlib.sha1(str(file).encode()).hexdigest()[:12]
    name = f"dcji_pin_model_code_{digest}.{module}"
    spec = importlib.util.spec_from_file_location(name, file)
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(folder))
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except Exception as exc:  # the user's code: any failure is one line naming the key
        sys.modules.pop(name, None)
        raise PythonObjectError(path, key, ref, f"importing {file} raised "
                                                f"{_one_line(exc)}") from None
    finally:
        if sys.path and sys.path[0] == str(folder):
            sys.path.pop(0)
    _LOADED[file] = mod
    return mod


def resolve(path: str | Path, key: str, ref: str, folder: Path) -> Any:
    """The attribute named by ``ref`` = "module:attribute", the module found in ``folder``.

    Raises:
        PythonObjectError: no such module or attribute, or importing the module failed.
    """
    path = str(path)
    module, _, attr = ref.partition(":")
    obj = _import(path, key, ref, Path(folder), module)
    for part in attr.split("."):
        if not hasattr(obj, part):
            public = sorted(n for n in vars(obj) if not n.startswith("_")) \
                if hasattr(obj, "__dict__") else []
            raise PythonObjectError(path, key, ref, f"'{module}' has no attribute '{attr}' "
                                                    f"(it has: {', '.join(public) or 'none'})")
        obj = getattr(obj, part)
    return obj


def _call(path: str, key: str, ref: str, folder: Path, robot, params) -> Any:
    factory = resolve(path, key, ref, folder)
    if not callable(factory):
        raise PythonObjectError(path, key, ref, f"is a {type(factory).__name__}, not a class or "
                                                f"function to call as attribute(robot, **params)")
    try:
        return factory(robot, **dict(params))
    except DcjiError:
        raise
    except Exception as exc:  # the user's code
        raise PythonObjectError(path, key, ref, f"calling it as attribute(robot, **params) "
                                                f"raised {_one_line(exc)}") from None


def _missing(obj: Any, members: tuple[str, ...]) -> list[str]:
    return [m for m in members if not hasattr(obj, m)]


def constraint_rows(robot, spec: ConstraintSpec | InputSpec, path: str | Path, key: str):
    """The rows object of a ``type = "python"`` constraint (not yet checked numerically).

    Raises:
        PythonObjectError: see the module docstring.
    """
    path = str(path)
    rows = _call(path, f"{key}.object", spec.object, spec.folder, robot, spec.params)
    missing = _missing(rows, ("n", "labels", "A", "dAv"))
    if missing:
        raise PythonObjectError(path, f"{key}.object", spec.object,
                                f"returned a {type(rows).__name__} without {', '.join(missing)}:"
                                f" expected a PfaffianRows (n, labels, A(q), dAv(q, v))")
    n = rows.n
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise PythonObjectError(path, f"{key}.object", spec.object,
                                f"returned rows with n = {n!r}: n must be an integer >= 1")
    return rows


def input_row(robot, spec: InputSpec, path: str | Path, key: str):
    """The one-row object of a ``type = "python"`` input (not yet checked numerically).

    Raises:
        PythonObjectError: see the module docstring (also: n ≠ 1).
    """
    path = str(path)
    rows = constraint_rows(robot, spec, path, key)
    if rows.n != 1:
        raise PythonObjectError(path, f"{key}.object", spec.object,
                                f"returned rows with n = {rows.n}: an input is one row s(q) "
                                f"of S(q) (u = s(q) v); give one [[inputs]] table per input")
    return rows


def output_object(robot, spec: OutputSpec, path: str | Path):
    """The output object of a ``type = "python"`` output, C(q) checked against k(q).

    Raises:
        PythonObjectError: see the module docstring.
        DerivativeMismatch: its C(q) disagrees with central differences of k(q).
    """
    path, key = str(path), "output.object"
    out = _call(path, key, spec.object, spec.folder, robot, spec.params)
    missing = _missing(out, ("r", "names", "value", "jacobian"))
    if missing:
        raise PythonObjectError(path, key, spec.object,
                                f"returned a {type(out).__name__} without {', '.join(missing)}: "
                                f"expected a PythonOutput (r, names, value(q), jacobian(q))")
    r = out.r
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 1 \
            or len(out.names) != r:
        raise PythonObjectError(path, key, spec.object,
                                f"returned an output with r = {r!r} and {len(out.names)} names: "
                                f"r must be an integer >= 1 with one name per component")
    c = np.random.default_rng(0).uniform(-1.0, 1.0, robot.nv)
    for q in (robot.q_neutral, robot.q_from_coordinates(c)):
        check_jacobian(robot, out.value, out.jacobian(q), q, f"output C(q) of {spec.object}")
    try:
        out.spec = OutputSpec("python", names=tuple(out.names), object=spec.object,
                              params=spec.params, folder=spec.folder)
    except (AttributeError, TypeError):
        raise PythonObjectError(path, key, spec.object,
                                f"returned a {type(out).__name__} whose 'spec' cannot be set "
                                f"(dcji-pin records the output there)") from None
    return out


def code_record(spec) -> list[dict]:
    """What results.json records of a model file's Python objects (empty: it names none).

    One entry per ``type = "python"`` table: its key, the ``"module:attribute"``, the params,
    the module's file and the SHA-256 of its text when it was recorded.
    """
    if spec is None:
        return []
    items = [(f"constraints[{i}]", c) for i, c in enumerate(spec.constraints)
             if c.type == "python"]
    items += [(f"inputs[{i}]", u) for i, u in enumerate(spec.inputs) if u.object is not None]
    if spec.output.type == "python" and spec.output.object is not None:
        items.append(("output", spec.output))
    out = []
    for key, item in items:
        file = module_file(item.folder, item.object.partition(":")[0])
        digest = hashlib.sha256(file.read_bytes()).hexdigest() if file is not None else ""
        out.append({"key": key, "object": item.object, "params": dict(item.params),
                    "file": str(file) if file is not None else "", "sha256": digest})
    return out
