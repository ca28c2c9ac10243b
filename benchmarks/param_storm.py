"""Benchmark: a parameter storm on the real-time loop, missed periods with and without it.

The four loop processes at 1 kHz in real time (plant_sim, observer, friction_estimator,
controller; normal scheduling, as ``bench_graph.py`` starts them), for each ``friction_sync``;
the storm is CALLS parameter sets (default 1000) at RATE Hz (default 100) on the friction
estimator from a client in this process (furuta_bench.faults: model switches over every model,
valid friction parameter changes, bad values of each kind). Three windows as long as the
storm: the loop alone, the storm's client listening (its judge takes every state and estimate,
2000 messages a second into this process), and the storm, so the last two differ by the calls
alone. Printed per run, side by side: plant_sim's missed periods over each window (from the
1 Hz status before it to the one after it, so up to a second of the neighbouring time is in
each) and its p99 latency since the loop closed at the end of the last two, then what the
judge found: bad values refused with a reason naming them, valid ones accepted, the estimate
within the active model's stiction bounds at each switch (largest |F| / bound), |θ| at the end.

Run: ``. env.sh && python benchmarks/param_storm.py [CALLS] [RATE] [RUNS]``; exit status 1 when
the judge found anything.
"""

from __future__ import annotations

import os
import sys
import time

import bench_graph
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor

from furuta_bench.faults.param_storm import StormJudge, storm_plan
from furuta_bench.faults.storm_node import StormNode
from furuta_ros_support.ros_plumbing import stamp_ns


class PlantStatus:
    """The newest plant_sim statistics on /furuta/status, kept by a subscription of ``node``."""

    def __init__(self, node) -> None:
        self.latest: dict[str, float] = {}
        node.create_subscription(DiagnosticArray, '/furuta/status', self._on_status, 10)

    def _on_status(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == 'plant_sim':
                self.latest = {kv.key: float(kv.value) for kv in s.values}
                self.latest['stamp_s'] = 1e-9 * stamp_ns(msg.header)


def spin_for(executor: SingleThreadedExecutor, seconds: float) -> None:
    """Spin ``executor`` for ``seconds`` of wall time."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def one_run(sync: str, calls: int, rate_hz: float, seed: int, domain: int) -> dict:
    """Quiet window, then the storm, on a fresh real-time graph; the figures of both.

    The storm's client listens through both windows (its judge takes every state and estimate,
    2000 messages a second into this process), so the two differ by the calls alone.
    """
    procs, logdir = bench_graph.start_graph('realtime', 1000.0, domain, sync, 0)
    rclpy.init(domain_id=domain)
    node = rclpy.create_node('param_storm_bench')
    plan, judge = storm_plan(calls, seed=seed), StormJudge(clock_stamps=True)  # real time: system clock
    storm = None
    try:
        alone_start = bench_graph.wait_for_loop(node)
        quiet_start = bench_graph.plant_status(node, calls / rate_hz + 1.0)  # no client yet
        storm = StormNode(plan, judge, rate_hz=rate_hz)
        status, executor = PlantStatus(node), SingleThreadedExecutor()
        executor.add_node(node)
        executor.add_node(storm)
        spin_for(executor, calls / rate_hz + 1.0)
        quiet_end = status.latest
        started = time.monotonic()
        storm.start(executor)
        while not storm.done and time.monotonic() < started + 120.0:
            executor.spin_once(timeout_sec=0.05)
        wall_s = time.monotonic() - started
        spin_for(executor, 1.2)
        storm_end = status.latest
    finally:
        if storm is not None:
            storm.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown()
        bench_graph.stop_graph(procs)
    if not storm.done:
        judge.failures.append(f'{storm.answered} of {calls} calls answered')
    return {'alone': bench_graph.window(alone_start, quiet_start),
            'quiet': bench_graph.window(quiet_start, quiet_end),
            'storm': bench_graph.window(quiet_end, storm_end),
            'p99_quiet': quiet_end.get('latency_p99_ms', float('nan')),
            'p99_storm': storm_end.get('latency_p99_ms', float('nan')),
            'theta_end': storm_end.get('theta', float('nan')), 'wall_s': wall_s, 'judge': judge,
            'bad': sum(1 for c in plan if c.bad), 'logdir': logdir}


def main() -> int:
    """Every run of both settings, printed as it ends."""
    calls = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    rate_hz = float(sys.argv[2]) if len(sys.argv) > 2 else 100.0
    runs = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    domain = 40 + os.getpid() % 50
    print(f'param storm: {calls} sets at {rate_hz:g} Hz on the real-time graph at 1 kHz, '
          f'normal scheduling, {runs} run(s) per friction_sync')
    print('missed periods: without the client | the client listening | the storm; p99 latency at the '
          'end of the last two')
    print(f'{"friction_sync":<14}{"run":>4}{"alone":>9}{"listening":>11}{"storm":>9}{"p99 listen":>12}'
          f'{"p99 storm":>11}  answers (refused/bad), switches, max |F|/bound, |θ| end, judge')
    failed = 0
    for sync in ('same_stamp', 'latest'):
        for run in range(runs):
            r = one_run(sync, calls, rate_hz, seed=run, domain=domain)
            j = r['judge']
            verdict = 'ok' if not j.failures else f'{len(j.failures)} FAILURES: {j.failures[:2]}'
            failed += bool(j.failures)
            print(f'{sync:<14}{run:>4}{r["alone"]["window_missed_percent"]:>8.2f}%'
                  f'{r["quiet"]["window_missed_percent"]:>10.2f}%'
                  f'{r["storm"]["window_missed_percent"]:>8.2f}%{r["p99_quiet"]:>10.2f}ms'
                  f'{r["p99_storm"]:>9.2f}ms  {j.answers["refused"]}/{r["bad"]}, {j.switches} '
                  f'(+{j.unseen_switches} unseen), '
                  f'{j.largest_share:.3f}, {abs(r["theta_end"]):.3f} rad, {verdict}', flush=True)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
