"""What the residual search may claim: local effects inside the data, resolved harmonics, sizes over errors.

Runs of furuta_bench.sim.closedloop_runs (Table C.2 plant balanced by LQ, 2π/4096 encoders unless
a test says 2048, a 60 s chirp to fit on and a 20 s step run to validate on), recorded at 1 kHz
(decimate 10) or 500 Hz (decimate 20). The checks are furuta_bench.analysis.effect_checks' and
furuta_bench.analysis.rival_effects'.
"""

from __future__ import annotations

import functools
import math
import re

import numpy as np
import pytest

from furuta_bench.analysis import residual as rs
from furuta_bench.analysis import residual_structure as st
from furuta_bench.analysis import weakform as wf
from furuta_bench.analysis.effect_checks import (
    LOCAL_WIDTH_SHARE,
    MIN_SIZE_IN_STD,
    covered_span,
    refusal,
    resolvable_harmonics,
    size_in_std,
)
from furuta_bench.analysis.residual_report import format_furuta, furuta_json
from furuta_bench.analysis.rival_effects import MIN_RIVAL_EVIDENCE, profiled, rival_evidence
from furuta_bench.sim.closedloop_runs import pair_scenarios, tape_run
from furuta_bench.sim.lockstep import simulate
from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams

PLANT, FRICTION = FurutaParams(), FrictionParams()


@functools.lru_cache(maxsize=4)
def tapes(changes: tuple, seed: int, counts: int) -> tuple:
    """The fit and validation tapes (kept: both rates are recorded from the same runs)."""
    return tuple(simulate(scenario=sc.with_changes(**dict(changes)))
                 for sc in pair_scenarios(None, seed=seed, quantization=2 * math.pi / counts))


def pair(*, decimate: int = 10, seed: int = 0, changes: dict | None = None, counts: int = 4096):
    """The fit and validation runs, with scenario ``changes`` (dotted fields) in both."""
    return tuple(tape_run(tape, decimate=decimate, source=name) for tape, name in
                 zip(tapes(tuple(sorted((changes or {}).items())), seed, counts), ('fit', 'validation'),
                     strict=True))


def scaled_levels(k: float) -> dict:
    """The plant's arm Coulomb and stiction levels k times the model's (Table C.2)."""
    return {f'plant_friction.{n}': k * getattr(FRICTION, n)
            for n in ('F_c_pos', 'F_c_neg', 'F_s_pos', 'F_s_neg')}


@pytest.mark.parametrize(('k', 'counts', 'decimate'), [(k, c, d) for k in (0.7, 1.4)
                                                      for c, d in ((4096, 10), (4096, 20), (2048, 10),
                                                                   (2048, 20))])
def test_a_friction_level_off_the_models_is_found_as_friction_level(k: float, counts: int,
                                                                    decimate: int) -> None:
    """Coulomb and stiction k× the model's: friction_level alone, ΔF_c± within 10 % of (k − 1) F_c±.

    Measured (docs/residual_closed_loop.md): within 6 % (×1.377 at 2048 counts, 500 Hz; there
    a level on four parameters lost to a gain on one, −26 %, and an input lag held without the
    command's innovation came beside the one-factor level). Without the span check ×1.3 came out
    as a friction_bump centred −143 rad wide 408 rad (the arm covers ±1.2 rad) and ×0.7 as a
    1-per-revolution position_friction, of which the runs cover under half a period; with the
    gain fitted by least squares ×1.4 came with a −6 % gain beside it. ×1.3 on 2048 counts at
    500 Hz is read as a gain: not tested, said in the docs, where
    benchmarks/bench_level_or_gain.py shows that there the true change itself does not beat a
    gain on held-out error (the recorded command's sampling noise).
    """
    fit, val = pair(changes=scaled_levels(k), counts=counts, decimate=decimate)
    report = wf.find_furuta([fit], [val], plant=PLANT)
    arm = report['rows']['arm']
    assert [e['effect'] for e in arm['added']] == ['friction_level'], report['verdict']
    assert report['rows']['pendulum']['added'] == [], report['verdict']
    phys = arm['added'][0]['physical']
    np.testing.assert_allclose([phys['dF_c_pos'], phys['dF_c_neg']],
                               [(k - 1) * FRICTION.F_c_pos, (k - 1) * FRICTION.F_c_neg], rtol=0.10)
    assert all(r['effect'] != 'friction_level' for r in arm['refused'])
    assert any(tail in report['verdict'] for tail in ('no structure left', 'structure remains',
                                                       'too few held-out windows')), report['verdict']


def test_a_spot_off_the_span_or_wider_than_its_share_is_refused_with_the_reason() -> None:
    """The bump rule on the clean runs' span: inside and narrow kept; off it, or too wide, refused."""
    fit, val = pair()
    rows, _ = wf.furuta_rows([fit], [val], plant=PLANT)
    segs = rows['furuta_arm'][0]
    lo, hi = covered_span(segs)
    assert -1.5 < lo < -0.5 and 0.5 < hi < 1.5  # the chirp's ±π/4 and the LQ's swing about it

    def bump(centre: float, width: float) -> dict:
        return {'effect': 'friction_bump', 'param': (centre, width), 'param_std': [1e-3, 1e-3],
                'coefficients': {}, 'physical': {'bump_centre_rad': centre, 'bump_width_rad': width}}
    assert refusal(bump(0.3, 0.4), segs, [], FRICTION) is None
    assert 'outside the span' in refusal(bump(hi + 0.5, 0.4), segs, [], FRICTION)
    wide = LOCAL_WIDTH_SHARE * (hi - lo) * 1.2
    assert 'a level, not a spot' in refusal(bump(0.0, wide), segs, [], FRICTION)


def test_the_harmonic_grid_keeps_what_the_runs_resolve() -> None:
    """Half a period inside the span covered, a period over two of the largest steps of φ."""
    fit, val = pair()
    rows, _ = wf.furuta_rows([fit], [val], plant=PLANT)
    segs = rows['furuta_arm'][0]
    lo, hi = covered_span(segs)
    kept = resolvable_harmonics(segs, [float(n) for n in range(1, 41)])
    assert kept == [float(n) for n in range(1, 41) if math.pi / n <= hi - lo]
    assert 1.0 not in kept and 2.0 in kept  # ±1.2 rad holds half of 2 per revolution, not of 1
    assert rs.REGISTRY['position_friction'].grid(segs) == [n for n in kept if n <= 8]


def test_on_the_clean_runs_no_candidate_reaches_the_size_threshold() -> None:
    """The rule's false-positive rate: every family fitted alone on runs with nothing to find.

    Two seeds × 1 kHz and 500 Hz, every family of both rows at its best grid value: all under
    MIN_SIZE_IN_STD (6) standard errors. The largest, a dead band at 1 kHz, reached 3.9-4.2; a
    motor gain reached 4.4-5.4 at 500 Hz while it was fitted by least squares, which is why the
    threshold is 6 and not 4. On 2048 counts (not asserted here) an input lag reaches 6.4 and 7.3
    at 500 Hz, 2 of 104 over 6 on both encoders (the held-out BIC gain stops both: the clean
    runs there get nothing, test_a_clean_run_on_coarse_encoders_gets_no_gain).
    """
    sizes = {}
    for seed in (0, 2):
        for decimate in (10, 20):
            fit, val = pair(decimate=decimate, seed=seed)
            rows, _ = wf.furuta_rows([fit], [val], plant=PLANT)
            for kind, (f, v) in rows.items():
                for name, effect in rs.REGISTRY.items():
                    if not effect.applies_to(kind) or name == 'input_delay':  # on an integer grid
                        continue
                    best, _ = profiled(f, [], name)
                    (e,) = rs._report(f, v, [best], [], 1.0)['added']
                    sizes[(seed, decimate, kind, name)] = size_in_std(e, f, [e])
    assert len(sizes) == 2 * 2 * 14
    over = {k: round(v, 1) for k, v in sizes.items() if v >= MIN_SIZE_IN_STD}
    assert over == {}, over


def test_a_refused_family_is_said_in_the_text_and_the_json() -> None:
    """The ×1.4 levels: the gain the search tried beside the level is named with its reason, in both outputs.

    Measured: its size 3.9 standard errors, under MIN_SIZE_IN_STD (the second-effect rule).
    """
    fit, val = pair(changes=scaled_levels(1.4))
    report = wf.find_furuta([fit], [val], plant=PLANT)
    assert [e['effect'] for e in report['rows']['arm']['added']] == ['friction_level']
    (refused,) = report['rows']['arm']['refused']
    assert refused['effect'] == 'motor_gain_error'
    assert re.fullmatch(r'its size is [\d.]+ standard errors \(under 6\)', refused['reason']), refused
    assert furuta_json(report)['rows']['arm']['refused'] == [refused]
    assert f'refused motor_gain_error: {refused["reason"]}' in format_furuta(report)


def test_the_structure_left_is_tested_against_the_command_time_and_friction_too() -> None:
    """States, u, sgn(u), t, the residual × sgn φ̇ against φ, θ, t, and frequency; none flagged clean.

    On the clean runs of this file. The false-flag rate per R² test is STRUCTURE_FALSE_RATE
    (1e-3, from the test's null distribution); over the clean runs of 4 seeds at 1 kHz and
    500 Hz with 4096- and 2048-count encoders (320 tests, benchmarks/bench_structure_false_rate.py)
    none was flagged, the largest R² at 0.94 of its limit.
    """
    fit, val = pair()
    report = wf.find_furuta([fit], [val], plant=PLANT)
    signed = [st.signed_name(a) for a in ('φ', 'θ', 't')]
    for row in ('arm', 'pendulum'):
        structure = report['rows'][row]['structure']
        assert [s['against'] for s in structure] == ['φ', 'φ̇', 'θ', 'θ̇', 'u', 'sgn(u)', 't', *signed,
                                                      'frequency']
        assert not any(s['flagged'] for s in structure), structure
        assert all(s['noise_r2'] < s['noise_limit'] < 1 for s in structure if 'r2' in s)
    assert report['verdict'].endswith('no structure left above the noise')


@pytest.mark.parametrize(('slope', 'decimate', 'seed'), [(3.0, 10, 0), (5.0, 10, 0), (5.0, 20, 1)])
def test_a_friction_no_family_has_is_never_left_as_no_structure(slope: float, decimate: int,
                                                                seed: int) -> None:
    """The arm's friction × (1 + k_θ sin θ): no family of the registry has it; the verdict says where.

    Measured: against θ of the residual × sgn φ̇, R² 0.44-0.82 against limits 0.37-0.65 (the
    plain residual against θ stays under its limit: friction's sign averages it out), with a
    spectral peak at 0.75 Hz at k_θ = 5, 1 kHz; nothing is added.
    """
    fit, val = pair(decimate=decimate, seed=seed, changes={'effects.theta_friction_slope': slope})
    report = wf.find_furuta([fit], [val], plant=PLANT)
    assert 'no structure left' not in report['verdict'], report['verdict']
    assert f'the arm row against {st.signed_name("θ")}' in report['verdict'], report['verdict']
    assert not report['added'], report['verdict']


BAND_CASES = [(b, c, d) for b in (1e-3, 2e-3, 4e-3)
              for c, d in ((4096, 10), (4096, 20), (2048, 10), (2048, 20))]


@pytest.mark.parametrize(('band_nm', 'counts', 'decimate'), BAND_CASES)
def test_a_dead_band_of_the_drive_is_found_as_a_dead_band_or_nothing_is_claimed(
        band_nm: float, counts: int, decimate: int) -> None:
    """The drive loses torques within ±b: drive_dead_band alone, within 20 %; else nothing claimed.

    The loop's 10 kHz command moves 28 mNm RMS between the recorded samples, which dithers a
    small band into a gain on the command's slow part (rival_effects); a band is kept only
    where the data tell it from a gain. Where not, nothing is added in the arm row and the
    verdict does not say that no structure is left, unless the true band itself (the oracle,
    its width given) lowers the held-out error by less than the search's 5 % (or the held-out
    windows are too few for the structure test to see half the variance). Never a gain.
    Measured (docs/residual_closed_loop.md): 4 mNm found at 1 kHz on both encoders (3.89,
    3.23 mNm), 2 and 1 mNm not told apart from a gain or under the data's resolution.
    """
    fit, val = pair(decimate=decimate, counts=counts, changes={'effects.drive_dead_band_nm': band_nm})
    report = wf.find_furuta([fit], [val], plant=PLANT)
    arm = report['rows']['arm']
    assert report['rows']['pendulum']['added'] == [], report['verdict']
    assert all(e['effect'] != 'motor_gain_error' for e in arm['added']), report['verdict']
    if arm['added']:
        assert [e['effect'] for e in arm['added']] == ['drive_dead_band'], report['verdict']
        assert arm['added'][0]['physical']['dead_band_nm'] == pytest.approx(band_nm, rel=0.20)
        return
    if 'no structure left' in report['verdict']:
        rows, _ = wf.furuta_rows([fit], [val], plant=PLANT)
        truth = 1 - (wf.heldout_rms(*rows['furuta_arm'], [rs.Added('drive_dead_band', band_nm)])
                     / wf.heldout_rms(*rows['furuta_arm'], []))
        assert truth < 0.05, (truth, report['verdict'])
    else:
        assert (arm['not_told_apart'] or 'structure remains' in report['verdict']
                or 'too few held-out windows' in report['verdict']), report['verdict']


@pytest.mark.parametrize(('counts', 'decimate', 'seed'), [(2048, 10, 1), (2048, 20, 1), (2048, 20, 2)])
def test_a_clean_run_on_coarse_encoders_gets_no_gain(counts: int, decimate: int, seed: int) -> None:
    """Nothing in the plant, 2048 counts: nothing added (a least-squares gain read 13-14 % at 500 Hz)."""
    fit, val = pair(decimate=decimate, counts=counts, seed=seed)
    report = wf.find_furuta([fit], [val], plant=PLANT)
    assert report['added'] == [], report['verdict']
    blind = [row for row, rep in report['rows'].items() if st.blind_to_structure(rep['structure'])]
    # a structure test that could miss half the residual variance does not say "no structure"
    assert ('no structure left' in report['verdict']) == (not blind), report['verdict']
    for row in blind:
        assert f"the {row} row's {len(report['rows'][row]['residual_after'])}" in report['verdict']


def test_a_gain_and_a_band_not_told_apart_are_said_so_in_text_and_json() -> None:
    """2 mNm at 1 kHz: neither reported, both named with their evidence, the better one kept unreported."""
    fit, val = pair(changes={'effects.drive_dead_band_nm': 2e-3})
    report = wf.find_furuta([fit], [val], plant=PLANT)
    arm = report['rows']['arm']
    (note,) = arm['not_told_apart']
    assert set(note['effects']) == {'drive_dead_band', 'motor_gain_error'} and arm['added'] == []
    assert all(e < MIN_RIVAL_EVIDENCE for e in note['evidence'].values()), note
    assert note['held']['effect'] in note['effects']
    assert arm['error_reduction'] > 0.2  # the held one explains the structure, unreported
    assert 'not told apart: neither added' in report['verdict']
    assert 'no structure left' not in report['verdict']
    assert furuta_json(report)['rows']['arm']['not_told_apart'] == [note]
    assert f'not told apart: {note["reason"]}' in format_furuta(report)


def test_a_rivals_evidence_is_what_each_explains_beyond_the_other() -> None:
    """On a −10 % gain at 1 kHz the gain explains far more beyond a band than a band beyond it."""
    fit, val = pair(changes={'effects.motor_gain_error': -0.1})
    rows, _ = wf.furuta_rows([fit], [val], plant=PLANT)
    f = rows['furuta_arm'][0]
    evidence = rival_evidence(f, [], rs.Added('motor_gain_error', None), 'drive_dead_band')
    assert evidence['motor_gain_error'] >= MIN_RIVAL_EVIDENCE > 10 * evidence['drive_dead_band']
    assert evidence['drive_dead_band'] >= 0.0
    assert MIN_RIVAL_EVIDENCE == MIN_SIZE_IN_STD ** 2


def test_the_gain_beside_the_commands_noise_is_the_plants() -> None:
    """A gain of the command is fitted on its predictable part: −10 % read within 5 % of it.

    By least squares the command's noise reads as gain: +1.3 % on the clean pair here, and the
    −10 % gain as −12.8 % on 2048 counts at 1 kHz, −23.8 % at 500 Hz (the innovation column of
    residual.fit_model takes that share).
    """
    gains = {}
    for counts, decimate in ((4096, 10), (2048, 10), (2048, 20)):
        fit, _ = pair(counts=counts, decimate=decimate, changes={'effects.motor_gain_error': -0.1})
        rows, _ = wf.furuta_rows([fit], [], plant=PLANT)
        theta, _, _, _, names, _ = rs.fit_model(rows['furuta_arm'][0] + rows['furuta_arm'][1],
                                                [rs.Added('motor_gain_error', None)])
        gains[(counts, decimate)] = -theta[names.index('motor_gain_error.gain')]
    np.testing.assert_allclose(list(gains.values()), -0.1, rtol=0.3)
    clean, _ = pair()
    rows, _ = wf.furuta_rows([clean], [], plant=PLANT)
    theta, std, _, _, names, _ = rs.fit_model(rows['furuta_arm'][0] + rows['furuta_arm'][1],
                                              [rs.Added('motor_gain_error', None)])
    assert abs(theta[names.index('motor_gain_error.gain')]) < 0.01
