"""Run a package's YAML launch file the way `ros2 launch PKG FILE name:=value` does.

The file is looked up in ``share/<PKG>/launch`` (or given as a path); each node starts as its own
process, its output prefixed with its name and kept in ``--log-dir``; Ctrl-C stops them all in
reverse order. ros2launch is not installable from the registries this workspace uses, so this
runs the subset of the YAML launch format the project's files use (furuta_bench.launching) and
refuses anything else by name. On a stock Jazzy `ros2 launch` runs the same files.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

from ..launching.description import LaunchFileError, load_launch_file, package_share, parse_launch_arguments
from ..launching.supervisor import Supervisor
from .run import find_executable


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta launch``."""
    parser.add_argument('package', help='package holding the launch file (or a path to the file, '
                        'then FILE is the first argument)')
    parser.add_argument('file', nargs='?', help='launch file name in share/<package>/launch')
    parser.add_argument('arguments', nargs='*', metavar='name:=value', help='launch arguments')
    parser.add_argument('--log-dir', type=pathlib.Path,
                        help='node logs (default log/launch/<time>)')
    parser.add_argument('--show-args', action='store_true',
                        help='list the arguments the file declares and exit')


def resolve_file(package: str, file: str | None) -> tuple[pathlib.Path, list[str]]:
    """(launch file, arguments that were in FILE's place) for ``PACKAGE FILE`` or ``PATH``."""
    as_path = pathlib.Path(package)
    if as_path.suffix == '.yaml' and as_path.is_file():
        return as_path, [file] if file else []
    if not file:
        raise LaunchFileError(f'{package}: give the launch file, e.g. furuta launch {package} '
                              'sim_graph.launch.yaml')
    path = package_share(package) / 'launch' / file
    if not path.is_file():
        folder = path.parent
        present = sorted(p.name for p in folder.glob('*.launch.yaml')) if folder.is_dir() else []
        raise LaunchFileError(f'no launch file {file!r} in package {package!r}; found: '
                              f'{", ".join(present) or "none"}')
    return path, []


def main(args: argparse.Namespace) -> int:
    """Read the launch file, run its nodes until they end or Ctrl-C."""
    try:
        path, more = resolve_file(args.package, args.file)
        plan = load_launch_file(path, parse_launch_arguments([*more, *args.arguments]))
    except LaunchFileError as exc:
        print(f'furuta launch: {exc}', file=sys.stderr)
        return 2
    if args.show_args:
        for name, description in sorted(plan.declared.items()):
            print(f'{name}: {description}')
        return 0
    log_dir = args.log_dir or pathlib.Path('log') / 'launch' / time.strftime('%Y-%m-%d-%H-%M-%S')
    supervisor = Supervisor(plan.nodes, resolve=find_executable, log_dir=log_dir)
    supervisor.say(f'{path.name}: {len(plan.nodes)} nodes, logs in {log_dir}')
    return supervisor.run()
