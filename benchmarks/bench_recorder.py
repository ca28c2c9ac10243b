"""Benchmark: what recording the loop costs, polled (the recorder) against a callback per message.

    . env.sh && python benchmarks/bench_recorder.py [SECONDS] [RUNS] [RATE]    # 30 s, 3 runs, 1 kHz

The four loop processes as bench_graph.py starts them (real time, normal scheduling,
``friction_sync: same_stamp``), then a recorder of every contract topic for SECONDS, taken in
turn two ways in each run, the graph restarted for each:

- ``callbacks``: a raw subscription per topic whose callback writes each message into the same
  SegmentedBagWriter (log time: the node clock at the callback), spun by the EventsExecutor as
  every node is: one executor wake and one Python call a message;
- ``polled``: ``furuta bag record`` itself (furuta_bench.bags.recorder_node): the subscriptions
  on a node no executor spins, their queues taken whole every 10 ms.

Printed per run and way: the recorder's CPU in % of a core and µs per recorded message, the loop
processes' CPU, plant_sim's missed periods over the window, and the bag's states against the
periods plant_sim counted over the same stamps (furuta_bench.analysis.soak.states_recorded)
and how many states the bag holds twice (stamps repeated).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time

import bench_graph
import numpy as np
from soak import SoakWatch

from furuta_bench.analysis.soak import states_recorded
from furuta_bench.bags.bagio import CONTRACT
from furuta_bench.bags.bagread import furuta_states, read_bag

WAYS = ('callbacks', 'polled')


def callbacks_recorder(output: str) -> None:
    """The baseline: every contract topic raw, a callback per message into the bag writer."""
    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from furuta_bench.bags.bagwriter import SegmentedBagWriter
    from furuta_bench.bags.recorder_node import message_class
    from furuta_ros_support.ros_plumbing import MARKER_QOS, TRANSIENT_LOCAL_TOPICS, spin

    writer = SegmentedBagWriter(output)
    qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)

    def node():
        n = rclpy.create_node('callbacks_recorder')
        for topic, msgtype in CONTRACT.items():
            writer.add_topic(topic, msgtype)

            def on_message(data: bytes, topic: str = topic) -> None:
                writer.write(topic, n.get_clock().now().nanoseconds, data)
            n.create_subscription(message_class(msgtype), topic, on_message,
                                  MARKER_QOS if topic in TRANSIENT_LOCAL_TOPICS else qos, raw=True)
        n.create_timer(0.1, writer.maybe_commit)
        return n
    try:
        spin(node, ['callbacks_recorder'])
    finally:
        writer.close()


def start_recorder(way: str, env: dict[str, str], output: str, logdir: str) -> subprocess.Popen:
    """The recorder of ``way`` as its own process."""
    args = ([sys.executable, '-m', 'furuta_bench.bags.recorder_node', '-o', output] if way == 'polled'
            else [sys.executable, __file__, '--callbacks-recorder', output])
    log = open(os.path.join(logdir, f'recorder_{way}.log'), 'w')
    return subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT)


def run(way: str, seconds: float, rate: float, domain: int) -> dict:
    """The loop, then the recorder of ``way`` for ``seconds``; its figures."""
    procs, logdir = bench_graph.start_graph('realtime', rate, domain, 'same_stamp', 0)
    watch = SoakWatch(domain)
    bag = os.path.join(logdir, 'bag')
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    try:
        while not watch.plant or watch.plant[-1].periods == 0:  # the loop closed
            watch.spin(0.5)
        recorder = start_recorder(way, env, bag, logdir)
        watch.spin(5.0)  # its subscriptions match
        first = watch.plant[-1]
        cpu0 = [bench_graph.cpu_seconds(p.pid) for p in [recorder, *procs]]
        t0, t0_ns = time.monotonic(), time.time_ns()
        watch.spin(seconds)
        wall, t1_ns = time.monotonic() - t0, time.time_ns()
        cpu = [(c1 - c0) / wall for c0, c1 in zip(
            cpu0, [bench_graph.cpu_seconds(p.pid) for p in [recorder, *procs]], strict=True)]
        last = watch.plant[-1]
        recorder.send_signal(signal.SIGINT)
        recorder.wait(timeout=30)
        watch.spin(1.5)
    finally:
        watch.close()
        bench_graph.stop_graph(procs)
    read = read_bag(bag)
    # log times are wall times both ways: the messages recorded while the CPU was measured
    times = [td.times() for td in read.topics.values()]
    messages = sum(int(((t >= t0_ns) & (t < t1_ns)).sum()) for t in times)
    stamps = furuta_states(read.topics['/furuta/measured_state'])[0]
    c = states_recorded(stamps, watch.plant)
    periods = last.periods - first.periods
    shutil.rmtree(logdir, ignore_errors=True)
    return {'recorder_cpu': cpu[0], 'loop_cpu': cpu[1:], 'messages': messages,
            'message_rate': messages / (1e-9 * (t1_ns - t0_ns)),
            'missed_percent': 100.0 * (last.missed - first.missed) / max(1, periods),
            'states': (c.recorded, c.published), 'problems': read.problems,
            'repeated': len(stamps) - len(np.unique(stamps))}


def main() -> int:
    """Every run, both ways, printed as it ends."""
    args = sys.argv[1:]
    seconds = float(args[0]) if args else 30.0
    runs = int(args[1]) if len(args) > 1 else 3
    rate = float(args[2]) if len(args) > 2 else 1000.0
    domain = 30 + os.getpid() % 60
    print(f'recorder of {len(CONTRACT)} topics beside the loop at {rate:g} Hz (4 processes, normal '
          f'scheduling, same_stamp), {seconds:g} s a run; {os.cpu_count()} cores', flush=True)
    for r in range(runs):
        for way in WAYS:
            res = run(way, seconds, rate, domain)
            per_message_us = 1e6 * res['recorder_cpu'] / max(1.0, res['message_rate'])
            loop = ', '.join(f'{100 * c:.0f}' for c in res['loop_cpu'])
            got, published = res['states']
            print(f'run {r + 1} {way:<9}: recorder {100 * res["recorder_cpu"]:5.1f} % of a core '
                  f'({per_message_us:5.1f} µs a message, {res["message_rate"]:.0f} messages/s); loop '
                  f'processes {loop} %; missed {res["missed_percent"]:5.2f} %; states '
                  f'{got}/{published}{"" if got == published else " DIFFER"}, {res["repeated"]} repeated'
                  f'{"; problems " + str(res["problems"][:2]) if res["problems"] else ""}', flush=True)
    return 0


if __name__ == '__main__':
    if len(sys.argv) == 3 and sys.argv[1] == '--callbacks-recorder':
        callbacks_recorder(sys.argv[2])
    else:
        sys.exit(main())
