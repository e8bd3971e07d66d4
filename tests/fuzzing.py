"""What the fuzz tests share: hypothesis strategies for values and mutations of nested
TOML/JSON documents, a TOML writer for any such document, and the in-process CLI runner
that checks the outcome (exit 0, or one typed line and exit 1 or 2; never a traceback)."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import sys
import time
from pathlib import Path

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from toml_writer import toml_value as plain_toml_value

from dcji_pin.cli import main

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
MODELS = sorted((ROOT / "models").glob("*.toml"))
URDFS = sorted((ROOT / "urdf").glob("*.urdf"))
SWEEPS = sorted((ROOT / "sweeps").glob("*.toml"))
CASE_SECONDS = 20.0
"""A case that runs longer hangs (each is bounded by a time limit or fails at once: a few
tenths of a second on a quiet machine; the margin is for a loaded one)."""

FUZZ = settings(deadline=None, database=None,
               derandomize=os.environ.get("DCJI_FUZZ") != "random",
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                      HealthCheck.data_too_large, HealthCheck.filter_too_much])
"""The settings every fuzz test starts from (``max_examples`` is set per test): the same
cases every run (CI), or new ones each run with ``DCJI_FUZZ=random`` in the environment."""

# ------------------------------------------------------------------ values
TEXT = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
"""Unicode text (no lone surrogates: a file cannot hold them)."""
NUMBER = st.one_of(
    st.integers(-10, 10), st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 0.0, -0.0, 1e-300, 1e300, 1.7e308, -1e308, math.nan, math.inf,
                     -math.inf, 10**6, 2**31, 5e-324]))
SCALAR = st.one_of(NUMBER, st.booleans(), TEXT,
                   st.sampled_from(["", " ", "pi", "-pi/2", "nan", "inf", "1e999", "x" * 300,
                                    "é", "日本", "\u202e", "0x10", "1_000", "..", "/", "null"]))
VALUE = st.recursive(SCALAR, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(TEXT, inner, max_size=3)), max_leaves=8)
"""Any TOML value: a scalar of any type, an empty or short array, a small table."""


# ------------------------------------------------------------------ documents
def paths(doc, prefix=()) -> list[tuple]:
    """Every key path into a nested dict/list document (tables, arrays, scalars)."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) \
        if isinstance(doc, list) else ()
    for k, v in items:
        out.append((*prefix, k))
        out.extend(paths(v, (*prefix, k)))
    return out


def _parent(doc, path):
    for k in path[:-1]:
        doc = doc[k]
    return doc


MUTATIONS = ("remove", "rename", "replace", "replace", "empty", "shorten", "lengthen",
             "negate", "huge", "nan", "unicode", "wrap")


@st.composite
def mutated(draw, doc, count: int = 3):
    """``doc`` (a deep copy) with 1..count mutations at drawn key paths: a key removed or
    renamed, a value replaced by any value (wrong type, empty, huge, negative, NaN, unicode),
    an array shortened or lengthened; returns (doc, the mutations)."""
    doc = json.loads(json.dumps(doc))  # a deep copy (the documents hold JSON types only)
    done = []
    for _ in range(draw(st.integers(1, count))):
        where = paths(doc)
        if not where:
            break
        path = draw(st.sampled_from(where))
        parent, key = _parent(doc, path), path[-1]
        op = draw(st.sampled_from(MUTATIONS))
        old = parent[key]
        if op == "remove":
            del parent[key]
        elif op == "rename" and isinstance(parent, dict):
            new = draw(st.one_of(TEXT, st.sampled_from([str(key).upper(), str(key) + "_",
                                                        str(key)[:-1] or "k"])))
            del parent[key]
            parent[new] = old
        elif op == "empty":
            parent[key] = draw(st.sampled_from(["", [], {}, 0]))
        elif op == "shorten" and isinstance(old, list) and old:
            parent[key] = old[:draw(st.integers(0, len(old) - 1))]
        elif op == "lengthen" and isinstance(old, list):
            parent[key] = old + draw(st.lists(st.one_of(SCALAR, st.just(old[0] if old else 1)),
                                              min_size=1, max_size=4))
        elif op == "negate" and isinstance(old, (int, float)) and not isinstance(old, bool):
            parent[key] = -old - draw(st.sampled_from([0, 1, 1e6]))
        elif op == "huge":
            parent[key] = draw(st.sampled_from([1e308, 10**18, 2**63 - 1, -1e308, "9" * 400,
                                                [0.0] * 200]))
        elif op == "nan":
            parent[key] = draw(st.sampled_from([math.nan, math.inf, -math.inf, "nan"]))
        elif op == "unicode":
            parent[key] = draw(st.sampled_from(["é", "日本語", "\u202e\u0000x", "🦀", "Ω" * 50]))
        elif op == "wrap":
            parent[key] = [old] if not isinstance(old, list) else {"value": old}
        else:
            parent[key] = draw(VALUE)
        done.append((op, path))
    return doc, done


def _key(k) -> str:
    return json.dumps(str(k), ensure_ascii=False)


def toml_value(x) -> str:
    """Any JSON-like value as TOML (inline tables and arrays, nan and ±inf; None as ""):
    :func:`toml_writer.toml_value`, with every key quoted and strings JSON-escaped (control
    characters, quotes, unicode)."""
    if x is None:
        return '""'
    if isinstance(x, (bool, int, float)):
        return plain_toml_value(x)
    if isinstance(x, str):
        return json.dumps(x, ensure_ascii=False)
    if isinstance(x, list):
        return "[" + ", ".join(toml_value(v) for v in x) + "]"
    if isinstance(x, dict):
        return "{ " + ", ".join(f"{_key(k)} = {toml_value(v)}" for k, v in x.items()) + " }"
    raise TypeError(type(x))


def toml_text(doc: dict, duplicate: str | None = None) -> str:
    """``doc`` as TOML text, one ``"key" = value`` line per top-level key; ``duplicate``: a
    top-level key written twice (a TOML error the reader must name)."""
    lines = [f"{_key(k)} = {toml_value(v)}" for k, v in doc.items()]
    if duplicate is not None and duplicate in doc:
        lines.append(f"{_key(duplicate)} = {toml_value(doc[duplicate])}")
    return "\n".join(lines) + "\n"


def read_toml(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))


# ------------------------------------------------------------------ running the CLI
def run_cli(argv: list[str], codes=(0, 2)) -> tuple[int, str, str]:
    """``dcji-pin argv`` in this process: (exit code, stdout, stderr), checked.

    Checks: the code is one of ``codes``; a non-zero code comes with one line on stderr
    beginning with ``dcji-pin``, or argparse's usage and its one ``error:`` line (exit 2);
    no traceback; the case ends within :data:`CASE_SECONDS`. Any exception other than
    argparse's exit propagates (the test fails with it: that is a bug).
    """
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: usage and one error line, exit 2
            code = exc.code
            assert code in (0, 2), (argv, code)
            text = err.getvalue()
            assert code == 0 or ": error: " in text.strip().split("\n")[-1], (argv, text)
            return code, out.getvalue(), text
    seconds = time.perf_counter() - t0
    text = err.getvalue()
    assert code in codes, (argv, code, text)
    assert "Traceback" not in text, (argv, text)
    if code != 0:
        lines = [line for line in text.strip().split("\n")
                 if line.startswith("dcji-pin") and ("error" in line or "failed" in line)]
        assert len(lines) == 1 and lines[0] == text.strip().split("\n")[-1], (argv, text)
    assert seconds < CASE_SECONDS, (argv, seconds)
    return code, out.getvalue(), text
