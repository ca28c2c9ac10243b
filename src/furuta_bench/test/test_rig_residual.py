"""`furuta residual --rig`: the residual search on a rig's identified plant, judged in closed loop.

Known answers: episodes of the QUBE-Servo v1's loop (its law, the recorded targets and
feedforward of five training episodes) simulated on the identified plant file by plant_sim, with
an effect the file lacks or none, rounded to the rig's 2048-count encoders and written in the
rig's own columns. Then the real training episodes: what the search adds there, and what the
closed-loop prediction of held-out episodes makes of it.
"""

import gzip
import json
import pathlib
import subprocess

import numpy as np
import pytest
from conftest import WORKSPACE
from measured_data import DATA

from furuta_bench.analysis import rig as rg
from furuta_bench.analysis import rig_loop as rl
from furuta_bench.analysis import rig_residual as rr

FURUTA = WORKSPACE / '.venv' / 'bin' / 'furuta'
RIG = WORKSPACE / 'examples' / 'qube_servo_v1'
TRAIN = sorted((DATA / 'qube_koopman_train').glob('*.csv.gz'))
FIT, HELD = (0, 4, 8), (2, 10)  # training episodes: fitted on, held out
WINDOWS = ['--set', 'v_stick=0.05']  # the default threshold keeps too few arm windows (docs)


def synthetic_episodes(folder: pathlib.Path, changes: dict) -> list[pathlib.Path]:
    """The rig's loop on the plant file plus ``changes``, from each episode's first sample."""
    rig = rg.load_rig(RIG)
    plant = rr.RigPlant.from_file(rig.plant_file).with_changes(changes)
    q = np.asarray(rig.quantum)
    roles = ('t', 'arm', 'pendulum', 'target_arm', 'target_pendulum', 'feedforward', 'input')
    paths = []
    folder.mkdir()
    for i in FIT + HELD:
        header, data, index = rg.read_columns(TRAIN[i], rig)
        col = {role: data[:, k] for role, k in index.items()}
        episode = rl.prepare_episode(str(TRAIN[i]), col['t'], np.column_stack([col['arm'], col['pendulum']]),
                                     np.column_stack([col['target_arm'], col['target_pendulum']]),
                                     col['feedforward'], col['input'], rig.law, rig.signs, start=0)
        sim = rr.simulate_on_plant(plant, episode, rig)
        encoders = q * np.floor(sim[:, :2] / q + 0.5)
        table = np.column_stack([col['t'], encoders, col['target_arm'], col['target_pendulum'],
                                 col['feedforward'], sim[:, 2]])
        path = folder / f'episode_{i:02d}.csv.gz'
        with gzip.open(path, 'wt') as f:
            np.savetxt(f, table, delimiter=',', header=','.join(header[index[r]] for r in roles),
                       comments='', fmt='%.12g')
        paths.append(path)
    return paths


def residual_on_rig(fit: list, held: list) -> dict:
    """`furuta residual FIT --validate HELD --rig RIG --json`."""
    out = subprocess.run([str(FURUTA), 'residual', *map(str, fit), '--validate', *map(str, held),
                          '--rig', str(RIG), *WINDOWS, '--json'], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.mark.parametrize(('changes', 'effect', 'check'), [
    ({}, None, None),
    ({'effects': {'ripple_amplitude': 5e-4, 'ripple_harmonic': 4.0, 'ripple_phase': 0.5}},
     'torque_ripple', lambda ph: (ph['ripple_per_rev'] == 4 and abs(ph['ripple_nm'] / 5e-4 - 1) < 0.05
                                  and abs(ph['ripple_phase_rad'] - 0.5) < 0.05)),
    ({'effects': {'arm_spring_nm_per_rad': 1e-3}},  # the cable 60 % stiffer than identified
     'position_spring', lambda ph: abs(ph['spring_nm_per_rad'] / 1e-3 - 1) < 0.05
     and abs(ph['spring_zero_rad']) < 0.02),
    ({'friction': {f'F_{k}_{side}': 1.5e-4 for k in ('c', 's') for side in ('pos', 'neg')}},
     'friction_level', lambda ph: all(abs(ph[f'dF_c_{side}'] / 1.5e-4 - 1) < 0.1 for side in ('pos', 'neg'))),
], ids=['clean', 'ripple', 'stiffer spring', 'Coulomb level x1.48'])
def test_an_effect_the_plant_file_lacks_is_found_sized_and_kept_by_the_closed_loop(
        tmp_path: pathlib.Path, changes: dict, effect: str | None, check) -> None:
    """Found with its size (within 5-10 %), kept, and the held-out prediction at least 10 % better.

    The clean episodes (the file's own plant) keep nothing: the weak form adds a dead band of
    0.07 mNm there, which the closed-loop judgement does not keep (1.18 → 1.36 %NRMSE). No gain
    beyond 0.5 % comes with any set (one fitted by least squares read −0.2 to −0.3 % on each,
    the 2048-count encoders' noise fed back through the loop).
    """
    paths = synthetic_episodes(tmp_path / 'episodes', changes)
    doc = residual_on_rig(paths[:len(FIT)], paths[len(FIT):])
    judged = doc['closed_loop']
    kept = [r['effect'] for r in judged[1:] if r['kept']]
    for row in judged[1:]:
        if row['effect'] == 'motor_gain_error':
            assert abs(row['physical']['gain_error']) < 0.005, row
    if effect is None:
        assert kept == [], judged
        return
    first = judged[1]
    assert first['effect'] == effect and check(first['physical']), first
    assert first['kept'] and first['nrmse_after'] < 0.9 * first['nrmse_before'], first
    assert kept[0] == effect


def test_on_the_qube_what_the_weak_form_adds_to_the_identified_plant_the_closed_loop_refuses(
        tmp_path: pathlib.Path) -> None:
    """The real training episodes: six fitted, three held out, the identified plant as the base.

    The weak form cannot tell a gain error from a dead band of 1.2 mNm here (3.6 of evidence
    each way beyond the other, rival_effects): neither is reported. It adds a spring that undoes
    most of the identified one (−1.08e-3 against the file's +1.7e-3 Nm/rad), which in closed
    loop makes the held-out prediction worse (2.59 → 2.96 %NRMSE, measured); a negative drag is
    refused as no plant's, a negative pendulum-joint viscosity is not judged. Nothing is kept,
    and structure remains (the arm row against u, a 0.2 Hz peak): what the library lacks.
    """
    doc = residual_on_rig([TRAIN[i] for i in (0, 4, 8, 12, 16, 22)], [TRAIN[i] for i in (2, 10, 18)])
    judged = {r['effect']: r for r in doc['closed_loop'][1:]}
    base = doc['closed_loop'][0]['nrmse_after']
    assert 2.0 < base < 3.2  # furuta predict scores these three 2.63 with its own kernel
    arm = doc['rows']['arm']
    (undecided,) = arm['not_told_apart']
    assert set(undecided['effects']) == {'motor_gain_error', 'drive_dead_band'}
    assert not {'motor_gain_error', 'drive_dead_band'} & set(judged)  # not reported, not judged
    spring = judged['position_spring']
    assert spring['physical']['spring_nm_per_rad'] < 0  # against the file's +1.7e-3
    assert spring['judged'] and not spring['kept'] and spring['nrmse_after'] > 1.1 * base
    assert any(r['effect'] == 'quadratic_drag' and 'drives the arm' in r['reason'] for r in arm['refused'])
    assert not any(r['kept'] for r in judged.values())
    flagged = [s['against'] for s in arm['structure'] if s['flagged']]
    assert flagged and 'remains' in doc['verdict']


def test_furuta_residual_rig_names_what_it_needs(tmp_path: pathlib.Path) -> None:
    """No held-out episodes, or options the rig folder says itself: one line naming it, exit 2."""
    for extra, named in ((['--refit-friction'], '--refit-friction does not go with --rig'),
                         ([], '--rig needs --validate')):
        args = [str(FURUTA), 'residual', str(TRAIN[0]), '--rig', str(RIG), *extra]
        if extra:
            args += ['--validate', str(TRAIN[2])]
        bad = subprocess.run(args, capture_output=True, text=True, timeout=300)
        assert bad.returncode == 2 and named in bad.stderr and len(bad.stderr.splitlines()) == 1, \
            bad.stderr
