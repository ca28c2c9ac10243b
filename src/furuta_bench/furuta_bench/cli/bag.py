"""Record, play and inspect bags: `furuta bag record|play|info`.

    furuta bag record [TOPICS...] -o OUT [--storage mcap|sqlite3] [--segment 0.5]
    furuta bag play BAG [--rate X] [--topics T...] [--clock] [--wait S]
    furuta bag info BAG

`record` writes a crash-safe bag (a segment committed every S seconds; a SIGKILL loses at most
the last S). `info` reads any rosbag2 bag, complete or not, and says which it is.
"""

from __future__ import annotations

import argparse
import sys

from furuta_bench.bags.arguments import add_play_arguments, add_record_arguments
from furuta_bench.bags.bagread import BagError, read_bag


def describe(path: str) -> tuple[list[str], bool]:
    """Lines describing a bag, and whether it is complete; raises BagError if it is none."""
    bag = read_bag(path)
    lines = [f'bag:      {path}']
    times = [td.times() for td in bag.topics.values() if td.count]
    if times:
        t0 = min(int(t.min()) for t in times)
        t1 = max(int(t.max()) for t in times)
        lines.append(f'duration: {(t1 - t0) * 1e-9:.3f} s (log time {t0 * 1e-9:.3f} .. {t1 * 1e-9:.3f} s)')
    lines.append(f'messages: {bag.count()}' + (f' (metadata.yaml lists {bag.metadata_count})'
                                                if bag.metadata_count not in (None, bag.count()) else ''))
    for topic in sorted(bag.topics):
        td = bag.topics[topic]
        lines.append(f'  {topic:<32} {td.msgtype:<40} {td.count:>9}')
    if bag.complete:
        lines.append('status:   complete')
    else:
        lines.append('status:   INCOMPLETE')
        lines.extend(f'  - {p}' for p in bag.problems)
    return lines, bag.complete


def info(args: argparse.Namespace) -> int:
    """Print the description; 0 for a readable bag (complete or not), 1 for none."""
    try:
        lines, _ = describe(args.bag)
    except BagError as exc:
        print(f'furuta bag info: {exc}', file=sys.stderr)
        return 1
    print('\n'.join(lines))
    return 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Subcommands record, play, info."""
    sub = parser.add_subparsers(dest='bag_command', metavar='record|play|info', required=True)
    rec = sub.add_parser('record', help='record topics of a running graph into a crash-safe bag')
    add_record_arguments(rec)
    rec.set_defaults(bag_handler=_record)
    play = sub.add_parser('play', help='republish a bag with its recorded timing')
    add_play_arguments(play)
    play.set_defaults(bag_handler=_play)
    inf = sub.add_parser('info', help='topics, counts, duration; says if the bag is incomplete')
    inf.add_argument('bag')
    inf.set_defaults(bag_handler=info)


def _record(args: argparse.Namespace) -> int:
    from furuta_bench.bags.recorder_node import record  # rclpy only when recording
    return record(args)


def _play(args: argparse.Namespace) -> int:
    from furuta_bench.bags.player_node import play
    return play(args)


def main(args: argparse.Namespace) -> int:
    """Dispatch."""
    return args.bag_handler(args)
