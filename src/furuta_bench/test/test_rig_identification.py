"""Identifying the QUBE-Servo v1's own plant from its closed-loop episodes, and predicting others.

The 28 training episodes of the data's paper (data/qube_koopman_train, MIT, arXiv:2303.15318);
the benchmark there: each episode predicted whole in closed loop, %NRMSE and R² (mean over the
two angles). The paper's closed-loop Koopman model scores 8.89 % / 0.897 on its 20 held-out
episodes, a grey box fitted by equation error 3.43 % / 0.985. Asserted here, on episodes no fit
saw, what the issue asks of the rig's plant: mean %NRMSE ≤ 3.0, R² ≥ 0.985, none diverging.
"""

from __future__ import annotations

import functools
import json
import pathlib
import subprocess

import numpy as np
from conftest import WORKSPACE
from measured_data import DATA

from furuta_bench.analysis import rig as rg
from furuta_bench.analysis import rig_identify as ri
from furuta_bench.analysis import rig_loop as rl

RIG = WORKSPACE / 'examples' / 'qube_servo_v1'
FURUTA = WORKSPACE / '.venv' / 'bin' / 'furuta'
TRAIN = sorted((DATA / 'qube_koopman_train').glob('qube_*.csv.gz'))
HELD_OUT_TEST_EPISODE = DATA / 'qube_koopman' / 'qube_20230828T164508_818_190_982.csv.gz'


@functools.cache
def rig() -> rg.Rig:
    """The rig folder."""
    return rg.load_rig(RIG)


@functools.cache
def episodes() -> tuple[rl.Episode, ...]:
    """The 28 training episodes, by file name."""
    return tuple(rg.load_episode(p, rig()) for p in TRAIN)


def test_the_nominal_plant_falls_over_on_the_rigs_own_loop() -> None:
    """SOURCE.txt's nominal values (back-EMF 0.042²/8.4 included) diverge on every episode tried."""
    p = rg.plant_vector(WORKSPACE / 'examples' / 'plant_qube_servo.yaml')
    p[rl.B] = 0.042 * 0.042 / 8.4
    p[rl.EPS] = 0.05
    scores = [ri.score_episode(p, ep, rig()) for ep in episodes()[:4]]
    assert all(s['diverged'] for s in scores)


def test_fitted_on_half_the_training_episodes_the_other_half_is_predicted_within_3_percent() -> None:
    """Output error on the even-numbered 14, scored on the odd-numbered 14.

    Measured: held out %NRMSE 2.63 ± 1.12, R² 0.9871, none diverged, against 9.4 % from the
    equation-error start; asserted what the issue asks (≤ 3.0 %, ≥ 0.985) and that the
    output-error stage at least halves the start's error.
    """
    eps = episodes()
    fit = ri.identify_rig(eps[::2], rig())
    held = ri.summary([ri.score_episode(fit['vector'], ep, rig()) for ep in eps[1::2]])
    start = ri.summary([ri.score_episode(fit['start'], ep, rig()) for ep in eps[1::2]])
    assert held['diverged'] == 0
    assert held['nrmse_pct_mean'] <= 3.0 and held['r2_mean'] >= 0.985, held
    assert held['nrmse_pct_mean'] < 0.5 * start['nrmse_pct_mean']


def test_the_rigs_plant_predicts_a_test_episode_it_was_not_fitted_on(tmp_path: pathlib.Path) -> None:
    """`furuta predict --rig` on one of the paper's held-out episodes: CSV, JSON, score.

    examples/qube_servo_v1/plant.yaml was identified from the 28 training episodes only; this
    episode (164508) is one of the paper's 20 test episodes. Measured 2.03 %, R² 0.9940.
    The CSV keeps every sample with the file's own columns.
    """
    out = subprocess.run([str(FURUTA), 'predict', str(HELD_OUT_TEST_EPISODE), '--rig', str(RIG),
                          '--out', str(tmp_path), '--json'], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    (score,) = doc['episodes']
    assert not score['diverged'] and score['nrmse_pct'] <= 3.0 and score['r2'] >= 0.985
    csv = tmp_path / 'qube_20230828T164508_818_190_982.csv'
    assert csv.read_text().splitlines()[0] == 't,theta,alpha'
    predicted = np.loadtxt(csv, delimiter=',', skiprows=1)
    recorded = np.loadtxt(HELD_OUT_TEST_EPISODE, delimiter=',', skiprows=1)
    assert predicted.shape == (10000, 3)
    np.testing.assert_array_equal(predicted[:, 0], recorded[:, 0])
    np.testing.assert_array_equal(predicted[:500, 1:], recorded[:500, 3:5])
    err = predicted[500:, 1:] - recorded[500:, 3:5]
    nrmse = np.mean(np.sqrt(np.mean(err ** 2, axis=0)) / np.max(np.abs(recorded[500:, 3:5]), axis=0))
    np.testing.assert_allclose(100 * nrmse, score['nrmse_pct'], rtol=1e-9)
