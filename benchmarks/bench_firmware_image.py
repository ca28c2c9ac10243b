"""The Mega 2560 image under simavr: how fast the simulated MCU runs here, and timing only the image has.

    . env.sh && python benchmarks/bench_firmware_image.py      # about 1 min on 2 cores

furuta_firmware_avr (firmware/simavr) runs the image `make setup` builds, one record per 1 ms
device period, as fast as it answers (no pacing). Prints markdown tables:

1. simulated seconds per wall second, with the encoders still, at the edge rates of swing-up
   from rest (peak |φ̇|, |θ̇| of the lockstep run, Table C.2 plant) and at 20 kHz of edges;
2. the encoder interrupt's cost per edge (``--profile``: cycles from the edge on the pin to the
   handler's reti, and inside the handler), and per edge rate on the arm alone and on both
   encoders: the edges lost, the frames missing and the jitter of the device's period;
3. the time from a command frame's last byte handed to the UART to the PWM output changing.
"""

from __future__ import annotations

import math
import os
import re
import sys
import time
import tty

import numpy as np

from furuta_hw_bridge.firmware_plant import IMAGE_ENV, SIMAVR_ENV, ImageProcess
from furuta_hw_bridge.frames import EncoderSensorFrame, FrameParser, VoltageCommandFrame

CPU_HZ = 16_000_000
PERIOD_US = 1000


class Run:
    """The image with its port open, records sent back to back."""

    def __init__(self, profile: bool = False) -> None:
        self.fw = ImageProcess(os.environ[SIMAVR_ENV], os.environ[IMAGE_ENV], profile=profile)
        self.fd = os.open(self.fw.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        self.parser, self.frames, self.t_us = FrameParser(), [], 0

    def period(self, arm: int, pendulum: int, step_us: int = PERIOD_US) -> None:
        """One record of ``step_us`` (a device period, or a part of one)."""
        self.t_us += step_us
        self.fw.period(self.t_us, arm, pendulum, False)
        self.drain()

    def drain(self) -> None:
        """Take the sensor frames the port holds."""
        try:
            self.frames += [f for f in self.parser.feed(os.read(self.fd, 1 << 16))
                            if isinstance(f, EncoderSensorFrame)]
        except BlockingIOError:
            pass

    def close(self) -> str:
        """The last frames, then the board stopped; its report."""
        time.sleep(0.01)
        self.drain()
        os.close(self.fd)
        return self.fw.close()


def swing_up_edge_rates() -> tuple[float, float]:
    """Peak arm and pendulum edge rates [edges/s] of swing-up from rest, 4096 counts per turn."""
    from furuta_bench.sim.lockstep import simulate
    from furuta_bench.sim.swingup_runs import swing_up_scenario

    x = np.asarray(simulate(scenario=swing_up_scenario('lugre_freidovich', noisy=False)).true_state)
    return (float(np.abs(x[:, 1]).max()) * 4096 / (2 * math.pi),
            float(np.abs(x[:, 3]).max()) * 4096 / (2 * math.pi))


def edges_run(arm_per_period: float, pendulum_per_period: float, periods: int = 1000,
              profile: bool = False) -> tuple[float, int, int, int, float, str]:
    """Both encoders turning at these rates [edges per period].

    Returns (simulated s per wall s, arm edges lost, pendulum edges lost, frames missing,
    max |period - 1 ms| [µs], the board's report).
    """
    run = Run(profile)
    run.period(0, 0)  # the boot after the open's reset: still
    start = time.perf_counter()
    arm = pendulum = 0
    for k in range(1, periods + 1):
        arm, pendulum = round(k * arm_per_period), round(k * pendulum_per_period)
        run.period(arm, pendulum)
    wall = time.perf_counter() - start
    for _ in range(3):
        run.period(arm, pendulum)
    report = run.close()
    f = run.frames
    seqs = [x.seq for x in f]
    missing = (seqs[-1] - seqs[0] + 1) - len(seqs)
    jitter = float(np.abs(np.diff([x.device_time_us for x in f]) - PERIOD_US).max())
    return (periods * PERIOD_US * 1e-6 / wall, arm - f[-1].arm_counts,
            pendulum - (f[-1].pendulum_counts - 2048), missing, jitter, report)


def main() -> int:
    """The three tables."""
    for env in (SIMAVR_ENV, IMAGE_ENV):
        if not os.environ.get(env):
            print(f'{env} is not set: `. env.sh` after `make setup`', file=sys.stderr)
            return 2
    arm_sw, pend_sw = swing_up_edge_rates()
    print(f'swing-up from rest (lockstep, Table C.2): peak arm {arm_sw:.0f} edges/s, '
          f'pendulum {pend_sw:.0f} edges/s at 4096 counts per turn\n')

    print('| encoders | simulated s per wall s |')
    print('|---|---|')
    for name, a, p in (('still', 0, 0), ('swing-up peaks', arm_sw / 1e3, pend_sw / 1e3),
                       ('20 kHz each', 20, 20)):
        print(f'| {name} | {edges_run(a, p, periods=3000)[0]:.2f} |', flush=True)

    _, _, _, _, _, report = edges_run(5, 0, profile=True)
    m = re.search(r'encoder interrupts: (\d+), ([\d.]+) cycles mean / (\d+) max from the edge to the return '
                  r'\(([\d.]+) / (\d+) in the handler\)', report)
    n, mean, worst, handler, handler_max = m.groups()
    print(f'\nencoder interrupt, {n} arm edges at 5 kHz: {float(mean):.0f} cycles mean, {worst} max from '
          f'the edge to reti ({float(mean) / 16:.1f} / {int(worst) / 16:.1f} µs), {float(handler):.0f} '
          f'mean / {handler_max} max in the handler; 16 MHz / {float(mean):.0f} = '
          f'{CPU_HZ / float(mean) / 1e3:.0f} k edges/s would leave nothing for the loop\n')

    # both encoders at one rate: their edges come at the same cycles, the worst case of two
    print('| edges per second | arm alone: lost, frames missing, max period jitter [µs] | both encoders: '
          'lost (arm, pendulum), frames missing, max jitter [µs] |')
    print('|---|---|---|')
    for rate_khz in (10, 20, 40, 60, 80, 100, 120):
        _, a_lost, _, a_miss, a_jit, _ = edges_run(rate_khz, 0)
        _, b_lost, p_lost, b_miss, b_jit, _ = edges_run(rate_khz, rate_khz)
        print(f'| {rate_khz} k | {a_lost}, {a_miss}, {a_jit:.0f} | ({b_lost}, {p_lost}), {b_miss}, '
              f'{b_jit:.0f} |', flush=True)

    # commands arriving at every phase of the period: records of a quarter period, a command
    # before one of the four at random
    rng = np.random.default_rng(7)
    run = Run(profile=True)
    run.period(0, 0)
    for k in range(300):
        slot = rng.integers(4)
        for j in range(4):
            if j == slot:
                os.write(run.fd, VoltageCommandFrame(k, 6000 if k % 2 else -3000).encode())
                time.sleep(0.002)  # through the kernel before the record
            run.period(0, 0, step_us=PERIOD_US // 4)
    report = run.close()
    m = re.search(r'commands: (\d+) changed the output, (\d+) cycles mean / (\d+) max', report)
    n, mean, worst = map(int, m.groups())
    print(f'\ncommand to PWM, arriving at random phases of the 1 ms period: {n} commands, {mean} cycles '
          f'mean, {worst} max from the last byte to the new output ({mean / 16:.0f} / {worst / 16:.0f} µs): '
          'the firmware applies a command at its next period')
    return 0


if __name__ == '__main__':
    sys.exit(main())
