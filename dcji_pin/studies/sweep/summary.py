"""The summary of a sweep's table: success rates, DC/MP ratios paired by goal, failures.

:func:`summarize` reads a sweep folder and writes ``summary.json`` (every number),
``summary.md`` (the same as Markdown tables, with the figures) and the figures of
:mod:`.figures`. With ``docs=FILE`` the Markdown replaces the block between
``<!-- sweep-summary:begin -->`` and ``<!-- sweep-summary:end -->`` in FILE and the figures go
to FILE's ``images/`` folder, so a docs page shows a real run's numbers without retyping.

Paired by goal: the DC and the MP task of the same model, goal, T, basis and planner
options. A ratio is DC/MP (< 1: the DCJI's plan is shorter / encloses less / uses less
energy); ratios are taken over the pairs in which both plans succeeded.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np

from .figures import histogram_figure, map_figure
from .store import load, read_manifest

__all__ = ["RATIOS", "pairs", "summarize", "write_block"]

RATIOS = {"length": "length", "area": "area_lobes", "energy": "energy"}
"""Ratio name → the column it divides (area: the lobe area, which never cancels)."""
PAIR_KEYS = ("model", "goal_key", "T", "harmonics", "options")
BEGIN, END = "<!-- {name}:begin -->", "<!-- {name}:end -->"


def _stem(model: str) -> str:
    return Path(model).stem if model.endswith(".toml") else model


def pairs(df, a: str = "dc", b: str = "mp"):
    """One row per goal that has both an ``a`` and a ``b`` task: the goal's columns, each
    inverse's success, length, area_lobes, energy (suffixes ``_dc``, ``_mp``) and the ratios
    ``length_ratio``, ``area_ratio``, ``energy_ratio`` (a/b; NaN unless both succeeded)."""
    import pandas as pd

    df = df.assign(goal_key=[tuple(g) for g in df["goal"]])
    goal_cols = [c for c in df.columns if c.startswith("goal_") and c != "goal_key"]
    keep = [*PAIR_KEYS, *goal_cols, "success", "error_type", *RATIOS.values()]
    left = df[df["inverse"] == a][keep]
    right = df[df["inverse"] == b][[*PAIR_KEYS, "success", "error_type", *RATIOS.values()]]
    keys = list(PAIR_KEYS)
    # T / harmonics may be missing (failed before the problem was made): compare as text
    for side in (left, right):
        for k in ("T", "harmonics"):
            side[k] = side[k].astype(str)
    p = pd.merge(left, right, on=keys, suffixes=(f"_{a}", f"_{b}"))
    both = p[f"success_{a}"] & p[f"success_{b}"]
    for name, col in RATIOS.items():
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = p[f"{col}_{a}"] / p[f"{col}_{b}"]
        p[f"{name}_ratio"] = ratio.where(both)
    return p


def _quantiles(x: np.ndarray) -> dict:
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return {"n": 0}
    q05, q50, q95 = np.quantile(x, [0.05, 0.5, 0.95])
    return {"n": len(x), "below_1": float(np.mean(x < 1.0)), "median": float(q50),
            "q05": float(q05), "q95": float(q95), "min": float(x.min()), "max": float(x.max())}


def _where(p) -> dict:
    """Share of pairs in which DC is shorter, by |θ_d| and by the distance ‖(x_d, y_d)‖."""
    out = {}
    ok = p[np.isfinite(p["length_ratio"])]
    if "goal_theta" in ok:
        edges = np.linspace(0.0, math.pi, 5)
        out["abs_theta"] = _binned(np.abs(ok["goal_theta"].to_numpy()), edges,
                                   ok["length_ratio"].to_numpy())
    if "goal_x" in ok and "goal_y" in ok:
        d = np.hypot(ok["goal_x"].to_numpy(), ok["goal_y"].to_numpy())
        edges = np.array([0.0, 0.2, 0.4, 0.6, 0.85])
        out["distance"] = _binned(d, edges, ok["length_ratio"].to_numpy())
    return out


def _binned(v: np.ndarray, edges: np.ndarray, ratio: np.ndarray) -> list[dict]:
    rows = []
    for lo, hi in itertools.pairwise(edges):
        sel = (v >= lo) & (v < hi) if hi < edges[-1] else (v >= lo) & (v <= hi)
        r = ratio[sel]
        rows.append({"low": float(lo), "high": float(hi), "n": int(sel.sum()),
                     "dc_shorter": float(np.mean(r < 1.0)) if len(r) else math.nan,
                     "median": float(np.median(r)) if len(r) else math.nan})
    return rows


def _finite(x):
    """``x`` with every non-finite float replaced by None (strict JSON)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _numbers(df) -> dict:
    """Every number of the summary (JSON-ready)."""
    out: dict = {"tasks": len(df), "by_inverse": [], "pairs": {}}
    for (model, inverse), g in df.groupby(["model", "inverse"], sort=True):
        failures = g.loc[~g["success"], "error_type"].fillna("unknown").value_counts()
        ce = g.loc[g["success"], "continuous_error"].dropna().to_numpy()
        out["by_inverse"].append({
            "model": _stem(model), "inverse": inverse, "tasks": len(g),
            "success": int(g["success"].sum()), "success_rate": float(g["success"].mean()),
            "failures": {k: int(v) for k, v in failures.items()},
            "median_seconds": float(g["seconds"].median()),
            "median_rollouts": float(g["rollouts"].median()),
            "continuous_error_median": float(np.median(ce)) if len(ce) else None,
            "continuous_error_max": float(np.max(ce)) if len(ce) else None,
        })
    if {"dc", "mp"} <= set(df["inverse"]):
        p = pairs(df)
        for model, g in p.groupby("model", sort=True):
            sd, sm = g["success_dc"], g["success_mp"]
            entry = {"pairs": len(g), "both_succeeded": int((sd & sm).sum()),
                     "only_dc_failed": int((~sd & sm).sum()),
                     "only_mp_failed": int((sd & ~sm).sum()),
                     "both_failed": int((~sd & ~sm).sum())}
            for name in RATIOS:
                entry[f"{name}_ratio"] = _quantiles(g[f"{name}_ratio"].to_numpy())
            entry["where"] = _where(g)
            worst = g[np.isfinite(g["length_ratio"])].nlargest(5, "length_ratio")
            cols = [c for c in g.columns if c.startswith("goal_") and c != "goal_key"]
            entry["worst"] = [{**{c[5:]: float(r[c]) for c in cols},
                               "length_ratio": float(r["length_ratio"])}
                              for _, r in worst.iterrows()]
            out["pairs"][_stem(model)] = entry
    return out


# ---------------------------------------------------------------------- Markdown
def _pct(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.1f} %"


def _g(x, fmt: str = ".3f") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, fmt)


def _markdown(numbers: dict, manifest: dict, figures: dict[str, list[str]]) -> str:
    L = [f"Sweep `{manifest['name']}`: {numbers['tasks']} of {manifest['tasks']} tasks "
         f"finished (sweep id `{manifest['sweep_id']}`, dcji-pin "
         f"{manifest.get('dcji_pin_version', '?')}).", "",
         "| model | inverse | tasks | success | rate | failures | median s | "
         "median rollouts | continuous error (median / max) |",
         "|---|---|---:|---:|---:|---|---:|---:|---|"]
    for e in numbers["by_inverse"]:
        fails = ", ".join(f"{k} {v}" for k, v in e["failures"].items()) or "none"
        ce = ("-" if e["continuous_error_median"] is None else
              f"{e['continuous_error_median']:.1e} / {e['continuous_error_max']:.1e}")
        L.append(f"| {e['model']} | {e['inverse']} | {e['tasks']} | {e['success']} | "
                 f"{_pct(e['success_rate'])} | {fails} | {_g(e['median_seconds'])} | "
                 f"{_g(e['median_rollouts'], '.0f')} | {ce} |")
    rates = {(e["model"], e["inverse"]): e for e in numbers["by_inverse"]}
    for model, e in numbers["pairs"].items():
        q, qe = e["length_ratio"], e["energy_ratio"]
        if not q.get("n"):
            continue
        dc, mp = rates.get((model, "dc")), rates.get((model, "mp"))
        L += ["", f"**{model}**: the DC plan is shorter than the MP plan for "
                  f"{_pct(q['below_1'])} of the {q['n']} goals where both succeeded "
                  f"(length DC/MP: median {_g(q['median'])}, 5 % {_g(q['q05'])}, "
                  f"95 % {_g(q['q95'])}); its energy is lower for {_pct(qe.get('below_1'))} "
                  f"(median ratio {_g(qe.get('median'))}). The DCJI failed on "
                  f"{_pct(1 - dc['success_rate']) if dc else '-'} of the goals, Moore-Penrose "
                  f"on {_pct(1 - mp['success_rate']) if mp else '-'}."]
    if numbers["pairs"]:
        L += ["", "DC/MP ratios, paired by goal (both plans succeeded; < 1: DC smaller):", "",
              "| model | pairs | both ok | only DC failed | only MP failed | both failed | "
              "ratio | DC smaller | median | 5 % | 95 % |",
              "|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|"]
        for model, e in numbers["pairs"].items():
            for i, name in enumerate(RATIOS):
                q = e[f"{name}_ratio"]
                head = (f"| {model} | {e['pairs']} | {e['both_succeeded']} | "
                        f"{e['only_dc_failed']} | {e['only_mp_failed']} | {e['both_failed']}"
                        if i == 0 else "| | | | | |")
                L.append(f"{head} | {name} | {_pct(q.get('below_1'))} | "
                         f"{_g(q.get('median'))} | {_g(q.get('q05'))} | {_g(q.get('q95'))} |")
        for model, e in numbers["pairs"].items():
            where = e["where"]
            for key, label in (("abs_theta", "abs(θ_d) [rad]"), ("distance", "‖(x_d, y_d)‖ [m]")):
                if key not in where:
                    continue
                L += ["", f"{model}: where DC is shorter, by {label}:", "",
                      f"| {label} | pairs | DC shorter | median length ratio |",
                      "|---|---:|---:|---:|"]
                L += [f"| {b['low']:.2f} to {b['high']:.2f} | {b['n']} | "
                      f"{_pct(b['dc_shorter'])} | {_g(b['median'], '.4f')} |"
                      for b in where[key]]
            if e["worst"]:
                names = [k for k in e["worst"][0] if k != "length_ratio"]
                L += ["", f"{model}: the goals where DC loses most (largest length ratio):", "",
                      "| " + " | ".join(names) + " | length ratio |",
                      "|" + "---:|" * (len(names) + 1)]
                L += ["| " + " | ".join(f"{w[n]:.3f}" for n in names)
                      + f" | {w['length_ratio']:.4f} |" for w in e["worst"]]
    for model, links in figures.items():
        L += [""] + [f"![{Path(link).stem} ({model})]({link})" for link in links]
    return "\n".join(L) + "\n"


def write_block(path: str | Path, name: str, text: str) -> None:
    """Replace the lines between the marker lines ``<!-- name:begin -->`` and
    ``<!-- name:end -->`` in ``path`` (each alone on its line; appended when missing)."""
    path = Path(path)
    begin, end = BEGIN.format(name=name), END.format(name=name)
    lines = path.read_text().splitlines() if path.exists() else []
    block = [begin, *text.rstrip().splitlines(), end]
    stripped = [line.strip() for line in lines]
    if begin in stripped and end in stripped[stripped.index(begin):]:
        i = stripped.index(begin)
        j = stripped.index(end, i)
        lines[i:j + 1] = block
    else:
        lines += ([""] if lines else []) + block
    path.write_text("\n".join(lines) + "\n")


def summarize(folder: str | Path, docs: str | Path | None = None, figures: bool = True) -> dict:
    """Summarize a sweep folder; returns the numbers (also written to ``summary.json``).

    Args:
        folder: the sweep folder.
        docs: a Markdown page to write the summary into (see the module docstring).
        figures: draw the figures (maps over the goals per θ slice, ratio histograms).

    Raises:
        SweepError: ``folder`` is not a sweep folder.
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    df = load(folder)
    numbers = _finite(_numbers(df))
    if docs is not None:
        fig_dir, prefix = Path(docs).parent / "images", "images/"
    else:
        fig_dir, prefix = folder / "figures", "figures/"
    links: dict[str, list[str]] = {}
    if figures and len(df):
        fig_dir.mkdir(parents=True, exist_ok=True)
        has_pairs = {"dc", "mp"} <= set(df["inverse"])
        p = pairs(df) if has_pairs else None
        for model, g in df.groupby("model", sort=True):
            stem = _stem(model)
            made = []
            fig = map_figure(g, p[p["model"] == model] if p is not None else None, stem)
            if fig is not None:
                made.append((f"sweep_map_{stem}.png", fig))
            if p is not None:
                made.append((f"sweep_hist_{stem}.png",
                             histogram_figure(p[p["model"] == model], stem)))
            for fname, fig in made:
                fig.savefig(fig_dir / fname, dpi=110)
            links[stem] = [prefix + fname for fname, _ in made]
    text = _markdown(numbers, manifest, links)
    (folder / "summary.json").write_text(json.dumps(numbers, indent=2, allow_nan=False))
    (folder / "summary.md").write_text(text if docs is None else
                                       text.replace("](images/", f"]({fig_dir.resolve()}/"))
    if docs is not None:
        write_block(docs, "sweep-summary", text)
    return numbers
