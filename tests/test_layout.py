"""The package's layout: folders that follow the data, imports that run one way down them.

The import graph is read from the source with :mod:`ast`: every module is a node, every
``import`` of a module of the package an edge (also imports inside functions). Imports under
``if TYPE_CHECKING:`` name types for annotations only and are never run: they are not edges
of the levels, but they keep to the folders' order like every import. A folder's
``__init__`` (its face) is not a node: an import of a face stands for the imports the face
makes. A module's level is one more than the highest level among the modules it imports.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "dcji_pin"

ORDER = ("robot", "motion", "planning", "results", "display", "studies", "cli")
"""The folders in the data's order: a module may import its own folder, the ones before it
and the root modules, never a folder after its own."""
MAX_ROOT_MODULES = 8
MAX_LEVELS = 12
MAX_LINES = 450


def _name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def _sources() -> dict[str, Path]:
    return {_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _faces() -> set[str]:
    return {name for name, path in _sources().items() if path.name == "__init__.py"}


def _typing_only(tree: ast.Module) -> set[int]:
    """The ids of the nodes under ``if TYPE_CHECKING:``."""
    inside: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and any(
                isinstance(n, (ast.Name, ast.Attribute))
                and getattr(n, "id", getattr(n, "attr", None)) == "TYPE_CHECKING"
                for n in ast.walk(node.test)):
            inside.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return inside


def _imported(name: str, path: Path, typing: bool) -> set[str]:
    """The package's modules (or faces) that ``name`` imports (with ``typing``, also those
    under ``if TYPE_CHECKING:``)."""
    sources = _sources()
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()

    def add(target: str) -> None:
        while target not in sources and "." in target:
            target = target.rsplit(".", 1)[0]
        if target in sources and target != name:
            found.add(target)

    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = set() if typing else _typing_only(tree)
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == PACKAGE.name:
                    add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] != PACKAGE.name:
                continue
            for alias in node.names:
                full = f"{module}.{alias.name}"
                add(full if full in sources else module)
    return found


@cache
def _graph(typing: bool = False) -> dict[str, frozenset[str]]:
    """Module → the modules it imports, faces replaced by what they import (with ``typing``,
    also the imports under ``if TYPE_CHECKING:``)."""
    direct = {name: _imported(name, path, typing) for name, path in _sources().items()}
    faces = _faces()
    graph = {}
    for name in direct:
        if name in faces:
            continue
        seen: set[str] = set()
        todo = list(direct[name])
        while todo:
            target = todo.pop()
            if target in seen:
                continue
            seen.add(target)
            if target in faces:
                todo.extend(direct[target])
        graph[name] = frozenset(t for t in seen if t not in faces and t != name)
    return graph


def _levels() -> tuple[dict[str, int], list[list[str]]]:
    """Each module's level, and the cycles met (each as the path that closes it)."""
    graph = _graph()
    level: dict[str, int] = {}
    cycles: list[list[str]] = []
    path: list[str] = []

    def visit(name: str) -> int:
        if name in level:
            return level[name]
        if name in path:
            cycles.append(path[path.index(name):] + [name])
            return 0
        path.append(name)
        level[name] = 1 + max((visit(t) for t in sorted(graph[name])), default=0)
        path.pop()
        return level[name]

    for name in sorted(graph):
        visit(name)
    return level, cycles


def _folder(name: str) -> str | None:
    """The data-order folder a module stands in (None: a root module, the errors included)."""
    parts = name.split(".")
    return parts[1] if len(parts) > 2 and parts[1] in ORDER else None


def test_the_graph_is_read():
    graph = _graph()
    assert "dcji_pin.planning.planner" in graph and "dcji_pin.robot" not in graph
    assert "dcji_pin.motion.tape" in graph["dcji_pin.motion.rollout"]
    # a face stands for what it imports; a typing-only import is no edge of the levels
    assert "dcji_pin.errors.planning" in graph["dcji_pin.planning.planner"]
    assert "dcji_pin.robot.system" not in graph["dcji_pin.motion.tape"]
    assert "dcji_pin.robot.system" in _graph(typing=True)["dcji_pin.motion.tape"]


def test_at_most_eight_modules_at_the_root():
    root = sorted(p.name for p in PACKAGE.glob("*.py")
                  if p.name not in ("__init__.py", "__main__.py"))
    assert len(root) <= MAX_ROOT_MODULES, root


def test_no_cycles_and_at_most_twelve_levels():
    level, cycles = _levels()
    assert not cycles, cycles
    deepest = max(level, key=level.get)
    assert level[deepest] <= MAX_LEVELS, (deepest, level[deepest])


def test_imports_run_down_the_folders():
    rank = {folder: i for i, folder in enumerate(ORDER)}
    wrong = []
    for name, targets in _graph(typing=True).items():
        if name == "dcji_pin.__main__":
            continue
        here = _folder(name)
        for target in targets:
            there = _folder(target)
            if there is None:
                continue
            if here is None or rank[there] > rank[here]:
                wrong.append(f"{name} -> {target}")
    assert not wrong, wrong


@pytest.mark.parametrize("name", sorted(_sources()))
def test_no_module_over_450_lines(name):
    lines = len(_sources()[name].read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_LINES, f"{name}: {lines} lines"


def test_the_design_page_shows_every_module():
    """docs/design.md's layout table names each module (or its subfolder) in its folder."""
    text = (PACKAGE.parent / "docs" / "design.md").read_text(encoding="utf-8")
    table = text[text.index("## The layers"):]
    missing = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).parts
        if rel[-1] in ("__init__.py", "__main__.py") and len(rel) <= 2:
            continue
        top_folder = len(rel) > 1 and rel[0] in ORDER
        if len(rel) > (2 if top_folder else 1):   # a subfolder: errors/, schemes/, viewer/, ...
            name = f"`{rel[1] if top_folder else rel[0]}/`"
        else:
            name = f"`{rel[-1]}`"
        if name not in table:
            missing.append("/".join(rel))
    assert not missing, missing
