"""Benchmark: scoring a 20 s, 10 kHz bag, the scorer against a plain AnyReader loop (issue: bench).

Side by side in one run on the same bag (`furuta sim`, thesis step cycle, every sample written:
7 topics x 200 000 messages + markers, about 1.4 M messages):

1. ``furuta_bench.analysis.score.score_bag`` (column reader + fixed-layout CDR views), median of 3 runs;
2. what one writes with rosbags alone: AnyReader over /furuta/measured_state, /furuta/reference
   and /furuta/cycle, ``deserialize`` of every message, arrays, windows, then the same
   ``error_matrix``.

Both read the file from the page cache (a first untimed read warms it) and must agree on Q.

Run: ``. env.sh && python benchmarks/bench_score.py`` (about a minute).
"""

from __future__ import annotations

import pathlib
import statistics
import sys
import tempfile
import time

import numpy as np
from rosbags.highlevel import AnyReader

from furuta_bench.analysis import score
from furuta_bench.bags import bagio
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario
from furuta_controller.metrics import error_matrix


def plain_anyreader_q(path: pathlib.Path) -> np.ndarray:
    """Q of the (single) marked window, with rosbags' reader and deserialiser only."""
    topics = ('/furuta/measured_state', '/furuta/reference', '/furuta/cycle')
    rows: dict[str, list] = {t: [] for t in topics}
    with AnyReader([path], default_typestore=bagio.typestore()) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            t = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            if conn.topic == '/furuta/cycle':
                rows[conn.topic].append((t, m.event))
            else:
                rows[conn.topic].append((t, m.phi, m.phi_dot, m.theta, m.theta_dot))
    state = np.array(rows['/furuta/measured_state'])
    ref = np.array(rows['/furuta/reference'])
    start = next(t for t, e in rows['/furuta/cycle'] if e == 0)
    end = next(t for t, e in rows['/furuta/cycle'] if e == 1)
    inside = (state[:, 0] >= start) & (state[:, 0] < end)
    ref_idx = np.searchsorted(ref[:, 0], state[inside, 0], side='right') - 1
    return error_matrix(state[inside, 1:], ref[ref_idx, 1:])


def main() -> int:
    """Build the bag, time both, print the ratio."""
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Scenario(duration=20.0).with_changes(**{'cycle.kind': 'step',
                                                           'estimator.model': 'lugre_freidovich'})
        tape = simulate(scenario=scenario)
        bag = bagio.write_tape(tape, pathlib.Path(tmp) / 'run')
        size = sum(f.stat().st_size for f in bag.iterdir())
        n = sum(1 for _ in bag.glob('*.mcap'))
        score.score_bag(bag)  # warm the page cache and the compiled scanners
        times, windows = [], None
        for _ in range(3):
            t0 = time.perf_counter()
            windows = score.score_bag(bag)
            times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        q_plain = plain_anyreader_q(bag)
        plain = time.perf_counter() - t0
        (w,) = windows
        np.testing.assert_allclose(w.Q, q_plain, rtol=1e-12)
        np.testing.assert_allclose(w.Q, tape.error_matrix(), rtol=1e-12)
        count = len(tape.t) * 7 + 2
        ours = statistics.median(times)
        print(f'bag: 20 s at 10 kHz, {count} messages, {size / 1e6:.0f} MB in {n} MCAP file(s)')
        print(f'scorer (score_bag):            median {ours:.3f} s of 3 (min {min(times):.3f} s)')
        print(f'plain AnyReader + deserialise: {plain:.3f} s')
        print(f'ratio plain / scorer: {plain / ours:.1f}x   (goal: scorer <= 2 s and >= 10x)')
        print(f'Q11 both ways: {w.Q11:.6e} rad^2')
    return 0


if __name__ == '__main__':
    sys.exit(main())
