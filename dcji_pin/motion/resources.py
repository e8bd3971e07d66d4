"""The memory a plan needs, estimated from its sizes before anything is allocated.

A rollout on N RK4 steps (:mod:`dcji_pin.motion.rollout`) holds arrays whose sizes follow from
N, the basis (k functions per input, s = m k), the system (nv, nq, the rows [A; S] and their
frames) and what it is asked for: the stage tape (4N + 1 stages), the basis on the grid and
its Simpson products w_n f_n f_nᵀ ((N + 1) k²), the per-step transition matrices of the
variational equation (Φ_n (nv, nv), Γ_n (nv, s): about ten (N, nv, s) arrays at their
peak), the metric R (s, s) and the Jacobian inverses' (s, s) matrices; with the running
costs' sensitivities Ξ_n at every node ((N + 1) nv s). :func:`rollout_bytes` adds these
terms; ``tests/test_bounded.py`` checks the sum against the peak that ``tracemalloc``
measures on real rollouts.

A plan runs one rollout object at a time, on its base grid (``steps``) and, when the
certification refines, on grids up to ``steps_max`` (:mod:`dcji_pin.planning.certify`), so
its peak is that of the finest grid it may use; the certification's accurate integration
keeps a dense output of at most :data:`~dcji_pin.motion.continuous.MAX_EVALUATIONS` / 12
DOP853 steps.
:func:`check_memory` refuses a plan whose estimate exceeds ``PlannerOptions.memory_limit``
(default: half of the machine's available memory, :func:`available_memory`) with a
:class:`~dcji_pin.errors.MemoryLimit` naming the option and the estimate;
:func:`check_trajectory_file` does the same for a result's trajectory CSV before the viewer
or :func:`~dcji_pin.results.folder.load_result` reads it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from ..errors.inputs import MemoryLimit, ProblemError, format_bytes
from ..robot.system import System
from .continuous import MAX_EVALUATIONS
from .tape import StageTape

__all__ = ["CSV_COPIES", "DEFAULT_FRACTION", "Estimate", "available_memory", "check_memory",
           "check_trajectory_file",
           "default_memory_limit", "estimate_plan", "format_bytes", "parse_bytes",
           "rollout_bytes"]

DEFAULT_FRACTION = 0.5
"""The default memory limit: this fraction of the machine's available memory."""
FLOAT = 8
"""Bytes of one float64."""
_DENSE_STEP = 8 * FLOAT + 640
"""Bytes of one DOP853 dense-output step per coordinate (8 floats) plus its fixed overhead."""


@dataclass(frozen=True)
class Estimate:
    """The memory a plan may need [bytes].

    Attributes:
        rollout: one rollout (with J and R) on the base grid of ``steps`` steps.
        finest: one rollout on the finest grid the certification may use (``steps_max``),
            with the running costs' sensitivities when the plan optimises.
        certification: the accurate integration's dense output (at most
            ``MAX_EVALUATIONS`` / 12 DOP853 steps).
        total: the plan's peak: the finest grid's rollout and the certification.
        steps, steps_max, s: the sizes it was computed for.
    """

    rollout: int
    finest: int
    certification: int
    total: int
    steps: int
    steps_max: int
    s: int

    def describe(self) -> str:
        """One line: the total and its parts."""
        finest = (f", of the finest grid of {self.steps_max} steps "
                  f"{format_bytes(self.finest)}" if self.steps_max > self.steps else "")
        return (f"{format_bytes(self.total)} (a rollout of {self.steps} steps "
                f"{format_bytes(self.rollout)}{finest}; s = {self.s})")


def _tape_sizes(system: System) -> tuple[int, int, int]:
    """(rows of [A; S], stacked frame-Jacobian rows, products of the derivative pass)."""
    tape = StageTape(system, 1)
    pairs = tape._cross.a.size + (tape._turn.a.size if tape._turn is not None else 0)
    return system.rows.n, tape._J.shape[1], pairs


def rollout_bytes(system: System, k: int, steps: int, sensitivities: bool = False,
                  sizes: tuple[int, int, int] | None = None) -> int:
    """The peak memory of one rollout object and one ``evaluate(jacobian=True,
    metric=True)`` on ``steps`` RK4 steps with k basis functions per input [bytes].

    Args:
        system: the system (nv, nq, m, the rows and their frames).
        k: functions per input (s = m k).
        steps: N, the RK4 steps.
        sensitivities: also Ξ_n at every node (the running costs of :mod:`dcji_pin.optimize`).
        sizes: :func:`_tape_sizes` of the system, if known.
    """
    nv, nq, m = system.nv, system.robot.nq, system.m
    rows, jrows, pairs = sizes or _tape_sizes(system)
    N, s = int(steps), m * int(k)
    cap = 4 * N + 1
    redundant = system.constraints.redundant
    grid = (N + 1) * k * k + 6 * (N + 1) * k + 3 * (N + 1)           # f, f_stage, w f f, t
    tape = cap * (nq + nv * (nv + 1) + jrows * nv + rows * nv
                  + (nv * nv + nv * rows if redundant else 0))
    finish = cap * (3 * nv * nv + 3 * pairs * nv + rows * nv + nv * m)  # |N|, ∂(Nv)/∂q, G
    xi = 10 * N * nv * s + 6 * N * nv * nv                             # B, Q_i, Γ, Φ, P_i
    metric = (N + 1) * (nv * nv + nv * m + nq + m * m) + 4 * s * s      # M, F, R
    inverse = 6 * s * s + 4 * s * system.r                              # R⁻¹, D, J#
    nodes = (N + 1) * nv * s if sensitivities else 0
    return FLOAT * (grid + tape + max(finish, xi) + metric + inverse + nodes
                    + (2 * N + 1) * m)


def estimate_plan(system: System, k: int, steps: int, steps_max: int,
                  optimize: bool = False) -> Estimate:
    """The :class:`Estimate` of a plan on ``system`` with k functions per input.

    Args:
        steps: the base grid (``PlannerOptions.steps``).
        steps_max: the finest grid the certification may refine to.
        optimize: the plan optimises a running cost (sensitivities on every grid).
    """
    sizes = _tape_sizes(system)
    base = rollout_bytes(system, k, steps, optimize, sizes)
    finest = rollout_bytes(system, k, max(steps, steps_max), optimize, sizes)
    dense = (MAX_EVALUATIONS // 12) * (_DENSE_STEP + FLOAT * 8 * system.nv)
    return Estimate(base, finest, dense, max(base, finest) + dense, int(steps),
                    int(max(steps, steps_max)), system.m * int(k))


def available_memory() -> int | None:
    """The machine's available memory [bytes] (``MemAvailable`` of /proc/meminfo, else the
    free physical pages), or None when the system does not say."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def default_memory_limit() -> float:
    """:data:`DEFAULT_FRACTION` of :func:`available_memory` [bytes] (inf when unknown)."""
    free = available_memory()
    return DEFAULT_FRACTION * free if free else math.inf


def check_memory(estimate: Estimate, limit: float | None, option: str = "memory_limit",
                 what: str = "the plan") -> Estimate:
    """``estimate``, or :class:`~dcji_pin.errors.MemoryLimit` when its total exceeds
    ``limit`` bytes (None: :func:`default_memory_limit`). ``option`` names the setting in
    the message (``--memory-limit`` on the command line)."""
    default = limit is None
    bound = default_memory_limit() if default else float(limit)
    if estimate.total > bound:
        raise MemoryLimit(what, estimate.total, bound, option, estimate.describe(), default)
    return estimate


_UNITS = {"": 1, "b": 1, "k": 1e3, "kb": 1e3, "kib": 2**10, "m": 1e6, "mb": 1e6,
          "mib": 2**20, "g": 1e9, "gb": 1e9, "gib": 2**30, "t": 1e12, "tb": 1e12,
          "tib": 2**40}


def parse_bytes(text: str, field: str = "memory_limit") -> float:
    """A memory size from text: a number of bytes, or one with a unit (``512MiB``, ``4GB``,
    ``2.5 GiB``; k, M, G, T are powers of 1000, KiB, MiB, GiB, TiB of 1024).

    Raises:
        ProblemError: not a size, or not > 0.
    """
    raw = str(text).strip()
    number = raw.rstrip("bBkKmMgGtTiI ")
    unit = raw[len(number):].strip().lower()
    try:
        value = float(number) * _UNITS[unit]
    except (ValueError, KeyError):
        raise ProblemError(field, text, "expected a size such as 4GiB, 512MB or 2e9 "
                                        "(bytes)") from None
    if not (math.isfinite(value) and value > 0):
        raise ProblemError(field, text, "must be a finite size > 0")
    return value


CSV_COPIES = 8
"""A trajectory CSV of B bytes holds at most B / 2 numbers (one digit and a comma each), 4 B
bytes as floats; reading it keeps the table and the Trajectory's arrays: the estimate is
CSV_COPIES · B bytes (a CSV that dcji-pin wrote, 20 characters a number, needs 0.44 B)."""


def check_trajectory_file(path, limit: float | None = None,
                          option: str = "memory_limit") -> int:
    """The estimated memory of reading and showing the trajectory CSV ``path`` [bytes]
    (:data:`CSV_COPIES` times its size); MemoryLimit above ``limit`` (None: half of the
    available memory), before the file is read."""
    try:
        size = os.stat(path).st_size
    except OSError:
        return 0  # the reader names the missing file
    estimate = CSV_COPIES * size
    default = limit is None
    bound = default_memory_limit() if default else float(limit)
    if estimate > bound:
        raise MemoryLimit(f"the trajectory {path}", estimate, bound, option,
                          f"{format_bytes(estimate)} ({CSV_COPIES} x its "
                          f"{format_bytes(size)})", default,
                          "read it on a machine with more memory, or raise")
    return estimate
