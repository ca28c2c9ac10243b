"""Benchmark: what the display costs the loop (issue: launch files and a view of the pendulum).

    . env.sh && python benchmarks/bench_display.py [RUNS] [SECONDS] [RATE]

The real-time graph of bench_graph.py (plant_sim at RATE Hz, default 1000, observer,
friction_estimator, controller; normal scheduling, friction_sync same_stamp) run RUNS times
(default 3) each way, alternating: bare, and with the display: the joint_states node
(/joint_states at 50 Hz), ``furuta view`` and a WebSocket client subscribed to every channel
the view advertises (as the Foxglove app is). Per run, over SECONDS (default 30) after the loop
closed: missed periods and state->command p99 (plant_sim's status), the CPU of every loop
process and of the display's processes. Last, the means of each way side by side.
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time

import rclpy
from bench_graph import (
    FURUTA,
    NODES,
    cpu_seconds,
    plant_status,
    start_graph,
    stop_graph,
    wait_for_loop,
    window,
)


def start_display(env: dict[str, str], logdir: str) -> tuple[list[subprocess.Popen], int]:
    """joint_states and `furuta view --port 0`; the view's port from its log line."""
    joint_log = open(os.path.join(logdir, 'joint_states.log'), 'w')
    joint = subprocess.Popen([FURUTA, 'run', 'furuta_bench', 'joint_states'], env=env, stdout=joint_log,
                             stderr=subprocess.STDOUT, start_new_session=True)
    view = subprocess.Popen([FURUTA, 'view', '--port', '0'], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    for line in view.stdout:
        if match := re.search(r'ws://127\.0\.0\.1:(\d+)', line):
            threading.Thread(target=lambda: [None for _ in view.stdout], daemon=True).start()
            return [joint, view], int(match.group(1))
    raise RuntimeError('furuta view ended before it served')


def watch(port: int, stop: threading.Event, counts: dict[str, int]) -> None:
    """A Foxglove client: subscribe to every advertised channel, count what arrives until ``stop``."""
    import websockets

    async def client() -> None:
        async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1']) as ws:
            channels: dict[int, str] = {}
            while len(channels) < 3:
                message = json.loads(await ws.recv())
                if message['op'] == 'advertise':
                    channels.update({c['id']: c['topic'] for c in message['channels']})
            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': cid, 'channelId': cid} for cid in channels]}))
            while not stop.is_set():
                try:
                    data = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    continue
                if isinstance(data, bytes):
                    topic = channels[int.from_bytes(data[1:5], 'little')]
                    counts[topic] = counts.get(topic, 0) + 1
    asyncio.run(client())


def run(display: bool, seconds: float, rate: float, domain: int) -> dict:
    """One real-time run, with or without the display; its figures."""
    procs, logdir = start_graph('realtime', rate, domain, 'same_stamp', 0)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    extra, counts, stop, received = [], {}, threading.Event(), {}
    rclpy.init(domain_id=domain)
    node = rclpy.create_node('bench_display')
    try:
        if display:
            extra, port = start_display(env, logdir)
            client = threading.Thread(target=watch, args=(port, stop, counts), daemon=True)
            client.start()
        before = wait_for_loop(node)
        if display:
            time.sleep(3.0)  # past the display's imports and the client's subscription
            before = plant_status(node, 1.5)
        everyone = procs + extra
        cpu_before, wall_before = [cpu_seconds(p.pid) for p in everyone], time.monotonic()
        counts_before = dict(counts)
        after = plant_status(node, seconds)
        wall = time.monotonic() - wall_before
        received = {k: (v - counts_before.get(k, 0)) / wall for k, v in counts.items()}
        cpu = [(cpu_seconds(p.pid) - c) / wall for p, c in zip(everyone, cpu_before, strict=True)]
    finally:
        stop.set()
        node.destroy_node()
        rclpy.try_shutdown()
        stop_graph(procs + extra)
    names = list(NODES) + (['joint_states', 'view'] if display else [])
    return {**window(before, after), 'p99_ms': after.get('latency_p99_ms', float('nan')),
            'theta_end': after.get('theta', float('nan')), 'cpu': dict(zip(names, cpu, strict=True)),
            'received': received}


def main() -> int:
    """Alternate bare and displayed runs; print each, then the means side by side."""
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
    rate = float(sys.argv[3]) if len(sys.argv) > 3 else 1000.0
    tempfile.tempdir = tempfile.mkdtemp(prefix='bench_display_')
    results: dict[bool, list[dict]] = {False: [], True: []}
    domain = 71
    for i in range(runs):
        for display in (False, True):
            r = run(display, seconds, rate, domain)
            domain += 1
            results[display].append(r)
            cpu = ', '.join(f'{n} {100 * c:.1f} %' for n, c in r['cpu'].items())
            seen = ', '.join(f'{t} {hz:.0f}/s' for t, hz in sorted(r['received'].items()))
            print(f'run {i + 1} {"display" if display else "bare   "}: {r["window_rate_hz"]:.0f} Hz, missed '
                  f'{r["window_missed_percent"]:.2f} %, p99 {r["p99_ms"]:.2f} ms, θ at end '
                  f'{r["theta_end"]:.3f} rad; CPU {cpu}{"; client got " + seen if seen else ""}', flush=True)
    print(f'means over {runs} runs of {seconds:.0f} s at {rate:.0f} Hz (normal scheduling, '
          f'{os.cpu_count()} cores):')
    for display in (False, True):
        rs = results[display]
        loop_cpu = {n: 100 * sum(r['cpu'][n] for r in rs) / len(rs) for n in NODES}
        extra = {n: 100 * sum(r['cpu'][n] for r in rs) / len(rs) for n in ('joint_states', 'view')
                 if display}
        print(f'  {"display" if display else "bare   "}: missed '
              f'{sum(r["window_missed_percent"] for r in rs) / len(rs):.2f} %, p99 '
              f'{sum(r["p99_ms"] for r in rs) / len(rs):.2f} ms; loop CPU '
              + ', '.join(f'{n} {c:.1f} %' for n, c in loop_cpu.items())
              + (', display ' + ', '.join(f'{n} {c:.1f} %' for n, c in extra.items()) if extra else ''))
    return 0


if __name__ == '__main__':
    sys.exit(main())
