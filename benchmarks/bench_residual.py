"""The closed-loop residual search: what each method finds on the same runs, and what it costs.

    . env.sh && python benchmarks/bench_residual.py          # about 2 min on 2 cores

Runs of furuta_bench.sim.closedloop_runs (Table C.2 plant balanced by LQ at 10 kHz, 2π/4096
encoders, device velocities, torque reported as commanded, 4 mNm PRBS dither, 1 kHz; fit on a
60 s chirp, validated on a 20 s step run), one per undeclared effect, the same as the tests'.
Side by side on each pair:

- **weak form** (kept; furuta_bench.analysis.weakform): both rows of the plant's equations as momentum
  balances against test functions, the model's friction held fixed;
- **strong form**: the same data through the inverse models that differentiate the angles
  twice (Savitzky-Golay, 20 ms): ``--kind arm --set J_arm=...`` (the arm row alone) and
  ``--kind pendulum``;
- the weak form's arm-window width, which trades the noise (and the closed-loop bias a noisy
  command brings) against how many windows stay free of sticking.

Then the cost: the weak-form search on 80 s of 1 kHz data on one core (bound: 30 s).
"""

from __future__ import annotations

import os
import statistics
import sys
import time

os.environ.setdefault('OMP_NUM_THREADS', '1')
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402

from furuta_bench.analysis import residual as rs  # noqa: E402
from furuta_bench.analysis import weakform as wf  # noqa: E402
from furuta_bench.sim.closedloop_runs import simulated_pair  # noqa: E402
from furuta_friction.params import FrictionParams  # noqa: E402
from furuta_plant_sim.model import FurutaParams  # noqa: E402

CASES = {
    'clean': {},
    'ripple 3 mNm, 12/rev': {'ripple_amplitude': 3e-3, 'ripple_harmonic': 12.0, 'ripple_phase': 1.0},
    'friction × (1 + 0.3 cos 2φ)': {'position_friction_amplitude': 0.3,
                                    'position_friction_harmonic': 2.0,
                                    'position_friction_phase': 0.5},
    'friction spot +80 % at 0.3 rad': {'friction_bump_amplitude': 0.8, 'friction_bump_center': 0.3,
                                       'friction_bump_width': 0.4},
    'drive lag 10 ms': {'actuator_lag': 0.01},
    'dead time 20 ms': {'actuator_delay': 200},
    'gain error +15 %': {'motor_gain_error': 0.15},
    'drag 2e-3 Nm s²/rad²': {'quadratic_drag': 2e-3},
    'friction drift 2 %/s': {'friction_drift_rate': 0.02},
    'pendulum viscous 1e-3': {'pendulum_viscous': 1e-3},
    'pendulum Coulomb 0.5 mNm': {'pendulum_coulomb': 5e-4, 'pendulum_coulomb_width': 0.01},
}


def describe(added: list[dict]) -> str:
    """Effects added, with their sizes (harmonics left out)."""
    if not added:
        return 'nothing'
    parts = []
    for e in added:
        size = ', '.join(f'{k}={v:.3g}' for k, v in e['physical'].items()
                         if isinstance(v, float) and not k.endswith('per_rev'))
        parts.append(f'{e["effect"]}({size})')
    return ' + '.join(parts)


def strong_form(fit, val) -> str:
    """What the inverse models that differentiate twice find on the same pair."""
    found = []
    for kind, extra in (('arm', {'J_arm': FurutaParams().J, 'friction': FrictionParams()}),
                        ('pendulum', {})):
        segs = []
        for run in (fit, val):
            r = run.slice()
            r.meta.update({'kind': kind, **extra})
            segs.append(rs.segment_of(r))
        found.append(f'{kind}: {describe(rs.find_effects([segs[0]], [segs[1]])["added"])}')
    return '; '.join(found)


def main() -> int:
    """Print the comparison, the window-width sweep and the cost."""
    plant = FurutaParams()
    print('case | weak form (kept): added, held-out RMS change of its row | strong form (d²/dt²)')
    pairs = {}
    for name, effects in CASES.items():
        fit, val = pairs[name] = simulated_pair(effects)
        rep = wf.find_furuta([fit], [val], plant=plant)
        rows = ', '.join(f'{row} {-100 * r["error_reduction"]:+.0f} %' for row, r in rep['rows'].items())
        print(f'{name} | {describe(rep["added"])} [{rows}] | {strong_form(fit, val)}')
    print('\narm half-width h | gain error +15 % reads | lag 10 ms reads | dead time 20 ms: first | clean')
    for h in (0.03, 0.05, 0.08, 0.12):
        out = []
        for name in ('gain error +15 %', 'drive lag 10 ms', 'dead time 20 ms', 'clean'):
            rep = wf.find_furuta([pairs[name][0]], [pairs[name][1]], plant=plant, arm_half_width_s=h)
            out.append(describe(rep['rows']['arm']['added'][:1]))
        print(f'{1e3 * h:.0f} ms | ' + ' | '.join(out))
    fit, val = pairs['ripple 3 mNm, 12/rev']
    seconds = float(fit.t[-1] + val.t[-1])
    times = []
    for _ in range(3):
        started = time.perf_counter()
        wf.find_furuta([fit], [val], plant=plant)
        times.append(time.perf_counter() - started)
    print(f'\ncost: {seconds:.0f} s of {1 / np.median(np.diff(fit.t)):.0f} Hz data, one core: '
          f'median {statistics.median(times):.2f} s of 3 (min {min(times):.2f} s); bound 30 s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
