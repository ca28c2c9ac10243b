"""After a stop signal the recorder takes what is already queued: the drain of spin_nodes."""

from __future__ import annotations

import time

import pytest

pytest.importorskip('rclpy')

from furuta_ros_support.ros_plumbing import _drain  # noqa: E402


class StreamExecutor:
    """Stands in for the executor: a backlog, then a message every ``period_s``; spin_once takes one.

    Taking costs ``take_s``; with nothing queued, spin_once waits up to its timeout for the next.
    """

    def __init__(self, backlog: int, period_s: float | None = None, take_s: float = 0.0) -> None:
        self.backlog, self.period_s, self.take_s = backlog, period_s, take_s
        self.t0, self.taken = time.monotonic(), 0

    def queued(self) -> int:
        """Messages arrived and not yet taken."""
        arrived = int((time.monotonic() - self.t0) / self.period_s) if self.period_s else 0
        return self.backlog + arrived - self.taken

    def spin_once(self, timeout_sec: float) -> None:
        """Take one message, or wait the timeout when there is none."""
        if self.queued() > 0:
            time.sleep(self.take_s)
            self.taken += 1
        else:
            time.sleep(timeout_sec)


def test_the_drain_takes_the_backlog_then_stops_once_the_queue_is_empty() -> None:
    """300 queued, nothing more coming: all taken, at once."""
    executor = StreamExecutor(300)
    t0 = time.monotonic()
    _drain(executor, lambda: executor.taken, limit_s=10.0)
    assert executor.taken == 300 and executor.queued() == 0
    assert time.monotonic() - t0 < 1.0


def test_a_live_stream_does_not_hold_the_drain_once_the_backlog_is_taken() -> None:
    """2000 queued and a message every ms still coming, taken in 0.1 ms: the backlog and done.

    The stream never pauses for 0.1 s, so a drain waiting for quiet would run to its limit.
    """
    executor = StreamExecutor(2000, period_s=1e-3, take_s=1e-4)
    t0 = time.monotonic()
    _drain(executor, lambda: executor.taken, limit_s=10.0)
    elapsed = time.monotonic() - t0
    assert executor.taken >= 2000 and elapsed < 5.0, (executor.taken, elapsed)


def test_a_source_faster_than_the_taker_is_cut_at_the_limit() -> None:
    """Messages come faster than they are taken: the drain gives up after limit_s, having taken some."""
    executor = StreamExecutor(1, period_s=1e-5, take_s=1e-4)
    t0 = time.monotonic()
    _drain(executor, lambda: executor.taken, limit_s=0.5)
    elapsed = time.monotonic() - t0
    assert executor.taken > 0 and 0.5 <= elapsed < 2.0
