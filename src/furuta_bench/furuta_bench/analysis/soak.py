"""Figures of a soak (a long real-time run of the graph): memory growth, missed periods, a complete bag.

Pure functions over what a soak collects: resident-memory samples of each process, plant_sim's
1 Hz statistics from /furuta/status, and the stamps of the states in the bag that was recorded
meanwhile. ``benchmarks/soak.py`` runs the graph and calls them.

- **Memory**: a process's growth is its largest resident set after ``after_s`` (the first minute:
  imports, numba compilation and DDS discovery have settled by then) over its first sample at or
  after it.
- **Missed periods** per window of plant_sim's own counters, from the last statistics at or before
  the window's start to the first at or after its end (so up to one status interval of the
  neighbouring time is in it).
- **Completeness**: plant_sim publishes exactly one state per period once the loop is closed,
  stamped with its clock before it counts the next period, and its status is stamped with the same
  clock after counting. So the states stamped in ``(s_a, s_b]`` between two of its statistics
  ``a`` and ``b`` number exactly ``periods_b - periods_a``; a bag that holds fewer lost some.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np


@dataclasses.dataclass(frozen=True)
class PlantSample:
    """One plant_sim statistics message: its stamp [ns], periods and missed periods so far."""

    stamp_ns: int
    periods: int
    missed: int


def rss_growth_percent(samples: Sequence[tuple[float, int]], after_s: float) -> float:
    """Growth of a resident set after ``after_s`` [%], from (elapsed [s], RSS [KiB]) samples.

    The largest RSS after the baseline (the first sample at or after ``after_s``) over that
    baseline, minus one. NaN when no sample reaches ``after_s``.
    """
    later = [rss for t, rss in samples if t >= after_s]
    if not later or later[0] <= 0:
        return float('nan')
    return 100.0 * (max(later) - later[0]) / later[0]


def missed_percent(samples: Sequence[PlantSample], start_ns: int, end_ns: int) -> float:
    """Missed periods over ``[start_ns, end_ns]`` [% of the periods in it] from plant_sim's counters.

    Raises
    ------
    ValueError
        No statistics at or before ``start_ns`` and at or after ``end_ns``, or no period between.
    """
    before = [s for s in samples if s.stamp_ns <= start_ns]
    after = [s for s in samples if s.stamp_ns >= end_ns]
    if not before or not after:
        raise ValueError(f'window {start_ns * 1e-9:.1f}-{end_ns * 1e-9:.1f} s: plant_sim statistics '
                         'do not cover it')
    a, b = before[-1], after[0]
    if b.periods <= a.periods:
        raise ValueError(f'window {start_ns * 1e-9:.1f}-{end_ns * 1e-9:.1f} s: no periods in it '
                         f'(periods {a.periods} -> {b.periods})')
    return 100.0 * (b.missed - a.missed) / (b.periods - a.periods)


def first_and_last_missed(samples: Sequence[PlantSample], start_ns: int, end_ns: int,
                          span_s: float) -> tuple[float, float]:
    """Missed periods [%] in the first and the last ``span_s`` of ``[start_ns, end_ns]``."""
    span_ns = int(span_s * 1e9)
    if end_ns - start_ns < span_ns:
        raise ValueError(f'span_s = {span_s}: longer than the run ({(end_ns - start_ns) * 1e-9:.1f} s)')
    return (missed_percent(samples, start_ns, start_ns + span_ns),
            missed_percent(samples, end_ns - span_ns, end_ns))


@dataclasses.dataclass(frozen=True)
class Completeness:
    """States in the bag against the periods plant_sim counted over the same stamps."""

    recorded: int
    published: int
    first_ns: int
    last_ns: int

    @property
    def complete(self) -> bool:
        """True when the bag holds every state published in the span, and no more."""
        return self.recorded == self.published and self.published > 0


def states_recorded(state_stamps_ns: np.ndarray, samples: Sequence[PlantSample],
                    margin_ns: int = 1_000_000_000) -> Completeness:
    """Compare the bag's state stamps with plant_sim's period count (see the module docstring).

    The span runs between the first and the last statistics lying ``margin_ns`` inside the bag's
    first and last state (the recorder starts and stops while the loop runs). A loop that was
    reset or opened in between republishes states without counting periods: not for a soak.

    Raises
    ------
    ValueError
        Fewer than two statistics inside the recorded span.
    """
    t = np.sort(np.asarray(state_stamps_ns, dtype=np.int64))
    if len(t) == 0:
        raise ValueError('the bag holds no states')
    inside = [s for s in samples if t[0] + margin_ns <= s.stamp_ns <= t[-1] - margin_ns]
    if len(inside) < 2:
        raise ValueError(f'{len(inside)} plant_sim statistics inside the recorded span '
                         f'{t[0] * 1e-9:.1f}-{t[-1] * 1e-9:.1f} s: need two')
    a, b = inside[0], inside[-1]
    lo, hi = np.searchsorted(t, [a.stamp_ns, b.stamp_ns], side='right')
    recorded = int(hi - lo)
    return Completeness(recorded, b.periods - a.periods, a.stamp_ns, b.stamp_ns)
