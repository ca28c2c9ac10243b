"""After a stop signal the recorder takes what is already queued: the drain of spin_nodes."""

from __future__ import annotations

import time

import pytest

pytest.importorskip('rclpy')

from furuta_ros_support.ros_plumbing import _drain  # noqa: E402


class QueuedExecutor:
    """Stands in for the executor: each spin_once takes one queued message while there are any."""

    def __init__(self, queued: int, refill: bool = False) -> None:
        self.queued, self.taken, self.refill = queued, 0, refill

    def spin_once(self, timeout_sec: float) -> None:
        """Take one message, or wait the timeout when there is none."""
        if self.queued:
            self.queued -= 0 if self.refill else 1
            self.taken += 1
        else:
            time.sleep(timeout_sec)


def test_the_drain_takes_the_backlog_then_stops_at_the_first_quiet_stretch() -> None:
    """300 queued: all taken, and the drain ends within a few quiet stretches of 0.1 s."""
    executor = QueuedExecutor(300)
    t0 = time.monotonic()
    _drain(executor, lambda: executor.taken, limit_s=10.0)
    assert executor.taken == 300 and executor.queued == 0
    assert time.monotonic() - t0 < 5.0


def test_a_source_that_never_stops_is_cut_at_the_limit() -> None:
    """Publishers still running: the drain gives up after limit_s, having taken messages."""
    executor = QueuedExecutor(1, refill=True)
    t0 = time.monotonic()
    _drain(executor, lambda: executor.taken, limit_s=0.5)
    elapsed = time.monotonic() - t0
    assert executor.taken > 0 and 0.5 <= elapsed < 2.0
