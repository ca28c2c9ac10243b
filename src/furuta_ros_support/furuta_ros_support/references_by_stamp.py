"""References kept by stamp, for the nodes that use /furuta/reference (no rclpy).

The bench stamps each reference a few periods ahead of the state it answers
(``reference_lead_s``), so a reference may arrive before the state it is for. A node applies
to each state the reference in force at the state's stamp: the newest one stamped at or before
it (zero-order hold, the rule the scorer applies to the bag), never one stamped later.
"""

from __future__ import annotations

import collections

import numpy as np

#: references stamped ahead kept (the bench leads by 5 ms; 0.1 s at 1 kHz)
MAX_PENDING_REFERENCES = 100


class ReferencesByStamp:
    """The reference in force at a stamp, from references that may come ahead of it.

    Up to ``max_pending`` references stamped ahead are kept (beyond that the oldest comes into
    force); one stamped before the newest kept (a restarted clock) clears them.
    """

    def __init__(self, max_pending: int = MAX_PENDING_REFERENCES) -> None:
        self.current = np.zeros(4)  # in force at the last stamp asked for
        self._pending: collections.deque[tuple[int, np.ndarray]] = collections.deque()
        self._max_pending = int(max_pending)

    @property
    def newest_ns(self) -> int | None:
        """Stamp of the newest reference kept ahead, None when none is."""
        return self._pending[-1][0] if self._pending else None

    def add(self, ns: int, x_ref: tuple | np.ndarray) -> None:
        """A reference stamped ``ns`` [ns]: in force from the first stamp at or after ``ns``."""
        if self._pending and ns < self._pending[-1][0]:  # the publisher's clock went back
            self._pending.clear()
        if len(self._pending) >= self._max_pending:
            self.current = self._pending.popleft()[1]
        self._pending.append((ns, np.asarray(x_ref, dtype=float)))

    def at(self, ns: int) -> np.ndarray:
        """The reference in force at stamp ``ns``; stamps must be asked for in increasing order."""
        while self._pending and self._pending[0][0] <= ns:
            self.current = self._pending.popleft()[1]
        return self.current
