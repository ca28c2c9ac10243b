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

    @property
    def listed(self) -> list[str]:
        """What is latched, the emergency stop last."""
        return self.reasons + (['emergency stop'] if self.emergency_stop else [])

    def clear(self) -> list[str]:
        """Release all latches; returns what had been latched."""
        cleared = self.listed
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

    An input the law waits for that never arms is named too (``awaited`` of :meth:`missing`):
    once the reference input (the measured state) has armed and the awaited one's publisher is
    matched, it is judged from the latest of those two moments and its own last message. So a
    subscription that matched but is never delivered to (as Fast DDS's shared-memory transport
    can leave one, docs/node_graph.md) is a fault named like a stopped input, where it used
    to leave the law answering each state without its estimate, unnoticed; an input whose node
    has not started yet (no publisher) is only waited for.
    """

    def __init__(self, check_interval_s: float, arm_after: int = 100,
                 reference: str = '/furuta/measured_state') -> None:
        self.check = StalenessWatchdog(check_interval_s)
        self.arm_after = int(arm_after)
        self.reference = reference  # the input that comes every period, whatever else does
        self._counts: dict[str, int] = {}
        self._last_ns: dict[str, int] = {}
        self.longest_gap_ns: dict[str, int] = {}  # per input, at on-time checks
        self._arrival_ns: int | None = None  # of the last message missing_beside judged at
        self._seen_ns: dict[str, int] = {}  # last message of each input, armed or not
        self._armed_ns: dict[str, int] = {}  # when each input armed
        self._matched_ns: dict[str, int] = {}  # since when each awaited input's publisher is matched
        self._judged_ns: int | None = None  # the latest verdict as of its own time (either method)
        #: the latest pause between such verdicts longer than two check intervals: (before, after)
        self.last_pause_ns: tuple[int, int] | None = None

    def seen(self, name: str, now_ns: int) -> None:
        """A message of input ``name`` at ``now_ns``."""
        count = self._counts[name] = self._counts.get(name, 0) + 1
        self._seen_ns[name] = now_ns
        if count >= self.arm_after:
            self._last_ns[name] = now_ns
            self._armed_ns.setdefault(name, now_ns)

    def disarm(self) -> None:
        """Forget every input (after a fault is cleared: each arms again once it runs)."""
        for judged in (self._counts, self._last_ns, self._seen_ns, self._armed_ns, self._matched_ns):
            judged.clear()
        self._arrival_ns = None

    def silence(self, name: str, now_ns: int) -> str:
        """How long ``name`` has been silent at ``now_ns``, for the log of its fault.

        With the latest pause in this process's verdicts when it ended within that silence:
        a process that stalled judges nothing until it runs again and its queue has drained (a
        check late, states over two periods apart), so the verdict waited for the pause's end,
        and the log says why it came later than ``max_periods`` after the input's last message.
        """
        if name in self._seen_ns:
            since = self._seen_ns[name]
            text = f'its last {(now_ns - since) * 1e-6:.1f} ms before'
        else:
            since = self._matched_ns.get(name, now_ns)
            text = f'none received in the {(now_ns - since) * 1e-6:.1f} ms since its publisher matched'
        pause = self.last_pause_ns
        if pause is not None and pause[1] > since:
            text += (f'; stalled meanwhile: no verdict for {(pause[1] - pause[0]) * 1e-6:.1f} ms '
                     f'until {(now_ns - pause[1]) * 1e-6:.1f} ms before')
        return text

    def _judging(self, now_ns: int) -> None:
        """A verdict as of ``now_ns``: the pause since the one before, when over two check intervals."""
        if self._judged_ns is not None and now_ns - self._judged_ns > 2 * self.check.check_interval_ns:
            self.last_pause_ns = (self._judged_ns, now_ns)
        self._judged_ns = now_ns

    def pending(self, names: Iterable[str]) -> list[str]:
        """Those of ``names`` not armed (yet, or since the last :meth:`disarm`)."""
        return [name for name in names if name not in self._last_ns]

    def _awaited_since(self, name: str) -> int | None:
        """From when an awaited input that has not armed is judged (None: not yet)."""
        if self.reference not in self._armed_ns or name not in self._matched_ns:
            return None
        return max(self._armed_ns[self.reference], self._matched_ns[name], self._seen_ns.get(name, 0))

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
        if now_ns - previous > 2 * period_s * 1e9:
            judged_at = previous
        else:
            judged_at = now_ns
            self._judging(now_ns)
        return [other for other, last in self._last_ns.items()
                if other != name and is_stale(last, judged_at, period_s, max_periods)]

    def missing(self, now_ns: int, period_s: float, max_periods: int,
                awaited: Iterable[str] = (), matched: Iterable[str] = ()) -> list[str]:
        """Names of the inputs stale at this check (none when the check came late).

        The armed inputs, and those of ``awaited`` (what the law waits for, beside the measured
        state) not armed yet whose publisher is among ``matched`` (class docstring).
        """
        publishers = set(matched)
        for name in list(self._matched_ns):
            if name not in publishers:  # its publisher went: judged afresh when one comes
                del self._matched_ns[name]
        for name in publishers:
            self._matched_ns.setdefault(name, now_ns)
        if not self.check.on_time(now_ns):
            return []
        self._judging(now_ns)
        for name, last in self._last_ns.items():
            self.longest_gap_ns[name] = max(self.longest_gap_ns.get(name, 0), now_ns - last)
        stale = [name for name, last in self._last_ns.items()
                 if is_stale(last, now_ns, period_s, max_periods)]
        return stale + [name for name in self.pending(awaited)
                        if is_stale(self._awaited_since(name), now_ns, period_s, max_periods)]


def latch_stale(latch: FaultLatch, dog: InputWatchdog, names: Iterable[str], now_ns: int,
                max_periods: int, ignored: Iterable[str] = ()) -> list[str]:
    """Latch ``no NAME for N periods`` for each stale input of ``names`` not ``ignored``.

    An input latched already stays latched once, whatever N was then (``stale_periods`` set
    anew while latched does not name the same silence twice). Returns the reasons newly
    latched, each with how long the input was silent, for the log.
    """
    skip = set(ignored)
    skip.update(name for name in names if any(r.startswith(f'no {name} for ') for r in latch.reasons))
    return [f'{reason} ({dog.silence(name, now_ns)})'
            for name in names if name not in skip
            and latch.trip(reason := f'no {name} for {max_periods} periods')]
