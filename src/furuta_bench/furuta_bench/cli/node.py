"""The nodes of a running graph, as `ros2 node list` prints them: `furuta node list`.

Hidden nodes (a name starting with an underscore, such as this command's own) are left out
unless ``-a``; one full name a line, sorted. Seeing none after ``--spin-time``, it waits up to
5 s more for the graph's first announcement (:func:`furuta_bench.cli.topic.discover`).
"""

from __future__ import annotations

import argparse

DISCOVERY_S = 1.5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta node``."""
    sub = parser.add_subparsers(dest='verb', metavar='VERB', required=True)
    listing = sub.add_parser('list', help='the nodes the graph shows')
    listing.add_argument('-a', '--all', action='store_true', help='hidden nodes too')
    listing.add_argument('--spin-time', type=float, default=DISCOVERY_S,
                         help=f'seconds to discover the graph first ({DISCOVERY_S})')


def full_names(names_and_namespaces: list[tuple[str, str]], *, hidden: bool) -> list[str]:
    """``/namespace/name`` of each node, sorted, without the hidden ones unless asked."""
    out = {f'{ns.rstrip("/")}/{name}' for name, ns in names_and_namespaces
           if hidden or not name.startswith('_')}
    return sorted(out)


def main(args: argparse.Namespace) -> int:
    """Discover for ``--spin-time`` seconds, print the names."""
    from rclpy.executors import ExternalShutdownException

    from furuta_bench.cli.topic import discover, hidden_node
    try:
        with hidden_node('node') as (node, executor):
            discover(executor, args.spin_time, lambda: full_names(
                node.get_node_names_and_namespaces(), hidden=False))
            for name in full_names(node.get_node_names_and_namespaces(), hidden=args.all):
                print(name)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
