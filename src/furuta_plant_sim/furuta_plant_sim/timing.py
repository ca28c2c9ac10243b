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
