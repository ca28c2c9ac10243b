"""Where each loop node's CPU goes per period, in thread CPU time, inside the running graph.

    . env.sh && python benchmarks/callback_cpu.py [SECONDS] [MODE] [FRICTION_SYNC] [RUNS]   # ~1 min a run

Starts plant_sim, observer, friction_estimator and controller as bench_graph.py does (MODE
``realtime``, the default, at 1 kHz with normal scheduling, or ``lockstep``; FRICTION_SYNC
``same_stamp`` by default), each under benchmarks/timed_node.py, which times every subscription
and timer callback and every publish in the CPU time of the thread that runs it. After the loop
closes, SECONDS (default 20) of running; printed per node, in µs per plant period:

==================  ====================================================================
process             all its threads (/proc/PID/task)
node's own work     inside its callbacks, publishes left out (decoding, the core, encoding)
publish             rclpy's ``Publisher.publish``: into rcl, Fast DDS and each reader's
                    shared-memory port, one wake-up of the reader's process per reader
executor            the rest of the main thread: rclpy's EventsExecutor taking and
                    dispatching each message, waiting, the Python loop around it
DDS threads         Fast DDS's shared-memory receive thread (one wake-up per message
                    that comes) and its event thread
other threads       the executor's timer thread and any other
==================  ====================================================================

Unlike a sampling profiler's samples, thread CPU time does not count the time a thread is
runnable but waiting for a CPU: on two loaded cores a publish that wakes a reader is often
preempted by it, and py-spy counts that wait as the publisher's. The timing costs two thread
clock reads a call (``clock read`` on the first line: what one costs here).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

import bench_graph
import bench_graph_floor
import rclpy

TIMED_NODE = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'timed_node.py')
MODULES = {'plant_sim': 'furuta_plant_sim.plant_sim_node', 'observer': 'furuta_controller.observer_node',
           'friction_estimator': 'furuta_friction.friction_estimator_node',
           'controller': 'furuta_controller.controller_node'}
COLUMNS = ('process', "node's own work", 'publish', 'executor', 'DDS threads', 'other threads')


def start_timed(env: dict[str, str], logdir: str, name: str, params: tuple[str, ...]) -> subprocess.Popen:
    """The loop node ``name`` under timed_node.py, with the parameters bench_graph gives it."""
    args = [sys.executable, TIMED_NODE, os.path.join(logdir, name + '.json'), MODULES[name]]
    args += ['--ros-args'] + [x for p in params for x in ('-p', p)]
    log = open(os.path.join(logdir, name + '.log'), 'w')
    return subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def thread_cpu_ns(pid: int) -> dict[int, tuple[str, int]]:
    """(name, user + system CPU [ns]) of each thread of process ``pid``."""
    threads = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            name, seconds = bench_graph_floor.read_stat(f'/proc/{pid}/task/{tid}/stat')
        except FileNotFoundError:  # a thread that ended
            continue
        threads[int(tid)] = (name, round(seconds * 1e9))
    return threads


def snapshot(pid: int, totals_path: str) -> dict:
    """The node's timing totals and its threads' CPU, read together."""
    if not os.path.exists(totals_path):
        raise RuntimeError(f'{totals_path} not written: the node ended or never started (its log '
                           f'{totals_path[:-len(".json")]}.log says why)')
    with open(totals_path) as f:
        totals = json.load(f)
    return {'totals': totals, 'threads': thread_cpu_ns(pid)}


def split(before: dict, after: dict, pid: int) -> dict[str, float]:
    """CPU [ns] over the window by column (the main thread from its own clock, not /proc's ticks)."""
    t0, t1 = before['totals'], after['totals']
    callbacks = t1['callbacks'][0] - t0['callbacks'][0]
    publish = t1['publishes'][0] - t0['publishes'][0]
    main = t1['main_thread_ns'] - t0['main_thread_ns']
    dds = other = 0
    for tid, (name, ns) in after['threads'].items():
        if tid == pid:
            continue
        spent = ns - before['threads'].get(tid, (name, 0))[1]
        if name.startswith('dds.'):
            dds += spent
        else:
            other += spent
    return {'process': main + dds + other, "node's own work": callbacks - publish, 'publish': publish,
            'executor': main - callbacks, 'DDS threads': dds, 'other threads': other,
            'callbacks': t1['callbacks'][1] - t0['callbacks'][1],
            'publishes': t1['publishes'][1] - t0['publishes'][1]}


def run(seconds: float, mode: str, sync: str, domain: int, rate: float = 1000.0) -> dict:
    """The timed graph for ``seconds`` after the loop closed: per node, CPU per period by column."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    logdir = tempfile.mkdtemp(prefix='callback_cpu_')
    arguments = bench_graph.node_arguments(mode, rate, sync, 0)
    procs = {name: start_timed(env, logdir, name, params[2:]) for name, params in arguments.items()}
    rclpy.init(domain_id=domain)
    node = rclpy.create_node('callback_cpu')
    try:
        status_before = bench_graph.wait_for_loop(node)
        before = {n: snapshot(p.pid, os.path.join(logdir, n + '.json')) for n, p in procs.items()}
        status_after = bench_graph.plant_status(node, seconds)
        after = {n: snapshot(p.pid, os.path.join(logdir, n + '.json')) for n, p in procs.items()}
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        bench_graph.stop_graph(list(procs.values()))
    w = bench_graph.window(status_before, status_after)
    wall = after['plant_sim']['totals']['written'] - before['plant_sim']['totals']['written']
    periods = max(1.0, w['window_rate_hz'] * wall)
    nodes = {n: {k: v / periods for k, v in split(before[n], after[n], procs[n].pid).items()} for n in procs}
    return {**w, 'nodes': nodes, 'clock_read_ns': before['plant_sim']['totals']['clock_read_ns']}


def main() -> int:
    """Every run printed: rate, missed periods, and the table of µs per period."""
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    mode = sys.argv[2] if len(sys.argv) > 2 else 'realtime'
    sync = sys.argv[3] if len(sys.argv) > 3 else 'same_stamp'
    runs = int(sys.argv[4]) if len(sys.argv) > 4 else 1
    for k in range(runs):
        r = run(seconds, mode, sync, 74 + k)
        unit = 'steps/s' if mode == 'lockstep' else 'Hz'
        print(f'run {k + 1}: {mode}, friction_sync {sync}, {seconds:.0f} s: {r["window_rate_hz"]:.0f} '
              f'{unit}, missed {r["window_missed_percent"]:.2f} %; clock read {r["clock_read_ns"]:.0f} ns',
              flush=True)
        print(f'  {"µs per period":<20}' + ''.join(f'{c:>17}' for c in COLUMNS) + '   callbacks, publishes')
        for name, figures in r['nodes'].items():
            print(f'  {name:<20}' + ''.join(f'{1e-3 * figures[c]:17.0f}' for c in COLUMNS)
                  + f'   {figures["callbacks"]:.2f}, {figures["publishes"]:.2f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
