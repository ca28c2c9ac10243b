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

    def trip(self, reason: str) -> bool:
        """Latch a fault (repeated reasons are kept once); True when ``reason`` is new."""
        if reason in self.reasons:
            return False
        self.reasons.append(reason)
        return True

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


class StalenessWatchdog:
    """:func:`is_stale`, judged only at a check that came on time after the one before.

    A check more than twice ``check_interval_s`` after the previous one means this process was
    stalled itself: the inputs that came meanwhile are still queued behind the check, so it
    judges nothing and the next check, after the queue has drained, does. Judging at once
    would latch "no fresh state" after the controller's own 200 ms stall on a loaded 2-core
    machine, with 200 states waiting in its queue, and drop a pendulum the queue would hold.
    A real loss of input trips at the first on-time check past the limit.
    """

    def __init__(self, check_interval_s: float) -> None:
        self.check_interval_ns = check_interval_s * 1e9
        self._last_check_ns: int | None = None
        self.own_stalls = 0
        self.longest_gap_ns = 0  # the longest time without input seen at an on-time check

    def on_time(self, now_ns: int) -> bool:
        """Record a check at ``now_ns``; False when it came late (this process stalled)."""
        previous, self._last_check_ns = self._last_check_ns, now_ns
        if previous is not None and now_ns - previous > 2 * self.check_interval_ns:
            self.own_stalls += 1
            return False
        return True

    def stale(self, last_ns: int | None, now_ns: int, period_s: float, max_periods: int) -> bool:
        """True when the input is stale and this check came on time."""
        if not self.on_time(now_ns):
            return False
        if last_ns is not None:
            self.longest_gap_ns = max(self.longest_gap_ns, now_ns - last_ns)
        return is_stale(last_ns, now_ns, period_s, max_periods)


class InputWatchdog:
    """The inputs a loop waits for, by name, each judged stale as :class:`StalenessWatchdog` judges.

    An input arms after ``arm_after`` messages of it (start-up discovery can pause the first
    ones for a while). :meth:`missing` names every armed input that has not come for more than
    ``max_periods`` periods, at a check that came on time: one judgement of this process's own
    stall for all of them, so a stalled controller blames none of its inputs.
    :meth:`missing_beside` judges the same at each message of one input that keeps coming (the
    measured state, every period), so an input that stops beside it is named at the first such
    message more than ``max_periods`` periods after its last one, not a timer interval later.
    """

    def __init__(self, check_interval_s: float, arm_after: int = 100) -> None:
        self.check = StalenessWatchdog(check_interval_s)
        self.arm_after = int(arm_after)
        self._counts: dict[str, int] = {}
        self._last_ns: dict[str, int] = {}
        self.longest_gap_ns: dict[str, int] = {}  # per input, at on-time checks
        self._arrival_ns: int | None = None  # of the last message missing_beside judged at

    def seen(self, name: str, now_ns: int) -> None:
        """A message of input ``name`` at ``now_ns``."""
        count = self._counts[name] = self._counts.get(name, 0) + 1
        if count >= self.arm_after:
            self._last_ns[name] = now_ns

    def disarm(self) -> None:
        """Forget every input (after a fault is cleared: each arms again once it runs)."""
        self._counts.clear()
        self._last_ns.clear()
        self._arrival_ns = None

    def age_ns(self, name: str, now_ns: int) -> int:
        """Time since the last armed message of ``name`` [ns] (0 when it is not armed)."""
        return now_ns - self._last_ns.get(name, now_ns)

    def missing_beside(self, name: str, now_ns: int, period_s: float, max_periods: int) -> list[str]:
        """At a message of input ``name`` (already :meth:`seen`): the other armed inputs stale now.

        When the message before it that was judged here came more than two periods earlier,
        this process (or that input) may have stalled, and the other inputs' messages of the
        meantime may still wait in the queue behind this one: the inputs are then judged as of
        that earlier message, whose own queue had been taken (messages are dispatched in the
        order they came), so only an input already stale then is named. (Skipping such a
        message would name nothing while the states come over two periods apart, as a loaded
        machine's 1 kHz timer ticks for many periods in a row: 3.3 ms at p99.)
        """
        previous, self._arrival_ns = self._arrival_ns, now_ns
        if previous is None:
            return []
        judged_at = now_ns if now_ns - previous <= 2 * period_s * 1e9 else previous
        return [other for other, last in self._last_ns.items()
                if other != name and is_stale(last, judged_at, period_s, max_periods)]

    def missing(self, now_ns: int, period_s: float, max_periods: int) -> list[str]:
        """Names of the armed inputs stale at this check (none when the check came late)."""
        if not self.check.on_time(now_ns):
            return []
        for name, last in self._last_ns.items():
            self.longest_gap_ns[name] = max(self.longest_gap_ns.get(name, 0), now_ns - last)
        return [name for name, last in self._last_ns.items()
                if is_stale(last, now_ns, period_s, max_periods)]


def latch_stale(latch: FaultLatch, dog: InputWatchdog, names: Iterable[str], now_ns: int,
                max_periods: int, ignored: Iterable[str] = ()) -> list[str]:
    """Latch ``no NAME for N periods`` for each stale input of ``names`` not ``ignored``.

    Returns the reasons newly latched, each with the input's age at ``now_ns``, for the log.
    """
    skip = set(ignored)
    return [f'{reason} (its last {dog.age_ns(name, now_ns) * 1e-6:.1f} ms before)'
            for name in names if name not in skip
            and latch.trip(reason := f'no {name} for {max_periods} periods')]
