"""Command-line arguments of the recorder and the player, shared by their nodes and `furuta bag`.

Kept apart from both so that ``furuta bag --help`` needs no rclpy and the nodes need no CLI.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable


def add_record_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta bag record``."""
    parser.add_argument('topics', nargs='*', help='topics to record (default: the topic contract)')
    parser.add_argument('-o', '--output', required=True, help='bag directory to create')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    parser.add_argument('--segment', type=float, default=0.5, metavar='S',
                        help='commit a segment every S seconds: about the most a crash loses '
                        '(default 0.5, so that a crash loses under 1 s)')
    parser.add_argument('--use-sim-time', action='store_true', help='log times from /clock')
    parser.add_argument('--node-name', default='recorder',
                        help="the recorder node's name (default recorder; the bench's is <bench>_recorder)")


def add_play_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta bag play``."""
    parser.add_argument('bag', help='bag directory')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1: recorded timing)')
    parser.add_argument('--topics', nargs='+', help='only these topics (default: all in the bag)')
    parser.add_argument('--clock', action='store_true', help='publish /clock with the log time')
    parser.add_argument('--wait', type=float, default=0.0, metavar='S',
                        help='wait up to S seconds for a subscriber on every topic before playing')
    parser.add_argument('--settle', type=float, default=0.5, metavar='S',
                        help='with --wait, S seconds more once subscribers matched, before the '
                             'first message: the reader side of a match completes after the '
                             "writer's, and what is sent in between is dropped (default 0.5)")


def parse_node_arguments(prog: str, description: str | None,
                         add: Callable[[argparse.ArgumentParser], None],
                         argv: list[str] | None) -> argparse.Namespace:
    """The arguments of a console entry (``recorder``, ``player``), ROS arguments removed."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    add(parser)
    from rclpy.utilities import remove_ros_args  # the node entry points alone need rclpy
    return parser.parse_args(remove_ros_args(sys.argv if argv is None else argv)[1:])
