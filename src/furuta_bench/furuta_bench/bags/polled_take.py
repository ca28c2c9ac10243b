"""The recorder's subscriptions taken in batches off the executor: one poll, and the drain at a stop.

A raw subscription with a callback costs its process an executor wake and a Python call for each
message; at 1 kHz on six topics that took the recorder about a third of a core on the 2-core
machine, beside a loop that already fills both cores (docs/benchmarks.md, the soak). Polled,
the subscriptions belong to no executor: DDS keeps queueing what arrives into each reader's
history (KEEP_ALL), and every ``poll`` takes each queue whole, so a poll every 10 ms costs one wake
for tens of messages.

Pure Python over ``take`` callables, so the batching and the stop are tested without ROS; the
recorder node gives each topic its subscription's take (``furuta_bench.bags.recorder_node``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

#: one taken message: the CDR payload and when DDS received it [ns since the epoch, system clock]
Taken = tuple[bytes, int]


def take_of(subscription: Any) -> Callable[[], Taken | None]:
    """The take of a raw subscription: (payload, received_ns) or None when its queue is empty.

    The call rclpy's own executors make for a ready subscription (``Executor._take_subscription``:
    ``handle.take_message(msg_type, raw)`` inside ``with handle``), made here by the poll.
    """
    handle, msg_type = subscription.handle, subscription.msg_type

    def take() -> Taken | None:
        with handle:
            taken = handle.take_message(msg_type, True)
        return None if taken is None else (taken[0], taken[1]['received_timestamp'])
    return take


@dataclass(frozen=True)
class PolledTopic:
    """A topic and the take of its subscription (``None`` when its queue is empty)."""

    topic: str
    take: Callable[[], Taken | None]


def take_upto(topics: Sequence[PolledTopic], upto_ns: int, *,
              deadline_s: float = float('inf')) -> list[tuple[int, str, bytes]]:
    """Everything the topics had received by ``upto_ns``, sorted by reception: (received_ns, topic, payload).

    Takes each topic's queue until it is empty or holds a message received after ``upto_ns``
    (that one is kept too: it is taken and cannot be put back). Whatever DDS had received by
    ``upto_ns`` is in the queues then, so one pass over the topics gets all of it, however
    fast messages go on arriving: a take that reaches one received later ends its topic.
    ``deadline_s`` (``time.monotonic``) bounds a pass that cannot catch up. Sorting puts the
    topics' messages back into the order they arrived in, as a callback per message would have
    written them.
    """
    batch: list[tuple[int, str, bytes]] = []
    for polled in topics:
        while time.monotonic() < deadline_s:
            taken = polled.take()
            if taken is None:
                break
            payload, received_ns = taken
            batch.append((received_ns, polled.topic, payload))
            if received_ns > upto_ns:
                break
    batch.sort(key=lambda item: item[0])
    return batch
