"""Where each loop node's time per period goes: the graph at 1 kHz under py-spy.

    . env.sh && python benchmarks/profile_graph.py [SECONDS] [RATE]     # about 1 min

Starts plant_sim (realtime), observer, friction_estimator and controller as bench_graph.py does
(normal scheduling, ``friction_sync: same_stamp``), waits for the loop to close, then samples
every node process with py-spy for SECONDS (default 15) at 250 Hz without stopping it
(``--nonblocking``: with ``--native`` py-spy must stop the process for each sample, and the loop
then closes a few dozen periods a second), Python frames only, idle threads left out. A thread
that is runnable but waiting for a CPU is not idle to py-spy: on two loaded cores a publish that
wakes its reader is often preempted by it, and that wait counts as the publisher's. So this
says which Python frames run; for CPU time per period, benchmarks/callback_cpu.py (thread CPU).
The executor is rclpy's EventsExecutor, C++, so its own work (take,
dispatch, the DDS below it) shows as time in ``spin_nodes`` itself. Each sample's stack is put in one
category:

==================  ====================================================================
publish             a frame of rclpy's ``Publisher.publish`` (the call into rcl and DDS)
clock               ``Clock.now`` (a stamp read per message or tick)
the node's work     any other Python frame of furuta_* inside the executor's callback
                    (decoding the raw message, the core, encoding)
rclpy Python        other Python frames of rclpy inside the callback
executor (native)   no Python frame below ``spin``: take, dispatch, DDS, wait-set work
other               outside ``spin`` (other threads)
==================  ====================================================================

Printed per node: CPU in % of a core (from /proc over the window), µs per plant tick, and the
share and µs per tick of each category, with the heaviest innermost Python frames. The
samplers take CPU of their own (four py-spy processes on the same two cores).
"""

from __future__ import annotations

import collections
import os
import subprocess
import sys
import time

import rclpy
from bench_graph import (
    NODES,
    cpu_loads,
    cpu_seconds,
    plant_status,
    start_graph,
    stop_graph,
    wait_for_loop,
    window,
)

CATEGORIES = ('publish', 'clock', 'the node\'s work', 'rclpy Python', 'executor (native)', 'other')


def categorise(frames: list[str]) -> str:
    """The category of one stack (outermost frame first)."""
    # the executor loop: ros_plumbing.spin_nodes (spin calls it)
    spins = [i for i, f in enumerate(frames) if f.startswith('spin_nodes (furuta_ros_support')]
    if not spins:
        return 'other'
    inside = frames[spins[0] + 1:]
    python = [f for f in inside if not f.startswith('0x')]
    if any(f.startswith('Publisher.publish') for f in python):
        return 'publish'
    if any(f.startswith('Clock.now') for f in python):
        return 'clock'
    if any('furuta_' in f for f in python):
        return "the node's work"
    if python:
        return 'rclpy Python'
    return 'executor (native)'


def read_raw(path: str) -> list[tuple[list[str], int]]:
    """py-spy's raw (collapsed) output: ``frame;frame;... count`` per line."""
    stacks = []
    with open(path) as f:
        for line in f:
            line = line.rstrip('\n')
            if not line:
                continue
            stack, _, count = line.rpartition(' ')
            stacks.append((stack.split(';'), int(count)))
    return stacks


def main() -> int:
    """Start the graph, sample every node, print the table."""
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 15.0
    rate = float(sys.argv[2]) if len(sys.argv) > 2 else 1000.0
    domain = 63
    procs, logdir = start_graph('realtime', rate, domain, 'same_stamp', 0)
    rclpy.init(domain_id=domain)
    node = rclpy.create_node('profile_graph')
    spy = os.path.join(os.environ.get('VIRTUAL_ENV', '.venv'), 'bin', 'py-spy')
    outputs = {name: os.path.join(logdir, f'{name}.raw') for name in NODES}
    try:
        before = wait_for_loop(node)
        cpu0, wall0 = [cpu_seconds(p.pid) for p in procs], time.monotonic()
        spies = [subprocess.Popen([spy, 'record', '--pid', str(p.pid), '--duration', str(int(seconds)),
                                   '--rate', '250', '--nonblocking', '--format', 'raw',
                                   '--output', outputs[name]],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                 for name, p in zip(NODES, procs, strict=True)]
        after = plant_status(node, seconds + 1.0)
        for s in spies:
            s.wait(timeout=60)
        cpu = cpu_loads(procs, cpu0, time.monotonic() - wall0)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop_graph(procs)
    w = window(before, after)
    achieved = max(w['window_rate_hz'], 1e-9)  # plant ticks per second over the window
    print(f'{rate:.0f} Hz, {seconds:.0f} s sampled, normal scheduling, same_stamp: '
          f'{achieved:.0f} plant ticks/s, {w["window_missed_percent"]:.1f} % of them missed; '
          'µs below are per tick')
    for name, load in zip(NODES, cpu, strict=True):
        if not os.path.exists(outputs[name]):
            print(f'{name}: no samples (py-spy failed)')
            continue
        stacks = read_raw(outputs[name])
        total = sum(c for _, c in stacks) or 1
        per_cat: collections.Counter[str] = collections.Counter()
        inner: collections.Counter[str] = collections.Counter()
        for frames, count in stacks:
            per_cat[categorise(frames)] += count
            python = [f for f in frames if not f.startswith('0x')]
            inner[python[-1].split(' (')[0] if python else 'native'] += count
        us = 1e6 * load / achieved
        parts = ', '.join(f'{c} {100 * per_cat[c] / total:.0f} % ({us * per_cat[c] / total:.0f} µs)'
                          for c in CATEGORIES)
        print(f'{name}: {100 * load:.0f} % of a core = {us:.0f} µs per tick; {parts}')
        heavy = ', '.join(f'{f} {100 * c / total:.0f} %' for f, c in inner.most_common(6))
        print(f'    heaviest innermost Python frames: {heavy}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
