"""The newest message of a topic, taken when a display asks for it, not delivered to a callback.

A display reads the loop's display twins (ros_plumbing.DisplayTwin: 50 Hz of stamp time, so
in lockstep as fast as the loop runs) on its own timer. The reader lives on a node that is
never spun: DDS keeps the newest sample in the reader's history (keep-last 1, best effort, so
no writer waits for it), and :meth:`NewestSample.take` takes it with rcl's take at the
display's rate; no Python runs per message.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from .ros_plumbing import DECODERS, DISPLAY_QOS, decode_or_warn


def reader_node(name: str) -> Node:
    """A node for :class:`NewestSample` readers, never to be spun.

    It ignores the process's command line (a launch file's ``-r __node:=NAME`` would rename it
    to its sibling's name) and has no /rosout publisher of its own.
    """
    return Node(name, use_global_arguments=False, enable_rosout=False,
                start_parameter_services=False)


class NewestSample:
    """The newest decoded message of ``topic`` (``kind``: a key of ros_plumbing.DECODERS).

    ``reader_node`` must not be added to an executor: its subscriptions are only taken here.
    """

    def __init__(self, reader_node: Node, kind: str, topic: str) -> None:
        msg_type, self._decode = DECODERS[kind]
        self._topic, self._logger = topic, reader_node.get_logger()
        self._sub = reader_node.create_subscription(msg_type, topic, _never_called, DISPLAY_QOS,
                                                    raw=True)
        self.latest: tuple | None = None

    def take(self) -> tuple | None:
        """The newest message since the last take, decoded; None if none came since.

        One that does not decode is dropped with the loop readers' warning (subscribe_raw's).
        """
        newest = None
        with self._sub.handle:
            while (taken := self._sub.handle.take_message(self._sub.msg_type, True)) is not None:
                newest = taken[0]
        if newest is None:
            return None
        decoded = decode_or_warn(self._decode, newest, self._topic, self._logger)
        if decoded is not None:
            self.latest = decoded
        return decoded


def _never_called(_: Any) -> None:  # the reader node is never spun
    raise AssertionError('NewestSample readers are taken, not spun')
