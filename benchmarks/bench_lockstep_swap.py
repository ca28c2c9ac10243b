"""Where the lockstep chain's time goes: each loop node in turn in place of its bare stand-in.

    . env.sh && python benchmarks/bench_lockstep_swap.py [SECONDS] [RUNS] [FRICTION_SYNC]   # ~3 min a run

The bare chain of benchmarks/bench_graph_floor.py (four processes with the loop nodes' topics and
QoS, each passing a prebuilt payload on) steps in lockstep as fast as it answers. Here one of its
four processes at a time is the real node (plant_sim in lockstep, observer, friction_estimator,
controller on /clock), started as bench_graph.py starts it; the other three stay bare. Printed
per run: steps per second of the bare chain, of each mix and of the four real nodes, and every
process's CPU per step [µs], so what each node adds over its stand-in, in rate and in CPU, is
measured side by side in one run (defaults: 20 s windows, 1 run, ``same_stamp``).
"""

from __future__ import annotations

import functools
import sys
import tempfile

import bench_graph
import bench_graph_floor

ROLE_NODE = dict(zip(bench_graph_floor.ROLES, bench_graph.NODES, strict=True))
#: a real node imports numba kernels and the cores before it spins: longer than the bare 5 s
STARTUP_S = 15.0


def start_real(role: str, rate: float, sync: str, logdir: str, env: dict):
    """The loop node standing for ``role`` in lockstep, started as bench_graph.start_graph starts it."""
    arguments = bench_graph.node_arguments('lockstep', rate, sync, 0)[ROLE_NODE[role]]
    return bench_graph.start(env, logdir, *arguments)


def line(label: str, r: dict) -> str:
    """Steps per second and each process's CPU per step."""
    steps = max(r['rate_hz'], 1e-9)
    cpu = ', '.join(f'{ROLE_NODE[n] if n in r["real"] else "bare " + n} {1e6 * c / steps:.0f} µs'
                    for n, c in r['cpu'].items())
    return f'{label:<28} {r["rate_hz"]:6.0f} steps/s; CPU per step: {cpu}'


def main() -> int:
    """Bare chain, each single swap, all four real: every run printed."""
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    sync = sys.argv[3] if len(sys.argv) > 3 else 'same_stamp'
    rate, domain = 1000.0, 70
    mixes = [()] + [(role,) for role in bench_graph_floor.ROLES] + [bench_graph_floor.ROLES]
    for k in range(runs):
        logdir = tempfile.mkdtemp(prefix='bench_lockstep_swap_')
        print(f'run {k + 1}, lockstep, friction_sync {sync}, {seconds:.0f} s each (logs {logdir})',
              flush=True)
        for mix in mixes:
            real = {role: functools.partial(start_real, role, rate, sync, logdir) for role in mix}
            if len(mix) == len(bench_graph_floor.ROLES):  # no bare process left to count the steps
                r = bench_graph.run('lockstep', seconds, rate, domain, sync, 0)
                r = {'rate_hz': r['window_rate_hz'], 'real': mix,
                     'cpu': dict(zip(bench_graph_floor.ROLES, r['cpu'].values(), strict=True))}
            else:
                r = {**bench_graph_floor.run(seconds, rate, sync, domain, lockstep=True, real=real,
                                             startup_s=STARTUP_S if mix else 5.0), 'real': mix}
            domain += 1
            label = 'bare chain' if not mix else 'all four real' if len(mix) == 4 else \
                f'real {ROLE_NODE[mix[0]]}'
            print('  ' + line(label, r), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
