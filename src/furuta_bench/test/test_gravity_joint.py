"""The gravity-loaded joint kind on the DFKI simple pendulum (real data, measured torque).

``tau = J q̈ + m c_x g sin q + F_v q̇ + F_c atan(100 q̇) + offset``: the published fit of the
sysid run (system_identification_result.txt) is J 0.0626, m c_x 0.1022, F_v 0.0471,
F_c 0.1839, offset −0.0759.
"""

from __future__ import annotations

import numpy as np
import pytest
from measured_data import DATA

from furuta_bench.analysis import dataio
from furuta_bench.analysis import residual as rs
from furuta_bench.analysis.identification import gravity_joint_regressors, identify_runs

COLUMNS = {'t': 'time', 'q': 'position', 'q_dot': 'velocity', 'torque': 'torque'}
PUBLISHED = {'J': 0.0626, 'm_cx': 0.1022, 'F_v': 0.0471, 'F_c': 0.1839, 'offset': -0.0759}


def dfki(name: str, kind: str = 'gravity_joint') -> dataio.Run:
    """One run of the DFKI simple pendulum."""
    return dataio.load_csv(DATA / 'dfki_simple_pendulum' / name, COLUMNS, meta={'kind': kind})


def test_the_published_fit_is_reproduced_within_5_percent() -> None:
    """Every one of the five parameters within 5 % of the published value (here within 0.2 %)."""
    (run,) = identify_runs([dfki('sysid_pd_swingup_measured.csv.gz')])['gravity_joint']['runs']
    got = {k: v['value'] for k, v in run['fit'].items()}
    for name, value in PUBLISHED.items():
        np.testing.assert_allclose(got[name], value, rtol=0.05, err_msg=name)


def test_a_cutoff_that_is_not_positive_is_refused_naming_it() -> None:
    """The preprocessing settings are checked before they are used."""
    run = dfki('sysid_pd_swingup_measured.csv.gz')
    run.meta['torque_cutoff_hz'] = -1.0
    with pytest.raises(dataio.DataError, match='torque_cutoff_hz = -1.0'):
        gravity_joint_regressors(run)


def test_a_run_without_the_measured_velocity_is_refused_naming_the_column() -> None:
    """The acceleration comes from the measured velocity: without q_dot, one clear error."""
    run = dfki('sysid_pd_swingup_measured.csv.gz')
    del run.columns['q_dot']
    with pytest.raises(dataio.DataError, match="no column 'q_dot'"):
        identify_runs([run])


def test_residual_fitted_on_sysid_and_held_out_on_energy_shaping() -> None:
    """What the residual search reports on the energy-shaping run, asserted as measured.

    The published form, refitted on the 3.9 s sysid run, predicts the 20 s energy-shaping run
    worse than no model at all (held-out relative error 130 %): the short run does not pin the
    model down for the larger swings. The search adds a first-order lag of the measured torque
    at the edge of its grid (0.2 s) with coefficient about 1 — a smoothing of the torque that
    stands in for what the library lacks, and is flagged as such — cutting the held-out RMS by
    28 %. Bands: the relative error before above 100 %, the cut at least 20 %, the lag flagged.
    """
    fit = rs.segment_of(dfki('sysid_pd_swingup_measured.csv.gz'))
    val = rs.segment_of(dfki('energy_shaping_measured.csv.gz'))
    report = rs.find_effects([fit], [val])
    assert report['validation_relative_before'] > 1.0
    assert report['added'] and report['added'][0]['effect'] == 'input_lag'
    assert report['added'][0]['at_grid_edge']
    assert report['error_reduction'] >= 0.2
