"""Swing-up from the pendulum hanging at rest, for every friction model: catch time, arm travel, energy.

    . env.sh && python benchmarks/bench_swingup.py      # about 1.5 min on 2 cores

furuta_bench.sim.swingup_runs: Table C.2 plant and friction on the fast runner (10 kHz), θ = π
at rest, swing-up (excitation, energy law 3.3-3.11, catch, LQ) with each model compensating;
exactly at rest (one run) and with the main job's sensor noise and 2π/4096 encoders (5 seeds).
Per model: time to catch (|θ| < 0.1 rad held for the rest of the 15 s run, at least 5 s), peak
|φ|, and ∫u² dt of the command. Prints a markdown table.
"""

from __future__ import annotations

import statistics
import sys

from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.swingup_runs import swing_up_result, swing_up_scenario
from furuta_friction.estimators import MODEL_NAMES

SEEDS = range(5)


def main() -> int:
    """Run every model, print the table."""
    print('| model | from exact rest: catch [s], peak \\|φ\\| [rad], ∫u² dt [N²m²s] | with noise and '
          '2π/4096 encoders, 5 seeds: catch mean (max) [s], peak \\|φ\\| max, ∫u² dt mean |')
    print('|---|---|---|')
    for model in MODEL_NAMES:
        exact = swing_up_result(simulate(scenario=swing_up_scenario(model, noisy=False)))
        noisy = [swing_up_result(simulate(scenario=swing_up_scenario(model, noisy=True, seed=k)))
                 for k in SEEDS]
        catches = [r.catch_s for r in noisy]
        print(f'| {model} | {exact.catch_s:.2f}, {exact.peak_arm_rad:.2f}, {exact.control_energy:.4f} | '
              f'{statistics.mean(catches):.2f} ({max(catches):.2f}), '
              f'{max(r.peak_arm_rad for r in noisy):.2f}, '
              f'{statistics.mean(r.control_energy for r in noisy):.4f} |', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
