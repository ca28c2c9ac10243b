"""Closing the loop for every family: what was found, which loop part took it, Q11 before/after.

    . env.sh && python benchmarks/bench_closeloop.py                 # fast runner, about 4 min
    . env.sh && python benchmarks/bench_closeloop.py --runner graph  # the node graph, about 8 min a case
    . env.sh && python benchmarks/bench_closeloop.py --cases 'gain error +15 %' 'clean'

For each case of benchmarks/bench_residual.py (one undeclared plant effect each, the same sizes),
a voltage-driven motor's back-EMF and a drive's dead band:
``furuta closeloop``'s chain (furuta_bench.analysis.closeloop) with the loop's scheme
lugre_freidovich and the Table C.2 model: fit and validation runs, the residual search, the
extended model loaded by the friction estimator and the controller, the zero, step and chirp
cycles again. Prints one markdown row per case: the effects added, the part of the loop that
took each, and Q11 of each cycle relative to the plant without the effect (clean), before and
after. On the graph a dead time is counted in graph periods (1 ms), on the fast runner in
10 kHz samples, so both are 20 ms.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))

from bench_residual import CASES as RESIDUAL_CASES  # noqa: E402

from furuta_bench.analysis.closeloop import CYCLES, RUNNERS, close_the_loop  # noqa: E402

#: the residual benchmark's cases, a voltage-driven motor whose back-EMF (k_t k_m/R_m =
#: 0.042²/0.84) the model is not told about, and a drive's dead band
CASES = {**RESIDUAL_CASES, 'back-EMF 2.1e-3 Nm s/rad': {
    'motor_resistance_ohm': 0.84, 'motor_torque_constant': 0.042, 'motor_emf_constant': 0.042},
    'dead band 3 mNm': {'drive_dead_band_nm': 3e-3}}


def describe(result: dict) -> str:
    """Effects added with their loop part and sizes."""
    parts = []
    for c in result['extended_model']['compensation']:
        size = ', '.join(f'{k} {v:.3g}' for k, v in c.get('parameters', {}).items()
                         if not k.startswith(('F_s', 'ripple_harmonic', 'pos_harmonic')))
        parts.append(f'{c["effect"]} → **{c["part"]}**' + (f' ({size})' if size else ''))
    return '; '.join(parts) or 'nothing'


def main() -> int:
    """Run the cases, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runner', choices=RUNNERS, default='fast')
    parser.add_argument('--cases', nargs='+', choices=sorted(CASES), default=list(CASES))
    args = parser.parse_args()
    print(f'runner {args.runner}; scheme lugre_freidovich; Q11 of each cycle against the plant '
          'without the effect: before -> after')
    print('| case | added → loop part | ' + ' | '.join(CYCLES) + ' |')
    print('|---|---|' + '---|' * len(CYCLES))
    with tempfile.TemporaryDirectory() as tmp:
        for k, case in enumerate(args.cases):
            effects = dict(CASES[case])
            if args.runner == 'graph' and 'actuator_delay' in effects:
                effects['actuator_delay'] = round(effects['actuator_delay'] / 10)
            t0 = time.perf_counter()
            result = close_the_loop(effects=effects, out_dir=os.path.join(tmp, str(k)),
                                    runner=args.runner)
            cells = []
            for cycle in CYCLES:
                q = result['q11'][cycle]
                cells.append(f'{100 * (q["before"] / q["clean"] - 1):+.1f} % → '
                             f'{100 * (q["after"] / q["clean"] - 1):+.1f} %')
            print(f'| {case} | {describe(result)} | ' + ' | '.join(cells) + f' |  '
                  f'<!-- {time.perf_counter() - t0:.0f} s -->', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
