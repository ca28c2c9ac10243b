"""A run of the project's own loop predicted in closed loop on a plant file (`furuta predict RUN --plant`).

Known answers from the lockstep runner: runs of a plant that is not Table C.2, with the loop
designed for Table C.2 (``controller_plant``), written as bags. The loop replayed on the recorded
states gives the recorded commands exactly; predicted on the run's own plant the run is matched
to the encoders' resolution and what it does to the loop, on Table C.2 it is not.
"""

import json
import pathlib
import subprocess

import numpy as np
import pytest
import yaml

from furuta_bench.analysis import loop_predict as lp
from furuta_bench.bags import bagio
from furuta_bench.cli.predict import read_loop_run
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario, scenario_from_mapping

FURUTA = pathlib.Path(__file__).resolve().parents[3] / '.venv' / 'bin' / 'furuta'
ENCODER_RAD = 2 * np.pi / 4096

#: the runs' plant, away from Table C.2 in inertia, pendulum mass and friction
TRUE_PLANT = {'plant': {'J': 0.00182, 'm2': 0.024},
              'plant_friction': {'F_c_pos': 0.02, 'F_c_neg': 0.018, 'F_s_pos': 0.026, 'F_s_neg': 0.024}}
LOOPS = {
    'LQ on measured states, Coulomb compensation': {
        'duration': 3.0, 'cycle': {'kind': 'chirp'}, 'estimator': {'model': 'coulomb'},
        'sensor': {'quantization': ENCODER_RAD}},
    'observer feedback, LuGre compensation, velocities by difference': {
        'duration': 3.0, 'cycle': {'kind': 'step'}, 'controller': {'feedback': 'observer'},
        'estimator': {'model': 'lugre_freidovich'},
        'sensor': {'quantization': ENCODER_RAD, 'velocity': 'difference', 'analog_filter_hz': 200.0}},
    'energy swing-up from rest, caught by the LQ': {
        'duration': 8.0, 'initial_state': [0.0, 0.0, np.pi, 0.0], 'controller': {'swing_up': True},
        'sensor': {'quantization': ENCODER_RAD}},
}


def recorded(tmp_path: pathlib.Path, loop: dict, decimate: int = 1) -> tuple[pathlib.Path, Scenario]:
    """A bag of the loop on the true plant, designed for Table C.2."""
    s = scenario_from_mapping({**loop, **TRUE_PLANT, 'controller_plant': {}})
    bag = tmp_path / f'run_{decimate}'
    bagio.write_tape(simulate(scenario=s), bag, decimate=decimate)
    return bag, s


def plant_file(tmp_path: pathlib.Path, doc: dict, name: str) -> pathlib.Path:
    """A plant file of ``doc``'s sections."""
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize('loop', list(LOOPS), ids=list(LOOPS))
def test_a_run_is_predicted_on_its_own_plant_and_not_on_table_c2(tmp_path: pathlib.Path,
                                                                   loop: str) -> None:
    """Replay exact; own plant ≤ 1.5 %NRMSE, Table C.2 at least 3× worse; a decimated bag alike.

    The own plant's error is what the encoders' rounding of the first state (the prediction
    starts from it, velocities as measured) does to the loop over the run: 0.02-0.9 % here.
    """
    bag, s = recorded(tmp_path, LOOPS[loop])
    run, own = read_loop_run(str(bag))
    assert own == s
    replay = lp.replay_error(own, run)
    assert replay is not None and replay['replay_max_abs_nm'] <= 1e-12
    own_plant = Scenario(plant=s.plant, plant_friction=s.plant_friction)
    _, right = lp.predict_loop_run(loop=own, plant=own_plant, run=run)
    _, wrong = lp.predict_loop_run(loop=own, plant=Scenario(), run=run)
    assert not right['diverged'] and right['nrmse_pct'] <= 1.5 and right['r2'] >= 0.999
    assert wrong['nrmse_pct'] >= 3 * right['nrmse_pct'], (right, wrong)
    decimated, _ = read_loop_run(str(recorded(tmp_path, LOOPS[loop], decimate=10)[0]))
    assert lp.replay_error(own, decimated) is None  # the observer needs every period
    _, sparse = lp.predict_loop_run(loop=own, plant=own_plant, run=decimated)
    assert abs(sparse['nrmse_pct'] - right['nrmse_pct']) <= 0.1 * right['nrmse_pct'] + 0.01


def test_furuta_predict_of_a_bag_writes_its_prediction_and_says_when_the_loop_is_not_the_one_that_ran(
        tmp_path: pathlib.Path) -> None:
    """The CLI on a bag: JSON scores and replay, a CSV row per state; bad input named, exit 2."""
    loop = LOOPS['observer feedback, LuGre compensation, velocities by difference']
    bag, s = recorded(tmp_path, loop)
    true_file = plant_file(tmp_path, TRUE_PLANT, 'true.yaml')
    out = subprocess.run([str(FURUTA), 'predict', str(bag), '--plant', str(true_file), '--json',
                          '--out', str(tmp_path / 'pred')], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)['episodes'][0]
    assert doc['replay']['replay_max_abs_nm'] <= 1e-12 and doc['nrmse_pct'] <= 1.5
    table = np.loadtxt(doc['prediction_csv'], delimiter=',', skiprows=1)
    assert table.shape == (s.n_samples, 5)
    assert open(doc['prediction_csv']).readline().strip() == 't,phi,phi_dot,theta,theta_dot'
    # another loop than the one that ran (a heavier input weight): said, and measured in the JSON
    other = tmp_path / 'other.yaml'
    other.write_text(yaml.safe_dump({**loop, 'controller': {**loop['controller'], 'R': 8000.0}}))
    out = subprocess.run([str(FURUTA), 'predict', str(bag), '--plant', str(true_file), '--json',
                          '--scenario', str(other)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and 'not the loop that ran' in out.stderr, out.stderr
    assert json.loads(out.stdout)['episodes'][0]['replay']['replay_max_abs_nm'] > 1e-4
    # bad input: one line naming it, exit 2
    meta = bag / 'metadata.yaml'
    doc = yaml.safe_load(meta.read_text())
    doc['rosbag2_bagfile_information']['custom_data'].pop('furuta.scenario')
    meta.write_text(yaml.safe_dump(doc))
    slow = tmp_path / 'slow.yaml'
    slow.write_text(yaml.safe_dump({**loop, 'sample_time': 3e-4}))
    for extra, named in (([], 'give the loop that ran as --scenario'),
                         (['--scenario', str(slow)], "not on the loop's period"),
                         (['--scenario', str(tmp_path / 'missing.yaml')], 'missing.yaml')):
        bad = subprocess.run([str(FURUTA), 'predict', str(bag), '--plant', str(true_file), *extra],
                             capture_output=True, text=True, timeout=300)
        assert bad.returncode == 2 and named in bad.stderr and len(bad.stderr.splitlines()) == 1, \
            bad.stderr
    bad = subprocess.run([str(FURUTA), 'predict', str(bag)], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and '--plant' in bad.stderr, bad.stderr
