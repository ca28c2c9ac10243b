"""How often the residual search's structure test flags the clean closed-loop runs.

    . env.sh && python benchmarks/bench_structure_false_rate.py [SEEDS]   # about 70 s for 4 seeds

furuta_bench.analysis.residual_structure.remaining_structure on the held-out residual of every clean pair
(furuta_bench.sim.closedloop_runs: Table C.2 plant balanced by LQ, a 60 s chirp to fit, a 20 s
step to validate) for seeds 0 .. SEEDS - 1 (default 4), at 1 kHz and 500 Hz, with 2π/4096 and
2π/2048 encoders. Prints each pair's verdict, then the R² tests run, the flagged ones (noise
alone flags one in STRUCTURE_FALSE_RATE = 1e-3) and the five largest R² over their limit.
"""

from __future__ import annotations

import math
import sys

from furuta_bench.analysis import weakform as wf
from furuta_bench.sim.closedloop_runs import pair_scenarios, tape_run
from furuta_bench.sim.lockstep import simulate
from furuta_plant_sim.model import FurutaParams


def main(argv: list[str]) -> int:
    """The sweep of the module docstring."""
    seeds = int(argv[0]) if argv else 4
    tests = flags = 0
    largest = []
    for counts in (4096, 2048):
        q = 2 * math.pi / counts
        for rate_hz, decimate in ((1000, 10), (500, 20)):
            for seed in range(seeds):
                fit, val = (tape_run(simulate(scenario=sc.with_changes(**{'sensor.quantization': q})),
                                     decimate=decimate, source=name)
                            for sc, name in zip(pair_scenarios(None, seed=seed), ('fit', 'validation'),
                                                strict=True))
                report = wf.find_furuta([fit], [val], plant=FurutaParams())
                for row, rep in report['rows'].items():
                    for s in rep['structure']:
                        if 'r2' in s:
                            tests += 1
                            flags += s['flagged']
                            largest.append((s['r2'] / max(s['noise_limit'], 0.05), row, s['against'],
                                            f'seed {seed}, {rate_hz} Hz, {counts} counts'))
                print(f'seed {seed}, {rate_hz} Hz, {counts} counts: {report["verdict"]}', flush=True)
    largest.sort(reverse=True)
    print(f'\n{tests} R² tests, {flags} flagged; the largest R² over its limit:')
    for ratio, row, against, where in largest[:5]:
        print(f'  {ratio:.2f}  {row} row against {against} ({where})')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
