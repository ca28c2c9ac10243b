"""The Furuta kind on a real pendulum: the QUBE-Servo v1 of data/qube_koopman.

Three 20 s episodes at 500 Hz, balanced upright by a PD loop with a PRBS feedforward, encoders of
2π/2048; voltage input, turned into motor torque with the nominal R_m, k_t, k_m (back-EMF
included); the plant is examples/plant_qube_servo.yaml (SOURCE.txt's nominal values); fitted on
two episodes, validated on the third. What the data shows, asserted with the bands below.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import WORKSPACE
from measured_data import DATA

from furuta_bench.analysis import dataio
from furuta_bench.analysis import weakform as wf

COLUMNS = {'t': 't', 'phi': 'theta', 'theta': 'alpha', 'voltage': 'plant_input'}
META = {'kind': 'furuta', 'R_m': 8.4, 'k_t': 0.042, 'k_m': 0.042, 'skip_s': 1.0}


@functools.cache
def plant() -> wf.FurutaParams:
    """The QUBE in the thesis's parameters."""
    return wf.load_plant(str(WORKSPACE / 'examples' / 'plant_qube_servo.yaml'))


def episodes(theta_sign: float) -> list[dataio.Run]:
    """The three episodes, the pendulum angle multiplied by ``theta_sign``."""
    return [wf.prepared_run(dataio.load_csv(p, COLUMNS, units={'theta': str(theta_sign)}, meta=META))
            for p in sorted((DATA / 'qube_koopman').glob('qube_*.csv.gz'))]


def test_the_recorded_pendulum_angle_runs_opposite_to_the_thesis_theta() -> None:
    """The pendulum row's momentum balance closes only with alpha's sign turned.

    No base model is fitted in that row (a frictionless joint), so its windows' RMS is what the
    model leaves: 4.8 mNm as recorded, 0.10 mNm turned (the dataset's alpha counts the other way
    round from eq. 2.28's θ). Asserted: at least ten times smaller turned.
    """
    rms = {}
    for sign in (1.0, -1.0):
        _, pend = wf.furuta_segments(episodes(sign)[0], plant(), friction=None, v_stick=0.1)
        rms[sign] = float(np.sqrt(np.mean(pend.y ** 2)))
    assert rms[-1.0] < 0.1 * rms[1.0]


def test_with_the_nominal_parameters_the_torque_reads_57_percent_too_small() -> None:
    """The arm row adds a gain of the drive first, +57 % on every split of the episodes.

    With the nominal (QUBE-Servo 2) constants the voltage-derived torque is 1.57 times smaller
    than the momenta of the nominal mechanics need: 0.565, 0.571 and 0.574 on the three ways of
    holding one episode out, cutting the arm row's held-out error by 84-93 %. Either the v1's
    arm and pendulum or its motor constants differ from the nominal ones (SOURCE.txt: "assumed to
    match; identify to confirm"); a gain is the one effect that rescales them all. Asserted on
    one split: gain error within 20 % of 0.57, held-out arm error at least halved, nothing
    added in the pendulum row.
    """
    runs = episodes(-1.0)
    report = wf.find_furuta(runs[:2], runs[2:], plant=plant(), friction=None, v_stick=0.1)
    arm = report['rows']['arm']
    assert arm['added'][0]['effect'] == 'motor_gain_error'
    np.testing.assert_allclose(arm['added'][0]['physical']['gain_error'], 0.57, rtol=0.2)
    assert arm['error_reduction'] >= 0.5
    assert report['rows']['pendulum']['added'] == []


def test_a_voltage_run_without_the_motor_constants_is_refused_naming_them() -> None:
    """Turning a voltage into torque needs R_m, k_t and k_m."""
    run = dataio.load_csv(sorted((DATA / 'qube_koopman').glob('qube_*.csv.gz'))[0], COLUMNS,
                          meta={'kind': 'furuta'})
    with pytest.raises(dataio.DataError, match=r'needs R_m > 0 \(--set R_m=...\), got None'):
        wf.prepared_run(run)
