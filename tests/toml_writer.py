"""Writing small TOML model files in tests (the standard library reads TOML, not writes it)."""

import math
from pathlib import Path


def toml_value(x) -> str:
    """A Python value as TOML text (inline tables and arrays; nan and ±inf as TOML has them)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, (int, float)):
        return repr(x)
    if isinstance(x, (str, Path)):
        s = str(x).replace("\\", "\\\\").replace('"', '\\"')
        return f'"{s}"'
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in x) + "]"
    if isinstance(x, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in x.items()) + " }"
    raise TypeError(type(x))


def write_model(folder: Path, data: dict, name: str = "model.toml") -> Path:
    """Write ``data`` as a TOML model file (one ``key = value`` line per top-level key)."""
    path = folder / name
    path.write_text("".join(f"{k} = {toml_value(v)}\n" for k, v in data.items()),
                    encoding="utf-8")
    return path
