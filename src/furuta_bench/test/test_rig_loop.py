"""The rig's closed loop in simulation: its controller's replay, the plant file, the mechanics.

On the QUBE-Servo v1 episodes of data/ (MIT, arXiv:2303.15318) and on made-up plants; no ROS.
"""

from __future__ import annotations

import dataclasses
import pathlib
import subprocess

import numpy as np
import pytest
import yaml
from conftest import WORKSPACE
from measured_data import DATA

from furuta_bench.analysis import rig as rg
from furuta_bench.analysis import rig_loop as rl
from furuta_bench.analysis import rig_residual as rr
from furuta_bench.analysis.dataio import DataError
from furuta_plant_sim import model
from furuta_plant_sim.graph_plant import build_settings

RIG = WORKSPACE / 'examples' / 'qube_servo_v1'
FURUTA = WORKSPACE / '.venv' / 'bin' / 'furuta'
EPISODE = DATA / 'qube_koopman_train' / 'qube_20230828T150615_434_696_394.csv.gz'


def rig() -> rg.Rig:
    """The QUBE-Servo v1 rig folder."""
    return rg.load_rig(RIG)


def test_the_replayed_law_reproduces_the_recorded_control_output() -> None:
    """controller.toml replayed on the recorded errors gives control_output to 1e-12 V."""
    r = rig()
    header, data, i = rg.read_columns(EPISODE, r)
    errors = data[:, [i['target_arm'], i['target_pendulum']]] - data[:, [i['arm'], i['pendulum']]]
    u, _ = r.law.replay(errors)
    np.testing.assert_allclose(u, data[:, header.index('control_output')], rtol=0, atol=1e-12)


def test_the_kernel_controls_as_the_replay_does_on_the_recorded_angles() -> None:
    """The kernel's law, fed the recorded angles' plant, starts from the replayed filter state.

    The first voltage the simulation applies is the recorded plant_input of that sample: the
    angles at the start are the recorded ones, the filter state the replay's.
    """
    r = rig()
    ep = rg.load_episode(EPISODE, r)
    out = rl.simulate_episode(rg.plant_vector(r.plant_file), ep, r.law, r.signs,
                              quantum=r.quantum)
    assert out[0, 2] == pytest.approx(ep.volts[0], abs=1e-9)


def frictionless(p: model.FurutaParams) -> np.ndarray:
    """The lumped vector of a FurutaParams with no drive, friction or spring."""
    v = np.zeros(rl.N_PARAMETERS)
    v[[rl.I0, rl.C1, rl.C2R, rl.GC2, rl.K_V, rl.EPS]] = [p.C3 + p.J, p.C1, p.C2 * p.R, p.g * p.C2,
                                                         1.0, 1.0]
    return v


@pytest.mark.parametrize('plant', [model.FurutaParams(), model.FurutaParams(R=0.085, L=0.0645,
                                   L2=0.0645, m=0.012, m2=0.012, J=2.3e-4)], ids=['C.2', 'qube'])
def test_with_the_drive_off_the_mechanics_keep_their_energy(plant: model.FurutaParams) -> None:
    """Gains and feedforward zero, no friction: the Lagrangian's energy (2.16) stays put.

    RK4 at 1 ms over 2 s of a pendulum falling from θ = 0.3 rad with the arm turning: the energy
    (velocities by central differences of the returned angles) within 5e-3 of the pendulum's
    potential swing, and it did fall.
    """
    n = 1000
    law = rl.LinearFeedback(kp=(0.0, 0.0), kd=(0.0, 0.0), tau=50.0, sample_time_s=0.002, u_max=10.0)
    ep = rl.Episode('made up', np.arange(n) * 0.002, np.zeros((n, 2)), np.zeros((n, 2)),
                    np.zeros(n), np.zeros(n), np.array([0.0, 0.5, 0.3, 0.0]), np.zeros(4), 0.0)
    out = rl.closed_loop_kernel(frictionless(plant), ep.x0, ep.targets, ep.feedforward, law.vector,
                                ep.law_state, 0.0, np.ones(2), np.zeros(2), 2)
    e0 = model.total_energy(ep.x0, plant)
    phi, theta = out[:, 0], out[:, 1]
    phi_dot = np.gradient(phi, 0.002)
    theta_dot = np.gradient(theta, 0.002)
    energy = np.array([model.total_energy((0, a, b, c), plant)
                       for a, b, c in zip(phi_dot, theta, theta_dot, strict=True)])[5:-5]
    swing = model.total_energy((0, 0, 0, 0), plant) - model.total_energy((0, 0, np.pi, 0), plant)
    # the differences' own error, (ω dt)²/6 of a velocity at ω up to 20 rad/s, is about 3e-4
    assert np.ptp(energy) < 5e-3 * swing
    assert abs(energy[0] - e0) < 5e-3 * swing
    assert np.ptp(theta) > 1.0  # it did fall


def test_the_plant_file_round_trips_and_plant_sim_reads_it(tmp_path: pathlib.Path) -> None:
    """plant_document -> YAML -> plant_vector gives the vector back; plant_sim takes the file."""
    r = rig()
    p = rg.plant_vector(r.plant_file)
    path = tmp_path / 'plant.yaml'
    path.write_text(yaml.safe_dump(rg.plant_document(p, r)))
    np.testing.assert_allclose(rg.plant_vector(path), p, rtol=1e-12)
    settings = build_settings({'params_file': str(path), 'initial_state': [0, 0, 0.1, 0]})
    assert settings['plant'].k_u == pytest.approx(1 / p[rl.K_V])
    assert settings['effects'].back_emf_damping == pytest.approx(p[rl.B])
    assert settings['effects'].pendulum_viscous == pytest.approx(p[rl.D_P])


HELD_OUT = DATA / 'qube_koopman' / 'qube_20230828T164508_818_190_982.csv.gz'


def test_plant_sim_simulates_the_rigs_drive_as_furuta_predict_does() -> None:
    """plant_sim's plant of the identified file predicts the held-out 164508 as `furuta predict` does.

    The episode whole in the rig's loop (rig_residual.simulate_on_plant, plant_sim's FurutaPlant
    with the file's tanh Coulomb friction): within 0.1 %NRMSE of furuta predict's kernel (their
    integrators and dead-time splits differ; measured 2.07 against 2.11). Each drive term of the file left
    out costs plant_sim at least 0.05 points (measured 0.11, 0.13 and 1.39): the file's offset, dead time and
    spring are simulated, and they matter.
    """
    r = rig()
    ep = rg.load_episode(HELD_OUT, r)
    kernel = rl.simulate_episode(rg.plant_vector(r.plant_file), ep, r.law, r.signs, quantum=r.quantum)
    kernel_score = rl.episode_scores(kernel[:, :2], ep.measured)['nrmse_pct']
    plant = rr.RigPlant.from_file(r.plant_file)
    full = rl.episode_scores(rr.simulate_on_plant(plant, ep, r)[:, :2], ep.measured)['nrmse_pct']
    assert abs(full - kernel_score) < 0.1, (full, kernel_score)
    for term in ('motor_voltage_offset_v', 'drive_dead_time_s', 'arm_spring_nm_per_rad'):
        without = dataclasses.replace(plant, effects=dataclasses.replace(plant.effects, **{term: 0.0}))
        left_out = rl.episode_scores(rr.simulate_on_plant(without, ep, r)[:, :2], ep.measured)['nrmse_pct']
        assert left_out > full + 0.05, (term, left_out, full)


def test_a_controller_file_without_a_gain_is_refused_naming_it(tmp_path: pathlib.Path) -> None:
    """kd_alpha missing: the file and the key in the message."""
    path = tmp_path / 'controller.toml'
    path.write_text('kp_theta = 6.0\nkd_theta = 1.8\nkp_alpha = 30.0\ntau = 50.0\n')
    with pytest.raises(DataError, match=r'controller .*controller.toml: kd_alpha is missing'):
        rl.load_controller(path, ('theta', 'alpha'), sample_time_s=0.002, u_max=10.0)


def copy_rig(tmp_path: pathlib.Path, edit=None, controller: str | None = None) -> pathlib.Path:
    """The QUBE's rig folder copied, rig.yaml passed through ``edit``."""
    folder = tmp_path / 'rig'
    folder.mkdir()
    doc = yaml.safe_load((RIG / 'rig.yaml').read_text())
    if edit:
        edit(doc)
    (folder / 'rig.yaml').write_text(yaml.safe_dump(doc))
    (folder / 'controller.toml').write_text(controller or (RIG / 'controller.toml').read_text())
    (folder / 'plant.yaml').write_text((RIG / 'plant.yaml').read_text())
    return folder


def short_episode(tmp_path: pathlib.Path, rows: int) -> pathlib.Path:
    """The first ``rows`` rows of an episode, as plain CSV."""
    import gzip
    lines = gzip.open(EPISODE, 'rt').read().splitlines()[:rows + 1]
    path = tmp_path / 'short.csv'
    path.write_text('\n'.join(lines) + '\n')
    return path


@pytest.mark.parametrize('case', ['missing column', 'missing gain', 'too short'])
def test_bad_input_to_predict_is_one_line_naming_it(tmp_path: pathlib.Path, case: str) -> None:
    """A column map naming a column the file lacks, a gain missing, an episode too short: exit 2."""
    episode = str(EPISODE)
    if case == 'missing column':
        folder = copy_rig(tmp_path, lambda d: d['columns'].update(feedforward='ff'))
        expect = "column 'ff' (columns.feedforward of the rig) not found"
    elif case == 'missing gain':
        folder = copy_rig(tmp_path, controller='kp_theta = 6.0\nkd_theta = 1.8\nkp_alpha = 30.0\n'
                                               'kd_alpha = 2.5\n')
        expect = 'tau is missing'
    else:
        folder = copy_rig(tmp_path)
        episode = str(short_episode(tmp_path, 520))
        expect = '520 samples, too short to predict from sample 500'
    out = subprocess.run([str(FURUTA), 'predict', episode, '--rig', str(folder)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stdout
    assert len(out.stderr.strip().splitlines()) == 1 and expect in out.stderr, out.stderr


def test_an_episode_too_still_to_identify_from_is_refused(tmp_path: pathlib.Path) -> None:
    """Its angles held at the first sample's: `furuta identify --kind furuta` says so, exit 2."""
    import gzip
    lines = gzip.open(EPISODE, 'rt').read().splitlines()
    header = [h.strip() for h in lines[0].split(',')]
    data = np.loadtxt(lines[1:], delimiter=',')
    for name in ('theta', 'alpha'):
        data[:, header.index(name)] = data[0, header.index(name)]
    path = tmp_path / 'still.csv'
    np.savetxt(path, data, delimiter=',', header=','.join(header), comments='')
    out = subprocess.run([str(FURUTA), 'identify', str(path), '--kind', 'furuta', '--rig', str(RIG)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert 'too still to identify from: the arm angle spans 0 rad' in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
