"""lugre_adaptive against fixed compensation and the closed-loop observers: the tables of docs/adaptation.md.

    . env.sh && python benchmarks/bench_adaptive.py      # about 6 min on 2 cores

furuta_bench.sim.adaptive_runs on the fast runner (10 kHz): the Table C.2 loop with the plant's
forces 0.7x, 1.3x or 1.0x the estimators' nominal Table C.2 set (section 6.1.1), every scheme
starting from that set. Prints four markdown tables of Q11 (eq. 3.20, rad²) per scheme:

1. 40 s of the zero and step cycles, exact sensors, Q11 over the second 20 s; beside it LuGre
   given the plant's true forces and the share of the gap to it that each scheme closes;
2. the same with 1e-4 rad noise, 2π/4096 encoders, velocities by differences, observer feedback;
3. a drift of the whole friction of 0.5 %/s, 60 s, Q11 of the last 10 s;
4. 10 minutes of the step cycle with encoders and noise: Q11 of the last minute, and the
   adapted forces at the end and their range over the run (over nominal).
"""

from __future__ import annotations

import concurrent.futures
import sys

import numpy as np

from furuta_bench.sim.adaptive_runs import (
    SCHEMES,
    adaptive_scenario,
    force_ratios,
    gap_recovered,
    q11_between,
)
from furuta_bench.sim.lockstep import simulate
from furuta_friction.adaptation import adapted_params, checks
from furuta_friction.params import FrictionParams

NOMINAL = FrictionParams()
TRUE = 'lugre (true forces)'


def _run(job: tuple) -> tuple[float, np.ndarray, str]:
    """One run: Q11 over the span, force ratios at the end / min / max, the sets' checks.

    The checks (eq. 1.5, dissipativity) are of lugre_adaptive's set at every second of the run.
    """
    cycle, factor, scheme, duration, span, noisy, drift = job
    params = NOMINAL.scaled_forces(factor) if scheme == TRUE else NOMINAL
    model = 'lugre_freidovich' if scheme == TRUE else scheme
    tape = simulate(scenario=adaptive_scenario(cycle=cycle, plant_factor=factor, model=model,
                                               duration_s=duration, estimator_params=params,
                                               noisy=noisy, drift_per_s=drift))
    ratios = force_ratios(tape)
    verdict = ''
    if scheme == 'lugre_adaptive':  # the others' set never changes
        sets = [checks(adapted_params(NOMINAL, f)) for f in tape.estimator_forces[::10_000]]
        verdict = (f'eq. 1.5 fails at |v| <= {max(c.passive_below for c in sets):.3g} rad/s at '
                   f'worst; dissipative in {sum(c.dissipative for c in sets)} of {len(sets)} sets')
    return (q11_between(tape, *span), np.array([ratios[-1], ratios.min(axis=0), ratios.max(axis=0)]),
            verdict)


def _table(title: str, rows: list[tuple[str, float, float]], schemes: tuple[str, ...],
           duration: float, span: tuple[float, float], noisy: bool, drift: float,
           pool: concurrent.futures.Executor, gap: bool) -> dict:
    jobs = {(label, s): (cycle, factor, s, duration, span, noisy, drift)
            for label, cycle, factor in rows for s in schemes}
    results = dict(zip(jobs, pool.map(_run, jobs.values()), strict=True))
    print(f'\n{title}\n')
    head = ' | '.join(schemes) + (' | adaptive: gap closed' if gap else '')
    print(f'| case | {head} | adaptive: forces at the end / nominal |')
    print('|---|' + '---|' * (len(schemes) + (2 if gap else 1)))
    for label, _, factor in rows:
        q = {s: results[(label, s)][0] for s in schemes}
        cells = [f'{q[s]:.3e}' for s in schemes]
        if gap:
            cells.append(f'{gap_recovered(q["lugre_freidovich"], q["lugre_adaptive"], q[TRUE]):.1%}'
                         if factor != 1.0 else
                         f'cost {q["lugre_adaptive"] / q["lugre_freidovich"] - 1:+.1%}')
        end = results[(label, 'lugre_adaptive')][1][0]
        cells.append(' '.join(f'{r:.3f}' for r in end))
        print(f'| {label} | ' + ' | '.join(cells) + ' |', flush=True)
    return results


def main() -> int:
    """Print the four tables."""
    forty = [(f'{cycle} {factor}x', cycle, factor) for cycle in ('zero', 'step')
             for factor in (0.7, 1.3, 1.0)]
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as pool:
        _table('1. 40 s, exact sensors: Q11 over 20-40 s [rad²]', forty, SCHEMES + (TRUE,), 40.0,
               (20.0, 40.0), False, 0.0, pool, gap=True)
        _table('2. 40 s, 1e-4 rad noise, 2π/4096 encoders, observer feedback: Q11 over 20-40 s',
               forty, SCHEMES + (TRUE,), 40.0, (20.0, 40.0), True, 0.0, pool, gap=True)
        _table('3. friction drifting 0.5 %/s (whole friction), exact sensors: Q11 over 50-60 s',
               [('zero drift', 'zero', 1.0), ('step drift', 'step', 1.0)], SCHEMES, 60.0,
               (50.0, 60.0), False, 0.005, pool, gap=False)
        long = _table('4. 10 min of the step cycle, noise and encoders: Q11 over 540-600 s',
                      [('step 1.3x', 'step', 1.3), ('step 1.0x', 'step', 1.0)], SCHEMES, 600.0,
                      (540.0, 600.0), True, 0.0, pool, gap=False)
    print('\nlugre_adaptive over the 10 minutes, forces / nominal (F_c+ F_c- F_s+ F_s-):')
    for label in ('step 1.3x', 'step 1.0x'):
        _, (end, low, high), verdict = long[(label, 'lugre_adaptive')]
        print(f'  {label}: end {np.round(end, 3)}, min {np.round(low, 3)}, max {np.round(high, 3)}; '
              f'{verdict}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
