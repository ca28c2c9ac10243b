"""Run a loop node with its callbacks and publishes timed in thread CPU time (for callback_cpu.py).

    python benchmarks/timed_node.py OUT_JSON MODULE [--ros-args ...]

``MODULE`` is the node's module (``furuta_controller.controller_node``); its ``main`` runs as
``ros2 run`` would run it. Before the node is built, rclpy's ``Node.create_subscription`` and
``Node.create_timer`` are wrapped so that every callback, and ``Publisher.publish`` so that
every publish, adds the calling thread's CPU time (``time.thread_time_ns``) to a running total.
A daemon thread writes the totals, with the CPU time of the main thread (the executor's), to
``OUT_JSON`` every 0.2 s; the benchmark differences two of them over its window.

Each timed call reads the thread clock twice; ``clock_read_ns`` is what one read costs here
(the median of 2001, measured at start), so a reader can tell the timing's own share.
"""

from __future__ import annotations

import importlib
import json
import os
import statistics
import sys
import threading
import time
from collections.abc import Callable

import rclpy.node
import rclpy.publisher

#: callbacks (subscriptions and timers, publishes inside them included) and publishes: [ns, calls]
TOTALS = {'callbacks': [0, 0], 'publishes': [0, 0]}


def timed(key: str, function: Callable) -> Callable:
    """``function`` adding its thread CPU time to ``TOTALS[key]``."""
    total = TOTALS[key]

    def call(*args, **kwargs):
        start = time.thread_time_ns()
        try:
            return function(*args, **kwargs)
        finally:
            total[0] += time.thread_time_ns() - start
            total[1] += 1
    return call


def install() -> None:
    """Wrap rclpy's subscription and timer callbacks and its publish, for every node built after."""
    create_subscription, create_timer = rclpy.node.Node.create_subscription, rclpy.node.Node.create_timer
    publish = rclpy.publisher.Publisher.publish

    def timed_subscription(self, msg_type, topic, callback, *args, **kwargs):
        return create_subscription(self, msg_type, topic, timed('callbacks', callback), *args, **kwargs)

    def timed_timer(self, period, callback, *args, **kwargs):
        return create_timer(self, period, timed('callbacks', callback), *args, **kwargs)

    rclpy.node.Node.create_subscription = timed_subscription
    rclpy.node.Node.create_timer = timed_timer
    rclpy.publisher.Publisher.publish = timed('publishes', publish)


def clock_read_ns() -> float:
    """What one ``time.thread_time_ns`` read costs [ns] (median of 2001)."""
    reads = []
    for _ in range(2001):
        start = time.perf_counter_ns()
        time.thread_time_ns()
        reads.append(time.perf_counter_ns() - start)
    return statistics.median(reads)


def write_totals(path: str, main_clock: int, read_ns: float) -> None:
    """Every 0.2 s: the totals and the main thread's CPU time, replacing the file whole."""
    while True:
        snapshot = {key: list(value) for key, value in TOTALS.items()}
        snapshot.update(main_thread_ns=time.clock_gettime_ns(main_clock), clock_read_ns=read_ns,
                        main_tid=threading.main_thread().native_id, written=time.monotonic())
        with open(path + '.tmp', 'w') as f:
            json.dump(snapshot, f)
        os.replace(path + '.tmp', path)
        time.sleep(0.2)


def main() -> None:
    """Install the timing, start the writer, run the node's ``main``."""
    out, module = sys.argv[1], sys.argv[2]
    install()
    main_clock = time.pthread_getcpuclockid(threading.main_thread().ident)
    threading.Thread(target=write_totals, args=(out, main_clock, clock_read_ns()), daemon=True).start()
    node_module = importlib.import_module(module)
    sys.argv = [module] + sys.argv[3:]
    node_module.main()


if __name__ == '__main__':
    main()
