"""``lq_report``: LQ gain and closed-loop poles for a plant (section 3.1.3, Table C.2 weights).

Usage: ``ros2 run furuta_controller lq_report [PARAMS.yaml] [--kind discrete|continuous]
[--sample-time T] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import sys

from furuta_friction.config import ConfigError
from furuta_plant_sim.config import load_plant_params
from furuta_plant_sim.model import FurutaParams, PlantParameterError

from .lq import TABLE_C2_SAMPLE_TIME, design_lq


def main(argv: list[str] | None = None) -> int:
    """Print K and the closed-loop poles."""
    parser = argparse.ArgumentParser(prog='lq_report', description=__doc__)
    parser.add_argument('params', nargs='?', help='parameters YAML with a plant: section')
    parser.add_argument('--kind', choices=('discrete', 'continuous'), default='discrete')
    parser.add_argument('--sample-time', type=float, default=TABLE_C2_SAMPLE_TIME, help='T [s]')
    parser.add_argument('--json', action='store_true', help='print JSON')
    args = parser.parse_args(argv)
    try:
        p = load_plant_params(args.params) if args.params else FurutaParams()
        design = design_lq(p, kind=args.kind, sample_time=args.sample_time)
    except (ConfigError, PlantParameterError, ValueError) as exc:
        print(f'lq_report: {exc}', file=sys.stderr)
        return 2
    poles = [[float(z.real), float(z.imag)] for z in design.closed_loop_poles]
    if args.json:
        print(json.dumps({'kind': design.kind, 'sample_time': design.sample_time,
                          'K': design.K.tolist(), 'closed_loop_poles': poles}, indent=2))
    else:
        print(f'{design.kind} LQ, T = {design.sample_time:g} s')
        print('K =', ' '.join(f'{k:.6g}' for k in design.K))
        print('closed-loop poles:', ', '.join(f'{re:.6g}{im:+.6g}j' for re, im in poles))
    return 0


if __name__ == '__main__':
    sys.exit(main())
