"""`furuta launch` on the project's launch files: the bench completes, Ctrl-C and killed nodes."""

from __future__ import annotations

import json
import os
import pathlib
import re
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

pytest.importorskip('rclpy')

from graph import (  # noqa: E402
    FURUTA,
    alive,
    launch,
    read_lines_in_background,
    started_pids,
    wait_for,
    wait_for_nodes,
)

from furuta_bench.analysis.score import score_bag  # noqa: E402
from furuta_bench.sim import runner_twin  # noqa: E402
from furuta_bench.sim.lockstep import simulate  # noqa: E402
from furuta_bench.sim.scenario import Scenario  # noqa: E402
from furuta_plant_sim.model import FurutaParams  # noqa: E402


def run_bench_launch(ros_env: dict[str, str], tmp_path: pathlib.Path, *arguments: str) -> list[str]:
    """``furuta launch furuta_bench bench.launch.yaml ARGUMENTS`` to its end (exit 0); its output lines."""
    proc = launch(ros_env, tmp_path / 'logs', 'furuta_bench', 'bench.launch.yaml', *arguments)
    lines = read_lines_in_background(proc.stdout)
    try:
        code = proc.wait(timeout=240)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert code == 0, '\n'.join(lines[-60:])
    return lines


@pytest.mark.parametrize('composed', [False, True])
def test_the_bench_launch_runs_a_cycle_on_the_lockstep_graph_and_ends(
        ros_env: dict[str, str], tmp_path: pathlib.Path, composed: bool) -> None:
    """bench.launch.yaml (including sim_graph.launch.yaml): one chirp window, recorded, then the end.

    The same with ``composed:=true``: the four loop nodes in one composed_graph process.

    Its Q11 is the lockstep runner's on the same scenario (the first window starts from the
    plant's initial state, as the runner's). The compensated chirp tracks to about 1e-4 rad², so
    a reference the controller takes a period late shows: with the bench's lag it put the graph
    1-9 % off the runner, until the controller waited for the reference of each state
    (reference_sync: same_stamp, set by the launch file in lockstep). Both then step the same
    kernels on the same inputs (torques equal to 1e-12 Nm), so 0.5 % is a bound with room.
    """
    bag = tmp_path / 'bag'
    lines = run_bench_launch(ros_env, tmp_path, 'lockstep:=true', 'model:=lugre_freidovich',
                             'cycles:=[chirp]', 'schemes:=[lugre_freidovich]', 'duration_s:=3.0',
                             'settle_s:=0.5', f'record_bag:={bag}', f'composed:={str(composed).lower()}')
    pids = started_pids(lines)
    assert sorted(pids) == (['bench', 'composed_graph'] if composed else
                            ['bench', 'controller', 'friction_estimator', 'observer', 'plant_sim'])
    assert any('bench (pid' in line and 'ended: exit code 0' in line for line in lines)
    assert not [p for ps in pids.values() for p in ps if alive(p)]  # none left behind
    problems: list[str] = []
    windows = score_bag(bag, problems=problems)
    assert len(windows) == 1, (problems, lines[-40:])
    (window,) = windows
    assert window.cycle == 'chirp' and window.scheme == 'lugre_freidovich'
    (twin,) = runner_twin.twin_scores(windows, tmp_path / 'twin', settle_s=0.5)
    print(f'chirp/lugre_freidovich from {window.start_s:.3f} s: graph Q11 {window.Q11:.6e}, '
          f'runner {twin.Q11:.6e} ({window.Q11 / twin.Q11 - 1:+.3%})')
    np.testing.assert_allclose(window.Q11, twin.Q11, rtol=5e-3)
    assert window.Q11 < 0.05  # it followed the chirp: standing still leaves (π/4)²/2 = 0.31 rad²
    # the bench scored its own bag with the same code, beside it, and logged the table
    (own,) = json.loads(bag.with_name('bag.score.json').read_text())['windows']
    assert own['Q11'] == window.Q11 and bag.with_name('bag.q11.png').is_file()
    assert any(line.startswith('[bench] ') and 'lugre_freidovich' in line and 'e-' in line
               for line in lines), lines[-30:]
    assert any(line.startswith('[bench] ') for line in lines)  # output prefixed by name


def test_the_lockstep_bench_on_a_plant_file_is_the_runner_on_that_plant(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """params_file:=F: plant_sim simulates F's plant, the controller designs its LQ for it.

    The runner designs its LQ for the plant it simulates; so the graph's chirp window scores as
    the runner's on F's plant (0.5 %, as on Table C.2) only if the controller read F too: with
    the controller's params_file left out of the launch, the graph was 22 % off. The Table C.2
    runner is 14 % away from F's, so a graph that ignored F altogether fails too (asserted).
    """
    plant = {'J': 1.5 * FurutaParams().J, 'm2': 1.3 * FurutaParams().m2}
    plant_file = tmp_path / 'plant.yaml'
    plant_file.write_text(yaml.safe_dump({'plant': plant}))
    bag = tmp_path / 'bag'
    run_bench_launch(ros_env, tmp_path, 'lockstep:=true', 'model:=lugre_freidovich', 'cycles:=[chirp]',
                     'schemes:=[lugre_freidovich]', 'duration_s:=3.0', 'settle_s:=0.5',
                     f'record_bag:={bag}', f'params_file:={plant_file}')
    (window,) = score_bag(bag)
    base = Scenario(plant=FurutaParams(**plant))
    (twin,) = runner_twin.twin_scores([window], tmp_path / 'twin', settle_s=0.5, base=base)
    (table_c2_lq,) = runner_twin.twin_scores([window], tmp_path / 'twin_c2', settle_s=0.5)
    print(f'chirp on the plant file: graph Q11 {window.Q11:.6e}, runner {twin.Q11:.6e} '
          f'({window.Q11 / twin.Q11 - 1:+.3%}); Table C.2 runner {table_c2_lq.Q11:.6e}')
    np.testing.assert_allclose(window.Q11, twin.Q11, rtol=5e-3)
    assert abs(table_c2_lq.Q11 / twin.Q11 - 1) > 0.03


@pytest.mark.parametrize('on_time', [False, pytest.param(True, marks=pytest.mark.realtime)],
                         ids=['any_machine', 'machine_keeping_time'])
def test_the_composed_bench_launch_in_real_time_holds_and_scores_its_windows(
        ros_env: dict[str, str], tmp_path: pathlib.Path, on_time: bool) -> None:
    """bench.launch.yaml composed:=true in real time at 1 kHz: zero and step windows, recorded, scored.

    At ``realtime_priority:=50``, the remedy the docs give for a real-time run on a busy machine.
    Real time loses periods: the bag holds each window's states, and those the recording lacks
    (a tick that came late, a state the recorder lost) are counted by the scorer and said; the
    zero window held near upright, the step followed. Measured beside two nice-19 busy loops:
    step Q11 2-13 % above the lockstep runner's at priority 50 in eight runs (+1 % on an idle
    machine), +65 % at normal scheduling. The priority did not keep the loop's time every
    time on this shared machine: in three more loaded runs plant_sim missed 10-12 % of its
    periods, and the step window held 852-1411 of its 3000 states and scored −2 % to +89 %.
    So on any machine (the suite's case) the step followed within a factor 3 (a loop that does
    not follow it scores 0.62 rad², 6× the runner's 0.105); where the machine keeps the loop's
    time (``-m realtime``) within 25 %, and at least a third of the states recorded.
    """
    bag = tmp_path / 'bag'
    lines = run_bench_launch(ros_env, tmp_path, 'composed:=true', 'model:=lugre_freidovich',
                             'cycles:=[zero,step]', 'schemes:=[lugre_freidovich]', 'duration_s:=3.0',
                             'settle_s:=1.0', f'record_bag:={bag}', 'realtime_priority:=50')
    assert sorted(started_pids(lines)) == ['bench', 'composed_graph']
    problems: list[str] = []
    windows = {w.cycle: w for w in score_bag(bag, problems=problems)}
    assert sorted(windows) == ['step', 'zero'], (problems, lines[-40:])
    for w in windows.values():  # 3 s at 1 kHz of the node clock
        said = [p for p in problems if f'window {w.cycle}/' in p and 'states missing' in p]
        lost = sum(int(re.search(r'(\d+) states missing', p).group(1)) for p in said)
        assert 2500 <= w.samples + lost <= 3100 and w.samples >= (1000 if on_time else 1), (w, problems)
    # the lockstep runner's step window after 1 s of settling (real-time stamps are the wall clock's,
    # so the runner's twin of a window cannot be found by its stamps)
    runner = simulate(scenario=Scenario(duration=4.0).with_changes(**{
        'estimator.model': 'lugre_freidovich', 'cycle.kind': 'step', 'cycle.start': 1.0,
        'cycle.duration': 3.0})).error_matrix()[0, 0]
    print(f"composed real time: zero Q11 {windows['zero'].Q11:.3e}, step Q11 {windows['step'].Q11:.4f} "
          f"(runner {runner:.4f}), {windows['zero'].samples} / {windows['step'].samples} states; "
          f'{problems}')
    assert windows['zero'].Q11 < 1e-3  # held: standing still at the top
    # followed as the lockstep runner follows it: real time differs by the periods it missed
    if on_time:
        np.testing.assert_allclose(windows['step'].Q11, runner, rtol=0.25)
    else:
        assert runner / 3 < windows['step'].Q11 < 3 * runner, (windows['step'], runner)


def test_ctrl_c_stops_every_node(ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """SIGINT to the launcher (a terminal's Ctrl-C): every node it started is gone, exit 0."""
    proc = launch(ros_env, tmp_path / 'logs', 'furuta_bench', 'sim_graph.launch.yaml',
                  'lockstep:=true')
    lines = read_lines_in_background(proc.stdout)
    try:
        assert wait_for(lambda: len(started_pids(lines)) == 4, 60), lines
        assert wait_for_nodes(ros_env, set(started_pids(lines)), 90), lines  # past their imports
        time.sleep(2.0)  # the loop running
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole foreground group
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    pids = [p for ps in started_pids(lines).values() for p in ps]
    assert len(pids) == 4 and not [p for p in pids if alive(p)], lines
    assert code == 0, lines[-30:]
    assert any('shutting down: SIGINT' in line for line in lines)
    for name in started_pids(lines):  # a clean stop of each: exit 0, one line, no traceback
        assert any(re.fullmatch(rf'\[launch\] {name} \(pid \d+\) ended: exit code 0', line)
                   for line in lines), (name, lines[-40:])
        assert sum(f'[{name}]: stopped by SIGINT' in line for line in lines) == 1, (name, lines[-40:])
    assert not [line for line in lines if 'Traceback' in line or '[FATAL]' in line], lines[-60:]


def test_a_killed_node_is_reported_respawned_where_asked_and_ends_the_launch_where_not(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """SIGKILL: reported by name; the respawn node comes back, the other ends the launch with 1."""
    spec = tmp_path / 'two.launch.yaml'
    spec.write_text('launch:\n'
                    '- node: {pkg: furuta_controller, exec: observer, name: observer, '
                    'respawn: "true", respawn_delay: 0.5}\n'
                    '- node: {pkg: furuta_friction, exec: friction_estimator, '
                    'name: friction_estimator, on_exit: shutdown}\n')
    proc = launch(ros_env, tmp_path / 'logs', str(spec))
    lines = read_lines_in_background(proc.stdout)
    try:
        assert wait_for(lambda: len(started_pids(lines)) == 2, 60), lines
        (observer,) = started_pids(lines)['observer']
        os.kill(observer, signal.SIGKILL)
        assert wait_for(lambda: len(started_pids(lines).get('observer', [])) == 2, 30), lines
        assert f'[launch] observer (pid {observer}) ended: killed by SIGKILL' in lines
        (estimator,) = started_pids(lines)['friction_estimator']
        os.kill(estimator, signal.SIGKILL)
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert f'[launch] friction_estimator (pid {estimator}) ended: killed by SIGKILL' in lines
    assert code == 1  # a node that was not respawned died: the launch failed
    assert not [p for ps in started_pids(lines).values() for p in ps if alive(p)], lines


@pytest.mark.parametrize('args, message', [
    (['furuta_bench', 'nope.launch.yaml'], "no launch file 'nope.launch.yaml' in package "
                                           "'furuta_bench'; found: bench.launch.yaml"),
    (['no_such_pkg', 'x.launch.yaml'], "package 'no_such_pkg' not found"),
    (['furuta_bench', 'sim_graph.launch.yaml', 'modle:=dahl'], 'no argument modle'),
    (['furuta_bench', 'hw_graph.launch.yaml', 'port'], "launch argument 'port': expected name:=value"),
])
def test_refusals_are_one_line(ros_env: dict[str, str], tmp_path: pathlib.Path, args: list[str],
                               message: str) -> None:
    """A missing file, an unknown package, an undeclared or malformed argument: exit 2, one line."""
    done = subprocess.run([str(FURUTA), 'launch', *args], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
