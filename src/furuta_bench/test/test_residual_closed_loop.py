"""The residual search on the pendulum's own closed-loop runs, measured by digital-rig sensors.

Runs of furuta_bench.sim.closedloop_runs: Table C.2 plant balanced by LQ at 10 kHz, 2π/4096 encoders,
device velocities (first difference, 50 Hz), the torque reported as commanded, a 4 mNm PRBS
dither, recorded at 1 kHz; fit on a 60 s chirp, validated on a separate 20 s step run. The tool
is told nothing of the effect in the plant.

The oracle of each case is the same metric (held-out RMS of the effect's row) for the model
given the effect's true form (its true harmonic, time constant, centre and width; coefficients
fitted): on quantised data the noise floor limits what any model removes, so the tool must
reach half of what the truth itself reaches, and the case is valid only where the truth
lowers the error by at least 15 % (the +15 % gain's truth: 19 %, its coefficient fitted on
the command's predictable part).
"""

from __future__ import annotations

import json
import pathlib
import subprocess

import numpy as np
import pytest

from furuta_bench.analysis import weakform as wf
from furuta_bench.analysis.dataio import load_bag
from furuta_bench.analysis.residual import Added
from furuta_bench.sim.closedloop_runs import (
    closed_loop_scenario,
    fit_and_validation,
    simulated_pair,
    tape_run,
)
from furuta_bench.sim.lockstep import simulate
from furuta_plant_sim.model import FurutaParams

FURUTA = pathlib.Path(__file__).resolve().parents[3] / '.venv' / 'bin' / 'furuta'
PLANT = FurutaParams()

# case -> (plant effects, names that count as the family, row, oracle's Added, checks)
# a check is (physical key, true value, relative tolerance) or (key, true, 'abs', tolerance)
CASES = {
    'torque_ripple': ({'ripple_amplitude': 3e-3, 'ripple_harmonic': 12.0, 'ripple_phase': 1.0},
                      {'torque_ripple'}, 'arm', Added('torque_ripple', 12.0),
                      [('ripple_nm', 3e-3, 0.2), ('ripple_per_rev', 12.0, 'abs', 0.0),
                       ('ripple_phase_rad', 1.0, 'abs', 0.3)]),
    'position_friction': ({'position_friction_amplitude': 0.3, 'position_friction_harmonic': 2.0,
                           'position_friction_phase': 0.5},
                          {'position_friction'}, 'arm', Added('position_friction', 2.0),
                          [('friction_harmonic', 0.3, 0.2), ('friction_per_rev', 2.0, 'abs', 0.0)]),
    'friction_bump': ({'friction_bump_amplitude': 0.8, 'friction_bump_center': 0.3,
                       'friction_bump_width': 0.4},
                      {'friction_bump'}, 'arm', Added('friction_bump', (0.3, 0.4)),
                      [('bump_amplitude', 0.8, 0.2), ('bump_centre_rad', 0.3, 'abs', 0.4 / 5),
                       ('bump_width_rad', 0.4, 0.2)]),
    # a lag and a dead time of the drive: either answer counts for either
    'input_lag': ({'actuator_lag': 0.01}, {'input_lag', 'input_delay'}, 'arm',
                  Added('input_lag', 0.01), [('lag_s|delay_s', 0.01, 0.2)]),
    'input_delay': ({'actuator_delay': 200}, {'input_lag', 'input_delay'}, 'arm',
                    Added('input_delay', 20.0), [('lag_s|delay_s', 0.02, 0.2)]),
    'motor_gain_error': ({'motor_gain_error': 0.15}, {'motor_gain_error'}, 'arm',
                         Added('motor_gain_error', None), [('gain_error', 0.15, 0.2)]),
    'quadratic_drag': ({'quadratic_drag': 2e-3}, {'quadratic_drag'}, 'arm',
                       Added('quadratic_drag', None), [('drag_nm_s2_per_rad2', 2e-3, 0.2)]),
    'friction_drift': ({'friction_drift_rate': 0.02}, {'friction_drift'}, 'arm',
                       Added('friction_drift', None), [('drift_per_s', 0.02, 0.2)]),
    # a voltage-driven motor's back-EMF, k_t k_m / R_m = 0.042² / 0.84 = 2.1e-3 Nm s/rad
    'back_emf': ({'motor_resistance_ohm': 0.84, 'motor_torque_constant': 0.042,
                  'motor_emf_constant': 0.042}, {'viscous_friction'}, 'arm',
                 Added('viscous_friction', None), [('viscous_nm_s_per_rad', 2.1e-3, 0.2)]),
    'pendulum_viscous': ({'pendulum_viscous': 1e-3}, {'pendulum_joint_friction'}, 'pendulum',
                         Added('pendulum_joint_friction', None), [('viscous_nm_s_per_rad', 1e-3, 0.2)]),
    'pendulum_coulomb': ({'pendulum_coulomb': 5e-4, 'pendulum_coulomb_width': 0.01},
                         {'pendulum_joint_friction'}, 'pendulum',
                         Added('pendulum_joint_friction', None), [('coulomb_nm', 5e-4, 0.2)]),
}


def physical_value(effect: dict, key: str) -> float:
    """A physical parameter; 'a|b' takes whichever the effect reports."""
    for k in key.split('|'):
        if k in effect['physical']:
            return float(effect['physical'][k])
    raise KeyError(key)


@pytest.fixture(scope='module')
def clean_pair():
    """The pair with no effect in the plant."""
    return simulated_pair()


def test_the_clean_run_gets_nothing_added(clean_pair) -> None:
    """No effect in the plant: nothing added in either row, and the verdict says so."""
    report = wf.find_furuta([clean_pair[0]], [clean_pair[1]], plant=PLANT)
    assert report['added'] == [], [e['effect'] for e in report['added']]
    assert report['verdict'].startswith('nothing worth adding')


@pytest.mark.parametrize('case', sorted(CASES))
def test_an_undeclared_effect_is_found_sized_and_lowers_the_error(case: str) -> None:
    """Ranked first, sizes within tolerance, at least half the oracle's error reduction.

    A continuous grid value (a lag, a bump's centre and width) comes with its standard error,
    under a tenth of the value and, where the family is the truth's, holding it within 4 σ.
    """
    effects, names, row, truth, checks = CASES[case]
    fit, val = simulated_pair(effects)
    rows, _ = wf.furuta_rows([fit], [val], plant=PLANT)
    kind = f'furuta_{row}'
    before = wf.heldout_rms(*rows[kind], [])
    oracle = 1 - wf.heldout_rms(*rows[kind], [truth]) / before
    assert oracle >= 0.15, f'the case is too small to test: the true form lowers the error {oracle:.1%}'
    report = wf.find_furuta([fit], [val], plant=PLANT)
    assert report['added'], report['verdict']
    first = report['added'][0]
    assert first['effect'] in names and first['row'] == row, report['verdict']
    rep = report['rows'][row]
    assert rep['error_reduction'] >= 0.5 * oracle, (rep['error_reduction'], oracle)
    for check in checks:
        value = physical_value(first, check[0])
        if check[2] == 'abs':
            assert abs(value - check[1]) <= check[3] + 1e-12, (check, value)
        else:
            assert value == pytest.approx(check[1], rel=check[2]), (check, value)
    other = 'pendulum' if row == 'arm' else 'arm'
    assert report['rows'][other]['added'] == [], report['verdict']
    if first['param_std'] is not None:  # a continuous grid value: its standard error is given
        values, stds = np.atleast_1d(first['param']), np.asarray(first['param_std'])
        assert np.all(np.isfinite(stds)) and np.all(stds > 0) and np.all(stds < 0.1 * np.abs(values))
        if first['effect'] == truth.name:  # the truth within four standard errors
            assert np.all(np.abs(values - np.atleast_1d(truth.param)) <= 4 * stds), (values, stds)


def test_the_bag_of_a_run_reads_as_the_in_memory_run(tmp_path: pathlib.Path) -> None:
    """tape_run (used above to skip bag writing) gives what load_bag reads from the bag."""
    from furuta_bench.bags.bagio import write_tape
    tape = simulate(scenario=closed_loop_scenario(duration_s=2.0, effects={'actuator_lag': 0.01}))
    write_tape(tape, tmp_path / 'bag', decimate=10)
    from_bag, direct = load_bag(tmp_path / 'bag'), tape_run(tape)
    np.testing.assert_allclose(from_bag.t, direct.t, atol=1e-9)
    for name in direct.columns:
        np.testing.assert_allclose(from_bag[name], direct[name], rtol=0, atol=1e-15)
    # the bag reports the command, not the lagged torque the plant applied
    np.testing.assert_allclose(from_bag['torque'], tape.arm_torque[::10], atol=1e-15)
    assert from_bag.meta['control_sample_time_s'] == 1e-4


def test_the_example_scenario_file_is_the_closed_loop_scenario() -> None:
    """examples/scenario_closed_loop_sensors.yaml is what the tests run."""
    from furuta_bench.sim.scenario import load_scenario
    path = pathlib.Path(__file__).resolve().parents[3] / 'examples' / 'scenario_closed_loop_sensors.yaml'
    assert load_scenario(path) == closed_loop_scenario()


def run_cli(*args: str) -> subprocess.CompletedProcess:
    """`furuta residual ARGS` from the workspace's venv."""
    return subprocess.run([str(FURUTA), 'residual', *args], capture_output=True, text=True, timeout=300)


def test_the_command_takes_bags_of_the_topic_contract_without_a_kind(tmp_path: pathlib.Path) -> None:
    """`furuta residual FIT --validate VAL --json`: the Furuta kind by itself, one verdict."""
    fit_and_validation(tmp_path, {'ripple_amplitude': 3e-3, 'ripple_harmonic': 12.0,
                                  'ripple_phase': 1.0})
    out = run_cli(str(tmp_path / 'fit'), '--validate', str(tmp_path / 'validation'), '--json',
                  '--report', str(tmp_path / 'report'))
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc['kind'] == 'furuta'
    assert doc['added'][0]['effect'] == 'torque_ripple'
    assert doc['verdict'].startswith('added torque_ripple in the arm row')
    assert (tmp_path / 'report' / 'furuta_residual.png').stat().st_size > 10_000
    # the families that exist for the Furuta rows only can be named in --effects
    only = ('friction_bump', 'quadratic_drag')
    out = run_cli(str(tmp_path / 'fit'), '--validate', str(tmp_path / 'validation'), '--json',
                  '--effects', *only)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    tried = {c['effect'] for rep in doc['rows'].values() for st in rep['steps'] for c in st['candidates']}
    assert tried == set(only), tried


def test_bad_input_gets_one_line_and_status_2(tmp_path: pathlib.Path) -> None:
    """No torque topic, a plant file missing a value or with a non-physical one, a short run."""
    from furuta_bench.bags.bagio import write_tape
    tape = simulate(scenario=closed_loop_scenario(duration_s=3.0))
    write_tape(tape, tmp_path / 'short', decimate=10)
    from furuta_bench.bags import bagio
    from furuta_ros_support import cdr
    stamps = np.round(tape.t[::10] * 1e9).astype(np.int64)
    bagio.write_streams(tmp_path / 'no_torque', stamps, {
        '/furuta/measured_state': cdr.encode_furuta_states(stamps, tape.measured_state[::10])})
    (tmp_path / 'missing.yaml').write_text('plant: {R: 0.254, L: 0.421, L2: 0.2105, m: 0.015, m2: 0.02}\n')
    (tmp_path / 'negative.yaml').write_text(
        'plant: {R: 0.254, L: 0.421, L2: 0.2105, m: 0.015, m2: 0.02, J: -0.0014}\n')
    cases = {
        'no_torque': ([str(tmp_path / 'no_torque')], 'no /furuta/applied_torque'),
        'missing': ([str(tmp_path / 'short'), '--plant', str(tmp_path / 'missing.yaml')],
                    'plant.J is missing'),
        'negative': ([str(tmp_path / 'short'), '--plant', str(tmp_path / 'negative.yaml')],
                     'plant.J = -0.0014: must be > 0'),
        'short': ([str(tmp_path / 'short')], 'too short'),
    }
    for name, (args, text) in cases.items():
        out = run_cli(*args)
        assert out.returncode == 2, (name, out.stdout, out.stderr)
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and text in lines[0], (name, out.stderr)
