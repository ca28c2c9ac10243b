"""Serve the running graph live to the Foxglove app over a WebSocket on localhost.

The 3D pendulum (transforms of base_link, arm_link, pendulum_link and its drawn bodies) and
plots of φ, θ, the torques and the friction estimate, read from the loop's topics at a display
rate (:mod:`furuta_bench.display.view_node`). In the Foxglove app: Open connection,
``ws://localhost:PORT``. Ctrl-C stops it; the graph is not touched.

    furuta view                 # ws://127.0.0.1:8765
    furuta view --port 0        # any free port; the log line says which
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta view``."""
    parser.add_argument('--port', type=int, default=8765,
                        help='TCP port on 127.0.0.1 (0: any free one; default 8765)')
    parser.add_argument('--rate-hz', type=float, default=50.0,
                        help='messages per second on each channel, 1-200 (default 50)')


def refusal(port: int, rate_hz: float) -> str | None:
    """What is wrong with the arguments, naming it, or None."""
    if not 0 <= port <= 65535:
        return f'furuta view: --port = {port}: expected 0-65535'
    if not 1.0 <= rate_hz <= 200.0:
        return f'furuta view: --rate-hz = {rate_hz:g}: expected 1-200'
    return None


def main(args: argparse.Namespace) -> int:
    """Start the view node and spin it until Ctrl-C or SIGTERM."""
    reason = refusal(args.port, args.rate_hz)
    if reason:
        print(reason, file=sys.stderr)
        return 2
    from furuta_bench.display.view_node import FoxgloveViewNode
    from furuta_ros_support.ros_plumbing import spin
    try:
        spin(lambda: FoxgloveViewNode(port=args.port, rate_hz=args.rate_hz))
    except RuntimeError as exc:  # the server could not start (the port is taken)
        print(f'furuta view: --port = {args.port}: {exc}', file=sys.stderr)
        return 1
    return 0
