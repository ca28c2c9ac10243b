"""``frame_tool``: decode a captured serial stream, or encode a frame, in the bridge's format.

Usage::

    ros2 run furuta_hw_bridge frame_tool decode CAPTURE.bin      # one line per valid frame
    ros2 run furuta_hw_bridge frame_tool encode-command --seq 1 --volts 2.5
    ros2 run furuta_hw_bridge frame_tool board --port /dev/ttyACM0 --volts 1 --seconds 0.5
                                               # bring-up of an encoder board (bring_up.py)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys

from .bring_up import bring_up
from .frames import CommandFrame, FrameParser, volts_to_counts


def main(argv: list[str] | None = None) -> int:
    """Decode or encode frames."""
    parser = argparse.ArgumentParser(prog='frame_tool', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='command', required=True)
    dec = sub.add_parser('decode', help='decode a binary capture (- for stdin)')
    dec.add_argument('capture')
    enc = sub.add_parser('encode-command', help='print a command frame as hex')
    enc.add_argument('--seq', type=int, default=0)
    enc.add_argument('--volts', type=float, required=True, help='motor voltage, clamped to ±10 V')
    board = sub.add_parser('board', help='bring-up of an encoder board: identify, drive, watchdog')
    board.add_argument('--port', required=True)
    board.add_argument('--baud', type=int, default=1_000_000)
    board.add_argument('--volts', type=float, default=1.0, help='motor voltage while driving')
    board.add_argument('--seconds', type=float, default=0.5, help='how long to drive')
    args = parser.parse_args(argv)
    if args.command == 'board':
        return bring_up_board(args.port, args.baud, args.volts, args.seconds)
    if args.command == 'encode-command':
        print(CommandFrame(args.seq, volts_to_counts(args.volts)).encode().hex())
        return 0
    try:
        data = (sys.stdin.buffer.read() if args.capture == '-'
                else pathlib.Path(args.capture).read_bytes())
    except OSError as exc:
        print(f'frame_tool: {args.capture}: {exc.strerror}', file=sys.stderr)
        return 2
    stream = FrameParser()
    for frame in stream.feed(data):
        print(json.dumps({'type': type(frame).__name__, **dataclasses.asdict(frame)}))
    print(json.dumps({'frames_ok': stream.frames_ok, 'bad_crc': stream.bad_crc,
                      'bad_type': stream.bad_type, 'bytes_skipped': stream.bytes_skipped}),
          file=sys.stderr)
    return 0


def bring_up_board(port: str, baud: int, volts: float, seconds: float) -> int:
    """``frame_tool board``: bring_up on a serial port; 1 with the reason when it fails."""
    import serial

    try:
        with serial.Serial(port, baud, timeout=0.005) as line:
            bring_up(line, volts, seconds)
    except (OSError, RuntimeError, ValueError) as exc:  # serial.SerialException is an OSError
        print(f'frame_tool board: {port}: {exc}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
