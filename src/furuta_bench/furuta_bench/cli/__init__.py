"""The ``furuta`` command-line tool: one entry point, one subcommand per job.

Each subcommand lives in its own module with ``add_arguments(parser)`` and ``main(args)``; this
file only wires them together, so ``furuta SUBCOMMAND --help`` works for every one of them.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: subcommand -> (module, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    'run': ('furuta_bench.cli.run', 'start an executable of a package, the way `ros2 run` does'),
    'launch': ('furuta_bench.cli.launch', "run a package's YAML launch file, as `ros2 launch` does"),
    'sim': ('furuta_bench.cli.sim', 'run a scenario on the fast lockstep runner, record a bag'),
    'sweep': ('furuta_bench.cli.sweep', 'run many scenarios in parallel, one bag and JSON each'),
    'param': ('furuta_bench.cli.param', 'get, set, list parameters of a running node (as ros2 param)'),
    'topic': ('furuta_bench.cli.topic', "list a running graph's topics, echo one, measure its rate "
              '(as ros2 topic)'),
    'node': ('furuta_bench.cli.node', "list a running graph's nodes (as ros2 node list)"),
    'bag': ('furuta_bench.cli.bag', 'record a crash-safe bag, play one back, or inspect one'),
    'score': ('furuta_bench.cli.score', 'Q (eq. 3.20-3.21) per cycle window and scheme from bags'),
    'identify': ('furuta_bench.cli.identify', 'friction parameters from recorded runs (chapter 4)'),
    'predict': ('furuta_bench.cli.predict', "a rig's recorded episodes predicted in closed loop, scored"),
    'residual': ('furuta_bench.cli.residual', 'find the effect the model lacks, add it, error before/after'),
    'view': ('furuta_bench.cli.view', 'the running graph live in the Foxglove app (3D pendulum, plots)'),
    'closeloop': ('furuta_bench.cli.closeloop', 'effect -> bags -> residual -> extended model -> '
                  'cycles: Q11 before/after'),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """Parser with every subcommand registered; with ``only``, just that one's module is imported.

    A subcommand's module may import the whole numerical stack (numpy, scipy, numba kernels):
    importing all of them takes 1.6 s on an idle 2-core machine, several times a ``furuta param
    get`` whose own work is one service round trip.
    """
    parser = argparse.ArgumentParser(
        prog='furuta', description='furuta_ws: friction-compensation experiments on a Furuta '
        'pendulum (ROS 2 Jazzy). Run `furuta SUBCOMMAND --help` for details.')
    sub = parser.add_subparsers(dest='command', metavar='SUBCOMMAND', required=True)
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        if only is not None and name != only:
            sub.add_parser(name, help=help_text)
            continue
        module = importlib.import_module(module_name)
        sub_parser = sub.add_parser(name, help=help_text, description=module.__doc__)
        module.add_arguments(sub_parser)
        sub_parser.set_defaults(handler=module.main)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` and run the subcommand; returns the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    only = argv[0] if argv and argv[0] in SUBCOMMANDS else None
    args = build_parser(only).parse_args(argv)
    return int(args.handler(args) or 0)


if __name__ == '__main__':
    sys.exit(main())
