"""Offline scoring (eq. 3.20-3.21) and the bench's cycle sequence, on real bags in tmp_path."""

from __future__ import annotations

import json
import math
import pathlib
import subprocess

import numpy as np
import pytest

from furuta_bench.analysis import score
from furuta_bench.bags import bagio
from furuta_bench.bags.bagwriter import SegmentedBagWriter
from furuta_bench.sequencer import END, START, BenchSequencer, Run, bench_plan
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario
from furuta_controller.metrics import repeat_statistics

FURUTA = pathlib.Path(__file__).resolve().parents[3] / '.venv' / 'bin' / 'furuta'
NOISY = {'sensor.noise_std': (2e-4, 2e-3, 2e-4, 2e-3)}


def sim_bag(tmp_path: pathlib.Path, name: str, model: str, cycle: str, seed: int,
            duration: float = 1.0) -> tuple[pathlib.Path, np.ndarray]:
    """A `furuta sim`-style bag of one run, and the runner's own Q."""
    s = Scenario(duration=duration, seed=seed).with_changes(**{
        'estimator.model': model, 'cycle.kind': cycle, 'cycle.duration': duration, **NOISY})
    tape = simulate(scenario=s)
    return bagio.write_tape(tape, tmp_path / name, repeat=seed), tape.error_matrix()


@pytest.mark.parametrize('cycle', ['zero', 'step', 'chirp'])
def test_q_from_the_bag_equals_the_runners_q(tmp_path: pathlib.Path, cycle: str) -> None:
    """Full-rate bag: the scorer's window and reference alignment reproduce Tape.error_matrix."""
    bag, q = sim_bag(tmp_path, 'b', 'lugre_freidovich', cycle, 0)
    problems: list[str] = []
    (w,) = score.score_bag(bag, problems=problems)
    assert problems == []
    assert (w.cycle, w.scheme, w.repeat, w.samples) == (cycle, 'lugre_freidovich', 0, 10000)
    np.testing.assert_allclose(w.Q, q, rtol=1e-12, atol=1e-300)


def test_repeats_give_eq_3_21_statistics_and_the_t_test_separates_schemes(
        tmp_path: pathlib.Path) -> None:
    """Mean and sample std over repeats per scheme; compensation vs none is significant."""
    windows = []
    for model in ('none', 'lugre_freidovich'):
        for seed in range(3):
            bag, _ = sim_bag(tmp_path, f'{model}-{seed}', model, 'step', seed, duration=2.0)
            windows += score.score_bag(bag)
    groups = {g.scheme: g for g in score.group_scores(windows)}
    for model, g in groups.items():
        qs = [w.Q for w in windows if w.scheme == model]
        mean, std = repeat_statistics(qs)
        np.testing.assert_allclose(g.Q_mean, mean)
        np.testing.assert_allclose(g.Q_std, std)
        assert g.n == 3 and g.Q_std[0, 0] > 0  # the noise seeds really differ
    (c,) = score.comparisons(list(groups.values()))
    assert c.ratio > 1.0 and c.p_value < 0.01  # none is worse than LuGre, and clearly so
    table = score.format_table(list(groups.values()), [c])
    assert 'lugre_freidovich' in table and 'vs none' in table


def test_the_bench_report_scores_as_furuta_score_and_writes_beside_the_bag(
        tmp_path: pathlib.Path) -> None:
    """bench_report: the same Q11 as score_bag, the table's lines, score.json and the plot beside."""
    bag, q = sim_bag(tmp_path, 'run', 'lugre_freidovich', 'step', 0)
    lines = score.bench_report([str(bag)])
    assert f'score {bag}:' in lines and any('lugre_freidovich' in line for line in lines)
    summary = json.loads((tmp_path / 'run.score.json').read_text())
    (window,) = summary['windows']
    np.testing.assert_allclose(window['Q11'], q[0, 0], rtol=1e-12)
    assert (tmp_path / 'run.q11.png').stat().st_size > 1000
    assert sorted(p.name for p in bag.iterdir()) == sorted(  # nothing added inside the bag
        p.name for p in bag.iterdir() if not p.name.endswith(('.json', '.png')))
    broken = tmp_path / 'not_a_bag'
    broken.mkdir()
    lines = score.bench_report([str(broken)])
    assert any(line.startswith(f'score {broken}: ') for line in lines)  # named, not raised
    assert json.loads((tmp_path / 'not_a_bag.score.json').read_text())['windows'] == []
    assert not (tmp_path / 'not_a_bag.q11.png').exists()


def test_window_pairing_reports_what_does_not_pair() -> None:
    """END without START, START without END, a repeated START: each one line, the rest paired."""
    def m(t: float, event: int, repeat: int = 0) -> dict:
        return {'stamp_ns': int(t * 1e9), 'event': event, 'cycle': 'step', 'scheme': 'none',
                'repeat': repeat}
    problems: list[str] = []
    windows = score.pair_windows([m(0.5, END), m(1, START), m(2, END), m(3, START, 1),
                                  m(4, START, 1), m(5, END, 1), m(6, START, 2)], problems, 'bag')
    assert [(w['start_ns'], w['end_ns'], w['repeat']) for w in windows] == [
        (10 ** 9, 2 * 10 ** 9, 0), (4 * 10 ** 9, 5 * 10 ** 9, 1)]
    assert len(problems) == 3
    assert 'END of step/none repeat 0 at 0.500 s without a START' in problems[0]
    assert 'earlier START is dropped' in problems[1]
    assert 'repeat 2 opened at 6.000 s has no END' in problems[2]


def test_score_cli_scores_what_it_can_and_names_the_rest(tmp_path: pathlib.Path) -> None:
    """Not a bag, a bag without states, an empty window: one line each; good bags still scored."""
    good, q = sim_bag(tmp_path, 'good', 'dahl', 'zero', 0, duration=0.5)
    (tmp_path / 'notabag').mkdir()
    (tmp_path / 'notabag' / 'readme.txt').write_text('hi')
    # a bag with markers but no states, and one whose window holds no states
    with SegmentedBagWriter(tmp_path / 'nostates') as w:
        w.add_topic('/furuta/cycle', 'furuta_interfaces/msg/CycleMarker')
        w.write('/furuta/cycle', 0, bagio.cycle_marker(START, 0, 'zero', 'none', 0, 1.0))
    tape = simulate(scenario=Scenario(duration=0.1))
    empty = bagio.write_tape(tape, tmp_path / 'emptywin')
    with SegmentedBagWriter(tmp_path / 'late') as w:
        w.add_topic('/furuta/cycle', 'furuta_interfaces/msg/CycleMarker')
        w.add_topic('/furuta/measured_state', 'furuta_interfaces/msg/FurutaState')
        w.write('/furuta/measured_state', 0, bagio.cdr.encode_furuta_states(
            np.array([0]), np.zeros((1, 4)))[0].tobytes())
        for event, t in ((START, 5 * 10 ** 9), (END, 6 * 10 ** 9)):
            w.write('/furuta/cycle', t, bagio.cycle_marker(event, t, 'zero', 'none', 0, 1.0))
    out = subprocess.run([str(FURUTA), 'score', str(good), str(tmp_path / 'notabag'),
                          str(tmp_path / 'nostates'), str(tmp_path / 'late'), str(tmp_path / 'gone'),
                          '--json', '--plot', str(tmp_path / 'q.png')],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 1, out.stderr
    lines = out.stderr.strip().splitlines()
    assert any('notabag: not a rosbag2 bag' in s for s in lines)
    assert any('nostates: no /furuta/measured_state messages' in s for s in lines)
    assert any('late: window zero/none repeat 0 (5.000-6.000 s): no states in it' in s for s in lines)
    assert any('late: no /furuta/reference messages: scoring against a zero reference' in s
               for s in lines)
    assert any('gone: no such bag directory' in s for s in lines)
    result = json.loads(out.stdout)
    (w,) = result['windows']
    np.testing.assert_allclose(w['Q'], q, rtol=1e-12)
    assert result['groups'][0]['Q11_std'] is None  # one repeat: std undefined, not 0
    assert (tmp_path / 'q.png').stat().st_size > 1000
    assert empty.exists()
    nothing = subprocess.run([str(FURUTA), 'score', str(tmp_path / 'notabag')], capture_output=True,
                             text=True, timeout=120)
    assert nothing.returncode == 2 and 'nothing could be scored' in nothing.stderr


def test_plan_is_repeat_major_and_refuses_bad_names() -> None:
    """All schemes' cycles once per repeat; unknown cycles, schemes, repeats are named."""
    plan = bench_plan(['zero', 'step'], ['none', 'dahl'], 2)
    assert plan[:4] == [Run('zero', 'none', 0), Run('step', 'none', 0), Run('zero', 'dahl', 0),
                        Run('step', 'dahl', 0)]
    assert len(plan) == 8 and plan[-1] == Run('step', 'dahl', 1)
    with pytest.raises(ValueError, match="cycles: 'ramp'"):
        bench_plan(['ramp'], ['none'], 1)
    with pytest.raises(ValueError, match="schemes: 'magic'"):
        bench_plan(['zero'], ['magic'], 1)
    with pytest.raises(ValueError, match='repeats = 0'):
        bench_plan(['zero'], ['none'], 0)


def drive(seq: BenchSequencer, answer: bool | dict[str, bool | None] = True, period_ns: int = 10 ** 6,
          limit: int = 100_000) -> list[tuple[int, str, Run | str]]:
    """Feed 1 kHz stamps; answer switches immediately (None: never); log markers and requests."""
    log = []
    for k in range(limit):
        t = k * period_ns
        a = seq.step(t)
        log += [(t, 'START' if e == START else 'END', r) for e, r in a.markers]
        if a.unanswered is not None:
            log.append((t, 'unanswered', a.unanswered[0]))
        if a.switch_to is not None:
            log.append((t, 'switch', a.switch_to))
            ok = answer if isinstance(answer, bool) else answer[a.switch_to]
            if ok is not None:
                seq.switch_result(ok, 'refused by test', t, a.switch_to)
        if a.done:
            return log
    raise AssertionError('sequence did not finish')


def test_sequencer_marks_windows_settles_and_switches_only_on_scheme_change() -> None:
    """Windows, settling and switching follow the plan.

    START after settle_s, END after duration_s at the first state at/after it; one switch per
    scheme change; the reference is the cycle's during a window and zero outside.
    """
    plan = bench_plan(['zero', 'step'], ['none', 'dahl'], 1)
    seq = BenchSequencer(plan, duration_s=0.5, settle_s=0.2)
    log = drive(seq)
    kinds = [k for _, k, _ in log]
    assert kinds == ['switch', 'START', 'END', 'START', 'END', 'switch', 'START', 'END', 'START', 'END']
    t = [t for t, _, _ in log]
    assert t[1] == 200 * 10 ** 6 and t[2] - t[1] == 500 * 10 ** 6 and t[3] - t[2] == 200 * 10 ** 6
    seq2 = BenchSequencer(bench_plan(['step'], ['none'], 1), duration_s=1.0, settle_s=0.0)
    assert seq2.step(0).switch_to == 'none'
    seq2.switch_result(True, '', 0)
    refs = [0.0] + [seq2.step(k * 10 ** 6).reference[0] for k in range(1, 1200)]
    # switch request at 0 (zero), START at 1 ms: φ_ref = 45° for the step's first half-period
    assert refs[0] == 0.0 and refs[1] == pytest.approx(math.pi / 4) and refs[1100] == 0.0


def test_sequencer_skips_the_runs_of_a_refused_scheme() -> None:
    """A refused switch skips that scheme's runs with the reason; the others still run."""
    plan = bench_plan(['zero'], ['none', 'lugre', 'dahl'], 1)
    seq = BenchSequencer(plan, duration_s=0.1, settle_s=0.0)
    log = drive(seq, answer={'none': True, 'lugre': False, 'dahl': True})
    started = [r.scheme for _, k, r in log if k == 'START']
    assert started == ['none', 'dahl']
    assert seq.skipped == [(Run('zero', 'lugre', 0), 'refused by test')]


def test_sequencer_skips_the_runs_of_an_unanswered_switch_and_asks_again_for_the_next() -> None:
    """No answer within switch_timeout_s (a friction node that died): skipped, the plan goes on.

    The model in force is unknown after it, so the next run asks for its scheme even though it
    was the last one answered; each unanswered request waits the timeout once.
    """
    plan = bench_plan(['zero'], ['none', 'lugre'], 2)  # none, lugre, none, lugre
    seq = BenchSequencer(plan, duration_s=0.1, settle_s=0.0, switch_timeout_s=0.05)
    log = drive(seq, answer={'none': True, 'lugre': None})
    events = [(k, r if isinstance(r, str) else r.scheme) for _, k, r in log]
    assert events == [('switch', 'none'), ('START', 'none'), ('END', 'none'), ('switch', 'lugre'),
                      ('unanswered', 'lugre'), ('switch', 'none'), ('START', 'none'), ('END', 'none'),
                      ('switch', 'lugre'), ('unanswered', 'lugre')]
    asked = [t for t, k, r in log if k == 'switch' and r == 'lugre']
    gave_up = [t for t, k, _ in log if k == 'unanswered']
    assert [b - a for a, b in zip(asked, gave_up, strict=True)] == [50 * 10 ** 6] * 2
    reason = 'no answer to the switch within switch_timeout_s = 0.05 s'
    assert seq.skipped == [(Run('zero', 'lugre', 0), reason), (Run('zero', 'lugre', 1), reason)]


def test_a_late_answer_to_an_unanswered_switch_is_not_taken_for_the_next_one() -> None:
    """The answer to the timed-out request comes while the next switch waits: ignored."""
    seq = BenchSequencer(bench_plan(['zero'], ['lugre', 'dahl'], 1), duration_s=0.1, settle_s=0.0,
                         switch_timeout_s=0.01)
    assert seq.step(0).switch_to == 'lugre'
    followed = seq.step(10 * 10 ** 6)  # the timeout: lugre skipped, dahl asked for at once
    assert followed.unanswered[0] == 'lugre' and followed.switch_to == 'dahl'
    seq.switch_result(True, '', 11 * 10 ** 6, 'lugre')  # late: dahl's request is still waiting
    assert seq.phase == 'switching' and seq.active_scheme is None
    seq.switch_result(True, '', 12 * 10 ** 6, 'dahl')
    assert seq.phase == 'settle' and seq.active_scheme == 'dahl'


def test_experiment_sequencer_gives_the_chapter_4_moments() -> None:
    """Settle at zero, then the experiment's moment; markers carry kind and level."""
    from furuta_bench.sequencer import ExperimentSequencer
    seq = ExperimentSequencer('ramp', [0.02], 1, duration_s=1.0, settle_s=0.1)
    moments, markers = [], []
    for k in range(1200):
        a = seq.step(k * 10 ** 6, 0.0, 0.0)
        moments.append(a.torque)
        markers += [(e, r.cycle, r.scheme) for e, r in a.markers]
    assert markers == [(START, 'ramp', '0.02'), (END, 'ramp', '0.02')]
    assert moments[50] == 0.0 and moments[100 + 250] == pytest.approx(0.02)
    assert moments[100 + 750] == pytest.approx(-0.02) and a.done
    p = ExperimentSequencer('p_oscillation', [5.0], 1, duration_s=1.0, settle_s=0.0, k_u=10.0)
    first = p.step(0, 0.3, 0.0)
    assert first.torque == pytest.approx(5.0 * 1.0 / 10.0)  # a 1 rad step from where it stands
    assert p.step(10 ** 6, 0.8, 0.0).torque == pytest.approx(5.0 * 0.5 / 10.0)
    with pytest.raises(ValueError, match="experiment = 'wobble'"):
        ExperimentSequencer('wobble', [1.0], 1, duration_s=1.0, settle_s=0.0)


def test_states_missing_inside_a_window_are_counted() -> None:
    """Every 1 ms, 80 lost after 683 ms and 2 after 790 ms: 82 missing; a held duplicate is none."""
    ms = 1_000_000
    t = np.array([0, 0] + [k * ms for k in range(1, 684)] + [k * ms for k in range(764, 791)]
                 + [k * ms for k in range(793, 900)])
    assert score.missing_states(t, float(ms)) == 80 + 2
    assert score.missing_states(np.arange(0, 100) * ms, float(ms)) == 0
    assert score.missing_states(np.array([5 * ms]), float(ms)) == 0


def test_a_state_resent_with_its_stamp_is_one_sample(tmp_path: pathlib.Path) -> None:
    """A lockstep plant_sim resends its state while unanswered: the window counts it once."""
    ms = 10 ** 6
    stamps = np.arange(1000, dtype=np.int64) * ms
    x = np.column_stack([np.sin(stamps * 1e-9), np.zeros(1000), 0.1 * np.cos(stamps * 1e-9),
                         np.zeros(1000)])
    resent_at = (10, 400, 400, 999)  # the 400 ms state three times in all
    q = {}
    for name, extra in (('once', ()), ('resent', resent_at)):
        order = np.sort(np.concatenate([np.arange(1000), np.array(extra, dtype=int)]))
        raw = bagio.cdr.encode_furuta_states(stamps[order], x[order])
        with SegmentedBagWriter(tmp_path / name) as w:
            w.add_topic('/furuta/cycle', 'furuta_interfaces/msg/CycleMarker')
            w.add_topic('/furuta/measured_state', 'furuta_interfaces/msg/FurutaState')
            w.write('/furuta/cycle', 0, bagio.cycle_marker(START, 0, 'zero', 'none', 0, 1.0))
            for stamp, msg in zip(stamps[order], raw, strict=True):
                w.write('/furuta/measured_state', int(stamp), msg.tobytes())
            w.write('/furuta/cycle', 1000 * ms, bagio.cycle_marker(END, 1000 * ms, 'zero', 'none', 0, 1.0))
        problems: list[str] = []
        (window,) = score.score_bag(tmp_path / name, problems=problems)
        assert window.samples == 1000, (name, problems)
        q[name] = window.Q
    np.testing.assert_allclose(q['resent'], q['once'], rtol=1e-12)
