r"""Close the loop in one command: effect → bags → residual → extended model → cycles, Q11 before/after.

    furuta closeloop --effect ripple_amplitude=0.003 ripple_harmonic=12 --out out/cl
    furuta closeloop --plant plant_sim.yaml --runner graph --out out/cl_graph --json

The plant carries the effects (``--effect`` PlantEffects fields, or the ``effects:`` section of a
plant_sim parameters file); nobody tells the loop. A fit and a validation run are recorded, ``furuta
residual`` searches them, its extended model (``OUT/extended.yaml``, a ROS 2 parameters file) is
loaded by the friction estimator and the controller, and the zero, step and chirp cycles are run
again: Q11 (eq. 3.20) on the plant without the effect (clean), with it and the loop as it was
(before), and with the extended model (after). ``--runner fast`` (default) is the 10 kHz lockstep
runner, ``--runner graph`` the nodes, bench and recorder on the lockstep graph (a few minutes).
Steps in furuta_bench/analysis/closeloop.py.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

from furuta_bench.analysis.dataio import DataError, parse_values
from furuta_friction.config import read_yaml_section
from furuta_plant_sim.plant import PlantEffects


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of `furuta closeloop`."""
    from furuta_bench.analysis.closeloop import RUNNERS
    from furuta_friction.estimators import MODEL_NAMES
    parser.add_argument('--effect', nargs='+', metavar='NAME=VALUE', default=[],
                        help='plant effects nobody declares (furuta_plant_sim PlantEffects fields)')
    parser.add_argument('--plant', metavar='PLANT.yaml', help="a plant_sim parameters file's effects:")
    parser.add_argument('--runner', choices=RUNNERS, default='fast')
    parser.add_argument('--scheme', choices=MODEL_NAMES, default='lugre_freidovich',
                        help='the friction model of the loop (default lugre_freidovich)')
    parser.add_argument('--out', metavar='DIR', default='out/closeloop', help='bags and extended.yaml')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--cycle-s', type=float, default=20.0, metavar='S',
                        help='length of each zero, step and chirp cycle [s] (default 20)')
    parser.add_argument('--fit-chirps', type=int, default=3, metavar='N',
                        help='20 s chirps in the fit run (default 3)')
    parser.add_argument('--json', action='store_true')


def format_result(result: dict) -> str:
    """What was found, which part took it, Q11 per cycle."""
    from furuta_bench.analysis.residual_report import format_furuta
    lines = [f'plant effects: {result["effects"] or "none"} ({result["runner"]} runner)',
             format_furuta(result['report']), 'loop parts that took the effects up:']
    comp = result['extended_model']['compensation']
    for c in comp:
        what = (', '.join(f'{k} = {v:.4g}' for k, v in c['parameters'].items())
                if 'parameters' in c else c['why'])
        lines.append(f'  {c["effect"]} -> {c["part"]}: {what}')
    if not comp:
        lines.append('  none (nothing was added)')
    lines.append(f'extended model: {result["extended_yaml"]}')
    lines.append(f'{"cycle":<7}{"Q11 clean":>12}{"before":>12}{"after":>12}  [rad², eq. 3.20; '
                 'before and after against clean]')
    for cycle, q in result['q11'].items():
        rel = [100 * (q[k] / q['clean'] - 1) for k in ('before', 'after')]
        lines.append(f'{cycle:<7}{q["clean"]:>12.4e}{q["before"]:>12.4e}{q["after"]:>12.4e}  '
                     f'{rel[0]:+.1f} % -> {rel[1]:+.1f} %')
    return '\n'.join(lines)


def main(args: argparse.Namespace) -> int:
    """Parse the effects, run the chain, print the result."""
    from furuta_bench.analysis.closeloop import close_the_loop
    from furuta_bench.analysis.residual_report import furuta_json
    from furuta_bench.sim.graph_runs import GraphRunError
    try:
        effects = dict(read_yaml_section(pathlib.Path(args.plant), 'effects')) if args.plant else {}
        effects.update(parse_values(args.effect, '--effect'))
        PlantEffects.from_mapping(effects)  # refuses a bad name or value, naming it
        result = close_the_loop(effects=effects, out_dir=args.out, runner=args.runner,
                                scheme=args.scheme, seed=args.seed, cycle_s=args.cycle_s,
                                fit_chirps=args.fit_chirps)
    except (DataError, GraphRunError, ValueError, OSError) as exc:
        print(f'furuta closeloop: {exc}', file=sys.stderr)
        return 2
    for problem in result['problems']:
        print(f'furuta closeloop: {problem}', file=sys.stderr)
    if args.json:
        doc = {k: v for k, v in result.items() if k != 'report'}
        doc['report'] = furuta_json(result['report'])
        print(json.dumps(doc, indent=1, default=float))
    else:
        print(format_result(result))
    return 0
