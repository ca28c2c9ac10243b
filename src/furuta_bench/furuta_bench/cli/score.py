"""Score test-cycle bags offline: `furuta score BAG... [--json] [--plot OUT.png]`.

For every /furuta/cycle window in the bags (from the node graph's recorder or from `furuta sim`):
Q of eq. 3.20 on /furuta/measured_state against /furuta/reference; per cycle and scheme, Q11 mean
and sample standard deviation over the repeats (eq. 3.21); between schemes, Welch's t-test on
log Q11. Bad input (not a bag, a truncated one, a topic missing, an empty window) gets one line on
stderr naming what is wrong, and the rest is scored. Exit status: 0 all scored, 1 something could
not be scored, 2 nothing could.
"""

from __future__ import annotations

import argparse
import json
import sys

from furuta_bench.analysis import score


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta score``."""
    parser.add_argument('bags', nargs='+', metavar='BAG', help='bag directories')
    parser.add_argument('--json', action='store_true', help='print the scores as JSON on stdout')
    parser.add_argument('--plot', metavar='OUT.png', help='bar chart of Q11 per cycle and scheme')
    parser.add_argument('--state-topic', default=score.STATE_TOPIC,
                        help=f'state scored against the reference (default {score.STATE_TOPIC})')


def main(args: argparse.Namespace) -> int:
    """Score, print, plot."""
    report = score.score_bags(args.bags, state_topic=args.state_topic)
    for p in report.problems:
        print(f'furuta score: {p}', file=sys.stderr)
    if not report.windows:
        print('furuta score: nothing could be scored', file=sys.stderr)
        return 2
    if args.json:
        json.dump(report.mapping(), sys.stdout, indent=1)
        print()
    else:
        print(report.table())
    if args.plot:
        score.plot_groups(report.groups, args.plot)
        print(f'furuta score: plot written to {args.plot}', file=sys.stderr)
    return 1 if report.problems else 0
