"""Look at a running graph's topics as `ros2 topic` does: `furuta topic list|echo|hz`.

ros2cli is not on the registries the workspace installs from (docs/ros2_from_pip.md); these do
what its verbs do, with their output shapes:

    furuta topic list [-t]                       # names (and [types]) the graph shows
    furuta topic echo /furuta/status --once      # YAML of each message, '---' after each
    furuta topic hz /furuta/measured_state       # average rate, min/max/std dev of the gaps, window

``echo`` and ``hz`` wait for the topic to appear (a topic nobody publishes is waited for, as
ros2cli waits); they subscribe with the publishers' reliability and durability, so a best-effort
display topic is heard too. ``--duration S`` ends ``hz`` (and ``echo``) after S seconds, for scripts.
The command's own node is hidden (its name starts with an underscore, as ros2cli's daemon's does).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import math
import os
import sys
import time
from collections import deque

import numpy as np
import yaml

DISCOVERY_S = 1.5
EXTRA_DISCOVERY_S = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta topic``."""
    sub = parser.add_subparsers(dest='verb', metavar='VERB', required=True)
    listing = sub.add_parser('list', help='the topics the graph shows')
    listing.add_argument('-t', '--show-types', action='store_true', help='each with its [type]')
    echo = sub.add_parser('echo', help="print a topic's messages as YAML")
    echo.add_argument('topic')
    echo.add_argument('--once', action='store_true', help='print one message and exit')
    echo.add_argument('--no-arr', action='store_true', help='print the length of arrays only')
    hz = sub.add_parser('hz', help="a topic's rate, every second")
    hz.add_argument('topic')
    hz.add_argument('-w', '--window', type=int, default=10000, help='gaps the statistics span')
    for p in (listing, echo, hz):
        p.add_argument('--spin-time', type=float, default=DISCOVERY_S,
                       help=f'seconds to discover the graph first ({DISCOVERY_S})')
    for p in (echo, hz):
        p.add_argument('--duration', type=float, default=math.inf, metavar='S',
                       help='stop after S seconds (default: until Ctrl-C)')


def message_class(type_name: str):
    """``pkg/msg/Name`` -> the Python message class."""
    package, _, name = type_name.rpartition('/')
    module = importlib.import_module(package.replace('/', '.'))
    return getattr(module, name)


def to_plain(value, no_arr: bool = False):
    """A message (or field value) as plain dicts, lists and scalars, in field order."""
    if hasattr(value, 'get_fields_and_field_types'):
        out = {}
        for name, kind in value.get_fields_and_field_types().items():
            field = getattr(value, name)
            if kind in ('octet', 'byte') and isinstance(field, (bytes, bytearray)) and len(field) == 1:
                field = field[0]  # a byte field (a diagnostic level) as its number
            out[name] = to_plain(field, no_arr)
        return out
    if isinstance(value, (list, tuple, np.ndarray, bytes, bytearray)) and not isinstance(value, str):
        if no_arr:
            return f'<sequence type: {type(value).__name__}, length: {len(value)}>'
        return [to_plain(v, no_arr) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def hz_report(gaps: deque) -> str:
    """ros2cli's lines for the gaps between receipts [s]."""
    g = np.asarray(gaps)
    mean = float(np.mean(g))
    return (f'average rate: {1.0 / mean:.3f}\n\tmin: {g.min():.3f}s max: {g.max():.3f}s '
            f'std dev: {float(np.std(g)):.5f}s window: {len(g) + 1}')


def _qos_of_publishers(node, topic: str):
    """QoS matching every publisher: best effort if any is, transient local if all are."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    infos = node.get_publishers_info_by_topic(topic)
    best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                  for i in infos)
    return QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                      else ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _spin_for(executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=min(0.05, max(end - time.monotonic(), 0.0)))


def discover(executor, spin_time_s: float, seen) -> None:
    """Spin ``spin_time_s``; while ``seen()`` is still empty, on for up to 5 s more, then 0.5 s.

    A new participant usually finds the others in 0.3-1 s, but one that misses their first
    announcements waits for the next ones, seconds later (Fast DDS); a listing with nothing in
    it after the spin time is most often that, not an empty graph.
    """
    _spin_for(executor, spin_time_s)
    end = time.monotonic() + EXTRA_DISCOVERY_S
    while not seen() and time.monotonic() < end:
        _spin_for(executor, 0.1)
    if seen():
        _spin_for(executor, 0.5)


def _wait_for_type(node, executor, topic: str, deadline: float) -> str | None:
    """The topic's type once a publisher of it is seen; None at the deadline."""
    warned = False
    warn_at = time.monotonic() + 1.0  # a publisher's endpoint may show a moment after its topic
    while time.monotonic() < deadline:
        types = dict(node.get_topic_names_and_types())
        if topic in types and node.count_publishers(topic):
            return types[topic][0]
        if not warned and time.monotonic() >= warn_at:
            print(f'WARNING: topic [{topic}] does not appear to be published yet', file=sys.stderr)
            warned = True
        executor.spin_once(timeout_sec=0.1)
    return None


def run(args: argparse.Namespace, node, executor) -> int:
    """The verb, on an initialised node."""
    if args.verb == 'list':
        discover(executor, args.spin_time, lambda: [
            n for n, _ in node.get_topic_names_and_types()
            if n not in ('/rosout', '/parameter_events')])
        for name, types in sorted(node.get_topic_names_and_types()):
            print(f'{name} [{", ".join(types)}]' if args.show_types else name)
        return 0
    topic = args.topic if args.topic.startswith('/') else '/' + args.topic
    deadline = time.monotonic() + args.duration
    type_name = _wait_for_type(node, executor, topic, deadline)
    if type_name is None:
        return 0
    try:
        cls = message_class(type_name)
    except (ImportError, AttributeError, ValueError) as exc:
        print(f'furuta topic {args.verb}: {topic}: its type {type_name} cannot be imported here '
              f'({exc})', file=sys.stderr)
        return 1
    qos = _qos_of_publishers(node, topic)
    if args.verb == 'echo':
        done = []

        def on_message(msg) -> None:
            if done and args.once:
                return
            sys.stdout.write(yaml.safe_dump(to_plain(msg, args.no_arr), default_flow_style=False,
                                            sort_keys=False, allow_unicode=True) + '---\n')
            sys.stdout.flush()
            done.append(True)
        node.create_subscription(cls, topic, on_message, qos)
        while time.monotonic() < deadline and not (args.once and done):
            executor.spin_once(timeout_sec=0.1)
        return 0
    gaps: deque = deque(maxlen=max(args.window - 1, 1))
    last = []

    def on_raw(_msg) -> None:
        now = time.monotonic()
        if last:
            gaps.append(now - last[0])
            last[0] = now
        else:
            last.append(now)
    node.create_subscription(cls, topic, on_raw, qos, raw=True)
    next_report = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() >= next_report:
            next_report += 1.0
            print(hz_report(gaps) if gaps else 'no new messages', flush=True)
    return 0


@contextlib.contextmanager
def hidden_node(kind: str):
    """An initialised rclpy with a hidden node ``_furuta_<kind>_<pid>`` on its own executor.

    Yields ``(node, executor)``; the executor, the node and rclpy are shut down after.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    rclpy.init()
    node = rclpy.create_node(f'_furuta_{kind}_{os.getpid()}')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def main(args: argparse.Namespace) -> int:
    """Start a hidden node, run the verb, stop cleanly on Ctrl-C."""
    from rclpy.executors import ExternalShutdownException
    if args.verb == 'hz' and args.window < 2:
        print(f'furuta topic hz: --window {args.window}: at least 2', file=sys.stderr)
        return 2
    try:
        with hidden_node('topic') as (node, executor):
            return run(args, node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
