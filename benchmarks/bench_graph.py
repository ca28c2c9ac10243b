"""Benchmark: the node graph as separate processes (issue: node graph).

1. real time: plant_sim at RATE Hz (default 1000) with observer, friction_estimator and controller
   as four processes; after the loop closes, SECONDS (default 60) of running; plant_sim's status
   gives the missed-period percentage and the state->command latency p50/p99. Measured with the
   controller's ``friction_sync`` both ``same_stamp`` (wait for the estimate of the state: three
   hops) and ``latest`` (newest estimate: the estimator leaves the critical path);
2. lockstep: the same four processes with plant_sim publishing /clock; steps per second, also for
   both settings.

Run: ``. env.sh && python benchmarks/bench_graph.py [SECONDS] [RATE]``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray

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

    sub = node.create_subscription(DiagnosticArray, '/furuta/status', on_status, 10)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_subscription(sub)
    return latest


def run(mode: str, seconds: float, rate: float, domain: int, sync: str) -> dict[str, float]:
    """Start the graph in ``mode``, wait for the loop, measure for ``seconds``."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    logdir = tempfile.mkdtemp(prefix=f'bench_graph_{mode}_')
    sim_time = 'use_sim_time:=true' if mode == 'lockstep' else 'use_sim_time:=false'
    period = f'sample_time:={1.0 / rate}'
    procs = [start(env, logdir, 'furuta_plant_sim', 'plant_sim', f'clock_mode:={mode}',
                   f'rate_hz:={rate}'),
             # observer and estimator keep no time of their own: no /clock for them
             start(env, logdir, 'furuta_controller', 'observer', period),
             start(env, logdir, 'furuta_friction', 'friction_estimator', period),
             start(env, logdir, 'furuta_controller', 'controller', sim_time, period,
                   f'friction_sync:={sync}')]
    rclpy.init(domain_id=domain)
    node = rclpy.create_node('bench_graph')
    try:
        for _ in range(120):  # wait until the loop is closed and running
            if plant_status(node, 1.0).get('periods', 0) > 0:
                break
        before = plant_status(node, 1.5)
        after = plant_status(node, seconds)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for p in procs:
            os.killpg(p.pid, signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
    after['theta_end'] = after.get('theta', float('nan'))
    after['window_periods'] = after.get('periods', 0) - before.get('periods', 0)
    return after


def main() -> int:
    """Print the measurements."""
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    rate = float(sys.argv[2]) if len(sys.argv) > 2 else 1000.0
    for k, sync in enumerate(('same_stamp', 'latest')):
        rt = run('realtime', seconds, rate, 61 + k, sync)
        print(f'realtime {rate:.0f} Hz, {seconds:.0f} s, 4 processes, friction_sync {sync}: '
              f'achieved {rt.get("window_periods", 0) / seconds:.0f} Hz, missed '
              f'{rt.get("missed_percent", float("nan")):.2f} %, state->command latency p50 '
              f'{rt.get("latency_p50_ms", float("nan")):.2f} ms '
              f'p99 {rt.get("latency_p99_ms", float("nan")):.2f} ms, '
              f'θ at end {rt["theta_end"]:.3f} rad', flush=True)
    for k, sync in enumerate(('same_stamp', 'latest')):
        ls = run('lockstep', min(seconds, 20.0), rate, 63 + k, sync)
        print(f'lockstep, 4 processes, friction_sync {sync}: '
              f'{ls.get("steps_per_second", float("nan")):.0f} steps/s (goal >= 1500), '
              f'θ at end {ls["theta_end"]:.3f} rad', flush=True)
    print(f'goals: 1 kHz with <= 0.1 % missed and p99 <= 1 ms; machine: {os.cpu_count()} cores')
    return 0


if __name__ == '__main__':
    sys.exit(main())
