"""Command-path safety: clamp property over 1e5 random inputs, latch, staleness."""

import math
import random

import pytest

from furuta_controller.safety import (
    FaultLatch,
    InputWatchdog,
    StalenessWatchdog,
    all_finite,
    is_stale,
    latch_stale,
    safe_torque,
)
from furuta_plant_sim.model import FurutaParams


def test_clamp_property_over_random_inputs() -> None:
    """1e5 random demands incl. NaN, ±inf, huge and tiny: output finite and within the limit."""
    rng = random.Random(0)
    limit = FurutaParams().torque_limit  # ±10 V / k_u
    specials = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, limit, -limit]
    for i in range(100_000):
        u = specials[i % len(specials)] if i % 10 == 0 else rng.uniform(-1e3, 1e3) * \
            10 ** rng.uniform(-6, 3)
        out, ok = safe_torque(u, limit)
        assert math.isfinite(out) and -limit <= out <= limit
        assert ok == math.isfinite(u)
        if ok and abs(u) <= limit:
            assert out == u


def test_latch_and_emergency_stop_clear_together() -> None:
    """Faults latch until cleared; e-stop is a latch of its own, released by the same clear."""
    latch = FaultLatch()
    assert not latch.active
    latch.trip('non-finite state')
    latch.trip('non-finite state')
    latch.stop()
    assert latch.active and latch.reasons == ['non-finite state']
    assert latch.clear() == ['non-finite state', 'emergency stop'] and not latch.active


def test_staleness_and_finiteness() -> None:
    """Stale after more than N periods without input; NaN detection."""
    assert not is_stale(None, 10**9, 1e-3, 20)
    assert not is_stale(0, 20_000_000, 1e-3, 20)
    assert is_stale(0, 20_000_001, 1e-3, 20)
    assert all_finite([0.0, 1.0]) and not all_finite([0.0, math.nan])


def test_the_staleness_watchdog_judges_nothing_right_after_its_own_stall() -> None:
    """Checks every 10 ms; a check 250 ms late is skipped, the next on-time one judges."""
    dog = StalenessWatchdog(0.01)
    ms = 1_000_000
    assert not dog.stale(0, 10 * ms, 1e-3, 200)
    assert not dog.stale(0, 260 * ms, 1e-3, 200)  # own stall: the queue has not drained yet
    assert dog.own_stalls == 1
    assert not dog.stale(265 * ms, 270 * ms, 1e-3, 200)  # the queued states came in
    assert dog.stale(265 * ms, 466 * ms, 1e-3, 200) is False  # late check again
    assert dog.stale(265 * ms, 476 * ms, 1e-3, 200)  # on time, 211 ms without a state: stale


def test_the_input_watchdog_names_each_input_that_stopped_once_armed() -> None:
    """Armed after arm_after messages; at an on-time check, every stale input is named."""
    ms = 1_000_000
    dog = InputWatchdog(0.01, arm_after=3)
    for k in range(3):
        dog.seen('/furuta/measured_state', k * ms)
        dog.seen('/furuta/friction_estimate', k * ms)
    dog.seen('/furuta/estimated_state', 0)  # one message: not armed
    assert dog.missing(5 * ms, 1e-3, 10) == []
    for k in range(3, 20):
        dog.seen('/furuta/measured_state', k * ms)  # the estimator died after 2 ms
    assert dog.missing(14 * ms, 1e-3, 10) == ['/furuta/friction_estimate']
    assert dog.missing(60 * ms, 1e-3, 10) == []  # a late check (this process stalled): no verdict
    assert dog.missing(65 * ms, 1e-3, 10) == ['/furuta/measured_state', '/furuta/friction_estimate']
    assert dog.longest_gap_ns['/furuta/friction_estimate'] == 63 * ms and dog.check.own_stalls == 1
    dog.disarm()
    assert dog.missing(70 * ms, 1e-3, 10) == []


def test_a_verdict_deferred_by_this_process_stalling_says_so_in_its_log_text() -> None:
    """The estimate stops at 2 ms; this process stalls from the check at 10 ms to the one at 990 ms.

    Named at the next on-time check (1000 ms), its log text gives the pause in verdicts and how
    long before this one it ended; a pause over before the input's last message is not mentioned.
    """
    ms = 1_000_000
    dog = InputWatchdog(0.01, arm_after=1)
    dog.missing(0, 1e-3, 10)
    dog.seen(ESTIMATE, 1 * ms)
    assert dog.silence(ESTIMATE, 5 * ms) == 'its last 4.0 ms before'
    dog.seen(ESTIMATE, 2 * ms)
    assert dog.missing(10 * ms, 1e-3, 10) == []  # 8 ms: not yet stale
    assert dog.missing(990 * ms, 1e-3, 10) == []  # late: no verdict
    assert dog.missing(1000 * ms, 1e-3, 10) == [ESTIMATE]
    assert dog.silence(ESTIMATE, 1000 * ms) == \
        'its last 998.0 ms before; stalled meanwhile: no verdict for 990.0 ms until 0.0 ms before'
    dog.seen(ESTIMATE, 1001 * ms)
    assert dog.silence(ESTIMATE, 1050 * ms) == 'its last 49.0 ms before'


def test_a_verdict_beside_states_after_this_process_stalled_gives_the_pause() -> None:
    """States every 1 ms until 20 ms, the estimate until 15 ms; no state taken until 121 ms (a stall).

    The first state after it is judged as of the one before (nothing stale then), the next, 1 ms
    later, as of its own time: the estimate named, with the 102 ms without a verdict in its text.
    """
    ms = 1_000_000
    dog = InputWatchdog(0.01, arm_after=1)
    for k in range(21):
        dog.seen(STATE, k * ms)
        if k <= 15:
            dog.seen(ESTIMATE, k * ms)
        assert dog.missing_beside(STATE, k * ms, 1e-3, 10) == []
    dog.seen(STATE, 121 * ms)
    assert dog.missing_beside(STATE, 121 * ms, 1e-3, 10) == []
    dog.seen(STATE, 122 * ms)
    assert dog.missing_beside(STATE, 122 * ms, 1e-3, 10) == [ESTIMATE]
    assert dog.silence(ESTIMATE, 122 * ms) == \
        'its last 107.0 ms before; stalled meanwhile: no verdict for 102.0 ms until 0.0 ms before'


def test_an_input_that_stops_beside_the_state_is_named_at_the_first_state_past_the_limit() -> None:
    """missing_beside: judged at each state, the estimate named once over max_periods old."""
    ms = 1_000_000
    dog = InputWatchdog(0.01, arm_after=1)
    state, estimate = '/furuta/measured_state', '/furuta/friction_estimate'
    for k in range(5):
        dog.seen(state, k * ms)
        dog.seen(estimate, k * ms)
        assert dog.missing_beside(state, k * ms, 1e-3, 10) == []
    verdicts = []
    for k in range(5, 20):  # the estimator died after its message at 4 ms
        dog.seen(state, k * ms)
        verdicts.append((k, dog.missing_beside(state, k * ms, 1e-3, 10)))
    assert [k for k, names in verdicts if names] == list(range(15, 20))  # 11 ms > 10 periods
    assert verdicts[-1][1] == [estimate] and dog.silence(estimate, 15 * ms) == 'its last 11.0 ms before'


def test_an_input_is_named_beside_states_that_come_over_two_periods_apart() -> None:
    """States 3 ms apart at 1 kHz (a loaded machine's timer): each judged as of the one before.

    The estimate that stopped after 0 ms is named at the first state whose predecessor was
    already more than 10 periods after it (at 15 ms, judged as of 12 ms), not never.
    """
    ms = 1_000_000
    dog = InputWatchdog(0.01, arm_after=1)
    state, estimate = '/furuta/measured_state', '/furuta/friction_estimate'
    dog.seen(estimate, 0)
    verdicts = []
    for k in range(0, 22, 3):
        dog.seen(state, k * ms)
        verdicts.append((k, dog.missing_beside(state, k * ms, 1e-3, 10)))
    assert [k for k, names in verdicts if names] == [15, 18, 21]
    assert verdicts[-1][1] == [estimate]


STATE, ESTIMATE = '/furuta/measured_state', '/furuta/friction_estimate'


def test_an_awaited_input_never_received_is_named_once_its_publisher_matched() -> None:
    """Not armed, awaited: judged from the latest of the state arming, the match, its last message.

    The state arms at 4 ms (arm_after 5); no publisher of the estimate until 30 ms: only waited
    for. Matched at 30 ms, nothing received: named at the first on-time check over 10 periods
    later (41 ms), with the time since the match in its log text.
    """
    ms = 1_000_000
    dog = InputWatchdog(0.001, arm_after=5)
    verdicts = {}
    for k in range(60):
        dog.seen(STATE, k * ms)
        matched = [ESTIMATE] if k >= 30 else []
        verdicts[k] = dog.missing(k * ms, 1e-3, 10, awaited=[ESTIMATE], matched=matched)
    assert [k for k, names in verdicts.items() if names] == list(range(41, 60))
    assert verdicts[41] == [ESTIMATE]
    assert dog.silence(ESTIMATE, 41 * ms) == 'none received in the 11.0 ms since its publisher matched'
    assert dog.pending([ESTIMATE, STATE]) == [ESTIMATE]


@pytest.mark.parametrize(('estimates_until_ms', 'first_named_ms'), [
    (None, None),  # the estimate comes every period and arms: never named
    (20, 31),  # it stopped before arming (3 of 5 messages after the match): from its last one
])
def test_an_awaited_input_that_comes_is_not_named_and_one_that_stops_before_arming_is(
        estimates_until_ms: int | None, first_named_ms: int | None) -> None:
    """The estimates start at 18 ms (matched from 10 ms): the state armed at 4 ms, no latch."""
    ms = 1_000_000
    dog = InputWatchdog(0.001, arm_after=5)
    named = []
    for k in range(60):
        dog.seen(STATE, k * ms)
        if k >= 18 and (estimates_until_ms is None or k <= estimates_until_ms):
            dog.seen(ESTIMATE, k * ms)
        if dog.missing(k * ms, 1e-3, 10, awaited=[ESTIMATE], matched=[ESTIMATE] if k >= 10 else []):
            named.append(k)
    assert (named[0] if named else None) == first_named_ms


def test_an_awaited_input_is_judged_afresh_after_a_clear_and_after_its_publisher_went() -> None:
    """A clear (disarm) forgets the arming and the match; a publisher gone and back restarts its clock."""
    ms = 1_000_000
    dog = InputWatchdog(0.001, arm_after=1)
    dog.seen(STATE, 0)
    assert dog.missing(0, 1e-3, 10, [ESTIMATE], [ESTIMATE]) == []
    assert dog.missing(1 * ms, 1e-3, 10, [ESTIMATE], []) == []  # its publisher went
    for k in range(2, 13):
        dog.seen(STATE, k * ms)
        assert dog.missing(k * ms, 1e-3, 10, [ESTIMATE], [ESTIMATE]) == []  # matched again at 2 ms
    dog.seen(STATE, 13 * ms)
    assert dog.missing(13 * ms, 1e-3, 10, [ESTIMATE], [ESTIMATE]) == [ESTIMATE]
    dog.disarm()  # a clear: the state arms again first
    assert dog.missing(14 * ms, 1e-3, 10, [ESTIMATE], [ESTIMATE]) == []
    assert dog.missing(40 * ms, 1e-3, 10, [ESTIMATE], [ESTIMATE]) == []  # late check: no verdict
    assert dog.missing(41 * ms, 1e-3, 10, [ESTIMATE], [ESTIMATE]) == []  # no state armed since
    named = []
    for k in range(42, 60):  # the state armed again at 42 ms
        dog.seen(STATE, k * ms)
        if dog.missing(k * ms, 1e-3, 10, [ESTIMATE], [ESTIMATE]):
            named.append(k)
    assert named[0] == 53


def test_no_verdict_beside_a_state_that_came_after_a_stall() -> None:
    """A state over two periods after the one before (this process stalled): judged as of that one."""
    ms = 1_000_000
    dog = InputWatchdog(0.01, arm_after=1)
    dog.seen('/furuta/measured_state', 0)
    dog.seen('/furuta/friction_estimate', 0)
    assert dog.missing_beside('/furuta/measured_state', 0, 1e-3, 10) == []
    dog.seen('/furuta/measured_state', 50 * ms)  # the estimates of the stall still queued
    assert dog.missing_beside('/furuta/measured_state', 50 * ms, 1e-3, 10) == []
    dog.seen('/furuta/measured_state', 51 * ms)
    assert dog.missing_beside('/furuta/measured_state', 51 * ms, 1e-3, 10) == ['/furuta/friction_estimate']
    dog.disarm()
    dog.seen('/furuta/measured_state', 52 * ms)
    assert dog.missing_beside('/furuta/measured_state', 52 * ms, 1e-3, 10) == []


def test_a_latched_input_is_named_once_whatever_stale_periods_becomes() -> None:
    """Latched at 10 periods, then judged at 1000 (set anew while latched): no second fault."""
    ms = 1_000_000
    dog, latch = InputWatchdog(0.001, arm_after=1), FaultLatch()
    dog.seen(STATE, 0)
    dog.seen(ESTIMATE, 0)
    assert latch_stale(latch, dog, [ESTIMATE], 11 * ms, 10) == [
        f'no {ESTIMATE} for 10 periods (its last 11.0 ms before)']
    assert latch_stale(latch, dog, [ESTIMATE, STATE], 1100 * ms, 1000) == [
        f'no {STATE} for 1000 periods (its last 1100.0 ms before)']
    assert latch.reasons == [f'no {ESTIMATE} for 10 periods', f'no {STATE} for 1000 periods']
    assert latch_stale(latch, dog, [ESTIMATE], 1200 * ms, 10, ignored=[ESTIMATE]) == []
    latch.clear()
    assert latch_stale(latch, dog, [ESTIMATE], 1300 * ms, 1000) == [
        f'no {ESTIMATE} for 1000 periods (its last 1300.0 ms before)']
