"""Benchmark: the graph a user starts first, four processes against composed, as the user starts it.

Each try runs ``furuta launch furuta_bench sim_graph.launch.yaml model:=lugre_freidovich`` (real
time, 1 kHz, normal scheduling: the README's command), with ``composed:=true`` on every other
try, for SECONDS (default 22) after the loop closed; a monitor node reads plant_sim's status
(missed share and latency p99 over the try: the status's counters differenced from the first
status after the loop closed) and every /furuta/measured_state (the largest |θ|: π is a fallen
pendulum). Printed per try, then per kind: the tries' missed share, p99, max |θ|, falls.

Run: ``. env.sh && python benchmarks/bench_launch_hold.py [SECONDS] [TRIES_EACH]``.
"""

from __future__ import annotations

import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray

from furuta_interfaces.msg import FurutaState

FURUTA = os.path.join(os.environ.get('VIRTUAL_ENV', '.venv'), 'bin', 'furuta')
FALLEN_RAD = 1.0  # |θ| past this the controller does not bring it back (LQ region ~0.3 rad)


def one_try(composed: bool, seconds: float, domain: int) -> dict[str, float]:
    """One launch of the simulated graph; its statistics over ``seconds`` after the loop closed."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    logdir = tempfile.mkdtemp(prefix='bench_launch_hold_')
    args = [FURUTA, 'launch', 'furuta_bench', 'sim_graph.launch.yaml', 'model:=lugre_freidovich',
            f'composed:={str(composed).lower()}', '--log-dir', logdir]
    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True)
    rclpy.init(domain_id=domain)
    node = rclpy.create_node('bench_launch_hold')
    statuses: list[dict[str, str]] = []
    theta = [0.0]
    node.create_subscription(DiagnosticArray, '/furuta/status', lambda m: statuses.extend(
        {kv.key: kv.value for kv in s.values} for s in m.status if s.name == 'plant_sim'), 10)
    node.create_subscription(FurutaState, '/furuta/measured_state',
                             lambda m: theta.__setitem__(0, max(theta[0], abs(m.theta))), 100)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not any(float(s['periods']) > 0 for s in statuses):
            rclpy.spin_once(node, timeout_sec=0.1)
        first = next(s for s in statuses if float(s['periods']) > 0)
        theta[0] = 0.0
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        last = statuses[-1]
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    periods = float(last['periods']) - float(first['periods'])
    missed = float(last['missed']) - float(first['missed'])
    return {'missed_percent': 100.0 * missed / max(1.0, periods), 'periods': periods,
            'latency_p99_ms': float(last['latency_p99_ms']), 'max_theta': theta[0]}


def main() -> None:
    """Alternate the two launches TRIES times each and print each try and the medians."""
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 22.0
    tries = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    domain = 150 + os.getpid() % 50
    results: dict[bool, list[dict[str, float]]] = {False: [], True: []}
    for k in range(2 * tries):
        composed = k % 2 == 1  # alternating: both kinds see the same machine
        r = one_try(composed, seconds, domain)
        results[composed].append(r)
        print(f'try {k // 2 + 1} {"composed   " if composed else "4 processes"}: missed '
              f'{r["missed_percent"]:5.1f} % of {r["periods"]:.0f} periods, latency p99 '
              f'{r["latency_p99_ms"]:.2f} ms, max |theta| {r["max_theta"]:.3f} rad', flush=True)
    print(f'sim_graph.launch.yaml model:=lugre_freidovich, real time 1 kHz, normal scheduling, '
          f'{seconds:g} s a try, {tries} tries each, alternating:')
    for composed, rs in results.items():
        missed = [r['missed_percent'] for r in rs]
        p99 = [r['latency_p99_ms'] for r in rs]
        falls = sum(r['max_theta'] > FALLEN_RAD for r in rs)
        print(f'  {"composed:=true" if composed else "4 processes  "}: missed {min(missed):.1f}-'
              f'{max(missed):.1f} % (median {statistics.median(missed):.1f}), p99 {min(p99):.2f}-'
              f'{max(p99):.2f} ms, fell in {falls} of {len(rs)}')


if __name__ == '__main__':
    main()
