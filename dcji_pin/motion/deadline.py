"""A plan's wall-clock limit (``PlannerOptions.time_limit``), checked between rollouts.

:class:`Deadline` is asked before every rollout (:meth:`Deadline.late`, from
:meth:`~dcji_pin.planning.schemes.base.Continuation.charge`) whether the limit has passed or the
rollout, at the pace of the recent ones, would end past it; and, every
:data:`CHECK_EVERY` right-hand-side evaluations, from the certification's accurate
integration (:func:`~dcji_pin.motion.continuous.integrate`). The caller then raises
:class:`~dcji_pin.errors.TimeLimit` with the history so far. A limit of None never expires.
"""

from __future__ import annotations

import statistics
import time
from collections import deque

__all__ = ["CHECK_EVERY", "Deadline"]

CHECK_EVERY = 64
"""The accurate integration looks at the clock every this many evaluations."""
_PACE_WINDOW = 8
"""The pace of a rollout is the median of this many recent intervals between rollouts, per
RK4 step (a long pause between two rollouts — a certification's integration — does not
count as the pace of the next)."""


class Deadline:
    """A wall-clock limit of ``limit`` seconds from ``start`` (``time.perf_counter()``).

    Attributes:
        limit: the limit [s], or None (no limit).
        start: when the clock started (``time.perf_counter()``).
    """

    def __init__(self, limit: float | None, start: float | None = None):
        self.limit = None if limit is None else float(limit)
        self.start = time.perf_counter() if start is None else float(start)
        self._last: tuple[float, int] | None = None  # (time, steps) of the last rollout
        self._pace: deque[float] = deque(maxlen=_PACE_WINDOW)

    @property
    def elapsed(self) -> float:
        """Seconds since :attr:`start`."""
        return time.perf_counter() - self.start

    def expired(self) -> bool:
        """Whether the limit has passed."""
        return self.limit is not None and self.elapsed >= self.limit

    def late(self, steps: int) -> bool:
        """Before a rollout of ``steps`` RK4 steps: whether the limit has passed, or the
        rollout would end past it at the pace of the recent ones. Records the call."""
        if self.limit is None:
            return False
        now = time.perf_counter()
        if self._last is not None:
            t_last, n_last = self._last
            self._pace.append((now - t_last) / max(n_last, 1))
        self._last = (now, int(steps))
        ahead = statistics.median(self._pace) * steps if self._pace else 0.0
        return now - self.start + ahead >= self.limit
