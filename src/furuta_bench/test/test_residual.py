"""Closing the loop with measured data: undeclared effects found, nothing found where there is none."""

from __future__ import annotations

import pathlib
import subprocess

import numpy as np
import pytest
import yaml
from measured_data import DATA

from furuta_bench.analysis import dataio, free_arm
from furuta_bench.analysis import residual as rs
from furuta_bench.analysis.identification import excitation_run
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario
from furuta_friction.params import FrictionParams
from furuta_plant_sim.arm import ArmEffects

FURUTA = pathlib.Path(__file__).resolve().parents[3] / '.venv' / 'bin' / 'furuta'

MODEL = FrictionParams()  # the identified friction the tool is handed (Table C.2)


def search(effects: ArmEffects, seed: int = 1, **kwargs) -> dict:
    """An excitation run of the simulated arm carrying ``effects``; the model is told none."""
    run = excitation_run(effects, seed=seed)
    run.meta['friction'] = MODEL
    fit, val = rs.split_blocks(rs.segment_of(run))
    return rs.find_effects([fit], [val], **kwargs)


# effect switched on in the plant -> the names the tool may rank first, and a physical check
CASES = {
    'position_spring': (ArmEffects(spring_nm_per_rad=5e-4, spring_zero_rad=0.5), {'position_spring'},
                        ('spring_nm_per_rad', 5e-4, 0.05)),
    'constant_offset': (ArmEffects(offset_nm=3e-3), {'constant_offset'}, ('offset_nm', 3e-3, 0.05)),
    'torque_ripple': (ArmEffects(ripple_nm=3e-3, ripple_per_rev=12, ripple_phase_rad=1.0),
                      {'torque_ripple'}, ('ripple_nm', 3e-3, 0.05)),
    'position_friction': (ArmEffects(friction_harmonic=0.3, friction_per_rev=2),
                          {'position_friction'}, ('friction_harmonic', 0.3, 0.15)),
    'motor_gain_error': (ArmEffects(gain_error=0.1), {'motor_gain_error'}, ('gain_error', 0.1, 0.05)),
    'friction_drift': (ArmEffects(drift_per_s=0.005), {'friction_drift'}, ('drift_per_s', 0.005, 0.15)),
    # a 20 ms lag and a 20 ms dead time differ only in phase at frequencies this excitation
    # hardly has: either is the right answer
    'input_lag': (ArmEffects(lag_s=0.02), {'input_lag', 'input_delay'}, None),
}


@pytest.mark.parametrize('case', sorted(CASES))
def test_an_undeclared_effect_is_ranked_first_and_halves_the_validation_error(case: str) -> None:
    """The tool ranks the plant's effect first and the held-out RMS error falls by >= 50 %."""
    effects, names, check = CASES[case]
    report = search(effects)
    first = report['added'][0]
    assert first['effect'] in names, [e['effect'] for e in report['added']]
    assert report['steps'][0]['candidates'][0]['effect'] in names
    assert report['error_reduction'] >= 0.5, report['error_reduction']
    if check is not None:
        key, true, rtol = check
        np.testing.assert_allclose(first['physical'][key], true, rtol=rtol)


def test_a_clean_run_gets_nothing_added() -> None:
    """No effect in the plant: nothing passes, and the report says so (no false positive)."""
    report = search(ArmEffects(), seed=4)
    assert report['added'] == []
    assert report['verdict'].startswith('nothing worth adding')
    assert report['steps'][-1]['chosen'] is None
    assert report['validation_rms_after'] == report['validation_rms_before']


def test_the_registry_is_extensible() -> None:
    """A registered effect is tested like the built-in ones, and can win."""
    mine = rs.Effect('my_cable', 'a spring under another name',
                     lambda s, p: (('k',), s.signals['pos'][:, None]),
                     applies=lambda k: k == 'arm',
                     physical=lambda c, p, m: {'k': float(c[0])})
    rs.register(mine)
    try:
        report = search(ArmEffects(spring_nm_per_rad=5e-4), only=['my_cable', 'constant_offset'])
        assert report['added'][0]['effect'] == 'my_cable'
        np.testing.assert_allclose(report['added'][0]['physical']['k'], 5e-4, rtol=0.05)
    finally:
        del rs.REGISTRY['my_cable']


def test_pendulum_joint_friction_is_found_in_the_pendulum_row() -> None:
    """Pendulum-joint friction is found in the pendulum row, and only when it is there.

    Lockstep runner, chirp cycle, pendulum joint viscous friction on: ranked first in the
    pendulum row; without it, nothing is added.
    """
    found = []
    for viscous in (0.0, 1e-3):
        tape = simulate(scenario=Scenario(duration=20.0).with_changes(**{
            'cycle.kind': 'chirp', 'effects.pendulum_viscous': viscous}))
        k = slice(None, None, 10)
        run = dataio.Run('lockstep', tape.t[k], {'phi': tape.measured_state[k, 0],
                                                 'theta': tape.measured_state[k, 2]},
                         {'kind': 'pendulum'})
        fit, val = rs.split_blocks(rs.segment_of(run))
        found.append(rs.find_effects([fit], [val]))
    assert found[0]['added'] == []
    assert found[1]['added'][0]['effect'] == 'pendulum_joint_friction'
    assert found[1]['error_reduction'] >= 0.5


# -- real data -------------------------------------------------------------------------------------

def cable_run() -> dataio.Run:
    """QUBE-3 arm released from +90° with the motor off (J_arm 1.38e-4 kg m², the repo's)."""
    return dataio.load_csv(DATA / 'qube3_cable_return' / 'cable_return_excerpt_raw.csv',
                           {'t': 'Time', 'phi': 'theta'}, meta={'kind': 'free', 'J_arm': 1.38e-4})


def test_cable_return_needs_a_spring_to_explain_where_the_arm_goes_and_stops() -> None:
    """The cable-return data needs a spring to explain where the arm goes and stops.

    A rigid body with friction, released at rest, does not move; with the spring the tool adds,
    the simulation fitted on the first 60 % of the motion predicts the rest: held-out φ error
    1.47 -> 0.053 rad, and the resting angle within 0.05 rad of the measured 0.101 rad.
    """
    result = free_arm.free_response(cable_run())
    assert result['steps'][0]['chosen'] == 'position_spring'
    before, after = result['before'], result['after']
    assert after['terms'][0] == 'position_spring'
    assert after['heldout_rms_rad'] < 0.1 * before['heldout_rms_rad']
    assert abs(before['final_angle_rad'] - 1.574) < 0.01  # it never moves
    assert abs(after['final_angle_rad'] - after['measured_final_angle_rad']) < 0.05
    k = after['parameters']['k']['value']
    assert 1.0e-3 < k < 1.5e-3  # Nm/rad; period 2π sqrt(J/k) ≈ 2.1 s, as the data swings


def test_cable_return_inverse_model_is_too_noisy_to_decide() -> None:
    """The cable-return data through the inverse model: too noisy to decide, and said so.

    The same data through the inverse model: a 3e-3 rad encoder at 500 Hz leaves the
    acceleration noise-dominated, and the tool says nothing is worth adding rather than guess.
    """
    fit, val = rs.split_blocks(rs.segment_of(cable_run(), smooth_s=0.04))
    assert rs.find_effects([fit], [val])['added'] == []


def qube_runs() -> list[dataio.Run]:
    """The three QUBE-Servo v1 episodes, voltage-driven arm."""
    return [dataio.load_csv(p, {'t': 't', 'phi': 'theta', 'theta': 'alpha', 'voltage': 'plant_input'},
                            meta={'kind': 'dc_motor', 'R_m': 8.4, 'k_t': 0.042, 'k_m': 0.042})
            for p in sorted((DATA / 'qube_koopman').glob('qube_*.csv.gz'))]


def test_qube_fit_on_two_episodes_validated_on_the_third() -> None:
    """QUBE: fit on two episodes, validate on the third.

    A lag of the voltage at the edge of the grid (0.2 s, about the motor's mechanical time
    constant J R/(k_t k_m)) halves the held-out error: flagged as a stand-in, since it does the
    work of an acceleration the encoder cannot resolve. Without the drive candidates, nothing.
    """
    segs = [rs.segment_of(r, skip_s=1.0, smooth_s=0.06) for r in qube_runs()]
    report = rs.find_effects(segs[:2], segs[2:])
    assert report['added'][0]['effect'] == 'input_lag' and report['added'][0]['at_grid_edge']
    assert report['error_reduction'] > 0.5
    assert 0.09 < report['validation_relative_before'] < 0.115  # measured 10.27 %
    friction_only = [n for n in rs.REGISTRY if n not in ('input_lag', 'input_delay')]
    assert rs.find_effects(segs[:2], segs[2:], only=friction_only)['added'] == []


def test_emps_validation_error_falls_below_the_benchmark() -> None:
    """EMPS: the validation error falls below the benchmark's 6.9 %.

    EMPS fitted on the estimation set, validated on the pulses set: the tool adds asymmetric
    viscous friction and a Stribeck-type term among others (the benchmark describes asymmetric
    friction), and the validation error falls from 8.9 % to 5.5 %, below the benchmark's 6.9 %.
    """
    def emps(name: str) -> dataio.Run:
        return dataio.load_mat(DATA / 'emps' / name, {'t': 't', 'q': 'qm', 'input': 'vir'},
                               meta={'kind': 'idim', 'force_gain': 35.15})
    report = rs.find_effects([rs.segment_of(emps('DATA_EMPS.mat'))],
                             [rs.segment_of(emps('DATA_EMPS_PULSES.mat'))])
    names = {e['effect'] for e in report['added']}
    assert {'asymmetric_viscous', 'stribeck'} <= names
    assert 0.08 < report['validation_relative_before'] < 0.10
    assert report['validation_relative_after'] < 0.069


def test_residual_cli_reports_and_writes_the_extended_model(tmp_path: pathlib.Path) -> None:
    """`furuta residual` on the cable data: both searches printed, plots and JSON written."""
    out = subprocess.run([str(FURUTA), 'residual', str(DATA / 'qube3_cable_return' /
                                                       'cable_return_excerpt_raw.csv'),
                          '--kind', 'free', '--columns', 't=Time', 'phi=theta', '--set',
                          'J_arm=1.38e-4', '--smooth', '0.04', '--report', str(tmp_path / 'r'),
                          '--model-out', str(tmp_path / 'm.yaml')],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert 'added position_spring' in out.stdout and 'nothing worth adding' in out.stdout
    assert (tmp_path / 'r' / 'residual.png').stat().st_size > 1000
    doc = yaml.safe_load((tmp_path / 'm.yaml').read_text())
    assert 'friction_estimator' in doc
    bad = subprocess.run([str(FURUTA), 'residual', str(tmp_path / 'nope.csv'), '--kind', 'free'],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and 'no such file' in bad.stderr


