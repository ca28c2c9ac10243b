"""The bench's cycles on the lockstep node graph, as processes, for one recorded bag.

plant_sim (``clock_mode: lockstep``, the plant's effects from a parameters file, quantised
angles), friction_estimator and controller (each with an optional ``--params-file``, e.g. the
extended model of ``furuta residual --model-out``), and the bench, which runs the cycles with one
scheme and records them (``record_bag``). Every node is started with ``furuta run`` in its own
process group and stopped (SIGINT, then SIGKILL) when the bench is done. No rclpy here: the
nodes are processes, the environment is the caller's (``. env.sh``: the workspace, the DDS
settings and ``ROS_DOMAIN_ID``).
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import signal
import subprocess
import sys
import time


class GraphRunError(RuntimeError):
    """The graph did not finish its cycles; names the run and where its logs are."""


def _start(args: list[str], log: pathlib.Path, env: dict[str, str]) -> subprocess.Popen:
    with open(log, 'w') as out:
        return subprocess.Popen([sys.executable, '-m', 'furuta_bench.cli', 'run', *args], env=env,
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(procs: list[subprocess.Popen]) -> None:
    for proc in procs:
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGINT)
    deadline = time.monotonic() + 10
    for proc in procs:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _ros_args(params: dict[str, str], params_file: str | pathlib.Path | None) -> list[str]:
    out = ['--ros-args']
    if params_file:
        out += ['--params-file', str(params_file)]
    for key, value in params.items():
        out += ['-p', f'{key}:={value}']
    return out


def bench_on_graph(bag: str | pathlib.Path, *, cycles: list[str], scheme: str, duration_s: float,
                   repeats: int = 1, settle_s: float = 2.0, plant_params_file: str | pathlib.Path = '',
                   quantization_rad: float = 0.0, loop_params_file: str | pathlib.Path | None = None,
                   log_dir: str | pathlib.Path | None = None, env: dict[str, str] | None = None,
                   node_params: dict[str, dict[str, str]] | None = None,
                   timeout_s: float | None = None) -> pathlib.Path:
    """Run ``cycles`` with ``scheme`` on the lockstep graph, record them into ``bag``; return it.

    ``loop_params_file`` goes to friction_estimator and controller (``--params-file``);
    ``node_params`` adds ``-p`` values per executable (``{'controller': {'swing_up': 'true'}}``).
    ``timeout_s`` defaults to 20 s of wall time per simulated second plus a minute.
    """
    bag = pathlib.Path(bag)
    logs = pathlib.Path(log_dir or bag.parent / f'{bag.name}-logs')
    logs.mkdir(parents=True, exist_ok=True)
    env = dict(env or os.environ)
    simulated = repeats * len(cycles) * (duration_s + settle_s)
    timeout_s = timeout_s or 20.0 * simulated + 60.0
    nodes = [
        (['furuta_plant_sim', 'plant_sim'], {'clock_mode': 'lockstep', 'quantization': repr(quantization_rad),
                                             **({'params_file': str(plant_params_file)}
                                                if plant_params_file else {})}, None),
        # the scheme from the start: the bench's switch to it is then no change mid-run
        (['furuta_friction', 'friction_estimator'], {'model': scheme}, loop_params_file),
        (['furuta_controller', 'controller'], {'use_sim_time': 'true', 'reference_sync': 'same_stamp'},
         loop_params_file),
    ]
    extra = node_params or {}
    procs = [_start([*exe, *_ros_args({**p, **extra.get(exe[1], {})}, f)], logs / f'{exe[1]}.log', env)
             for exe, p, f in nodes]
    try:
        bench = _start(['furuta_bench', 'bench', *_ros_args({
            'cycles': '[' + ','.join(cycles) + ']', 'schemes': f'[{scheme}]', 'repeats': str(int(repeats)),
            'duration_s': repr(float(duration_s)), 'settle_s': repr(float(settle_s)),
            'record_bag': str(bag), **extra.get('bench', {})}, None)], logs / 'bench.log', env)
        procs.append(bench)
        code, deadline = None, time.monotonic() + timeout_s
        while code is None and time.monotonic() < deadline:
            try:
                code = bench.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                dead = [exe[1] for (exe, _, _), proc in zip(nodes, procs, strict=False)
                        if proc.poll() is not None]
                if dead:  # a loop node that exits leaves the bench waiting for ever
                    raise GraphRunError(f'{bag}: {", ".join(dead)} exited; node logs in {logs}')  from None
        if code != 0:
            raise GraphRunError(f'{bag}: the bench ' + ('did not finish in '
                                f'{timeout_s:.0f} s' if code is None else f'exited with {code}')
                                + f'; node logs in {logs}')
    finally:
        _stop(procs)
    return bag
