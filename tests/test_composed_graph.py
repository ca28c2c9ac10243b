"""The four loop nodes composed in one process: same names, parameters and topics as apart."""

from __future__ import annotations

import pathlib
import subprocess

import pytest

pytest.importorskip('rclpy')

from graph import FURUTA, Graph  # noqa: E402

from furuta_bench.analysis.score import score_bag  # noqa: E402

LOOP_PARAMS = '''plant_sim:
  ros__parameters: {clock_mode: lockstep}
controller:
  ros__parameters: {use_sim_time: true}
friction_estimator:
  ros__parameters: {model: coulomb}
'''


def test_the_composed_graph_runs_the_bench_and_takes_parameters(ros_env: dict[str, str],
                                                                tmp_path: pathlib.Path) -> None:
    """Lockstep composed_graph + bench: a 3 s zero window is recorded and held; param set works.

    The estimator's section of the parameters file reached it (model coulomb), and a set on
    /friction_estimator is answered by the composed process.
    """
    params = tmp_path / 'loop.yaml'
    params.write_text(LOOP_PARAMS)
    bag = tmp_path / 'bag'
    with Graph(ros_env, tmp_path) as graph:
        log = open(tmp_path / 'composed_graph.log', 'w')
        graph.procs.append(subprocess.Popen(
            [str(FURUTA), 'run', 'furuta_bench', 'composed_graph', '--ros-args', '--params-file',
             str(params)], env=ros_env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True))
        got = graph.param('get', '/friction_estimator', 'model')
        assert got.returncode == 0 and got.stdout.strip() == 'coulomb', got.stdout + got.stderr
        bench = graph.start('furuta_bench', 'bench', 'cycles:=[zero]', 'schemes:=[coulomb]',
                            'repeats:=1', 'duration_s:=3.0', 'settle_s:=0.5', f'record_bag:={bag}')
        assert bench.wait(timeout=180) == 0, graph.logs()
        changed = graph.param('set', '/friction_estimator', 'model', 'lugre_freidovich')
        assert changed.returncode == 0, changed.stdout + changed.stderr
    (window,) = score_bag(bag)
    assert window.scheme == 'coulomb' and window.samples >= 2900, window
    assert window.Q11 < 1e-3, window  # held: the arm within a few cm rad of zero
