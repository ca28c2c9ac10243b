"""Bench, recorder and player as processes: cycles on the graph, SIGKILL of the recorder, round trip."""

from __future__ import annotations

import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from bags import anyreader_payloads  # noqa: E402
from conftest import WORKSPACE  # noqa: E402
from graph import FURUTA, Graph, wait_for  # noqa: E402

sys.path.insert(0, str(WORKSPACE / 'benchmarks'))
import loop_publisher  # noqa: E402
import soak  # noqa: E402

from furuta_bench.analysis import score  # noqa: E402
from furuta_bench.bags import (
    bagio,  # noqa: E402
    bagread,  # noqa: E402
)
from furuta_bench.sim.lockstep import simulate  # noqa: E402
from furuta_bench.sim.scenario import Scenario  # noqa: E402
from furuta_ros_support import cdr  # noqa: E402


def start_recorder(graph: Graph, out: pathlib.Path, *topics: str) -> subprocess.Popen:
    """`furuta bag record` in its own process group, logging to the graph's directory."""
    log = open(graph.logdir / f'recorder-{out.name}.log', 'w')
    proc = subprocess.Popen([str(FURUTA), 'bag', 'record', *topics, '-o', str(out)], env=graph.env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    graph.procs.append(proc)
    return proc


def test_bench_runs_cycles_on_the_lockstep_graph_switches_models_and_records(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """The bench on the lockstep graph: every window recorded, each with its scheme's estimates.

    bench + plant_sim (lockstep) + controller + friction_estimator: 2 schemes x 2 repeats of the
    step cycle; the bag it recorded scores like any other bag.
    """
    bag = tmp_path / 'bench_bag'
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_plant_sim', 'plant_sim', 'clock_mode:=lockstep')
        graph.start('furuta_friction', 'friction_estimator')
        graph.start('furuta_controller', 'controller', 'use_sim_time:=true')
        bench = graph.start('furuta_bench', 'bench', 'cycles:=[step]',
                            'schemes:=[none,lugre_freidovich]', 'repeats:=2', 'duration_s:=1.5',
                            'settle_s:=1.0', f'record_bag:={bag}')
        assert bench.wait(timeout=240) == 0, graph.logs()
    lines, complete = __import__('furuta_bench.cli.bag', fromlist=['describe']).describe(str(bag))
    assert complete, lines
    problems: list[str] = []
    windows = score.score_bag(bag, problems=problems)
    assert problems == [], problems
    assert [(w.scheme, w.repeat) for w in windows] == [
        ('none', 0), ('lugre_freidovich', 0), ('none', 1), ('lugre_freidovich', 1)]
    assert [w.samples for w in windows] == [1500] * 4  # 1.5 s at the 1 kHz graph rate, none missed
    b = bagread.read_bag(bag)
    t_e, torque, models = bagread.friction_estimates(b.topics['/furuta/friction_estimate'])
    for w in windows:
        inside = (t_e >= w.start_s * 1e9) & (t_e < w.end_s * 1e9)
        assert set(models[inside]) == {w.scheme}  # the switch landed before START
        if w.scheme == 'none':
            assert np.all(torque[inside] == 0.0)
        else:
            assert np.max(np.abs(torque[inside])) > 1e-3
    # the arm followed the 45° step (standing still would give Q11 = (π/4)² = 0.62) and the
    # pendulum stayed up
    assert all(w.Q11 < 0.5 * (np.pi / 4) ** 2 for w in windows), [w.Q11 for w in windows]
    _, x = bagread.furuta_states(b.topics['/furuta/measured_state'])
    assert np.max(np.abs(x[:, 2])) < 0.3


def test_a_switch_the_dead_friction_estimator_never_answers_skips_its_runs_and_the_plan_ends(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """The estimator is SIGKILLed in the first window: the next switch goes unanswered.

    The controller uses the newest estimate (``friction_sync: latest``), so the lockstep loop runs
    on; the bench gives up on the switch after ``switch_timeout_s`` of state time, says so, skips
    that scheme's run, and ends the plan with the bag of what did run closed and scored.
    """
    bag = tmp_path / 'bench_bag'
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_plant_sim', 'plant_sim', 'clock_mode:=lockstep')
        estimator = graph.start('furuta_friction', 'friction_estimator')
        graph.start('furuta_controller', 'controller', 'use_sim_time:=true', 'friction_sync:=latest')
        bench = graph.start('furuta_bench', 'bench', 'cycles:=[zero]', 'schemes:=[none,coulomb]',
                            'repeats:=1', 'duration_s:=2.0', 'settle_s:=0.5', 'switch_timeout_s:=1.0',
                            f'record_bag:={bag}')
        bench_log = tmp_path / 'bench.log'
        assert wait_for(lambda: 'START zero/none' in bench_log.read_text(), 120), graph.logs()
        os.killpg(estimator.pid, signal.SIGKILL)
        assert bench.wait(timeout=120) == 0, graph.logs()
        log = bench_log.read_text()
    assert ("model = 'coulomb': no answer to the switch within switch_timeout_s = 1 s; its runs are "
            'skipped') in log, log
    assert 'END zero/none' in log and 'START zero/coulomb' not in log, log
    windows = score.score_bag(bag, problems=(problems := []))
    assert problems == [] and [(w.scheme, w.samples) for w in windows] == [('none', 2000)], problems


MARKER_PUBLISHER = pathlib.Path(__file__).parent / 'helpers' / 'marker_publisher.py'


def test_a_recorder_started_after_the_markers_were_published_still_records_them(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """The bench's markers are transient local: a recorder that matches late gets them all.

    The writer sees a new reader before the reader has matched the writer, so the bench's first
    START can go out in that gap; published volatile it was lost (a CI run scored no window).
    Here both markers are out before the recorder exists: the bag must still hold the pair.
    """
    out = tmp_path / 'late'
    with Graph(ros_env, tmp_path) as graph:
        publisher = subprocess.Popen([sys.executable, str(MARKER_PUBLISHER)], env=ros_env,
                                     stdout=subprocess.PIPE, text=True, start_new_session=True)
        graph.procs.append(publisher)
        assert publisher.stdout.readline().strip() == 'published'
        rec = start_recorder(graph, out, '/furuta/cycle')
        def recorded() -> int:  # segments are committed while it runs
            if not (out / 'metadata.yaml').exists():
                return 0
            return len(anyreader_payloads(out).get('/furuta/cycle', []))
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and recorded() < 2:
            time.sleep(0.2)
        time.sleep(1.0)  # nothing more arrives: the history holds two
        os.killpg(rec.pid, signal.SIGINT)
        assert rec.wait(timeout=30) == 0
    markers = [cdr.decode_cycle_marker(raw) for _, raw in anyreader_payloads(out).get('/furuta/cycle', [])]
    assert [(m['event'], m['stamp_ns']) for m in markers] == [(0, 10**9), (1, 3 * 10**9)]


def wait_until_recorded(out: pathlib.Path, topic: str, count: int, timeout_s: float) -> None:
    """Until the recorder's bag at ``out`` holds ``count`` messages of ``topic``, or ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    wait_for(lambda: (out / 'metadata.yaml').exists(), timeout_s)
    wait_for(lambda: len(anyreader_payloads(out).get(topic, [])) >= count,
             max(0.0, deadline - time.monotonic()))


def test_recorder_killed_with_sigkill_leaves_all_but_the_last_second_readable(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """SIGKILL of the recorder mid-run: all but the last second stays readable.

    Record a played bag, SIGKILL the recorder mid-run: AnyReader reads the bag, its last message
    is at most 1 s before the kill (segments of 0.5 s), and `furuta bag info` calls it incomplete.
    """
    src = bagio.write_tape(simulate(scenario=Scenario(duration=8.0)), tmp_path / 'src', decimate=20)
    out = tmp_path / 'killed'
    with Graph(ros_env, tmp_path) as graph:
        rec = start_recorder(graph, out, '/furuta/measured_state', '/furuta/arm_torque')
        player = graph.start_tool('furuta_bench', 'player', str(src), '--wait', '20',
                                  '--topics', '/furuta/measured_state', '/furuta/arm_torque')
        time.sleep(1.0)  # the player waits for the recorder, then plays 8 s
        wait_until_recorded(out, '/furuta/measured_state', 1000, 30)  # well inside the played stretch
        time.sleep(0.35)  # away from the commit just seen: late in a segment, the worse case
        killed_at_ns = time.time_ns()
        os.killpg(rec.pid, signal.SIGKILL)
        rec.wait()
        player.wait(timeout=60)
    got = anyreader_payloads(out)
    last = max(t for t, _ in got['/furuta/measured_state'])
    lost_s = (killed_at_ns - last) * 1e-9
    print(f'SIGKILL: last readable message {lost_s:.3f} s before the kill')
    assert 0 <= lost_s <= 1.0, lost_s  # the limit; one 0.5 s segment + commit tick + queue
    assert len(got['/furuta/measured_state']) >= 1000
    info = subprocess.run([str(FURUTA), 'bag', 'info', str(out)], capture_output=True, text=True,
                          env=ros_env, timeout=60)
    assert info.returncode == 0 and 'INCOMPLETE' in info.stdout and 'did not close' in info.stdout


def test_recorder_stopped_with_sigint_while_messages_flow_closes_promptly_and_keeps_them(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """SIGINT while a player publishes at 500 Hz: the bag closes within 3 s, nothing before is lost.

    The drain after SIGINT ends once the readers' queues are empty; a drain that waited for the
    stream to go quiet ran its full 10 s against a live graph.
    """
    src = bagio.write_tape(simulate(scenario=Scenario(duration=20.0)), tmp_path / 'src', decimate=20)
    out = tmp_path / 'stopped'
    with Graph(ros_env, tmp_path) as graph:
        rec = start_recorder(graph, out, '/furuta/measured_state')
        player = graph.start_tool('furuta_bench', 'player', str(src), '--wait', '20',
                                  '--topics', '/furuta/measured_state')
        wait_until_recorded(out, '/furuta/measured_state', 1000, 60)
        os.killpg(rec.pid, signal.SIGINT)
        stopped = time.monotonic()
        code = rec.wait(timeout=30)
        took_s = time.monotonic() - stopped
        assert player.poll() is None  # still playing: the stream never went quiet
    print(f'SIGINT with messages flowing: closed in {took_s:.2f} s')
    assert code == 0 and took_s < 3.0, took_s
    got = bagread.read_bag(out)
    assert got.complete and not got.problems, got.problems
    t, _ = bagread.furuta_states(got.topics['/furuta/measured_state'])
    assert np.all(np.diff(np.asarray(t)) == 2_000_000)  # every state up to the stop, none skipped


STALL_S, STALLS = 2.0, 5  # under the writers' 3 s history (PUBLISHER_QOS): nothing may be lost
#: what DDS and the recorder hold per message of a backlog [MiB] (docs/benchmarks.md: 0.55-0.6 KiB)
BACKLOG_MIB_PER_MESSAGE = 0.55 / 1024


def test_a_stalled_recorder_loses_nothing_and_keeps_no_backlog_per_stall(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """SIGSTOP the recorder for 2 s, five times, while the loop's five topics come at 1 kHz.

    What a loaded machine does to the recorder in the soak (docs/benchmarks.md): it falls seconds
    behind, then catches up. The writers keep 3 s, so every message is in the bag. DDS queues the
    backlog in the recorder's readers and keeps memory for the next one: the recorder does not
    grow while it keeps up (a reading as long without a stall), and after the stalls it is larger
    by about a backlog (10 000 messages, about 5.4 MiB), the later stalls adding an allocator's
    swing of 0-5 MiB each, not a backlog each. A leak per stall would leave five backlogs; the
    bound is half that.
    """
    out = tmp_path / 'stalled'
    with Graph(ros_env, tmp_path) as graph:
        rec = start_recorder(graph, out, *(topic for topic, _ in loop_publisher.TOPICS))
        publisher = subprocess.Popen([sys.executable, loop_publisher.__file__], env=ros_env,
                                     start_new_session=True)
        graph.procs.append(publisher)
        wait_until_recorded(out, '/furuta/arm_torque', 2000, 60)
        time.sleep(3.0)  # past start-up: the baseline is the recorder keeping up
        rss = [soak.rss_kib(rec.pid) / 1024]
        time.sleep(STALL_S + 5.0)  # as long as a stall and its catch-up, without the stall
        rss.append(soak.rss_kib(rec.pid) / 1024)
        for _ in range(STALLS):
            os.kill(rec.pid, signal.SIGSTOP)
            time.sleep(STALL_S)
            os.kill(rec.pid, signal.SIGCONT)
            time.sleep(5.0)  # it takes well under a second to write the 2 s it missed
            rss.append(soak.rss_kib(rec.pid) / 1024)
        assert publisher.poll() is None  # it published through every stall
        os.killpg(rec.pid, signal.SIGINT)
        assert rec.wait(timeout=30) == 0
    print('recorder RSS [MiB] at the start, after as long without a stall, after each stall: '
          + ', '.join(f'{r:.1f}' for r in rss))
    got = bagread.read_bag(out)
    assert got.complete and not got.problems, got.problems
    for topic, stamps in loop_publisher.recorded_stamps(got).items():
        # from the first recorded period to the last, every one: the stalls cost no message
        assert len(stamps) > STALLS * STALL_S * 500 and np.all(np.diff(stamps) == 1_000_000), topic
    # a leak of each backlog would leave STALLS of them; one kept for reuse, plus the allocator's
    # swings (up to two backlogs' worth over three stalls here), stays below half of that
    backlog_mib = STALL_S * 1000 * len(loop_publisher.TOPICS) * BACKLOG_MIB_PER_MESSAGE
    assert rss[-1] - rss[1] < STALLS * backlog_mib / 2, (rss, backlog_mib)
    assert rss[1] - rss[0] < 2.0, rss  # nothing grows while the recorder keeps up


def test_a_friction_estimator_runs_again_on_a_played_bag(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """Replay feeds a node: a friction_estimator run again on a recorded run.

    The recorded measured states, played to a friction_estimator with another model, give one
    new estimate per state, from that model.
    """
    src = bagio.write_tape(simulate(scenario=Scenario(duration=1.0).with_changes(**{
        'cycle.kind': 'step'})), tmp_path / 'src', decimate=10)
    out = tmp_path / 'estimates'
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_friction', 'friction_estimator', 'model:=dahl')
        rec = start_recorder(graph, out, '/furuta/friction_estimate')
        time.sleep(3.0)  # the estimator up and its publisher discovered by the recorder
        player = graph.start_tool('furuta_bench', 'player', str(src), '--wait', '20',
                                  '--topics', '/furuta/measured_state')
        assert player.wait(timeout=120) == 0, player.stdout.read()
        time.sleep(1.5)
        os.killpg(rec.pid, signal.SIGINT)
        assert rec.wait(timeout=30) == 0
    b = bagread.read_bag(out)
    t_e, torque, models = bagread.friction_estimates(b.topics['/furuta/friction_estimate'])
    t_s, _ = bagread.furuta_states(bagread.read_bag(src).topics['/furuta/measured_state'])
    assert set(models) == {'dahl'}
    np.testing.assert_array_equal(t_e, t_s)  # one estimate per played state, with its stamp
    assert np.max(np.abs(torque)) > 1e-3


def test_record_play_record_round_trip_keeps_every_message(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """Record, play, record again: every message kept.

    A `furuta sim` bag played and recorded again: every message of every topic, byte for byte and
    in order; the recorded timing is kept within scheduling jitter, and its span within 0.1 s
    plus what the player reports it fell behind the bag's timing. The writer and the recorder's
    readers are reliable with their whole history kept, so a recorder that stalls holds the
    player back (nothing is lost) and the stall shows in the span: a loaded CI run recorded 3.01 s
    for the bag's 2.00 s.
    """
    src = bagio.write_tape(simulate(scenario=Scenario(duration=2.0).with_changes(**{
        'estimator.model': 'lugre_freidovich', 'cycle.kind': 'chirp'})), tmp_path / 'src', decimate=10)
    out = tmp_path / 'again'
    with Graph(ros_env, tmp_path) as graph:
        rec = start_recorder(graph, out)  # the whole contract
        player = graph.start_tool('furuta_bench', 'player', str(src), '--wait', '20')
        assert player.wait(timeout=120) == 0, player.stdout.read()
        report = player.stdout.read()
        behind = re.search(r'latest ([\d.]+) ms behind the recorded timing', report)
        assert behind, report
        time.sleep(1.0)
        os.killpg(rec.pid, signal.SIGINT)
        assert rec.wait(timeout=30) == 0
    before, after = anyreader_payloads(src), anyreader_payloads(out)
    played = {t: m for t, m in before.items() if t in bagio.CONTRACT}
    assert set(after) == set(played)
    for topic, msgs in played.items():
        assert [p for _, p in after[topic]] == [p for _, p in msgs], topic
    t_src = np.array([t for t, _ in played['/furuta/measured_state']]) * 1e-9
    t_out = np.array([t for t, _ in after['/furuta/measured_state']]) * 1e-9
    gaps = np.diff(t_out) - np.diff(t_src)
    stretch = (t_out[-1] - t_out[0]) - (t_src[-1] - t_src[0])
    assert abs(stretch) < 0.1 + float(behind.group(1)) * 1e-3, (stretch, report)
    assert np.median(np.abs(gaps)) < 1e-3


def test_identified_parameters_load_into_the_friction_estimator(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """`furuta identify --yaml` output is a parameters file the friction_estimator node takes.

    Ramps and constant moments on the simulated arm, identified; the node started with
    ``--params-file`` reports the identified F_c and F_v through its parameter service.
    """
    from furuta_bench.analysis.identification import (
        ArmSetup,
        chapter4_experiments,
        estimator_parameters,
        identify_runs,
        tape_run,
    )
    runs = [tape_run(m, t) for m, t in chapter4_experiments(ArmSetup(), repeats=1)
            if m['kind'] in ('ramp', 'constant')]
    result = identify_runs(runs)
    params = tmp_path / 'friction.yaml'
    params.write_text(estimator_parameters(result))
    with Graph(ros_env, tmp_path) as graph:
        graph.start_tool('furuta_friction', 'friction_estimator', '--ros-args', '--params-file',
                         str(params))
        deadline = time.monotonic() + 60
        got = None
        while time.monotonic() < deadline:
            got = graph.param('get', '/friction_estimator', 'F_c_pos')
            if got.returncode == 0:
                break
            time.sleep(0.5)
        assert got is not None and got.returncode == 0, got.stderr if got else 'no answer'
        model = graph.param('get', '/friction_estimator', 'model')
        fv = graph.param('get', '/friction_estimator', 'F_v_neg')
    assert float(got.stdout) == pytest.approx(result['parameters']['F_c_pos'], rel=1e-12)
    assert float(fv.stdout) == pytest.approx(result['parameters']['F_v_neg'], rel=1e-12)
    assert model.stdout.strip() == 'lugre_freidovich'


def test_identification_experiments_on_the_graph_with_the_pendulum_detached(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """Chapter 4 through the node graph, with the pendulum detached.

    plant_sim (lockstep, arm alone, 1e-4 rad encoder) driven by
    the bench's P-control and ramp experiments, recorded, and identified from the bags: k_u within
    1 % and F_s within 5 % of the simulated arm's (graph rate 1 kHz).
    """
    from furuta_bench.analysis.dataio import load_runs
    from furuta_bench.analysis.identification import identify_runs
    from furuta_friction.params import FrictionParams
    bags = {'p_oscillation': tmp_path / 'p', 'ramp': tmp_path / 'ramp'}
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_plant_sim', 'plant_sim', 'clock_mode:=lockstep', 'pendulum:=detached',
                    'quantization:=0.0001', 'initial_state:=[0.0,0.0,0.0,0.0]')
        for kind, levels, duration in (('p_oscillation', '[5.0]', '3.0'), ('ramp', '[0.026]', '12.0')):
            bench = graph.start('furuta_bench', 'bench', f'experiment:={kind}', f'levels:={levels}',
                                'repeats:=1', f'duration_s:={duration}', 'settle_s:=0.5',
                                f'record_bag:={bags[kind]}')
            assert bench.wait(timeout=240) == 0, graph.logs()
    runs = [r for b in bags.values() for r in load_runs(b)]
    assert [r.meta['kind'] for r in runs] == ['p_oscillation', 'ramp']
    assert runs[0].meta['K_p'] == 5.0
    est = identify_runs(runs, J_arm=0.0014, quantization=1e-4)['estimates']
    true = FrictionParams()
    np.testing.assert_allclose(est['k_u']['value'], 10.96, rtol=0.01)
    np.testing.assert_allclose([est['F_s_pos']['value'], est['F_s_neg']['value']],
                               [true.F_s_pos, true.F_s_neg], rtol=0.05)
