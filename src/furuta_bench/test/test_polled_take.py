"""The recorder's polled take: a poll gets what was received by its time, in reception order."""

from __future__ import annotations

import time

import pytest

from furuta_bench.bags.polled_take import PolledTopic, take_upto


class StreamQueue:
    """A reader's queue: a backlog received before ``t0``, then a message every ``period_s``.

    ``take`` returns the oldest received message not taken yet (payload ``topic:index``), after
    ``take_s`` of work, or None when everything received so far is taken.
    """

    def __init__(self, topic: str, backlog_ns: list[int], period_s: float | None = None,
                 take_s: float = 0.0) -> None:
        self.topic, self.backlog_ns, self.period_s, self.take_s = topic, backlog_ns, period_s, take_s
        self.t0_ns, self.taken = time.time_ns(), 0

    def received_ns(self, index: int) -> int:
        """When message ``index`` was (or will be) received."""
        if index < len(self.backlog_ns):
            return self.backlog_ns[index]
        return self.t0_ns + int((index - len(self.backlog_ns) + 1) * self.period_s * 1e9)

    def take(self) -> tuple[bytes, int] | None:
        """Take the oldest message received by now."""
        time.sleep(self.take_s)
        if self.taken >= len(self.backlog_ns) and (
                self.period_s is None or self.received_ns(self.taken) > time.time_ns()):
            return None
        self.taken += 1
        return f'{self.topic}:{self.taken - 1}'.encode(), self.received_ns(self.taken - 1)

    def polled(self) -> PolledTopic:
        """The queue as the recorder polls it."""
        return PolledTopic(self.topic, self.take)


def test_a_poll_takes_every_queue_whole_and_puts_the_topics_back_in_reception_order() -> None:
    """Three backlogs received interleaved: all of them, sorted by reception time across topics."""
    now = time.time_ns()
    queues = [StreamQueue('/a', [now - 900, now - 600, now - 300]),
              StreamQueue('/b', [now - 800, now - 500]),
              StreamQueue('/c', [now - 700, now - 400, now - 200, now - 100])]
    batch = take_upto([q.polled() for q in queues], now)
    assert [received for received, _, _ in batch] == sorted(q.backlog_ns[i] for q in queues
                                                            for i in range(len(q.backlog_ns)))
    assert [topic for _, topic, _ in batch] == ['/a', '/b', '/c', '/a', '/b', '/c', '/a', '/c', '/c']
    assert batch[0][2] == b'/a:0' and batch[-1][2] == b'/c:3'
    assert take_upto([q.polled() for q in queues], time.time_ns()) == []


@pytest.mark.parametrize('topics', [1, 6])
def test_a_stop_gets_everything_received_before_it_while_messages_go_on_arriving(topics: int) -> None:
    """A 2 s backlog at 1 kHz per topic and 1 kHz arriving meanwhile: one pass ends, nothing lost.

    Every message received by the stop is taken, and at most one received after it per topic
    (the take that ended the topic), so a drain against a graph that goes on publishing ends.
    """
    start = time.time_ns()
    queues = [StreamQueue(f'/t{i}', [start - 2_000_000_000 + k * 1_000_000 for k in range(2000)],
                          period_s=0.001) for i in range(topics)]
    time.sleep(0.05)  # 50 more messages a topic received before the stop
    stop_ns = time.time_ns()
    batch = take_upto([q.polled() for q in queues], stop_ns, deadline_s=time.monotonic() + 10.0)
    for q in queues:
        received = [r for r, topic, _ in batch if topic == q.topic]
        before = sum(1 for k in range(q.taken + 1) if q.received_ns(k) <= stop_ns)
        assert received == [q.received_ns(k) for k in range(len(received))]
        assert sum(1 for r in received if r <= stop_ns) == before >= 2050
        assert sum(1 for r in received if r > stop_ns) <= 1
    assert [r for r, _, _ in batch] == sorted(r for r, _, _ in batch)


def test_a_pass_that_cannot_catch_up_ends_at_its_deadline() -> None:
    """Taking slower than messages arrive (2 ms a take, one every 1 ms): the deadline ends the pass."""
    queue = StreamQueue('/slow', [], period_s=0.001, take_s=0.002)
    time.sleep(0.05)
    t0 = time.monotonic()
    batch = take_upto([queue.polled()], time.time_ns() + 10**12, deadline_s=t0 + 0.3)
    assert 0.3 <= time.monotonic() - t0 < 1.0
    assert 50 <= len(batch) <= 160
