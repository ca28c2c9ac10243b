"""The drive's gain and dead band, and the arm's friction level, as the residual search reads them.

    . env.sh && python benchmarks/bench_drive_family.py      # about 5 min on a 2-core machine

Pairs of furuta_bench.sim.closedloop_runs (Table C.2 plant balanced by LQ, a 60 s chirp to fit,
a 20 s step to validate) with one undeclared effect each: a dead band of 1-4 mNm, the arm's
Coulomb and stiction levels ×0.7 / ×1.3 / ×1.4, a gain error of −10 % / +15 %, and none; on
2π/4096 and 2π/2048 encoders, recorded at 1 kHz and 500 Hz. Per case it prints what
``furuta residual FIT --validate VAL`` adds to the arm row (with sizes) and the verdict's tail,
and, side by side on the same fit data, the gain a least-squares fit reads against the gain
fitted on the command's predictable part (residual.fit_model's innovation column).
"""

from __future__ import annotations

import math
import sys

from furuta_bench.analysis import residual as rs
from furuta_bench.analysis import weakform as wf
from furuta_bench.sim.closedloop_runs import pair_scenarios, tape_run
from furuta_bench.sim.lockstep import simulate
from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams

FRICTION = FrictionParams()


def levels(k: float) -> dict:
    """The arm's Coulomb and stiction levels k× Table C.2's."""
    return {f'plant_friction.{n}': k * getattr(FRICTION, n)
            for n in ('F_c_pos', 'F_c_neg', 'F_s_pos', 'F_s_neg')}


CASES = {
    'none': {},
    **{f'dead band {b:g} mNm': {'effects.drive_dead_band_nm': b * 1e-3} for b in (1, 2, 3, 4)},
    **{f'friction levels ×{k:g}': levels(k) for k in (0.7, 1.3, 1.4)},
    'gain error −10 %': {'effects.motor_gain_error': -0.10},
    'gain error +15 %': {'effects.motor_gain_error': 0.15},
}


def size(effect: dict) -> str:
    """The sizes an effect reports, shortly."""
    p = effect['physical']
    if effect['effect'] == 'drive_dead_band':
        return f'{1e3 * p["dead_band_nm"]:.2f} mNm'
    if effect['effect'] == 'motor_gain_error':
        return f'{100 * p["gain_error"]:+.1f} %'
    if effect['effect'] == 'friction_level':
        return f'×{p["level_factor"]:.3f}: ΔF_c {1e3 * p["dF_c_pos"]:+.2f}/{1e3 * p["dF_c_neg"]:+.2f} mNm'
    if effect['effect'] == 'friction_level_per_direction':
        return f'ΔF_c {1e3 * p["dF_c_pos"]:+.2f}/{1e3 * p["dF_c_neg"]:+.2f} mNm'
    return ', '.join(f'{k} {v:.3g}' for k, v in p.items())


def gains(fit_segments: list) -> tuple[float, float]:
    """The gain error read by least squares and with the command's innovation as a nuisance."""
    out = []
    for innovation in (False, True):
        theta, _, _, _, names, _ = rs.fit_model(fit_segments, [rs.Added('motor_gain_error', None)],
                                                innovation=innovation)
        out.append(-theta[names.index('motor_gain_error.gain')])
    return out[0], out[1]


def main(argv: list[str]) -> int:
    """The sweep of the module docstring; ``argv`` may name cases (substrings) to run."""
    plant = FurutaParams()
    print(f'{"case":<24} {"encoder, rate":<16} {"arm row: added":<46} {"gain LS":>8} {"gain CF":>8}  '
          'verdict tail')
    for case, changes in CASES.items():
        if argv and not any(a in case for a in argv):
            continue
        for counts in (4096, 2048):
            tapes = [simulate(scenario=sc.with_changes(**changes))
                     for sc in pair_scenarios(None, seed=0, quantization=2 * math.pi / counts)]
            for rate_hz, decimate in ((1000, 10), (500, 20)):
                fit, val = (tape_run(t, decimate=decimate, source=n)
                            for t, n in zip(tapes, ('fit', 'validation'), strict=True))
                report = wf.find_furuta([fit], [val], plant=plant)
                arm = report['rows']['arm']
                added = ' + '.join(f'{e["effect"]} ({size(e)})' for e in arm['added']) or '-'
                if arm['not_told_apart']:
                    added += ' [' + ' | '.join(' or '.join(n['effects']) for n in arm['not_told_apart']) + ']'
                rows, _ = wf.furuta_rows([fit], [val], plant=plant)
                ls, cf = gains(rows['furuta_arm'][0])
                tail = report['verdict'].split('; ')[-1]
                where = f'{counts}, {rate_hz} Hz'
                print(f'{case:<24} {where:<16} {added:<46} {100 * ls:+7.1f}% {100 * cf:+7.1f}%  {tail}',
                      flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
