"""Benchmark: the node graph as separate processes (issue: node graph).

1. real time: plant_sim at RATE Hz (default 1000) with observer, friction_estimator and controller
   as four processes; after the loop closes, SECONDS (default 60) of running; plant_sim's status
   gives the missed-period percentage over the measured window and the state->command latency
   p50/p99 (since the loop closed). Measured with the controller's ``friction_sync`` both
   ``same_stamp`` (wait for the estimate of the state: three hops) and ``latest`` (newest
   estimate: the estimator leaves the critical path);
2. lockstep: the same four processes with plant_sim publishing /clock; steps per second over the
   window, also for both settings, each beside the bare chain's (bench_graph_floor.py, lockstep).

First the floor (benchmarks/bench_graph_floor.py: bare nodes with the same topics and QoS doing
no work, four processes and one), last the four nodes composed in one process (furuta_bench's
composed_graph), in real time and lockstep.

Real time is run with the nodes' ``realtime_priority`` 0 (normal scheduling) and 50 (SCHED_FIFO,
the observer at 40: see :func:`run`; refused without privilege, and the nodes' logs say so);
lockstep with normal scheduling only (the nodes ignore a priority there). Each line ends with the
CPU load of every process; under each real-time line with normal scheduling, each node's CPU per
period beside its bare stand-in's (the floor of the same friction_sync, run first).

Run: ``. env.sh && python benchmarks/bench_graph.py [SECONDS] [RATE]``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time

import bench_graph_floor
import rclpy
from bench_graph_floor import cpu_seconds
from diagnostic_msgs.msg import DiagnosticArray

from furuta_ros_support.ros_plumbing import stamp_ns

FURUTA = os.path.join(os.environ.get('VIRTUAL_ENV', '.venv'), 'bin', 'furuta')


def start(env: dict[str, str], logdir: str, package: str, exe: str, *params: str) -> subprocess.Popen:
    """A node process."""
    args = [FURUTA, 'run', package, exe]
    if params:
        args += ['--ros-args'] + [x for p in params for x in ('-p', p)]
    log = open(os.path.join(logdir, exe + '.log'), 'w')
    return subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def plant_status(node, seconds: float) -> dict[str, float]:
    """Latest plant_sim statistics after ``seconds`` of spinning."""
    latest: dict[str, float] = {}

    def on_status(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == 'plant_sim':
                latest.update({kv.key: float(kv.value) for kv in s.values})
                latest['stamp_s'] = 1e-9 * stamp_ns(msg.header)

    sub = node.create_subscription(DiagnosticArray, '/furuta/status', on_status, 10)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_subscription(sub)
    return latest


def start_graph(mode: str, rate: float, domain: int, sync: str, priority: int,
                composed: bool = False) -> tuple[list[subprocess.Popen], str]:
    """The four loop processes in ``mode`` on DDS domain ``domain``; their log directory.

    ``priority`` > 0 puts plant_sim, friction_estimator and controller at SCHED_FIFO ``priority``
    and the observer 10 below: its estimate is not fed back here (``observed`` all false), so it
    is off the state -> command path and should not take a core from a node on it. With
    ``composed`` the four nodes run in one process (furuta_bench's composed_graph) instead.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    logdir = tempfile.mkdtemp(prefix=f'bench_graph_{mode}_')
    if composed:
        params = os.path.join(logdir, 'loop.yaml')
        with open(params, 'w') as f:
            f.write(f'plant_sim:\n  ros__parameters: {{clock_mode: {mode}, rate_hz: {rate}, '
                    f'realtime_priority: {priority}}}\n'
                    f'controller:\n  ros__parameters: {{use_sim_time: {str(mode == "lockstep").lower()}, '
                    f'friction_sync: {sync}}}\n')
        log = open(os.path.join(logdir, 'composed_graph.log'), 'w')
        return [subprocess.Popen([FURUTA, 'run', 'furuta_bench', 'composed_graph', '--ros-args',
                                  '--params-file', params, '-p', f'sample_time:={1.0 / rate}'],
                                 env=env, stdout=log, stderr=subprocess.STDOUT,
                                 start_new_session=True)], logdir
    procs = [start(env, logdir, *args) for args in node_arguments(mode, rate, sync, priority).values()]
    return procs, logdir


def node_arguments(mode: str, rate: float, sync: str, priority: int) -> dict[str, tuple[str, ...]]:
    """Package, executable and parameters of each loop node in ``mode``, by name (NODES' order)."""
    sim_time = 'use_sim_time:=true' if mode == 'lockstep' else 'use_sim_time:=false'
    period = f'sample_time:={1.0 / rate}'
    rt = f'realtime_priority:={priority}'
    rt_observer = f'realtime_priority:={max(0, priority - 10) if priority else 0}'
    return {'plant_sim': ('furuta_plant_sim', 'plant_sim', f'clock_mode:={mode}', f'rate_hz:={rate}', rt),
            # observer and estimator keep no time of their own: no /clock for them
            'observer': ('furuta_controller', 'observer', period, rt_observer),
            'friction_estimator': ('furuta_friction', 'friction_estimator', period, rt),
            'controller': ('furuta_controller', 'controller', sim_time, period, f'friction_sync:={sync}', rt)}


def wait_for_loop(node) -> dict[str, float]:
    """Wait (up to 2 min) until the loop is closed and running; its statistics at that point."""
    for _ in range(120):
        if plant_status(node, 1.0).get('periods', 0) > 0:
            break
    return plant_status(node, 1.5)


def stop_graph(procs: list[subprocess.Popen]) -> None:
    """SIGINT every process group still running, SIGKILL what has not ended 10 s later."""
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


def window(before: dict[str, float], after: dict[str, float]) -> dict[str, float]:
    """Periods, their rate and the missed share between two plant_sim statistics.

    Over the measured window only: start-up (discovery, the first periods) is not counted; the
    rate is periods over the two status messages' stamps (plant_sim's wall clock).
    """
    periods = after.get('periods', 0) - before.get('periods', 0)
    missed = after.get('missed', 0) - before.get('missed', 0)
    interval = max(1e-9, after.get('stamp_s', 0.0) - before.get('stamp_s', 0.0))
    return {'window_periods': periods, 'window_rate_hz': periods / interval,
            'window_missed_percent': 100.0 * missed / max(1, periods)}


def cpu_loads(procs: list[subprocess.Popen], cpu_before: list[float], wall_s: float) -> list[float]:
    """CPU of each process since ``cpu_before`` (cpu_seconds of each), in cores."""
    return [(c1 - c0) / wall_s for c0, c1 in zip(cpu_before, [cpu_seconds(p.pid) for p in procs],
                                                  strict=True)]


def run(mode: str, seconds: float, rate: float, domain: int, sync: str,
        priority: int, composed: bool = False) -> dict[str, float]:
    """Start the graph in ``mode`` (:func:`start_graph`), wait for the loop, measure for ``seconds``."""
    procs, _ = start_graph(mode, rate, domain, sync, priority, composed)
    rclpy.init(domain_id=domain)
    node = rclpy.create_node('bench_graph')
    try:
        before = wait_for_loop(node)
        cpu_before, wall_before = [cpu_seconds(p.pid) for p in procs], time.monotonic()
        after = plant_status(node, seconds)
        cpu = cpu_loads(procs, cpu_before, time.monotonic() - wall_before)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop_graph(procs)
    return {**after, 'theta_end': after.get('theta', float('nan')), **window(before, after),
            'cpu': dict(zip(['composed_graph'] if composed else NODES, cpu, strict=True))}


NODES = ('plant_sim', 'observer', 'friction_estimator', 'controller')


def cpu_line(result: dict) -> str:
    """Per-process CPU load in % of one core."""
    return ', '.join(f'{name} {100 * load:.0f} %' for name, load in result['cpu'].items())


def above_floor_line(result: dict, floor: dict) -> str:
    """Each loop node's CPU per period [µs], its bare stand-in's and the difference.

    Each at its own achieved rate: per period rather than in % of a core, since a process whose
    timer ticks slower does less work.
    """
    parts = []
    for name, role in zip(NODES, bench_graph_floor.ROLES, strict=True):
        node_us = 1e6 * result['cpu'][name] / result['window_rate_hz']
        bare_us = 1e6 * floor['cpu'][role] / floor['rate_hz']
        parts.append(f'{name} {node_us:.0f} µs ({bare_us:.0f}, {node_us - bare_us:+.0f})')
    return ', '.join(parts)


def main() -> int:
    """Print the measurements: normal scheduling and SCHED_FIFO side by side, in one run."""
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    rate = float(sys.argv[2]) if len(sys.argv) > 2 else 1000.0
    domain = 61
    floors = {}  # the four bare processes at the loop's rate, by friction_sync
    for composed in (False, True):  # the floor: the same processes and topics doing no work
        for sync in ('same_stamp', 'latest'):
            f = bench_graph_floor.run(min(seconds, 20.0), rate, sync, domain, composed)
            domain += 1
            if not composed:
                floors[sync] = f
            cpu = ', '.join(f'{n} {100 * c:.0f} %' for n, c in f['cpu'].items())
            print(f'floor (bare nodes, {"1 process" if composed else "4 processes"}), friction_sync '
                  f'{sync}: {f["rate_hz"]:.0f} Hz, missed {f["missed_percent"]:.2f} %; CPU {cpu}',
                  flush=True)
    for priority in (0, 50):
        for sync in ('same_stamp', 'latest'):
            rt = run('realtime', seconds, rate, domain, sync, priority)
            domain += 1
            print(f'realtime {rate:.0f} Hz, {seconds:.0f} s, 4 processes, realtime_priority {priority}, '
                  f'friction_sync {sync}: achieved {rt["window_rate_hz"]:.0f} Hz, missed '
                  f'{rt["window_missed_percent"]:.2f} %, state->command latency p50 '
                  f'{rt.get("latency_p50_ms", float("nan")):.2f} ms '
                  f'p99 {rt.get("latency_p99_ms", float("nan")):.2f} ms, tick interval p1/p99 '
                  f'{rt.get("tick_interval_p1_ms", float("nan")):.2f}/'
                  f'{rt.get("tick_interval_p99_ms", float("nan")):.2f} ms, '
                  f'θ at end {rt["theta_end"]:.3f} rad; CPU {cpu_line(rt)}', flush=True)
            if priority == 0:  # the floor's scheduling
                print('  CPU a period: node (its bare stand-in, difference) '
                      f'{above_floor_line(rt, floors[sync])}', flush=True)
    for sync in ('same_stamp', 'latest'):  # normal scheduling: the nodes ignore a priority here
        floor = bench_graph_floor.run(min(seconds, 20.0), rate, sync, domain, lockstep=True)
        domain += 1
        ls = run('lockstep', min(seconds, 20.0), rate, domain, sync, 0)
        domain += 1
        print(f'lockstep, 4 processes, friction_sync {sync}: '
              f'{ls["window_rate_hz"]:.0f} steps/s (goal >= 2500), bare nodes beside it '
              f'{floor["rate_hz"]:.0f} steps/s ({100 * ls["window_rate_hz"] / floor["rate_hz"]:.0f} % of '
              f'it), θ at end {ls["theta_end"]:.3f} rad; CPU {cpu_line(ls)}', flush=True)
    for mode in ('realtime', 'lockstep'):  # the option beside the default: one process
        for sync in ('same_stamp', 'latest'):
            r = run(mode, min(seconds, 20.0) if mode == 'lockstep' else seconds, rate, domain, sync,
                    0, composed=True)
            domain += 1
            print(f'composed (1 process), {mode}, friction_sync {sync}: '
                  f'{r["window_rate_hz"]:.0f} {"Hz" if mode == "realtime" else "steps/s"}, missed '
                  f'{r["window_missed_percent"]:.2f} %, p99 {r.get("latency_p99_ms", float("nan")):.2f}'
                  f' ms, θ at end {r["theta_end"]:.3f} rad; CPU {cpu_line(r)}', flush=True)
    print(f'goals: 1 kHz with <= 0.5 % missed and p99 <= 1 ms; machine: {os.cpu_count()} cores')
    return 0


if __name__ == '__main__':
    sys.exit(main())
