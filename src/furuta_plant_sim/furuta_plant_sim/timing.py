"""Loop timing statistics that cost the same at the millionth sample as at the first.

The plant node used to keep every state->command latency in a list and take percentiles of all
of it once a second for its status: at 1 kHz that is 60 000 samples after a minute, a few
milliseconds of numpy on the thread that must also tick every millisecond, so the statistics
themselves made periods late. :class:`LatencyHistogram` counts into log-spaced bins instead
(1 % wide): recording is one ``math.log`` and an increment, and a percentile reads ~1600 counts.
"""

from __future__ import annotations

import math

import numpy as np


class LatencyHistogram:
    """Counts of latencies [s] in log-spaced bins from ``low_s`` to ``high_s``.

    Parameters
    ----------
    low_s, high_s : float
        Range [s]; values outside are counted in the first or last bin.
    relative_width : float
        Bin width relative to its lower edge; a percentile is exact to within this factor.
    """

    def __init__(self, low_s: float = 1e-6, high_s: float = 10.0,
                 relative_width: float = 0.01) -> None:
        if not 0 < low_s < high_s:
            raise ValueError(f'low_s = {low_s!r}, high_s = {high_s!r}: need 0 < low_s < high_s')
        if not relative_width > 0:
            raise ValueError(f'relative_width = {relative_width!r}: must be > 0')
        self._log_low = math.log(low_s)
        self._log_step = math.log1p(relative_width)
        n = int(math.ceil((math.log(high_s) - self._log_low) / self._log_step))
        self._counts = np.zeros(n, dtype=np.int64)
        # geometric bin centres: the value a percentile in that bin reports
        self._centres = np.exp(self._log_low + (np.arange(n) + 0.5) * self._log_step)
        self.count = 0

    def record(self, latency_s: float) -> None:
        """Count one latency [s]."""
        if latency_s > 0 and math.isfinite(latency_s):
            i = int((math.log(latency_s) - self._log_low) / self._log_step)
        else:
            i = 0
        self._counts[min(max(i, 0), len(self._counts) - 1)] += 1
        self.count += 1

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile [s] (0 <= q <= 100); NaN before any sample."""
        if not 0 <= q <= 100:
            raise ValueError(f'q = {q!r}: must be within [0, 100]')
        if self.count == 0:
            return math.nan
        rank = max(1, math.ceil(q / 100.0 * self.count))  # nearest-rank definition
        return float(self._centres[int(np.searchsorted(np.cumsum(self._counts), rank))])


class MissedShareWatch:
    """Whether the share of missed periods over the last ``window_s`` passed ``tolerance``.

    Fed the cumulative (periods, missed) counts once a second or so; the share is taken over the
    newest samples spanning at least ``window_s`` (none before that much was seen), so one stall
    at the start is not a verdict and a loop that stopped keeping up is one within seconds.
    """

    def __init__(self, tolerance: float, window_s: float = 5.0) -> None:
        if not 0.0 < tolerance <= 1.0:
            raise ValueError(f'missed_share_tolerance = {tolerance!r}: must be in (0, 1]')
        self.tolerance, self.window_s = tolerance, window_s
        self._samples: list[tuple[float, int, int]] = []
        self.share: float | None = None  # over the last window, once there is one
        self.exceeded_once = False

    def update(self, now_s: float, periods: int, missed: int) -> bool:
        """Add the counts at ``now_s``; True when the last window's share exceeds the tolerance."""
        self._samples.append((now_s, periods, missed))
        while len(self._samples) > 2 and now_s - self._samples[1][0] >= self.window_s:
            self._samples.pop(0)  # the oldest that still leaves a whole window
        t0, p0, m0 = self._samples[0]
        if now_s - t0 < self.window_s or periods <= p0:
            return False
        self.share = (missed - m0) / (periods - p0)
        return self.share > self.tolerance

    def check(self, now_s: float, periods: int, missed: int, rate_hz: float) -> tuple[list[str], bool]:
        """:meth:`update`; the status's warnings now, and True the first time there is one (to log)."""
        if not self.update(now_s, periods, missed):
            return [], False
        first, self.exceeded_once = not self.exceeded_once, True
        return [self.warning(rate_hz)], first

    def warning(self, rate_hz: float) -> str:
        """What the status and the log say while the share is over the tolerance."""
        return (f'{100 * self.share:.1f} % of the periods of the last {self.window_s:g} s missed '
                f'(tolerance {100 * self.tolerance:g} %): the loop does not keep {rate_hz:g} Hz here; '
                'start the graph composed in one process (composed:=true), at a real-time priority '
                '(realtime_priority:=50), or at a lower rate (rate_hz, with sample_time = 1 / rate_hz)')
