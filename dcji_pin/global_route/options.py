"""The options of the global stage: which OMPL planner searches, in which space, how long.

``[problem.global]`` of a model file or a sweep file, ``--global PLANNER`` and its flags on
the command line, and :class:`GlobalOptions` in Python are the same fields:

* ``planner``: an OMPL geometric planner of :data:`PLANNERS`, or ``"auto"``: the local plan
  first, and only when it fails a route from :data:`AUTO_PLANNER`;
* ``time`` [s]: the search's wall-clock limit: without a route by then, the plan fails with
  :class:`~dcji_pin.errors.NoRoute`;
* ``checks``: the search's deterministic end: it stops once it has a route and has checked
  this many states (OMPL's validity checks), so that the same seed gives the same route
  however busy the machine is; ``time`` stops it earlier only on a machine too slow for it
  (an event says so);
* ``space``: the base's SE(2) (``"se2"``: straight segments), ``"reeds_shepp"`` or
  ``"dubins"`` (car paths of ``turning_radius`` [m], forwards and backwards / forwards only);
* ``range`` [m]: the planner's longest edge (None: OMPL's default);
* ``seed``: OMPL's random seed (reproducible).

This module reads values only; :mod:`dcji_pin.global_route.search` runs OMPL.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

from ..errors import DcjiError, ProblemError

__all__ = ["AUTO", "AUTO_PLANNER", "DUBINS_PLANNERS", "GLOBAL_KEYS", "PLANNERS", "SPACES",
           "UNAVAILABLE", "GlobalOptions", "read_global"]

PLANNERS = {
    "rrtstar": "RRTstar", "rrtconnect": "RRTConnect", "rrt": "RRT",
    "informed_rrtstar": "InformedRRTstar", "sorrtstar": "SORRTstar", "bitstar": "BITstar",
    "aorrtc": "AORRTC", "fmt": "FMT", "kpiece": "KPIECE1", "bkpiece": "BKPIECE1",
    "lbkpiece": "LBKPIECE1",
}
"""The planner names dcji-pin accepts → the class of ``ompl.geometric``: the geometric
planners of the wheel 2.0.1 that run with a Python validity checker."""
UNAVAILABLE = {
    "prm": "OMPL's PRM grows its roadmap in a second thread, which waits forever for the "
           "Python validity checker (the wheel 2.0.1 holds the interpreter lock in solve)",
    "prmstar": "OMPL's PRM* grows its roadmap in a second thread, which waits forever for "
               "the Python validity checker (the wheel 2.0.1 holds the interpreter lock in "
               "solve)",
    "bfmt": "OMPL 2.0.1's BFMT* crashes (a segmentation fault) on these spaces",
}
"""Planners of the wheel that dcji-pin refuses, and why (found with ompl 2.0.1)."""
DUBINS_PLANNERS = ("rrt", "rrtconnect", "bitstar", "fmt", "kpiece", "bkpiece", "lbkpiece")
"""The planners that run in the Dubins space: the wheel's RRT*, informed RRT*, SORRT*,
AORRTC and PRM* crash there (a segmentation fault in solve)."""
AUTO = "auto"
"""``planner = "auto"``: the local plan first, the global route only when it fails."""
AUTO_PLANNER = "rrtstar"
"""The planner ``"auto"`` searches with (``"bitstar"`` in the Dubins space)."""
SPACES = ("se2", "reeds_shepp", "dubins")
"""The spaces of the search (the base's SE(2); Reeds–Shepp and Dubins car paths)."""
GLOBAL_KEYS = ("planner", "time", "checks", "space", "turning_radius", "range", "seed")
"""The keys of ``[problem.global]``."""


@dataclass(frozen=True)
class GlobalOptions:
    """How the global stage searches a route (see the module docstring).

    Attributes:
        planner: one of :data:`PLANNERS` or ``"auto"``.
        time: the search's wall-clock limit [s] (> 0).
        checks: the validity checks after which a search that has a route stops (≥ 0).
        space: one of :data:`SPACES`.
        turning_radius: the car paths' turning radius [m] (> 0; ``reeds_shepp``, ``dubins``).
        range: the planner's longest edge [m] (> 0), or None for OMPL's default.
        seed: OMPL's seed (≥ 0; OMPL is given seed + 1, as it takes no 0).
    """

    planner: str = AUTO_PLANNER
    time: float = 2.0
    checks: int = 50000
    space: str = "se2"
    turning_radius: float = 0.5
    range: float | None = None
    seed: int = 0

    def __post_init__(self):
        def bad(key: str, reason: str):
            raise ProblemError(f"global.{key}", getattr(self, key), reason)

        if self.planner in UNAVAILABLE:
            bad("planner", f"{UNAVAILABLE[self.planner]}; use one of {', '.join(PLANNERS)}")
        if self.planner != AUTO and self.planner not in PLANNERS:
            bad("planner", f"must be auto or one of {', '.join(PLANNERS)}")
        if self.space not in SPACES:
            bad("space", f"must be one of {', '.join(SPACES)}")
        if self.space == "dubins" and self.planner not in (AUTO, *DUBINS_PLANNERS):
            bad("planner", f"crashes OMPL 2.0.1 in the Dubins space; use one of "
                           f"{', '.join(DUBINS_PLANNERS)}")
        for key in ("time", "turning_radius"):
            x = getattr(self, key)
            if isinstance(x, bool) or not (isinstance(x, (int, float)) and math.isfinite(x)
                                           and x > 0):
                bad(key, "must be a finite number > 0" + (" [s]" if key == "time" else " [m]"))
            object.__setattr__(self, key, float(x))
        r = self.range
        if r is not None:
            if isinstance(r, bool) or not (isinstance(r, (int, float)) and math.isfinite(r)
                                           and r > 0):
                bad("range", "must be a finite number > 0 [m] (or absent: OMPL's default)")
            object.__setattr__(self, "range", float(r))
        for key in ("checks", "seed"):
            n = getattr(self, key)
            if isinstance(n, bool) or not (isinstance(n, int) and n >= 0):
                bad(key, "must be an integer >= 0")

    @property
    def search_planner(self) -> str:
        """The planner that searches (:data:`AUTO_PLANNER` for ``"auto"``; ``"bitstar"`` in
        the Dubins space)."""
        if self.planner != AUTO:
            return self.planner
        return "bitstar" if self.space == "dubins" else AUTO_PLANNER

    def to_dict(self) -> dict:
        """The ``[problem.global]`` form (``range`` left out when it is OMPL's default)."""
        d = asdict(self)
        if d["range"] is None:
            del d["range"]
        return d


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
