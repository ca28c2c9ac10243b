"""`make demo`: the friction-compensation comparison of chapters 5 and 6.2.1 on the simulated plant.

Runs the zero, step and chirp cycles (section 3.2.2) for no compensation, Coulomb, Dahl, LuGre
(Freidovich-discretised) and the closed-loop friction observers 1 and 2 on the fast lockstep runner
(10 kHz, plant with continuous Table C.2 LuGre friction, state feedback and high-gain observer
feedback), in parallel, one bag per run, and prints Q11 (eq. 3.20) per cycle and scheme, the
limit cycle without compensation, and a bar chart like Figs. 5.6-5.8.

    . env.sh && python tools/demo.py [-o OUT]
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

from furuta_bench.cmd_sweep import progress_bar
from furuta_bench.lockstep import simulate
from furuta_bench.scenario import Scenario
from furuta_bench.sweep import Sweep, SweepRun, run_sweep, write_summary

SCHEMES = ('none', 'coulomb', 'dahl', 'lugre_freidovich', 'lugre_observer_shiriaev',
           'lugre_observer_freidovich')
CYCLES = ('zero', 'step', 'chirp')
FEEDBACK = ('state', 'observer')


def limit_cycle(feedback: str) -> tuple[float, float]:
    """Peak-to-peak [rad] and frequency [Hz] of φ over the last 10 s of 40 s, no compensation."""
    tape = simulate(scenario=Scenario(duration=40.0).with_changes(**{
        'cycle.duration': 40.0, 'controller.feedback': feedback}))
    phi, v = tape.true_state[-100_000:, 0], tape.true_state[-100_000:, 1]
    signs = np.sign(v[np.abs(v) > 1e-3])
    return float(np.ptp(phi)), float(np.sum(signs[1:] != signs[:-1]) / 2 / 10.0)


def main() -> int:
    """Run, print, plot."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-o', '--output', default=f'out/demo-{time.strftime("%Y%m%d-%H%M%S")}')
    args = parser.parse_args()
    out = pathlib.Path(args.output)
    out.mkdir(parents=True, exist_ok=False)
    started = time.perf_counter()
    runs = tuple(SweepRun(f'{fb}/{cycle}/{scheme}', {'estimator.model': scheme,
                                                      'cycle.kind': cycle,
                                                      'controller.feedback': fb})
                 for fb in FEEDBACK for cycle in CYCLES for scheme in SCHEMES)
    sweep = Sweep(base=Scenario(duration=20.0), runs=runs, decimate=10)
    print(f'demo: {len(runs)} runs of 20 s at 10 kHz on the lockstep runner -> {out}',
          file=sys.stderr)
    results = {r['name']: r for r in run_sweep(sweep, out, progress=progress_bar)}
    write_summary(list(results.values()), out)
    for fb in FEEDBACK:
        print(f'\nQ11 [rad²] over the cycle window, {fb} feedback (eq. 3.20):')
        print(f"{'cycle':<6}" + ''.join(f'{s:>27}' for s in SCHEMES))
        for cycle in CYCLES:
            q = [results[f'{fb}/{cycle}/{s}']['Q11'] for s in SCHEMES]
            best = min(q[1:])
            print(f'{cycle:<6}' + ''.join(f'{v:>26.3e}{"*" if v == best else " "}' for v in q))
    print('\n* lowest with compensation. Limit cycle without compensation (last 10 s of 40 s):')
    for fb in FEEDBACK:
        p2p, freq = limit_cycle(fb)
        print(f'  {fb} feedback: φ peak-to-peak {p2p:.3f} rad at {freq:.2f} Hz')
    print(f'\nbags, results and summary.png in {out}; wall time {time.perf_counter() - started:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
