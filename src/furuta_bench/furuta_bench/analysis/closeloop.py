"""The whole loop with data on the simulator: an effect nobody declared, found, added, scored.

1. the simulated arm carries position-dependent friction (section 4.2.1) that the model
   (Table C.2 friction, as identified) does not have; an excitation run is recorded;
2. ``furuta residual``'s search finds the effect and its parameters;
3. the extended model is written as the friction estimator's parameters (``pos_amplitude``,
   ``pos_harmonic``, ``pos_phase``);
4. the test cycles are re-run on the Furuta plant carrying the same effect, with the estimator's
   model as it was and as extended: Q11 (eq. 3.20) before and after.

    . env.sh && python -m furuta_bench.analysis.closeloop
"""

from __future__ import annotations

import sys

import yaml

from furuta_bench.analysis import residual as rs
from furuta_bench.analysis.identification import excitation_run
from furuta_bench.analysis.residual_report import extended_model
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario
from furuta_friction.params import FrictionParams
from furuta_plant_sim.arm import ArmEffects

#: the undeclared effect: friction × (1 + 0.4 cos(2 φ + 0.7))
PLANT_EFFECT = {'amplitude': 0.4, 'harmonic': 2.0, 'phase': 0.7}


def close_the_loop(*, model: FrictionParams | None = None, effect: dict | None = None,
                   cycles: tuple[str, ...] = ('zero', 'step', 'chirp'), seed: int = 3) -> dict:
    """Run steps 1-4; returns the residual report, the extended parameters and Q11 per cycle."""
    model = model or FrictionParams()
    e = {**PLANT_EFFECT, **(effect or {})}
    run = excitation_run(ArmEffects(friction_harmonic=e['amplitude'], friction_per_rev=e['harmonic'],
                                    friction_phase_rad=e['phase']), seed=seed)
    run.meta['friction'] = model
    fit, val = rs.split_blocks(rs.segment_of(run))
    report = rs.find_effects([fit], [val])
    ext = extended_model(report, {'friction': model})
    values = dict(ext['friction_estimator']['ros__parameters'])
    values.pop('model')
    extended = FrictionParams(**values)
    q11 = {}
    for cycle in cycles:
        base = Scenario(duration=20.0).with_changes(**{
            'cycle.kind': cycle, 'estimator.model': 'lugre_freidovich', 'estimator.params': model,
            'effects.position_friction_amplitude': e['amplitude'],
            'effects.position_friction_harmonic': e['harmonic'],
            'effects.position_friction_phase': e['phase']})
        q11[cycle] = {
            'none': float(simulate(scenario=base.with_changes(**{'estimator.model': 'none'}))
                          .error_matrix()[0, 0]),
            'before': float(simulate(scenario=base).error_matrix()[0, 0]),
            'after': float(simulate(scenario=base.with_changes(**{'estimator.params': extended}))
                           .error_matrix()[0, 0])}
    return {'report': report, 'extended_model': ext, 'extended': extended, 'q11': q11}


def main() -> int:
    """Print what was found and Q11 before and after."""
    result = close_the_loop()
    for e in result['report']['added']:
        print(f'found {e["effect"]}: ' + ', '.join(f'{k} = {v:.4g}' for k, v in e['physical'].items()))
    r = result['report']
    print(f'held-out RMS residual {r["validation_rms_before"]:.3g} -> {r["validation_rms_after"]:.3g} Nm')
    print('estimator parameters added: ' + yaml.safe_dump(
        {k: getattr(result['extended'], k) for k in ('pos_amplitude', 'pos_harmonic', 'pos_phase')},
        default_flow_style=True).strip())
    print(f'{"cycle":<7}{"Q11 none":>12}{"Q11 before":>13}{"Q11 after":>12}  (lugre_freidovich, eq. 3.20)')
    for cycle, q in result['q11'].items():
        print(f'{cycle:<7}{q["none"]:>12.3e}{q["before"]:>13.3e}{q["after"]:>12.3e}  '
              f'({100 * (1 - q["after"] / q["before"]):.0f} % lower)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
