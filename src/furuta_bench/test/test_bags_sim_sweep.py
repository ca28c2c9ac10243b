"""Bags from `furuta sim` (real rosbag2 bags read back with AnyReader), CDR encoding, sweeps."""

import json
import pathlib
import subprocess

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from furuta_bench.bags import bagio
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario, with_plant_file
from furuta_bench.sim.sweep import run_sweep, sweep_from_mapping
from furuta_controller.metrics import error_matrix
from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams
from furuta_plant_sim.plant import PlantEffects
from furuta_ros_support import cdr

FURUTA = pathlib.Path(__file__).resolve().parents[3] / '.venv' / 'bin' / 'furuta'


def test_vectorised_cdr_is_byte_identical_to_rosbags() -> None:
    """FurutaState, FrictionEstimate and WrenchStamped bytes equal the generic serialiser's."""
    store = bagio.typestore()
    T = store.types
    stamps = np.array([0, 1_500_000_000, 12_345_678_901])
    states = np.array([[0.1, -0.2, 3.0, 4e-9], [1, 2, 3, 4], [-1e-300, 0, 1e300, -0.0]])
    recs = cdr.encode_furuta_states(stamps, states)
    for i, stamp in enumerate(stamps):
        header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=int(stamp // 10 ** 9), nanosec=int(stamp % 10 ** 9)), frame_id='')
        msg = T['furuta_interfaces/msg/FurutaState'](header, *states[i])
        assert recs[i].tobytes() == bytes(store.serialize_cdr(msg, msg.__msgtype__))
        for model in ('none', 'dahl', 'lugre_freidovich', 'lugre_observer_shiriaev'):
            rec = cdr.encode_friction_estimates(stamps[i:i + 1], model, states[i:i + 1, 0],
                                                states[i:i + 1, 1], states[i:i + 1, 2])
            msg = T['furuta_interfaces/msg/FrictionEstimate'](header, model, *states[i, :3])
            assert rec[0].tobytes() == bytes(store.serialize_cdr(msg, msg.__msgtype__))
        wrench = T['geometry_msgs/msg/WrenchStamped'](header, T['geometry_msgs/msg/Wrench'](
            T['geometry_msgs/msg/Vector3'](0.0, 0.0, 0.0),
            T['geometry_msgs/msg/Vector3'](0.0, 0.0, states[i, 3])))
        rec = cdr.encode_wrench_torques(stamps[i:i + 1], states[i:i + 1, 3])
        assert rec[0].tobytes() == bytes(store.serialize_cdr(wrench, wrench.__msgtype__))


def read_bag(path: pathlib.Path) -> dict[str, list]:
    """All messages per topic, deserialised, with the connection types."""
    out: dict[str, list] = {}
    with AnyReader([path], default_typestore=bagio.typestore()) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, reader.deserialize(raw, conn.msgtype)))
    out['__types__'] = types  # type: ignore[assignment]
    return out


@pytest.mark.parametrize(('storage', 'decimate'), [('mcap', 1), ('sqlite3', 10)])
def test_furuta_sim_writes_the_contract_and_its_q_matches_the_bag(
        tmp_path: pathlib.Path, storage: str, decimate: int) -> None:
    """`furuta sim --bag` gives every contract topic; Q from the bag equals the printed Q."""
    bag = tmp_path / 'run'
    out = subprocess.run([str(FURUTA), 'sim', '--friction', 'lugre_freidovich', '--cycle', 'step',
                          '--duration', '1', '--bag', str(bag), '--decimate', str(decimate),
                          '--storage', storage, '--json'], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    data = read_bag(bag)
    types = data.pop('__types__')
    for topic, msgtype in bagio.CONTRACT.items():
        if topic != '/furuta/status':
            assert types[topic] == msgtype
    n = 10000 // decimate
    for topic in ('/furuta/measured_state', '/furuta/estimated_state', '/furuta/reference',
                  '/furuta/friction_estimate', '/furuta/arm_torque', '/furuta/applied_torque',
                  bagio.SIM_TRUE_STATE):
        assert len(data[topic]) == n, topic
    events = [(m.event, m.cycle, m.scheme) for _, m in data['/furuta/cycle']]
    assert events == [(0, 'step', 'lugre_freidovich'), (1, 'step', 'lugre_freidovich')]
    assert data['/furuta/friction_estimate'][5][1].model == 'lugre_freidovich'
    measured = np.array([[m.phi, m.phi_dot, m.theta, m.theta_dot]
                         for _, m in data['/furuta/measured_state']])
    reference = np.array([[m.phi, m.phi_dot, m.theta, m.theta_dot]
                          for _, m in data['/furuta/reference']])
    if decimate == 1:
        np.testing.assert_allclose(error_matrix(measured, reference), result['Q'], rtol=1e-12)
    assert reference[:, 0].max() == pytest.approx(np.pi / 4)


def test_furuta_sim_names_bad_input(tmp_path: pathlib.Path) -> None:
    """A bad scenario field is named with its value; exit code 2."""
    scenario = tmp_path / 's.yaml'
    scenario.write_text('estimator:\n  params:\n    sigma_0: -5\n')
    out = subprocess.run([str(FURUTA), 'sim', str(scenario)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2 and 'sigma_0 = -5' in out.stderr


def test_furuta_sim_runs_the_plant_of_a_plant_file(tmp_path: pathlib.Path) -> None:
    """--plant F: F's plant, plant friction and effects, the LQ designed for that plant.

    The Q printed is the in-process runner's on a scenario built from F's values by hand; the
    plant differs enough from Table C.2 that the default scenario's Q11 is not it. The rig-drive
    effects (dead time, arm spring) are simulated as plant_sim does; a bad value is named.
    """
    plant_file = tmp_path / 'plant.yaml'
    plant_file.write_text('plant: {J: 0.0021, m2: 0.0338, k_u: 12.0}\nplant_friction: {F_c_pos: 0.012, '
                          'F_c_neg: 0.012}\neffects: {pendulum_viscous: 2.0e-5, '
                          'drive_dead_time_s: 0.00025, arm_spring_nm_per_rad: 0.002}\n')
    out = subprocess.run([str(FURUTA), 'sim', '--plant', str(plant_file), '--cycle', 'step',
                          '--duration', '2', '--json'], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    by_hand = Scenario(plant=FurutaParams(J=0.0021, m2=0.0338, k_u=12.0),
                       plant_friction=FrictionParams(F_c_pos=0.012, F_c_neg=0.012),
                       effects=PlantEffects(pendulum_viscous=2e-5, drive_dead_time_s=0.00025,
                                               arm_spring_nm_per_rad=0.002)).with_changes(
        **{'cycle.kind': 'step', 'duration': 2.0, 'cycle.duration': 2.0})
    assert with_plant_file(Scenario(), plant_file).plant == by_hand.plant
    expected = simulate(scenario=by_hand).error_matrix()
    np.testing.assert_allclose(json.loads(out.stdout)['Q'], expected, rtol=1e-9)
    default = simulate(scenario=Scenario().with_changes(
        **{'cycle.kind': 'step', 'duration': 2.0, 'cycle.duration': 2.0})).error_matrix()
    assert abs(default[0, 0] / expected[0, 0] - 1) > 0.05
    plant_file.write_text('plant: {J: -1.0}\n')
    bad = subprocess.run([str(FURUTA), 'sim', '--plant', str(plant_file)], capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and str(plant_file) in bad.stderr and 'J = -1.0' in bad.stderr, bad.stderr


def test_sweep_gives_the_same_numbers_locally_and_on_a_dask_local_cluster(
        tmp_path: pathlib.Path) -> None:
    """Issue: the sweep on the distributed engine's local cluster equals the local run."""
    sweep = sweep_from_mapping({
        'base': {'duration': 0.5}, 'decimate': 50,
        'runs': [{'name': 'nominal', 'changes': {'estimator.model': 'lugre_freidovich'}},
                 {'name': 'sigma0_x10', 'changes': {'estimator.model': 'lugre_freidovich'},
                  'scale': {'estimator.params.sigma_0': 10}}],
        'grid': {'cycle.kind': ['zero', 'chirp']}})
    assert [r.name for r in sweep.runs] == ['nominal', 'sigma0_x10', 'kind=zero', 'kind=chirp']
    assert sweep.runs[1].changes['estimator.params.sigma_0'] == pytest.approx(3400.0)
    local = run_sweep(sweep, tmp_path / 'local', engine='local', workers=2)
    dask = run_sweep(sweep, tmp_path / 'dask', engine='dask', workers=2)
    assert [r['Q'] for r in local] == [r['Q'] for r in dask]
    assert len({r['Q11'] for r in local}) == 4  # the runs really differ
    for r in dask:
        assert (pathlib.Path(r['bag']) / 'metadata.yaml').is_file()
        assert json.loads((pathlib.Path(r['bag']).parent / 'result.json').read_text()) == r


def test_sweep_refuses_bad_runs_before_starting() -> None:
    """A bad field in any run is named before anything runs."""
    with pytest.raises(ValueError, match='estimator.param'):
        sweep_from_mapping({'runs': [{'name': 'a', 'changes': {'estimator.param.sigma_0': 1}}]})
    with pytest.raises(ValueError, match='unique'):
        sweep_from_mapping({'runs': [{'name': 'a'}, {'name': 'a'}]})


def test_scenario_default_matches_thesis_window() -> None:
    """The default cycle window is the zero cycle's 20 s (section 3.2.2)."""
    assert Scenario().cycle.duration == 20.0 and Scenario().cycle.kind == 'zero'
