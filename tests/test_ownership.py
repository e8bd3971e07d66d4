"""An object is written by the module that owns it: no module assigns an attribute of an object
whose class another module of the package defines.

Read from the source with :mod:`ast`: every class of the package, with the attributes its
methods set on ``self``; then every assignment ``x.a = ...`` (or ``x.a += ...``) whose target
``x`` is not ``self`` or ``cls``. Such an assignment is an error when ``a`` is an attribute of
a class of another module and of no class of the module that assigns it (an object of a
foreign class, of the standard library or of a dependency, is not the package's to police).
"""

from __future__ import annotations

import ast
from collections import defaultdict
from functools import cache
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "dcji_pin"


@cache
def _trees() -> dict[str, ast.Module]:
    return {str(p.relative_to(PACKAGE.parent)): ast.parse(p.read_text(encoding="utf-8"))
            for p in sorted(PACKAGE.rglob("*.py"))}


def _own_attributes(tree: ast.Module) -> set[str]:
    """The attributes the classes of a module set on ``self`` (or declare in their body)."""
    out: set[str] = set()
    for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
        for node in ast.walk(cls):
            targets = node.targets if isinstance(node, ast.Assign) else \
                [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else []
            for target in targets:
                for t in ast.walk(target):
                    if isinstance(t, ast.Attribute) and isinstance(t.value, ast.Name) \
                            and t.value.id == "self":
                        out.add(t.attr)
        for stmt in cls.body:   # dataclass fields, class attributes
            if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
                out.add(stmt.target.id)
    return out


FOREIGN = {("dcji_pin/cli/__init__.py", "sub.required"),
           ("dcji_pin/robot/python_objects.py", "out.spec")}
"""Writes to objects that are not the package's but share an attribute name with a class of
it: argparse's subparsers action, and the output object a model file's Python code returned
(its ``spec`` records the model file's ``[output]`` table)."""


def _targets(node: ast.expr) -> list[ast.expr]:
    """The assigned names of a target (the elements of a tuple or list target)."""
    if isinstance(node, (ast.Tuple, ast.List)):
        return [t for elt in node.elts for t in _targets(elt)]
    return [node]


def _writes(tree: ast.Module) -> list[tuple[int, str, str]]:
    """(line, target, attribute) of each assignment to an attribute of something not self."""
    out = []
    for node in ast.walk(tree):
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else []
        for t in (t for target in targets for t in _targets(target)):
            if isinstance(t, ast.Attribute) and not (
                    isinstance(t.value, ast.Name) and t.value.id in ("self", "cls")):
                out.append((t.lineno, ast.unparse(t.value), t.attr))
    return out


def test_the_classes_attributes_are_read():
    owners = _own_attributes(_trees()["dcji_pin/planning/schemes/base.py"])
    assert {"plan_leg", "lam0_used", "budget", "inverse", "history", "rollout"} <= owners


def test_no_module_writes_attributes_of_another_modules_objects():
    owned: dict[str, set[str]] = defaultdict(set)   # attribute -> modules whose classes set it
    for name, tree in _trees().items():
        for attr in _own_attributes(tree):
            owned[attr].add(name)
    wrong = []
    for name, tree in _trees().items():
        mine = _own_attributes(tree)
        for line, target, attr in _writes(tree):
            if attr in owned and attr not in mine and (name, f"{target}.{attr}") not in FOREIGN:
                wrong.append(f"{name}:{line}: {target}.{attr} (owned by "
                             f"{', '.join(sorted(owned[attr]))})")
    assert not wrong, "\n".join(wrong)
