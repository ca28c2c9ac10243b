"""``plant_report``: constants, linearisation (eqs. 2.29-2.31) and open-loop poles of a plant.

Usage: ``ros2 run furuta_plant_sim plant_report [PARAMS.yaml] [--json]`` (defaults: Table C.2).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from furuta_friction.config import ConfigError

from .config import load_plant_params
from .model import FurutaParams, PlantParameterError, linearization


def main(argv: list[str] | None = None) -> int:
    """Print C1..C3, A_lin, B_lin and the eigenvalues of A_lin."""
    parser = argparse.ArgumentParser(prog='plant_report', description=__doc__)
    parser.add_argument('params', nargs='?', help='parameters YAML with a plant: section')
    parser.add_argument('--json', action='store_true', help='print JSON')
    args = parser.parse_args(argv)
    try:
        p = load_plant_params(args.params) if args.params else FurutaParams()
    except (ConfigError, PlantParameterError) as exc:
        print(f'plant_report: {exc}', file=sys.stderr)
        return 2
    A, B = linearization(p)
    poles = np.linalg.eigvals(A)
    result = {'parameters': p.as_dict(), 'C1': p.C1, 'C2': p.C2, 'C3': p.C3,
              'torque_limit_nm': p.torque_limit, 'A_lin': A.tolist(), 'B_lin': B.tolist(),
              'open_loop_poles': sorted(float(x.real) for x in poles)}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f'C1 = {p.C1:.6g} kg m2, C2 = {p.C2:.6g} kg m, C3 = {p.C3:.6g} kg m2, '
              f'torque limit = {p.torque_limit:.4g} Nm')
        print('A_lin =\n' + np.array2string(A, precision=5))
        print('B_lin =\n' + np.array2string(B, precision=5))
        print('open-loop poles [1/s]:', np.array2string(np.sort(poles.real), precision=4))
    return 0


if __name__ == '__main__':
    sys.exit(main())
