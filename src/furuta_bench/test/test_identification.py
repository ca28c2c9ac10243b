"""Chapter 4 identification: known answers on the simulated arm, real data from other labs."""

from __future__ import annotations

import functools
import pathlib
import subprocess

import numpy as np
import pytest
import yaml
from measured_data import DATA

from furuta_bench.analysis import dataio
from furuta_bench.analysis.identification import (
    ArmSetup,
    chapter4_experiments,
    identify_runs,
    tape_run,
    write_arm_bag,
)
from furuta_friction import identify as idf
from furuta_friction.params import FrictionParams
from furuta_plant_sim.arm import ArmEffects, ramp_to, simulate_arm

FURUTA = pathlib.Path(__file__).resolve().parents[3] / '.venv' / 'bin' / 'furuta'

TRUE = FrictionParams()  # Table C.2, the simulated arm's friction


@functools.cache
def chapter4_result() -> dict:
    """All chapter 4 experiments on the simulated arm, identified once for the tests below.

    Table C.2 friction, a 1e-4 rad encoder, two repeats of each experiment, in-memory runs.
    """
    runs = [tape_run(m, t) for m, t in chapter4_experiments(ArmSetup(), repeats=2)]
    return identify_runs(runs, J_arm=0.0014, quantization=1e-4)


def value(name: str) -> float:
    """An estimate's value."""
    return chapter4_result()['estimates'][name]['value']


@pytest.mark.parametrize(('name', 'true', 'rtol'), [
    ('k_u', 10.96, 0.01),
    ('F_s_pos', TRUE.F_s_pos, 0.05), ('F_s_neg', TRUE.F_s_neg, 0.05),
    ('F_c_pos', TRUE.F_c_pos, 0.05), ('F_c_neg', TRUE.F_c_neg, 0.05),
    ('F_v_pos', TRUE.F_v_pos, 0.10), ('F_v_neg', TRUE.F_v_neg, 0.10),
    ('F_c_pos_map', TRUE.F_c_pos, 0.05), ('F_c_neg_map', TRUE.F_c_neg, 0.05),
    ('F_v_pos_map', TRUE.F_v_pos, 0.10), ('F_v_neg_map', TRUE.F_v_neg, 0.10),
])
def test_known_parameters_are_recovered(name: str, true: float, rtol: float) -> None:
    """The issue's tolerances: k_u 1 %, F_c and F_s 5 %, F_v 10 %."""
    np.testing.assert_allclose(value(name), true, rtol=rtol)


def test_uncertainty_is_the_spread_over_repeats() -> None:
    """Repeats differ (velocity noise), so the reported std is a real spread, and it is small."""
    e = chapter4_result()['estimates']
    for name in ('k_u', 'F_s_pos', 'F_c_pos'):
        assert e[name]['n'] >= 2 and 0 < e[name]['std'] < 0.05 * e[name]['value'], name


def test_sigma0_below_the_encoder_resolution_gives_a_bound_that_holds() -> None:
    """σ0 not resolved by a 1e-4 rad encoder: a lower bound, and the true σ0 is above it.

    The presliding deflection (≈ 5e-5 rad) is below one step; the true σ0 = 340 Nm/rad must not
    be below the reported bound (section 4.2.3).
    """
    e = chapter4_result()['estimates']
    assert 'sigma_0_pos' not in e
    for side in ('pos', 'neg'):
        bound = e[f'sigma_0_{side}_lower_bound']['value']
        assert 0 < bound <= TRUE.sigma_0


@pytest.mark.parametrize('sign', [1, -1])
def test_sigma0_is_measured_within_20_percent_when_the_encoder_resolves_it(sign: int) -> None:
    """A 1e-6 rad encoder resolves the ≈ 5e-5 rad deflection: σ0 from the presliding fit."""
    F_s = TRUE.F_s_pos if sign > 0 else TRUE.F_s_neg
    runs = [tape_run({'kind': 'presliding'}, simulate_arm(
        experiment='torque', command=sign * ramp_to(0.9 * F_s, 20.0, 1e-4), friction=TRUE,
        quantization=1e-6, noise_std=(0, 2e-3), seed=s)) for s in range(2)]
    result = identify_runs(runs, quantization=1e-6)
    side = 'pos' if sign > 0 else 'neg'
    np.testing.assert_allclose(result['estimates'][f'sigma_0_{side}']['value'], TRUE.sigma_0,
                               rtol=0.2)


def test_the_assembled_set_is_judged_by_eq_1_5_and_loads_as_estimator_parameters(
        tmp_path: pathlib.Path) -> None:
    """The assembled set gets its eq. 1.5 verdict and loads as estimator parameters.

    Table C.2 violates 1.5 at small |v| (as the thesis's set does); the YAML is a valid
    friction_estimator parameters file whose values make a FrictionParams.
    """
    from furuta_bench.analysis.identification import estimator_parameters
    result = chapter4_result()
    assert result['verdict']['passive_1_5'] is False and result['verdict']['dissipative'] is True
    doc = yaml.safe_load(estimator_parameters(result))
    params = doc['friction_estimator']['ros__parameters']
    assert params.pop('model') == 'lugre_freidovich'
    p = FrictionParams(**params)
    np.testing.assert_allclose([p.F_c_pos, p.F_s_neg, p.F_v_pos], [TRUE.F_c_pos, TRUE.F_s_neg,
                                                                   TRUE.F_v_pos], rtol=0.1)


def test_a_bag_of_an_experiment_reads_back_as_the_same_run(tmp_path: pathlib.Path) -> None:
    """write_arm_bag -> load_run: same samples, same experiment description."""
    meta = {'kind': 'p_oscillation', 'K_p': 5.0}
    tape = simulate_arm(experiment='p_position', command=np.ones(3000), friction=TRUE, gains=(5.0, 0))
    run = dataio.load_run(write_arm_bag(meta, tape, tmp_path / 'b'))
    assert run.meta == meta
    np.testing.assert_allclose(run.t, tape.t, atol=1e-9)
    np.testing.assert_array_equal(run['phi'], tape.phi)
    np.testing.assert_array_equal(run['torque'], tape.torque)


def test_csv_and_mat_import_name_what_is_wrong(tmp_path: pathlib.Path) -> None:
    """Column mapping, units, bad values: each error names the file and the column."""
    csv = tmp_path / 'a.csv'
    csv.write_text('time, angle_deg, u\n0, 0, 1\n0.1, 90, 2\n0.2, 180, 3\n')
    run = dataio.load_csv(csv, {'t': 'time', 'phi': 'angle_deg', 'voltage': '2'}, {'phi': 'deg'})
    np.testing.assert_allclose(run['phi'], [0, np.pi / 2, np.pi])
    with pytest.raises(dataio.DataError, match="column 'angle' \\(for phi\\) not found"):
        dataio.load_csv(csv, {'t': 'time', 'phi': 'angle'})
    with pytest.raises(dataio.DataError, match="units phi='furlong'"):
        dataio.load_csv(csv, {'t': 'time', 'phi': 'angle_deg'}, {'phi': 'furlong'})
    bad = tmp_path / 'b.csv'
    bad.write_text('t,x\n0,1\n0.1,nan\n')
    with pytest.raises(dataio.DataError, match="column 'x' has 1 non-finite values"):
        dataio.load_csv(bad, {'t': 't', 'x': 'x'})
    with pytest.raises(dataio.DataError, match="no variable 'q'"):
        dataio.load_mat(DATA / 'emps' / 'DATA_EMPS.mat', {'t': 't', 'x': 'q'})


def test_position_dependent_friction_widens_the_breakaway_spread() -> None:
    """Section 4.2.1: friction that varies with φ shows as scatter of the breakaway moments."""
    setup = ArmSetup(effects=ArmEffects(friction_harmonic=0.2, friction_per_rev=3.0))
    runs = [tape_run(m, t) for m, t in chapter4_experiments(setup, repeats=2) if m['kind'] == 'ramp']
    spread = identify_runs(runs)['estimates']['F_s_pos']['std']
    assert spread > 5 * chapter4_result()['estimates']['F_s_pos']['std']


# -- real data -------------------------------------------------------------------------------------

def emps(name: str) -> dataio.Run:
    """An EMPS file: position qm [m], voltage vir [V], gtau = 35.15 N/V."""
    return dataio.load_mat(DATA / 'emps' / name, {'t': 't', 'q': 'qm', 'input': 'vir'},
                           meta={'kind': 'idim', 'force_gain': 35.15})


def test_emps_reference_fit_is_reproduced_within_1_percent() -> None:
    """IDIM-LS on DATA_EMPS.mat: M 95.11 kg, F_v 203.5 N s/m, F_c 20.39 N, offset −3.16 N.

    The errors measured here: estimation 4.6 % (benchmark 4.0 %); validation on the pulses set
    12.4 % against the raw motor force and 7.6 % against the force filtered like the position
    (benchmark 6.9 %). The asserted bands are those numbers ± 1 point: they move only with the
    processing (filter), which this test pins.
    """
    result = identify_runs([emps('DATA_EMPS.mat')], validation=[emps('DATA_EMPS_PULSES.mat')])
    (run,) = result['idim']['runs']
    got = {k: v['value'] for k, v in run['fit'].items()}
    np.testing.assert_allclose([got['M'], got['F_v'], got['F_c'], got['offset']],
                               [95.11, 203.5, 20.39, -3.16], rtol=0.01)
    assert 0.036 < run['relative_error'] < 0.056
    (val,) = run['validation']
    assert 0.114 < val['relative_error'] < 0.134 and 0.066 < val['relative_error_filtered'] < 0.086


def test_emps_fit_does_not_hinge_on_the_filter_cutoff() -> None:
    """Across position cut-offs of 40-150 Hz the four parameters stay within 1 % of the reference."""
    for cutoff in (40.0, 60.0, 150.0):
        run = emps('DATA_EMPS.mat')
        fit, _ = idf.idim_ls(run.t, run['q'], 35.15 * run['input'], cutoff_hz=cutoff)
        np.testing.assert_allclose(fit.theta, [95.11, 203.5, 20.39, -3.16], rtol=0.01)


def test_qube_coulomb_friction_is_consistent_across_episodes() -> None:
    """QUBE-Servo v1 arm: Coulomb friction resolved and consistent over three episodes.

    Voltage-driven (R_m 8.4 Ω, k_t = k_m = 0.042): on each episode F_c is positive and resolved
    (≥ 5 standard errors), the episodes agree within ±30 % of their mean, and the sign term
    lowers the fit error on every episode.
    """
    runs = [dataio.load_csv(p, {'t': 't', 'phi': 'theta', 'theta': 'alpha', 'voltage': 'plant_input'},
                            meta={'kind': 'dc_motor', 'R_m': 8.4, 'k_t': 0.042, 'k_m': 0.042})
            for p in sorted((DATA / 'qube_koopman').glob('qube_*.csv.gz'))]
    dc = identify_runs(runs)['dc_motor']
    fc = np.array([r['F_c_nm'] for r in dc['runs']])
    assert len(fc) == 3 and np.all(fc > 0)
    assert all(r['F_c_nm'] > 5 * r['F_c_std_nm'] for r in dc['runs'])
    assert np.all(np.abs(fc / fc.mean() - 1) < 0.3)
    assert all(r['relative_error'] < r['relative_error_without_coulomb'] for r in dc['runs'])


def test_identify_cli_on_emps_prints_the_fit(tmp_path: pathlib.Path) -> None:
    """`furuta identify` on the MAT file with a column mapping; a bad mapping is one line, exit 2."""
    mat = str(DATA / 'emps' / 'DATA_EMPS.mat')
    out = subprocess.run([str(FURUTA), 'identify', mat, '--kind', 'idim', '--columns', 't=t', 'q=qm',
                          'input=vir', '--set', 'force_gain=35.15'], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert 'M = 95.07' in out.stdout
    bad = subprocess.run([str(FURUTA), 'identify', mat, '--kind', 'idim', '--columns', 't=t', 'q=qx'],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "no variable 'qx'" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1




@pytest.mark.parametrize('damage', ['truncated', 'missing'])
def test_a_damaged_or_missing_compressed_file_is_one_line_naming_it(tmp_path: pathlib.Path,
                                                                     damage: str) -> None:
    """A .csv.gz cut short (a partial copy) or absent: one line naming the file, exit 2."""
    path = tmp_path / 'episode.csv.gz'
    if damage == 'truncated':
        whole = (DATA / 'qube_koopman' / 'qube_20230828T150615_434_696_394.csv.gz').read_bytes()
        path.write_bytes(whole[:len(whole) // 3])
    out = subprocess.run([str(FURUTA), 'identify', str(path), '--kind', 'dc_motor', '--columns',
                          't=t', 'phi=theta', 'theta=alpha', 'voltage=plant_input', '--set',
                          'R_m=8.4', 'k_t=0.042', 'k_m=0.042'], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and str(path) in out.stderr
