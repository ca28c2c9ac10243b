"""Benchmark: `furuta param get` and `set` answer times on a running node, daemon against none.

Side by side in one run, against one friction_estimator on a domain of its own: N calls of
`furuta param get /friction_estimator model` and N of `set ... model` (alternating between two
models, each answer checked), first with ``--no-daemon`` (the command's own DDS participant,
as before the daemon), then through the parameter daemon (furuta_bench.cli.param_daemon), on
domain 101 (outside the suite's 1-100). The time is the whole command as a user's shell sees
it, process start included. The daemon's first call, which starts it, is timed apart.

Run: ``. env.sh && python benchmarks/bench_param.py [N]`` (N = 20 by default; about 3 min).
"""

from __future__ import annotations

import os
import shutil
import signal
import statistics
import subprocess
import sys
import time

from furuta_bench.cli import param_daemon

MODELS = ('lugre_freidovich', 'coulomb')


def timed(env: dict[str, str], *args: str, expect: str) -> float:
    """Wall time of one `furuta param ARGS` [s]; its stdout must be ``expect``."""
    t0 = time.perf_counter()
    out = subprocess.run(['furuta', 'param', *args], env=env, capture_output=True, text=True,
                         timeout=120)
    elapsed = time.perf_counter() - t0
    if out.returncode != 0 or out.stdout != expect:
        raise SystemExit(f'furuta param {" ".join(args)}: exit {out.returncode}, '
                         f'{out.stdout!r} {out.stderr!r}')
    return elapsed


def series(env: dict[str, str], n: int, *extra: str) -> dict[str, list[float]]:
    """Sets (n, alternating models), each followed by a get of what was set."""
    times: dict[str, list[float]] = {'get': [], 'set': []}
    for k in range(n):
        model = MODELS[k % 2]
        times['set'].append(timed(env, 'set', '/friction_estimator', 'model', model, *extra,
                                  expect='Set parameter successful\n'))
        times['get'].append(timed(env, 'get', '/friction_estimator', 'model', *extra,
                                  expect=f'{model}\n'))
    return times


def row(label: str, values: list[float]) -> str:
    """Median, mean and max of one series [s]."""
    return (f'{label:<24}{statistics.median(values):>9.3f}{statistics.fmean(values):>9.3f}'
            f'{max(values):>9.3f}')


def main() -> int:
    """Start the node, run both series, print the table and the ratios."""
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    if shutil.which('furuta') is None:
        raise SystemExit('bench_param: `furuta` is not on PATH (. env.sh first)')
    env = dict(os.environ, ROS_DOMAIN_ID='101',
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', FURUTA_PARAM_DAEMON_IDLE_S='120')
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    node = subprocess.Popen(['furuta', 'run', 'furuta_friction', 'friction_estimator'], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    path = param_daemon.socket_path(env)
    try:
        timed(env, 'get', '/friction_estimator', 'model', '--no-daemon', '--timeout', '60',
              expect='none\n')  # the node is up
        direct = series(env, n, '--no-daemon')
        first = timed(env, 'get', '/friction_estimator', 'model', expect=f'{MODELS[(n - 1) % 2]}\n')
        daemon = series(env, n)
    finally:
        param_daemon.stop(path)
        os.killpg(node.pid, signal.SIGINT)
        node.wait(timeout=30)
    print(f'furuta param on one friction_estimator, {n} calls each, whole command [s]')
    print(f'{"":<24}{"median":>9}{"mean":>9}{"max":>9}')
    for verb in ('get', 'set'):
        print(row(f'{verb} --no-daemon', direct[verb]))
        print(row(f'{verb} through the daemon', daemon[verb]))
    print(f'first call, starting the daemon: {first:.3f} s')
    for verb in ('get', 'set'):
        ratio = statistics.median(direct[verb]) / statistics.median(daemon[verb])
        print(f'{verb}: the daemon answers {ratio:.1f}x sooner (median against median)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
