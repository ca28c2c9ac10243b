"""The observer node's log while the measured angles jump every period (an arm spinning away)."""

from __future__ import annotations

import math
import re
import time


def test_the_observer_logs_jumps_every_period_at_most_once_a_second(monitor, capfd) -> None:
    """2.5 s of states that each jumped: a restart for each, a log line a second, counting them all."""
    from furuta_controller.observer_node import JUMP_LOG_EVERY_S, ObserverNode

    node = ObserverNode()
    states = 0
    try:
        started = time.monotonic()
        while time.monotonic() - started < 2.5:
            # a fallen pendulum with the arm at 1600 rad/s: φ moves 1.6 rad a 1 ms period
            node._on_state(states * 1_000_000, (-1.6 * states, 0.0, 1.5, 0.0))
            states += 1
            time.sleep(0.001)
        elapsed = time.monotonic() - started
        restarts = node._observer.restarts
    finally:
        node.destroy_node()
    captured = capfd.readouterr()
    lines = [line for line in (captured.out + captured.err).splitlines() if 'measured angles jumped' in line]
    assert restarts == states - 1, (restarts, states)  # every state after the first jumped
    assert 1 <= len(lines) <= math.floor(elapsed / JUMP_LOG_EVERY_S) + 1, lines
    assert lines[0].endswith('(1 so far)'), lines[0]
    # each line counts every restart before it, logged or not
    counts = [int(re.search(r'\((\d+) so far\)', line).group(1)) for line in lines]
    assert counts == sorted(counts) and counts[-1] <= restarts, counts
    if len(lines) > 1:
        assert counts[1] > 100, counts  # a second's worth of periods between two lines
