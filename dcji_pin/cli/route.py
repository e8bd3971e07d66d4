"""The global stage's flags of ``dcji-pin plan``: ``--global PLANNER`` and its settings.

``--global`` turns the stage on (or picks another planner than the model file's
``[problem.global]``); the other flags change one field of the model file's table or of the
defaults (:class:`~dcji_pin.spec.GlobalOptions`). Without the ``ompl``
package, ``--global`` is one line naming the extra (exit 2).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

from ..errors import ProblemError
from ..spec import PLANNERS, SPACES, GlobalOptions

__all__ = ["add_global_arguments", "global_from_args", "strategy_line"]

_FLAGS = (("global_time", "time", float), ("global_checks", "checks", int),
          ("global_space", "space", str), ("turning_radius", "turning_radius", float),
          ("global_range", "range", float), ("global_seed", "seed", int))


def add_global_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``--global`` and its settings to the ``plan`` parser."""
    g = p.add_argument_group("global route (OMPL; pip install \"dcji-pin[global]\")")
    g.add_argument("--global", dest="global_planner", metavar="PLANNER",
                   help="search a route among the obstacles with OMPL first and plan along it: "
                        f"{', '.join(PLANNERS)}; auto: only when the local plan fails "
                        "(default: problem.global.planner, else none)")
    g.add_argument("--global-time", metavar="S",
                   help=f"the search's time limit [s] (default: {GlobalOptions.time:g})")
    g.add_argument("--global-checks", metavar="N",
                   help="the search ends once it has a route and made N validity checks "
                        f"(reproducible) (default: {GlobalOptions.checks})")
    g.add_argument("--global-space", metavar="{" + ",".join(SPACES) + "}",
                   help="the search space: the base's SE(2), or Reeds-Shepp / Dubins car "
                        "paths of --turning-radius; auto: Reeds-Shepp paths of the robot's "
                        "own turning radius for a base that cannot turn in place, else SE(2) "
                        "(default: auto)")
    g.add_argument("--turning-radius", metavar="R",
                   help=f"the car paths' turning radius [m] (default: "
                        f"{GlobalOptions.turning_radius:g})")
    g.add_argument("--global-range", metavar="R",
                   help="the planner's longest edge [m] (default: OMPL's)")
    g.add_argument("--global-seed", metavar="N",
                   help=f"OMPL's seed (default: {GlobalOptions.seed})")


def global_from_args(args: argparse.Namespace, system) -> GlobalOptions | None:
    """The global stage the flags ask for over the model file's ``[problem.global]``: None
    when neither turns it on.

    Raises:
        ProblemError: a bad value, or a setting without ``--global`` or ``[problem.global]``.
        ExtraMissing: the stage is on and ``ompl`` is not installed.
    """
    spec = system.spec.problem if system.spec is not None else None
    base = spec.global_route if spec is not None else None
    planner = getattr(args, "global_planner", None)
    changes = {}
    for flag, key, kind in _FLAGS:
        text = getattr(args, flag, None)
        if text is None:
            continue
        try:
            value = kind(text)
        except ValueError:
            raise ProblemError(f"global.{key}", text, f"expected {kind.__name__}") from None
        if kind is float and not math.isfinite(value):
            raise ProblemError(f"global.{key}", text, "must be finite")
        changes[key] = value
    if planner is None and base is None:
        if changes:
            flags = ", ".join("--" + f.replace("_", "-") for f, k, _ in _FLAGS if k in changes)
            raise ProblemError("global", flags, "needs --global PLANNER (or a "
                               "[problem.global] table in the model file)")
        return None
    if planner is not None:
        changes["planner"] = planner  # GlobalOptions names the valid ones
    opts = replace(base, **changes) if base is not None else GlobalOptions(**changes)
    from ..planning.global_route.search import require_ompl

    require_ompl(f"--global {opts.planner}" if planner is not None else "[problem.global]")
    return opts


def strategy_line(strategy: dict) -> str | None:
    """The summary's line on the global stage, or None when it did not run."""
    g = strategy.get("global")
    if not isinstance(g, dict):
        return None
    if not g.get("used", True):
        return "global       auto: the local plan succeeded; no route searched"
    return (f"global       OMPL's {g['planner']} route in {g['space']}: {len(g['states'])} "
            f"states, {g['length']:.4g} m, {g['seconds']:.3g} s of search "
            f"({g['checks']} validity checks, ended by {g['ended']}; seed {g['seed']})")
