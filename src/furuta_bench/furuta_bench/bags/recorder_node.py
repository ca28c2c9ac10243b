"""recorder node (`furuta bag record`): any topics of a running graph into a crash-safe bag.

Subscribes to each topic raw (the CDR bytes as they arrive, no deserialisation) and writes them
through :class:`furuta_bench.bags.bagwriter.SegmentedBagWriter`, which commits a complete segment every
``segment_s`` seconds: a SIGKILL loses at most that much. The subscriptions are on a hidden
companion node that no executor spins; every ``POLL_S`` the recorder takes their queues whole
(:mod:`furuta_bench.bags.polled_take`), one wake for tens of messages instead of one each. Log
times are when DDS received each message (wall time, as ``ros2 bag record`` has them), or with
use_sim_time the /clock time of the poll that took it; the messages' own header stamps are
inside the payloads and are what the scorer uses. Topics not yet on the graph are picked up when
they appear; their type comes from the contract or from the graph.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from furuta_bench.bags.arguments import add_record_arguments, parse_node_arguments
from furuta_bench.bags.bagio import CONTRACT
from furuta_bench.bags.bagwriter import SegmentedBagWriter
from furuta_bench.bags.polled_take import PolledTopic, take_of, take_upto
from furuta_bench.bags.recorder_process import reader_node_name
from furuta_ros_support.ros_plumbing import TRANSIENT_LOCAL_TOPICS, spin


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``pkg/msg/Name``."""
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


LAST_TOPIC = '/furuta/cycle'
#: the longest a stop spends writing what had arrived before it [s]: under the 5 s a launcher
#: waits before it escalates, for a recorder that has fallen behind a loaded graph
DRAIN_S = 3.0
#: how often the queues are taken [s]: 10 messages a topic at 1 kHz, well inside the 3 s that a
#: loop writer's history (PUBLISHER_QOS) keeps for a reader that is behind
POLL_S = 0.01


class RecorderNode(Node):
    """Raw subscriptions into a segmented bag."""

    def __init__(self, writer: SegmentedBagWriter, topics: list[str], *, name: str = 'recorder',
                 match_timeout_s: float = 5.0) -> None:
        super().__init__(name)
        self.writer = writer
        self.wanted = list(topics)
        self._subs: dict[str, object] = {}
        self._polled: list[PolledTopic] = []
        # without services: it is never spun
        self._reader = Node(reader_node_name(name), start_parameter_services=False, enable_rosout=False)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._steady = steady
        self._last_allowed_after = steady.now().nanoseconds + int(match_timeout_s * 1e9)
        # commit on a steady timer too, so a quiet topic does not hold a segment open
        self.create_timer(0.1, self.writer.maybe_commit, clock=steady)
        self.create_timer(POLL_S, self.poll, clock=steady)
        self.create_timer(0.2, self._discover, clock=steady)
        self._discover()
        self.get_logger().info(f'recording {len(self.wanted)} topics to {writer.path}')

    def _discover(self) -> None:
        graph = dict(self.get_topic_names_and_types())
        # /furuta/cycle last: the bench starts a window once the recorder hears its markers, so
        # by then every other subscription has matched its publishers (or the timeout passed)
        others_matched = all(sub.get_publisher_count() > 0 for topic, sub in self._subs.items()
                             if topic != LAST_TOPIC) and len(self._subs) > 0
        timed_out = self._steady.now().nanoseconds > self._last_allowed_after
        for topic in self.wanted:
            if topic in self._subs:
                continue
            if topic == LAST_TOPIC and len(self.wanted) > 1 and not (others_matched or timed_out):
                continue
            types = graph.get(topic) or ([CONTRACT[topic]] if topic in CONTRACT else [])
            if not types:
                continue
            msgtype = types[0]
            publishers = self.get_publishers_info_by_topic(topic)
            best_effort = publishers and all(
                p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in publishers)
            # transient local if every publisher is (a volatile one would not match), or, none
            # seen yet, if the contract says so: what was published before we matched (the
            # bench's first marker) is still recorded
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for p in publishers) if publishers else topic in TRANSIENT_LOCAL_TOPICS
            # reliable and unbounded on our side, so a burst is queued, not dropped; best effort
            # only if every publisher is, since a reliable reader would not match them
            qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=(
                ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE),
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE))
            self.writer.add_topic(topic, msgtype)
            # the callback is never called: no executor spins the reader node
            self._subs[topic] = self._reader.create_subscription(
                message_class(msgtype), topic, lambda _data: None, qos, raw=True)
            self._polled.append(PolledTopic(topic, take_of(self._subs[topic])))

    def poll(self, upto_ns: int | None = None, deadline_s: float = float('inf')) -> None:
        """Write what the queues received by ``upto_ns`` (now), in the order it was received."""
        batch = take_upto(self._polled, time.time_ns() if upto_ns is None else upto_ns,
                          deadline_s=deadline_s)
        clock = self.get_clock()
        sim_ns = clock.now().nanoseconds if clock.ros_time_is_active else None
        for received_ns, topic, payload in batch:
            self.writer.write(topic, received_ns if sim_ns is None else sim_ns, payload)

    def drain(self, limit_s: float = DRAIN_S) -> None:
        """At a stop: write everything received before it, for at most ``limit_s``."""
        self.poll(time.time_ns(), time.monotonic() + limit_s)

    def destroy_node(self) -> None:
        """Destroy the reader node with the recorder's."""
        self._reader.destroy_node()
        super().destroy_node()


def record(args: argparse.Namespace) -> int:
    """Record until SIGINT/SIGTERM; the bag is closed on the way out."""
    topics = args.topics or list(CONTRACT)
    try:
        writer = SegmentedBagWriter(args.output, storage=args.storage, segment_s=args.segment,
                                    custom_data={'furuta.source': 'furuta bag record'})
    except (FileExistsError, ValueError) as exc:
        print(f'furuta bag record: {exc}', file=sys.stderr)
        return 1
    ros_args = ['--ros-args', '-p', 'use_sim_time:=true'] if args.use_sim_time else []
    try:
        # on SIGINT, what already reached the readers' queues (a bench's last END) is written too
        spin(lambda: RecorderNode(writer, topics, name=args.node_name), ['recorder', *ros_args],
             on_stop=lambda nodes: nodes[0].drain() if nodes else None)
    finally:
        writer.close()
        print(f'furuta bag record: {args.output} closed', file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Console entry ``recorder`` (same arguments as ``furuta bag record``)."""
    return record(parse_node_arguments('recorder', __doc__, add_record_arguments, argv))


if __name__ == '__main__':
    sys.exit(main())
