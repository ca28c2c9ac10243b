"""A friction level or a drive gain: what the arm row's held-out error can tell, per encoder and rate.

    . env.sh && python benchmarks/bench_level_or_gain.py      # about 1 min on a 2-core machine

The arm's Coulomb and stiction levels ×1.3 and ×1.4, and a drive gain error of +15 % (Table C.2
plant balanced by LQ at 10 kHz, a 60 s chirp to fit, a 20 s step to validate;
furuta_bench.sim.closedloop_runs), recorded at 1 kHz and 500 Hz on 2π/4096 and 2π/2048 encoders.
Per case, the arm row's held-out RMS [mNm] with nothing added, with the true change in its exact
form (for a level the plant's own friction along the run times (k − 1)/k, for a gain the torque
the plant got beyond the command: what no family of the library can beat), with
``friction_level`` and with ``motor_gain_error``, each fitted on the fit run; then the same with
the recorded command (a 500 Hz or 1 kHz sample of the 10 kHz loop's) replaced by the loop's
command averaged over each sample's period, the torque as the plant got it (less a gain), which
these runs do not record. Where the true change does not beat the other family on
held-out error, no search that scores on held-out error can tell the two apart on such runs.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from furuta_bench.analysis import residual as rs
from furuta_bench.analysis import weakform as wf
from furuta_bench.sim.closedloop_runs import pair_scenarios, tape_run
from furuta_bench.sim.lockstep import simulate
from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams

FRICTION = FrictionParams()
TRUE_CHANGE = 'true_level_change'
rs.register(rs.Effect(
    TRUE_CHANGE, "the plant's own friction times (k − 1)/k (this benchmark's oracle)",
    lambda s, p: ((), np.zeros((len(s), 0))), applies=lambda k: False,
    weak=lambda s, p: (('true',), s.signals['true_level_change'][:, None])))
FAMILIES = (('nothing', []), ('true change', [rs.Added(TRUE_CHANGE, None)]),
            ('friction_level', [rs.Added('friction_level', None)]),
            ('motor_gain_error', [rs.Added('motor_gain_error', None)]))


def levels(k: float) -> dict:
    """The arm's Coulomb and stiction levels k× Table C.2's."""
    return {f'plant_friction.{n}': k * getattr(FRICTION, n)
            for n in ('F_c_pos', 'F_c_neg', 'F_s_pos', 'F_s_neg')}


def mean_command(tape, decimate: int, n: int) -> np.ndarray:
    """The loop's command averaged over each recorded sample's period [Nm]."""
    a = tape.arm_torque
    whole = len(a) // decimate * decimate
    means = a[:whole].reshape(-1, decimate).mean(axis=1)
    return np.concatenate([means, a[whole:].mean(keepdims=True)])[:n] if whole < len(a) else means[:n]


def true_change(tape, case: str, k: float) -> np.ndarray:
    """The case's change to the arm's torque balance along the run, per tape sample [Nm]."""
    if case == 'gain':  # what the drive gave beyond the command
        return tape.applied_torque - tape.arm_torque
    return tape.plant_friction * (k - 1) / k


def heldout_rms_mnm(tapes: tuple, case: str, k: float, decimate: int, averaged: bool) -> dict[str, float]:
    """Held-out RMS of the arm row [mNm] per family of FAMILIES."""
    runs = [tape_run(t, decimate=decimate, source=name)
            for t, name in zip(tapes, ('fit', 'val'), strict=True)]
    if averaged:
        for run, tape in zip(runs, tapes, strict=True):
            run.columns['torque'] = mean_command(tape, decimate, len(run.t))
    rows, _ = wf.furuta_rows(runs[:1], runs[1:], plant=FurutaParams())
    fit, val = rows['furuta_arm']
    for seg in fit + val:
        tape = tapes[0] if seg.source == 'fit' else tapes[1]
        seg.signals['true_level_change'] = np.interp(seg.signals['t'], tape.t - tape.t[0],
                                                     true_change(tape, case, k))
    return {name: 1e3 * wf.heldout_rms(fit, val, added) for name, added in FAMILIES}


def main() -> int:
    """Print the table of the module docstring."""
    print(f'{"case":<11} {"encoder, rate":<14} {"command":<14} ' + ' '.join(f'{n:>16}' for n, _ in FAMILIES)
          + '  the truth beats the other family')
    for case, k in (('level', 1.3), ('level', 1.4), ('gain', 0.15)):
        changes = levels(k) if case == 'level' else {'effects.motor_gain_error': k}
        other = 'motor_gain_error' if case == 'level' else 'friction_level'
        for counts in (4096, 2048):
            fit_sc, val_sc = pair_scenarios(None, quantization=2 * math.pi / counts)
            tapes = tuple(simulate(scenario=sc.with_changes(**changes)) for sc in (fit_sc, val_sc))
            for decimate in (10, 20):
                for averaged in (False, True):
                    rms = heldout_rms_mnm(tapes, case, k, decimate, averaged)
                    label = f'level ×{k:g}' if case == 'level' else f'gain {100 * k:+g} %'
                    print(f'{label:<11} {counts} {10000 // decimate} Hz{"":<4} '
                          f'{"period mean" if averaged else "recorded":<14} '
                          + ' '.join(f'{rms[n]:16.2f}' for n, _ in FAMILIES)
                          + f'  {"yes" if rms["true change"] < rms[other] else "NO"}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
