"""Closing the loop end to end on the fast runner: effect → bags → residual → loop parts → Q11."""

from __future__ import annotations

import json
import pathlib
import subprocess

import pytest
import yaml

from furuta_bench.analysis.closeloop import close_the_loop
from furuta_bench.analysis.compensation import CONTROLLER, ESTIMATOR, NOT_COMPENSATED

FURUTA = pathlib.Path(__file__).resolve().parents[3] / '.venv' / 'bin' / 'furuta'


def _departure(q: dict, label: str) -> float:
    """How far Q11 of ``label`` is from the clean plant's, |Q11/Q11_clean − 1| summed over the cycles.

    Absolute: a drive's gain or lag can lower Q11 of a cycle (a stiffer or slower loop than the
    one designed); compensating it brings the loop back to its design, whichever side it was on.
    """
    return sum(abs(c[label] / c['clean'] - 1) for c in q.values())


@pytest.mark.parametrize(('effects', 'family', 'part', 'key', 'truth'), [
    ({'ripple_amplitude': 3e-3, 'ripple_harmonic': 12.0, 'ripple_phase': 1.0}, 'torque_ripple',
     ESTIMATOR, 'ripple_nm', 3e-3),
    ({'quadratic_drag': 2e-3}, 'quadratic_drag', ESTIMATOR, 'drag_nm_s2', 2e-3),
    ({'motor_gain_error': 0.15}, 'motor_gain_error', CONTROLLER, 'drive_gain', 1.15),
    ({'actuator_delay': 200}, 'input_delay', CONTROLLER, 'drive_lag_s', 0.02),
    ({'drive_dead_band_nm': 3e-3}, 'drive_dead_band', CONTROLLER, 'drive_dead_band_nm', 3e-3),
])
def test_the_loop_part_takes_the_effect_and_q11_comes_back_to_the_clean_plants(
        effects: dict, family: str, part: str, key: str, truth: float, tmp_path: pathlib.Path) -> None:
    """The effect found is loaded where it belongs, and the loop comes back to the clean plant's Q11.

    Measured (20 s cycles, benchmarks/bench_closeloop.py): Q11 over the clean plant's, zero/step/
    chirp, before → after: ripple +15.6/+3.6/+3.4 % → +0.1/+0.2/−0.1 %; drag +4.9/+1.5/+8.8 % →
    +0.2/0.0/+0.2 %; gain +15 % −2.1/−0.2/+0.5 % → −0.6/0.0/0.0 %; dead time 20 ms +7.6/−3.0/−2.6 %
    → +1.8/+0.2/+0.2 %; dead band 3 mNm +28.9/−3.1/+9.2 % → 0.0/0.0/−0.3 %. Asserted on 10 s
    cycles: the family first, its size within 20 %, the departure from the clean plant
    (:func:`_departure`) at least 2 % before and halved after.
    """
    result = close_the_loop(effects=effects, out_dir=tmp_path, cycle_s=10.0)
    comp = result['extended_model']['compensation']
    assert comp and comp[0]['effect'] == family and comp[0]['part'] == part, comp
    assert comp[0]['parameters'][key] == pytest.approx(truth, rel=0.2)
    doc = yaml.safe_load(pathlib.Path(result['extended_yaml']).read_text())
    assert doc[part]['ros__parameters'][key] == comp[0]['parameters'][key]
    before, after = _departure(result['q11'], 'before'), _departure(result['q11'], 'after')
    assert before > 0.02, result['q11']  # the case is big enough to matter
    assert after < 0.5 * before, result['q11']


def test_closeloop_command_on_the_clean_plant_and_on_an_effect_nothing_can_take(
        tmp_path: pathlib.Path) -> None:
    """`furuta closeloop`: the clean plant changes nothing; pendulum friction is said uncompensated."""
    out = subprocess.run([str(FURUTA), 'closeloop', '--out', str(tmp_path / 'clean'), '--json',
                          '--cycle-s', '5'], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc['extended_model']['compensation'] == []
    for q in doc['q11'].values():
        assert q['after'] == pytest.approx(q['before'], rel=1e-9)  # the same loop, the same runs
    out = subprocess.run([str(FURUTA), 'closeloop', '--effect', 'pendulum_viscous=1e-3',
                          '--out', str(tmp_path / 'pend'), '--cycle-s', '5'], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert f'pendulum_joint_friction -> {NOT_COMPENSATED}: the pendulum joint has no actuator' \
        in out.stdout
    bad = subprocess.run([str(FURUTA), 'closeloop', '--effect', 'ripple_amplitud=0.003'],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and 'ripple_amplitud' in bad.stderr
    bad = subprocess.run([str(FURUTA), 'closeloop', '--fit-chirps', '0'], capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and 'fit_chirps = 0' in bad.stderr
