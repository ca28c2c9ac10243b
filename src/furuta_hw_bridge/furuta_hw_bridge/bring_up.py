"""Bring-up of an encoder board without ROS: identify it, drive the motor briefly, time the watchdog.

``frame_tool board --port /dev/ttyACM0 --volts 1.0 --seconds 0.5`` (docs/firmware.md, steps 2-5):
asks for the info frame, then sends a voltage command every 10 ms for ``seconds`` and prints a
line every 0.1 s with φ, θ (θ = π hanging) and the flags; then stops sending and says how long
after the last command the board flagged its output zeroed, and what φ and θ did meanwhile. The
port is anything with ``read(n)`` and ``write(bytes)`` (pyserial here, a pty in the tests).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Protocol

from .bridge import board_description, identify_board
from .frames import FLAG_ESTOP, FLAG_WATCHDOG, EncoderSensorFrame, FrameParser, InfoFrame, VoltageCommandFrame


class Port(Protocol):
    """The two calls of a serial port this uses."""

    def read(self, size: int) -> bytes:
        """Up to ``size`` bytes, waiting at most the port's timeout."""

    def write(self, data: bytes) -> int | None:
        """Queue ``data`` for sending."""


@dataclasses.dataclass
class BringUpResult:
    """What one bring-up run saw."""

    board: InfoFrame
    phi_start_rad: float
    phi_end_rad: float
    theta_start_rad: float
    theta_min_rad: float
    theta_max_rad: float
    watchdog_after_s: float | None  # last command -> first frame flagged zeroed; None: never
    estop_seen: bool


def bring_up(port: Port, volts: float, seconds: float, *, info_wait_s: float = 3.0,
             say: Callable[[str], None] = print, clock: Callable[[], float] = time.monotonic
             ) -> BringUpResult:
    """Identify the board, drive ``volts`` for ``seconds``, then wait for its watchdog.

    Raises RuntimeError when no encoder board answers within ``info_wait_s``.
    """
    board = identify_board(lambda: port.read(64), port.write, info_wait_s, clock=clock)
    if board is None:
        raise RuntimeError(f'no info frame within {info_wait_s:g} s: not an encoder board (or not '
                           'running the reference firmware)')
    say(board_description(board))
    arm_rad, pend_rad = board.rad_per_count
    parser = FrameParser()
    samples: list[tuple[float, EncoderSensorFrame]] = []
    last_sent = [math.nan]  # when the last command went out

    def read_for(duration_s: float, command_mv: int | None) -> None:
        end, next_command, next_line = clock() + duration_s, clock(), clock()
        while (now := clock()) < end:
            if command_mv is not None and now >= next_command:
                port.write(VoltageCommandFrame(len(samples) & 0xFFFF, command_mv).encode())
                last_sent[0] = now
                next_command = now + 0.01
            got = parser.feed(port.read(64))
            samples.extend((clock(), f) for f in got if isinstance(f, EncoderSensorFrame))
            if samples and now >= next_line:
                f = samples[-1][1]
                say(f'phi {f.arm_counts * arm_rad:+.4f} rad  theta {f.pendulum_counts * pend_rad:.4f} rad'
                    f'  flags {"watchdog " if f.flags & FLAG_WATCHDOG else ""}'
                    f'{"e-stop" if f.flags & FLAG_ESTOP else ""}')
                next_line = now + 0.1

    read_for(0.05, None)  # a sample at rest first
    if not samples:
        raise RuntimeError('the board answered but sends no sensor frames')
    first = samples[-1][1]
    read_for(seconds, int(round(volts * 1e3)))
    last_command, driven = last_sent[0], len(samples)
    read_for(0.2 + board.watchdog_ms / 1e3, None)
    zeroed = next((t for t, f in samples[driven:] if f.flags & FLAG_WATCHDOG), None)
    thetas = [f.pendulum_counts * pend_rad for _, f in samples]
    result = BringUpResult(board, first.arm_counts * arm_rad, samples[-1][1].arm_counts * arm_rad,
                           first.pendulum_counts * pend_rad, min(thetas), max(thetas),
                           None if zeroed is None else zeroed - last_command,
                           any(f.flags & FLAG_ESTOP for _, f in samples))
    say(f'phi {result.phi_start_rad:+.4f} -> {result.phi_end_rad:+.4f} rad, theta from '
        f'{result.theta_start_rad:.4f} within [{result.theta_min_rad:.4f}, {result.theta_max_rad:.4f}] rad')
    say('watchdog: never flagged' if zeroed is None else
        f'watchdog: output zero {result.watchdog_after_s * 1e3:.1f} ms after the last command '
        f'(the board\'s watchdog: {board.watchdog_ms} ms)')
    return result
