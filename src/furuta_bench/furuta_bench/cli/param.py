"""Get, set and list parameters of a running node through the rcl_interfaces services.

Exactly what `ros2 param` does: /NODE/set_parameters, /NODE/get_parameters and
/NODE/list_parameters (and describe_parameters for the ranges). VALUE is read as YAML, like
ros2cli: ``true`` is a bool, ``3`` an integer, ``3.0`` a double, ``[1, 2]`` an array, else a
string. A refused set prints the node's reason and exits 1. As ros2cli keeps a daemon, the
calls go through a parameter daemon (:mod:`furuta_bench.cli.param_daemon`) that keeps one DDS
participant alive between commands, so a call costs a service round trip instead of a new
participant's start and discovery; ``--no-daemon`` asks from the command's own process.

    furuta param set /friction_estimator model lugre_freidovich
    furuta param get /friction_estimator sigma_0
    furuta param list /friction_estimator
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta param``."""
    parser.add_argument('verb', choices=('set', 'get', 'list', 'describe'))
    parser.add_argument('node', help='node name, e.g. /friction_estimator')
    parser.add_argument('name', nargs='?', help='parameter name (set, get, describe)')
    parser.add_argument('value', nargs='?', help='new value (set), read as YAML')
    parser.add_argument('--timeout', type=float, default=10.0, help='seconds to wait for the node')
    parser.add_argument('--no-daemon', action='store_true',
                        help='ask from this process (a new DDS participant each time, 2-6 s) '
                        'instead of the parameter daemon (furuta_bench.cli.param_daemon)')


def refusal(verb: str, name: str | None, value: str | None) -> str | None:
    """What is missing from the command line, or None."""
    if verb in ('set', 'get', 'describe') and not name:
        return f'furuta param {verb}: a parameter name is needed'
    if verb == 'set' and value is None:
        return 'furuta param set: a value is needed'
    return None


def main(args: argparse.Namespace) -> int:
    """Run the verb, through the parameter daemon unless ``--no-daemon``."""
    from furuta_bench.cli import param_daemon
    from furuta_bench.cli.param_calls import execute_here
    problem = refusal(args.verb, args.name, args.value)
    if problem:
        print(problem, file=sys.stderr)
        return 2
    request = (args.verb, args.node, args.name, args.value, args.timeout)
    answer = None if args.no_daemon else param_daemon.ask(*request)
    code, out, err = answer if answer is not None else execute_here(*request)
    sys.stdout.write(out)
    sys.stderr.write(err)
    return code
