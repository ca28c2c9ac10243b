"""The newest message of a topic, taken when it is needed, not delivered to a callback.

A display reads the loop's display twins (ros_plumbing.DisplayTwin: 50 Hz of stamp time, so
in lockstep as fast as the loop runs) on its own timer. The reader lives on a node that is
never spun: DDS keeps the newest sample in the reader's history (keep-last 1, best effort, so
no writer waits for it), and :meth:`NewestSample.take` takes it with rcl's take at the
display's rate; no Python runs per message.

A loop node does the same for an input of which it needs, when its own sample comes, only the
newest value stamped before that sample (the observer's torque and friction estimate of the
previous sample, the estimator's torque): :class:`NewestBefore`, reliable. Taken this way a
message costs its process no executor wake-up and no dispatch, about 40-50 µs less per message
in the running graph (benchmarks/callback_cpu.py, the executor column), and the value is chosen
by its stamp, not by which message happened to be dispatched first.
"""

from __future__ import annotations

import collections
from typing import Any

from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from .ros_plumbing import DECODERS, DISPLAY_QOS, decode_or_warn

#: a loop input read by :class:`NewestBefore`: reliable; 100 periods queued between two samples
#: of its reader at most (older ones are dropped: only the newest before a sample counts)
INPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def reader_node_name(name: str) -> str:
    """The hidden companion of node ``name`` that holds readers taken by polls, never spun.

    furuta_bench's recorder_process names the recorder's reader node alike, in a module that
    must import without rclpy (tests/test_cores_are_pure_python.py), so it keeps its own.
    """
    return f'_{name}_reader'


def reader_node(name: str, context: Context | None = None) -> Node:
    """A node for :class:`NewestSample` readers, never to be spun.

    It ignores the process's command line (a launch file's ``-r __node:=NAME`` would rename it
    to its sibling's name) and has no /rosout publisher of its own.
    """
    return Node(name, context=context, use_global_arguments=False, enable_rosout=False,
                start_parameter_services=False)


def take_all(subscription: Any) -> list[bytes]:
    """The raw payloads queued in ``subscription`` (on a node never spun), oldest first.

    rcl's take, as rclpy's executors call it (``handle.take_message`` inside ``with handle``).
    """
    payloads = []
    with subscription.handle:
        while (taken := subscription.handle.take_message(subscription.msg_type, True)) is not None:
            payloads.append(taken[0])
    return payloads


class NewestSample:
    """The newest decoded message of ``topic`` (``kind``: a key of ros_plumbing.DECODERS).

    ``reader_node`` must not be added to an executor: its subscriptions are only taken here.
    """

    def __init__(self, reader_node: Node, kind: str, topic: str,
                 qos: QoSProfile = DISPLAY_QOS) -> None:
        msg_type, self._decode = DECODERS[kind]
        self._topic, self._logger = topic, reader_node.get_logger()
        self._sub = reader_node.create_subscription(msg_type, topic, _never_called, qos, raw=True)
        self.latest: tuple | None = None

    def take(self) -> tuple | None:
        """The newest message since the last take, decoded; None if none came since.

        One that does not decode is dropped with the loop readers' warning (subscribe_raw's).
        """
        payloads = take_all(self._sub)
        if not payloads:
            return None
        newest = payloads[-1]
        decoded = decode_or_warn(self._decode, newest, self._topic, self._logger)
        if decoded is not None:
            self.latest = decoded
        return decoded


def input_reader_node(node: Node) -> Node:
    """The hidden companion of loop node ``node`` holding its :class:`NewestBefore` readers.

    ``node`` destroys it with itself.
    """
    return reader_node(reader_node_name(node.get_name()), node.context)


class NewestBefore:
    """One field of an input of ``node``, read at the node's samples: the newest stamped before each.

    ``kind`` is a key of ros_plumbing.DECODERS and ``field`` the index of the value in what it
    decodes (1: a torque's Nm, 2: a friction estimate's). The reader lives on ``reader``
    (:func:`input_reader_node`, never spun) and the topic is resolved by ``node``, so a launch
    file's remapping of the input applies to it. Messages stamped at or after the sample asked
    for are kept for the next one; a stamp lower than the one before it (a plant restarted in
    lockstep counts from 0 again) drops those kept. Until a message stamped before a sample has
    come, the value is ``initial``.
    """

    def __init__(self, node: Node, reader: Node, kind: str, topic: str, field: int,
                 initial: float = 0.0) -> None:
        msg_type, self._decode = DECODERS[kind]
        self._topic, self._field, self._logger = node.resolve_topic_name(topic), field, node.get_logger()
        self._sub = reader.create_subscription(msg_type, self._topic, _never_called, INPUT_QOS, raw=True)
        self.value = initial
        self._ahead: collections.deque[tuple[int, float]] = collections.deque()
        self._last_ns: int | None = None

    def value_before(self, ns: int) -> float:
        """The newest value stamped before ``ns`` [ns] (the one before if none came since)."""
        for payload in take_all(self._sub):
            decoded = decode_or_warn(self._decode, payload, self._topic, self._logger)
            if decoded is None:
                continue
            if self._last_ns is not None and decoded[0] < self._last_ns:
                self._ahead.clear()  # its stamps started again
            self._last_ns = decoded[0]
            self._ahead.append((decoded[0], decoded[self._field]))
        while self._ahead and self._ahead[0][0] < ns:
            self.value = self._ahead.popleft()[1]
        return self.value


def _never_called(_: Any) -> None:  # the reader node is never spun
    raise AssertionError('readers on a node never spun are taken, not called')
