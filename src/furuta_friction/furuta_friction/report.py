"""``friction_report``: steady-state map and passivity / dissipativity of a friction parameter set.

Usage: ``ros2 run furuta_friction friction_report [PARAMS.yaml] [--json]`` (defaults: Table C.2).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import lugre
from .config import ConfigError, load_friction_params
from .params import FrictionParameterError, FrictionParams


def report(p: FrictionParams, velocities: np.ndarray) -> dict[str, object]:
    """Steady-state friction (eq. 4.8) and the verdicts of eq. 1.5 and section 5.2 per velocity."""
    passive = lugre.passivity_report(p, velocities)
    dissipative = lugre.dissipativity_report(p, velocities)
    return {
        'parameters': p.as_dict(),
        'passivity_bound_sigma_1': {'pos': lugre.passivity_bound(p, 'pos'),
                                    'neg': lugre.passivity_bound(p, 'neg')},
        'rows': [{'velocity_rad_s': float(v), 'steady_state_nm': float(f),
                  'sigma_1_v': float(s), 'passive': bool(ok_p), 'dissipative': bool(ok_d)}
                 for v, f, s, ok_p, ok_d in zip(velocities, lugre.steady_state_force(velocities, p),
                                                passive['sigma_1_v'], passive['passive'],
                                                dissipative['dissipative'], strict=True)],
    }


def main(argv: list[str] | None = None) -> int:
    """Print the report as a table or JSON."""
    parser = argparse.ArgumentParser(prog='friction_report', description=__doc__)
    parser.add_argument('params', nargs='?', help='parameters YAML with a friction: section')
    parser.add_argument('--json', action='store_true', help='print JSON')
    args = parser.parse_args(argv)
    try:
        p = load_friction_params(args.params) if args.params else FrictionParams()
    except (ConfigError, FrictionParameterError) as exc:
        print(f'friction_report: {exc}', file=sys.stderr)
        return 2
    velocities = np.array([-1.0, -0.1, -0.04, -0.01, -0.001, 0.0, 0.001, 0.01, 0.04, 0.1, 1.0])
    result = report(p, velocities)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"passivity (eq. 1.5) needs sigma_1(v) <= {result['passivity_bound_sigma_1']}")
    print(f"{'v [rad/s]':>10} {'F_ss [Nm]':>11} {'sigma_1(v)':>11} passive dissipative")
    for row in result['rows']:
        print(f"{row['velocity_rad_s']:>10.3g} {row['steady_state_nm']:>11.5f} "
              f"{row['sigma_1_v']:>11.4g} {str(row['passive']):>7} {str(row['dissipative']):>11}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
