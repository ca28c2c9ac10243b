"""SIGINT or SIGTERM to any node while the loop runs: exit status 0, one line in the log, no traceback."""

from __future__ import annotations

import os
import pathlib
import re
import signal
import time

import pytest

pytest.importorskip('rclpy')

from graph import Graph, read_lines_in_background, wait_for, wait_for_nodes  # noqa: E402

from furuta_bench.bags.bagread import read_bag  # noqa: E402

#: what a node may take from the signal to its exit [s]: under the 10 s a launcher gives it before
#: SIGKILL (sigterm_timeout + sigkill_timeout). The recorder writes what had arrived before the
#: stop for up to 3 s and the bench waits 1 s for its last marker; the rest is the close (a loaded
#: 2-core machine: up to 5.4 s for the recorder)
EXIT_LIMIT_S = 8.0


def _stop_and_time(proc, number: int) -> float:
    started = time.monotonic()
    os.kill(proc.pid, number)
    proc.wait(timeout=30)
    return time.monotonic() - started


def test_every_node_of_the_simulated_loop_stops_cleanly_on_either_signal(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """The real-time loop at 500 Hz with the bench recording, joint_states and a recorder.

    Each node is sent SIGTERM or SIGINT in turn while the others still run (the plant last, so
    every node before it stops with states still arriving): each ends with exit status 0 within
    EXIT_LIMIT_S, its log holds exactly one ``stopped by SIG...`` line and no traceback or FATAL.
    Both bags it leaves are closed and read without a problem.
    """
    T = 'sample_time:=0.002'
    with Graph(ros_env, tmp_path) as graph:
        nodes = {
            'plant_sim': graph.start('furuta_plant_sim', 'plant_sim', T),
            'observer': graph.start('furuta_controller', 'observer', T),
            'friction_estimator': graph.start('furuta_friction', 'friction_estimator', T,
                                              'model:=lugre_freidovich'),
            'controller': graph.start('furuta_controller', 'controller', T, 'friction_sync:=latest'),
            'bench': graph.start('furuta_bench', 'bench', 'cycles:=[step]', 'schemes:=[none]',
                                 'duration_s:=600.0', f'record_bag:={tmp_path / "bench_bag"}'),
            'joint_states': graph.start('furuta_bench', 'joint_states'),
        }
        recorder = graph.start_tool('furuta_bench', 'recorder', '-o', str(tmp_path / 'rec_bag'))
        recorder_lines = read_lines_in_background(recorder.stdout)
        assert wait_for(lambda: 'START step/none' in (tmp_path / 'bench.log').read_text(), 90), graph.logs()
        # every node past its imports (a signal before that meets Python's own handler)
        assert wait_for_nodes(ros_env, {*nodes, 'recorder', 'bench_recorder'}, 90), graph.logs()
        time.sleep(2.0)  # the loop runs, the bench is inside its window, both bags fill
        order = [('joint_states', signal.SIGTERM), ('recorder', signal.SIGINT),
                 ('bench', signal.SIGTERM), ('friction_estimator', signal.SIGINT),
                 ('controller', signal.SIGTERM), ('observer', signal.SIGINT),
                 ('plant_sim', signal.SIGTERM)]
        took = {}
        for name, number in order:
            proc = recorder if name == 'recorder' else nodes[name]
            assert proc.poll() is None, f'{name} ended before its signal: {graph.logs()}'
            took[name] = (_stop_and_time(proc, number), proc.returncode, number.name)
    print('signal -> exit [s]: ' + ', '.join(f'{n} {t:.2f} ({s})' for n, (t, _, s) in took.items()))
    logs = {name: (tmp_path / f'{name}.log').read_text() for name in nodes}
    logs['recorder'] = '\n'.join(recorder_lines)
    (tmp_path / 'recorder.log').write_text(logs['recorder'])
    for name, (seconds, code, signame) in took.items():
        assert code == 0, (name, code, logs[name][-3000:])
        assert seconds < EXIT_LIMIT_S, (name, seconds, logs[name][-1500:])
        assert 'Traceback' not in logs[name] and '[FATAL]' not in logs[name], (name, logs[name][-3000:])
        # the bench's log also holds its recorder child's lines: count the node's own
        stops = re.findall(rf'\[{name}\]: stopped by (SIG\w+)', logs[name])
        assert stops == [signame], (name, stops, logs[name][-2000:])
    for bag in ('bench_bag', 'rec_bag'):
        read = read_bag(tmp_path / bag)
        assert read.problems == [] and read.count() > 1000, (bag, read.problems, read.count())
