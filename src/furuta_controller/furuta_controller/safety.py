"""Safety of the command path as pure functions: clamp, non-finite inputs, staleness, latch."""

from __future__ import annotations

import math
from collections.abc import Iterable


def safe_torque(torque: float, limit: float) -> tuple[float, bool]:
    """Clamp a torque demand to ±limit [Nm]; a NaN or infinite demand gives (0, False).

    Never returns a value outside [-limit, limit] and never a non-finite value.
    """
    if not math.isfinite(torque):
        return 0.0, False
    return max(-limit, min(limit, torque)), True


def all_finite(values: Iterable[float]) -> bool:
    """True when every value is a finite number."""
    return all(math.isfinite(v) for v in values)


class FaultLatch:
    """Latched faults: once set, the output stays zero until :meth:`clear` (or e-stop released).

    ``reasons`` lists what tripped it, in order; ``emergency_stop`` is a latch of its own that the
    same clear releases, so an operator acknowledges both the same way.
    """

    def __init__(self) -> None:
        self.reasons: list[str] = []
        self.emergency_stop = False

    @property
    def active(self) -> bool:
        """True while the output must be zero."""
        return bool(self.reasons) or self.emergency_stop

    def trip(self, reason: str) -> None:
        """Latch a fault (repeated reasons are kept once)."""
        if reason not in self.reasons:
            self.reasons.append(reason)

    def stop(self) -> None:
        """Emergency stop."""
        self.emergency_stop = True

    def clear(self) -> list[str]:
        """Release all latches; returns what had been latched."""
        cleared = self.reasons + (['emergency stop'] if self.emergency_stop else [])
        self.reasons, self.emergency_stop = [], False
        return cleared


def is_stale(last_ns: int | None, now_ns: int, period_s: float, max_periods: int) -> bool:
    """True when no fresh input came for more than ``max_periods`` periods."""
    if last_ns is None:
        return False
    return (now_ns - last_ns) > max_periods * period_s * 1e9
