"""Known answers for the plant's identification: closed-loop runs of plants unlike Table C.2's.

The lockstep runner balances each plant with the LQ designed for it (Table C.2 weights), runs the
chirp with its 4 mNm PRBS dither for 40 s, and records it as a digital rig does (2π/4096
encoders, the torque as commanded) at 1 kHz or 500 Hz. The plant's parameters are scaled 0.6-1.8×
from Table C.2, one at a time and several at once. The weak-form identification
(:mod:`furuta_bench.analysis.plant_identify`) is linear least squares, so it needs no starting
plant; Table C.2's is what the runs depart from. Measured: every combination within 0.9 %, the
friction levels within 2 %; asserted 3 % and, for the LQ gains designed from the identified
plant against those from the truth, 5 % (the issue's bounds).
"""

from __future__ import annotations

import pathlib
import subprocess

import numpy as np
import pytest
import yaml
from conftest import WORKSPACE

from furuta_bench.analysis import plant_identify as pid
from furuta_bench.analysis.dataio import DataError, Run
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import load_scenario
from furuta_controller.lq import design_lq
from furuta_plant_sim.graph_plant import build_settings

SCENARIO = WORKSPACE / 'examples' / 'scenario_closed_loop_sensors.yaml'
C2 = {'R': 0.254, 'L': 0.421, 'L2': 0.2105, 'm': 0.015, 'm2': 0.02, 'J': 0.0014}
CASES = {
    'J x1.8': {'J': 1.8},
    'm x0.6': {'m': 0.6},
    'm2 x1.5': {'m2': 1.5},
    'R x1.4, L and L2 x0.7': {'R': 1.4, 'L': 0.7, 'L2': 0.7},
    'm2 x1.5, J x0.6, m x1.2': {'m2': 1.5, 'J': 0.6, 'm': 1.2},
}


def closed_loop_run(scales: dict, sample_time: float) -> tuple[Run, object]:
    """The chirp run of the scaled plant, as a Run of its measured angles and applied torque."""
    changes = {f'plant.{k}': C2[k] * f for k, f in scales.items()}
    sc = load_scenario(SCENARIO).with_changes(**{'sample_time': sample_time, 'duration': 40.0,
                                                  'cycle.duration': 40.0, **changes})
    tape = simulate(scenario=sc)
    run = Run('sim', tape.t, {'phi': tape.measured_state[:, 0], 'theta': tape.measured_state[:, 2],
                              'torque': tape.applied_torque})
    return run, sc


@pytest.mark.parametrize(('case', 'sample_time'), [(c, 1e-3) for c in CASES] +
                         [('J x1.8', 2e-3), ('R x1.4, L and L2 x0.7', 2e-3)])
def test_the_identifiable_combinations_and_the_lq_gains_are_recovered(case: str,
                                                                      sample_time: float) -> None:
    """I0, C1, C2R, g C2 within 3 %; F_c± within 5 %; the LQ gains within 5 % of the truth's."""
    run, sc = closed_loop_run(CASES[case], sample_time)
    p = sc.plant
    truth = {'I0': p.C3 + p.J, 'C1': p.C1, 'C2R': p.C2 * p.R, 'GC2': p.g * p.C2}
    got = pid.identify_torque_runs([run])['values']
    for name, value in truth.items():
        np.testing.assert_allclose(got[name], value, rtol=0.03, err_msg=name)
    np.testing.assert_allclose([got['F_c_pos'], got['F_c_neg']],
                               [sc.plant_friction.F_c_pos, sc.plant_friction.F_c_neg], rtol=0.05)
    identified = pid.furuta_params(got)
    for kind in ('discrete', 'continuous'):
        k_true = design_lq(p, kind=kind, sample_time=sample_time).K
        k_id = design_lq(identified, kind=kind, sample_time=sample_time).K
        np.testing.assert_allclose(k_id, k_true, rtol=0.05, err_msg=kind)


def test_the_plant_document_is_a_plant_sim_parameters_file(tmp_path: pathlib.Path) -> None:
    """The identified values written as plant:, plant_friction:, effects: that plant_sim takes."""
    run, sc = closed_loop_run({}, 2e-3)
    path = tmp_path / 'plant.yaml'
    path.write_text(yaml.safe_dump(pid.plant_document(pid.identify_torque_runs([run])['values'])))
    s = build_settings({'params_file': str(path), 'initial_state': [0, 0, 0.1, 0]})
    np.testing.assert_allclose([s['plant'].C1, s['plant'].C2, s['plant'].C3 + s['plant'].J],
                               [sc.plant.C1, sc.plant.C2, sc.plant.C3 + sc.plant.J], rtol=0.03)


def test_a_run_too_still_to_identify_from_is_refused() -> None:
    """A pendulum held at rest: no arm window slides; the message says so."""
    t = np.arange(0, 10, 1e-3)
    run = Run('still.csv', t, {'phi': np.zeros_like(t), 'theta': np.zeros_like(t),
                               'torque': np.zeros_like(t)})
    with pytest.raises(DataError, match=r'still.csv: 0 arm windows .* too short or too still'):
        pid.identify_torque_runs([run])


def test_furuta_identify_on_a_bag_writes_the_plant(tmp_path: pathlib.Path) -> None:
    """`furuta sim` records the loop as a bag; `furuta identify BAG --kind furuta` reads it back."""
    furuta = WORKSPACE / '.venv' / 'bin' / 'furuta'
    bag = tmp_path / 'bag'
    sim = subprocess.run([str(furuta), 'sim', str(SCENARIO), '--set', 'sample_time=0.002',
                          '--set', 'cycle.duration=30', '--duration', '30', '--set', 'plant.J=0.0025',
                          '--bag', str(bag)], capture_output=True, text=True, timeout=300)
    assert sim.returncode == 0, sim.stderr
    out = subprocess.run([str(furuta), 'identify', str(bag), '--kind', 'furuta', '--plant-out',
                          str(tmp_path / 'plant.yaml')], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    plant = yaml.safe_load((tmp_path / 'plant.yaml').read_text())['plant']
    i0 = plant['J'] + (plant['m'] + plant['m2']) * plant['R'] ** 2
    np.testing.assert_allclose(i0, 0.0025 + 0.035 * 0.254 ** 2, rtol=0.03)
