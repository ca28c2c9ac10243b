"""player node (`furuta bag play`): republish a bag with its recorded timing.

Messages go out raw (the recorded CDR bytes, no deserialisation) in log-time order, each at
``t0_wall + (t_log - t0_log) / rate``, so nodes downstream see the run as it happened: for example
a friction_estimator run again on a recorded /furuta/measured_state. Incomplete bags (a recorder
killed mid-run) play what can be read, after one line saying what is missing. ``--clock``
publishes /clock with the log time for nodes on use_sim_time. The loop's topics also go to their
display twins (``/furuta/display/...``, one per 20 ms of log time), as the graph's publishers
send them, so ``furuta view`` shows a played run.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from furuta_bench.bags.arguments import add_play_arguments, parse_node_arguments
from furuta_bench.bags.bagread import BagError, read_bag
from furuta_bench.bags.recorder_node import message_class
from furuta_ros_support.ros_plumbing import MARKER_QOS, TRANSIENT_LOCAL_TOPICS, DisplayTwin

#: what the graph's loop publishers also send to a display twin (ros_plumbing.DisplayTwin)
DISPLAYED_TYPES = ('furuta_interfaces/msg/FurutaState', 'furuta_interfaces/msg/FrictionEstimate',
                   'geometry_msgs/msg/WrenchStamped')

#: how long the player waits, after the last message, for its readers to acknowledge it [s]
ACK_WAIT_S = 5.0
PLAY_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


def play_order(bag, topics: list[str]) -> tuple[np.ndarray, list[str], list[bytes]]:
    """(log times [ns], topic per message, payloads) of ``topics``, merged in log-time order."""
    times, names, payloads = [], [], []
    for topic in topics:
        td = bag.topics[topic]
        t = td.times()
        times.append(t)
        names.extend([topic] * len(t))
        payloads.extend(td.raw())
    if not times:
        return np.zeros(0, np.int64), [], []
    t = np.concatenate(times)
    order = np.argsort(t, kind='stable')
    return t[order], [names[i] for i in order], [payloads[i] for i in order]


def play(args: argparse.Namespace) -> int:
    """Publish the bag once; returns 0, or 1 with one line on stderr for bad input."""
    if not args.rate > 0:
        print(f'furuta bag play: --rate = {args.rate!r}: must be > 0', file=sys.stderr)
        return 1
    if not args.settle >= 0:
        print(f'furuta bag play: --settle = {args.settle!r}: must be >= 0', file=sys.stderr)
        return 1
    try:
        bag = read_bag(args.bag)
    except BagError as exc:
        print(f'furuta bag play: {exc}', file=sys.stderr)
        return 1
    for problem in bag.problems:
        print(f'furuta bag play: {args.bag}: {problem}; playing what is readable', file=sys.stderr)
    topics = args.topics or sorted(bag.topics)
    missing = [t for t in topics if t not in bag.topics]
    if missing:
        print(f'furuta bag play: {args.bag}: no such topic(s): {", ".join(missing)} '
              f'(bag has {", ".join(sorted(bag.topics))})', file=sys.stderr)
        return 1
    stamps, names, payloads = play_order(bag, topics)
    rclpy.init(args=['player'])
    node = Node('player')
    try:
        pubs = {t: node.create_publisher(message_class(bag.topics[t].msgtype), t, MARKER_QOS
                                         if t in TRANSIENT_LOCAL_TOPICS else PLAY_QOS) for t in topics}
        twins = {t: DisplayTwin(node, message_class(bag.topics[t].msgtype), t)
                 for t in topics if t.startswith('/furuta/') and bag.topics[t].msgtype in DISPLAYED_TYPES}
        clock_pub = node.create_publisher(ClockMsg, '/clock', 10) if args.clock else None
        deadline = time.monotonic() + args.wait
        while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in pubs.values()):
            time.sleep(0.05)
        if args.wait > 0 and args.settle > 0:
            # the writer sees a new reader before that reader accepts its data: a recorder
            # lost the first /furuta/cycle marker this way (1 run in about 20)
            time.sleep(args.settle)
        late_max = 0.0
        if len(stamps):
            wall0, t0 = time.monotonic(), int(stamps[0])
            clock = ClockMsg()
            for t, topic, data in zip(stamps.tolist(), names, payloads, strict=True):
                due = wall0 + (t - t0) * 1e-9 / args.rate
                ahead = due - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
                else:
                    late_max = max(late_max, -ahead)
                if clock_pub is not None:
                    clock.clock.sec, clock.clock.nanosec = divmod(t, 1_000_000_000)
                    clock_pub.publish(clock)
                pubs[topic].publish(data)
                if topic in twins:
                    twins[topic].offer(t, data)
        # a reliable writer destroyed with data in flight drops it (a replayed run once came
        # back one estimate short): wait until every reader has acknowledged the last message
        unacked = [t for t, p in pubs.items() if not p.wait_for_all_acked(Duration(seconds=ACK_WAIT_S))]
        if unacked:
            print(f'furuta bag play: not acknowledged within {ACK_WAIT_S:g} s on '
                  f'{", ".join(unacked)}', file=sys.stderr)
        print(f'furuta bag play: {len(stamps)} messages on {len(topics)} topics, '
              f'latest {late_max * 1e3:.1f} ms behind the recorded timing', file=sys.stderr)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Console entry ``player`` (same arguments as ``furuta bag play``)."""
    return play(parse_node_arguments('player', __doc__, add_play_arguments, argv))


if __name__ == '__main__':
    sys.exit(main())
