"""The global stage: OMPL finds a route among the obstacles, the Jacobian inverse plans along it.

* :class:`GlobalOptions` (``[problem.global]``, ``--global``): a value of the model file's
  problem, in :mod:`dcji_pin.spec` (read by :func:`dcji_pin.model_file.read_global`);
* :mod:`~dcji_pin.planning.global_route.scene`: the base's discs among the obstacles (the
  validity of a pose), its turning radius and the search space of ``space = "auto"``;
* :mod:`~dcji_pin.planning.global_route.search`: OMPL's search (:func:`search_route`,
  :class:`Route`);
* :mod:`~dcji_pin.planning.global_route.track`: following the route;
* :mod:`~dcji_pin.planning.global_route.drive`: following a car path (its heading, the
  joint limits, a basis for its turns);
* :mod:`~dcji_pin.planning.global_route.stage`: :func:`plan_global`, the route as the
  waypoints of a bent output path.

Only :mod:`~dcji_pin.planning.global_route.search` imports ``ompl`` (the ``global`` extra), when it
searches.
"""

from importlib import import_module

from ...model_file import read_global
from ...spec import AUTO, AUTO_PLANNER, GLOBAL_KEYS, PLANNERS, SPACES, GlobalOptions

__all__ = ["AUTO", "AUTO_PLANNER", "GLOBAL_KEYS", "PLANNERS", "SPACES", "BaseScene",
           "GlobalOptions", "Route", "plan_global", "read_global", "require_ompl",
           "search_route", "waypoints"]

_LAZY = {"BaseScene": "scene", "Route": "search", "require_ompl": "search",
         "search_route": "search", "plan_global": "stage", "waypoints": "stage"}


def __getattr__(name: str):
    """The stage's names, imported on first use (the options are read by :mod:`dcji_pin.spec`,
    below the modules the stage builds on)."""
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
