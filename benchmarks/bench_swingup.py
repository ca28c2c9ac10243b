"""Swing-up from the pendulum hanging at rest, for every friction model: catch time, arm travel, energy.

    . env.sh && python benchmarks/bench_swingup.py      # about 2 min on 2 cores

furuta_bench.sim.swingup_runs: Table C.2 plant and friction on the fast runner (10 kHz), θ = π
at rest, swing-up (excitation, energy law 3.3-3.11, catch, LQ) with each model compensating;
exactly at rest (one run) and with the main job's sensor noise and 2π/4096 encoders (5 seeds).
Per model: time to catch (|θ| < 0.1 rad held for the rest of the 15 s run, at least 5 s), peak
|φ|, and ∫u² dt of the command. Prints a markdown table without a travel limit, the same with
``arm_limit`` 0.8 rad, and a sweep of the limit for three models from exact rest.
"""

from __future__ import annotations

import statistics
import sys

from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.swingup_runs import swing_up_result, swing_up_scenario
from furuta_friction.estimators import MODEL_NAMES

SEEDS = range(5)


#: the travel limit of the second table, and the sweep of the third [rad]
ARM_LIMIT = 0.8
LIMIT_SWEEP = (0.4, 0.5, 0.6, 0.7, 0.8, 1.0)


def model_table(arm_limit: float) -> None:
    """Every model from exact rest and with noise (5 seeds), with travel limit ``arm_limit``."""
    print(f'\narm_limit = {arm_limit} rad' + (' (none)' if not arm_limit else ''))
    print('| model | from exact rest: catch [s], peak \\|φ\\| [rad], ∫u² dt [N²m²s] | with noise and '
          '2π/4096 encoders, 5 seeds: catch mean (max) [s], peak \\|φ\\| max, ∫u² dt mean |')
    print('|---|---|---|')
    for model in MODEL_NAMES:
        exact = swing_up_result(simulate(scenario=swing_up_scenario(model, noisy=False,
                                                                    arm_limit=arm_limit)))
        noisy = [swing_up_result(simulate(scenario=swing_up_scenario(
            model, noisy=True, seed=k, arm_limit=arm_limit))) for k in SEEDS]
        catches = [r.catch_s for r in noisy]
        print(f'| {model} | {exact.catch_s:.2f}, {exact.peak_arm_rad:.2f}, {exact.control_energy:.4f} | '
              f'{statistics.mean(catches):.2f} ({max(catches):.2f}), '
              f'{max(r.peak_arm_rad for r in noisy):.2f}, '
              f'{statistics.mean(r.control_energy for r in noisy):.4f} |', flush=True)


def limit_sweep() -> None:
    """Catch time and peak |φ| from exact rest against the travel limit (nan: not caught in 15 s)."""
    models = ('none', 'coulomb', 'lugre_freidovich')
    print('\n| arm_limit [rad] | ' + ' | '.join(f'{m}: catch [s], peak \\|φ\\|' for m in models) + ' |')
    print('|---|' + '---|' * len(models))
    for limit in LIMIT_SWEEP:
        cells = [swing_up_result(simulate(scenario=swing_up_scenario(m, noisy=False, arm_limit=limit)))
                 for m in models]
        print(f'| {limit} | ' + ' | '.join(f'{r.catch_s:.2f}, {r.peak_arm_rad:.2f}' for r in cells)
              + ' |', flush=True)


def main() -> int:
    """Run every model without and with a travel limit, then the sweep; print the tables."""
    model_table(0.0)
    model_table(ARM_LIMIT)
    limit_sweep()
    return 0


if __name__ == '__main__':
    sys.exit(main())
