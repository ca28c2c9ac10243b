"""Run one scenario on the fast lockstep runner (10 kHz, in process) and optionally record it.

Without SCENARIO it runs the thesis's setup of chapter 5: Table C.2 plant and friction, discrete
LQ, state feedback, θ0 = 0.1 rad, plant friction = the Table C.2 LuGre set. The bag has the topics
and types of the topic contract (plus /furuta/sim/true_state). With --json the error matrix Q of
eq. 3.20 over the cycle window is printed as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import yaml

from furuta_bench.sim.scenario import Scenario, load_scenario, with_plant_file
from furuta_controller.references import CYCLES
from furuta_friction.config import ConfigError
from furuta_friction.estimators import MODEL_NAMES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta sim``."""
    parser.add_argument('scenario', nargs='?', help='scenario YAML (default: the thesis setup)')
    parser.add_argument('--plant', metavar='PLANT.yaml',
                        help="a plant_sim parameters file (furuta identify --plant-out): its plant:, "
                        'plant_friction: and effects: replace the scenario\'s; the LQ is designed for it')
    parser.add_argument('--friction', choices=MODEL_NAMES, metavar='MODEL',
                        help=f'friction estimator model: {", ".join(MODEL_NAMES)}')
    parser.add_argument('--cycle', choices=CYCLES, help='reference cycle')
    parser.add_argument('--duration', type=float, metavar='S',
                        help='run length [s]; the cycle window then spans the whole run')
    parser.add_argument('--bag', metavar='OUT', help='write a rosbag2 bag to this directory')
    parser.add_argument('--decimate', type=int, default=1, metavar='N',
                        help='write every N-th sample (default 1: full rate)')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    parser.add_argument('--backend', choices=('auto', 'compiled', 'python'), default='auto')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='change one scenario field by dotted path, value in YAML, e.g. '
                        'seed=3 or sensor.noise_std=[1e-4,0,1e-4,0] (repeatable)')
    parser.add_argument('--repeat', type=int, default=0, metavar='R',
                        help='repeat index written to the cycle markers (default 0)')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')


def _numbers(value: object) -> object:
    """YAML 1.1 reads 1e-3 (no dot) as a string; on the command line it means the number."""
    if isinstance(value, list):
        return [_numbers(v) for v in value]
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def build_scenario(args: argparse.Namespace) -> Scenario:
    """Scenario from the file (or defaults) with the command-line overrides applied."""
    scenario = load_scenario(args.scenario) if args.scenario else Scenario()
    if args.plant:
        scenario = with_plant_file(scenario, args.plant)
    changes: dict[str, object] = {}
    if args.friction:
        changes['estimator.model'] = args.friction
    if args.cycle:
        changes['cycle.kind'] = args.cycle
    if args.duration is not None:
        changes['duration'] = args.duration
        changes['cycle.duration'] = max(args.duration - scenario.cycle.start, 1e-9)
    for item in args.set:
        key, sep, value = item.partition('=')
        if not sep or not key:
            raise ValueError(f'--set {item!r}: expected KEY=VALUE')
        changes[key] = _numbers(yaml.safe_load(value))
    return scenario.with_changes(**changes) if changes else scenario


def main(args: argparse.Namespace) -> int:
    """Simulate, print Q, write the bag."""
    from furuta_bench.sim.lockstep import simulate  # import here: --help stays fast

    try:
        scenario = build_scenario(args)
    except (ConfigError, ValueError) as exc:
        print(f'furuta sim: {exc}', file=sys.stderr)
        return 2
    started = time.perf_counter()
    tape = simulate(scenario=scenario, backend=args.backend)
    wall = time.perf_counter() - started
    Q = tape.error_matrix()
    result = {'scenario': scenario.name, 'model': scenario.estimator.model,
              'cycle': scenario.cycle.kind, 'duration_s': scenario.duration,
              'sample_time_s': scenario.sample_time, 'Q': Q.tolist(), 'Q11': float(Q[0, 0]),
              'wall_s': round(wall, 3), 'real_time_factor': round(scenario.duration / wall, 1)}
    if args.bag:
        from furuta_bench.bags.bagio import write_tape
        try:
            write_tape(tape, args.bag, decimate=args.decimate, storage=args.storage,
                       repeat=args.repeat)
        except (ValueError, OSError) as exc:
            print(f'furuta sim: --bag {args.bag}: {exc}', file=sys.stderr)
            return 2
        result['bag'] = args.bag
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{result['scenario']}: {result['model']} on {result['cycle']}, "
              f"{scenario.duration:g} s in {wall:.2f} s: Q11 = {result['Q11']:.4e} rad^2"
              + (f", bag {args.bag}" if args.bag else ''))
    return 0
