"""The graph used as a user would, on a busy machine: does the pendulum stay up, and what gives way.

    . env.sh && python benchmarks/bench_graph_load.py [RUNS] [SECONDS] [HOGS] [STALE_PERIODS]

Per run: plant_sim (realtime, 1 kHz), observer, friction_estimator and controller with normal
scheduling, as bench_graph.py starts them; a recorder of the topic contract (``furuta bag
record``); every 3 s a user's parameter call (``furuta param get``, ``list``, and a ``set`` of
the friction model back and forth between none and lugre_freidovich); and HOGS (default 2)
busy processes at normal priority beside it, the way another job on a shared 2-core machine
takes it. Runs alternate friction_sync same_stamp and latest.

Printed per run: achieved rate and missed periods over the window (plant_sim's status), whether
the pendulum fell (|θ| > 0.5 rad in the bag), whether the controller latched a fault and why,
the controller's ``late_samples`` (states answered without their own estimate because the next
state came first) and ``own_stalls`` (watchdog checks skipped after the controller itself was
stalled), the longest time the controller went without a state (``longest_state_gap_ms``),
the plant's ``stale_commands``, and the slowest parameter call. About 45 s a run. STALE_PERIODS
sets the controller's ``stale_periods`` at the start of each run (default: the node's own).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import rclpy
from bench_graph import FURUTA, plant_status, start_graph, stop_graph, wait_for_loop, window

from furuta_bench.bags import bagio, bagread

USER_CALLS = (['get', '/friction_estimator', 'model'], ['list', '/controller'],
              ['set', '/friction_estimator', 'model', 'lugre_freidovich'],
              ['get', '/controller', 'stale_periods'],
              ['set', '/friction_estimator', 'model', 'none'])


def bag_summary(path: str) -> dict:
    """Fell?, the controller's faults and counters, the plant's stale commands, from a bag."""
    b = bagread.read_bag(path)
    _, x = bagread.furuta_states(b.topics['/furuta/measured_state'])
    theta = np.arctan2(np.sin(x[:, 2]), np.cos(x[:, 2]))
    store = bagio.typestore()
    last: dict[str, dict] = {}
    faults: set[str] = set()
    for raw in b.topics['/furuta/status'].raw():
        for st in store.deserialize_cdr(raw, 'diagnostic_msgs/msg/DiagnosticArray').status:
            last[st.name] = {kv.key: kv.value for kv in st.values}
            if st.name == 'controller' and st.level == 2:
                faults.add(st.message)
    return {'fell': bool(np.any(np.abs(theta) > 0.5)), 'faults': sorted(faults),
            'controller': last.get('controller', {}), 'plant': last.get('plant_sim', {})}


def run(seconds: float, sync: str, hogs: int, domain: int, stale_periods: int | None = None) -> dict:
    """One run of the module docstring."""
    procs, logdir = start_graph('realtime', 1000.0, domain, sync, 0)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    bag = os.path.join(tempfile.mkdtemp(prefix='bench_graph_load_'), 'bag')
    recorder = subprocess.Popen([FURUTA, 'bag', 'record', '-o', bag], env=env, start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init(domain_id=domain)
    node = rclpy.create_node('bench_graph_load')
    hog_procs: list[subprocess.Popen] = []
    slowest = 0.0
    try:
        before = wait_for_loop(node)
        if stale_periods is not None:
            subprocess.run([FURUTA, 'param', 'set', '/controller', 'stale_periods', str(stale_periods)],
                           env=env, check=True, stdout=subprocess.DEVNULL, timeout=60)
        hog_procs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(hogs)]
        deadline, k = time.monotonic() + seconds, 0
        while time.monotonic() < deadline:
            t0 = time.monotonic()
            subprocess.run([FURUTA, 'param', *USER_CALLS[k % len(USER_CALLS)]], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60)
            slowest, k = max(slowest, time.monotonic() - t0), k + 1
            plant_status(node, max(0.0, min(3.0 - (time.monotonic() - t0), deadline - time.monotonic())))
        after = plant_status(node, 1.5)
    finally:
        for h in hog_procs:
            h.kill()
        node.destroy_node()
        rclpy.try_shutdown()
        os.killpg(recorder.pid, signal.SIGINT)
        recorder.wait(timeout=30)
        stop_graph(procs)
    return {**window(before, after), **bag_summary(bag), 'slowest_call_s': slowest, 'logs': logdir}


def main() -> int:
    """Print every run."""
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
    hogs = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    stale_periods = int(sys.argv[4]) if len(sys.argv) > 4 else None
    fell = 0
    for k in range(runs):
        sync = ('same_stamp', 'latest')[k % 2]
        r = run(seconds, sync, hogs, 100 + k, stale_periods)
        fell += r['fell']
        c, p = r['controller'], r['plant']
        print(f'run {k + 1}, {sync}, {hogs} hogs, {seconds:.0f} s: {r["window_rate_hz"]:.0f} Hz, missed '
              f'{r["window_missed_percent"]:.2f} %, fell {r["fell"]}, faults {r["faults"] or "none"}, '
              f'late_samples {c.get("late_samples")}, own_stalls {c.get("own_stalls")}, '
              f'longest state gap {c.get("longest_state_gap_ms")} ms, '
              f'stale_commands {p.get("stale_commands")}, slowest param call {r["slowest_call_s"]:.1f} s',
              flush=True)
    print(f'fell in {fell} of {runs} runs; machine: {os.cpu_count()} cores')
    return 0


if __name__ == '__main__':
    sys.exit(main())
