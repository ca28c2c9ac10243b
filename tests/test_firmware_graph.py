"""The loop on the encoder board's path: hw_bridge against the reference firmware and its emulation.

firmware_sim runs the firmware's native build (its own logic, the host hardware layer) with
the project's plant behind it; ``device_emulator --board encoder`` plays the same board in
Python. In both, hw_bridge (``board: auto``) asks for the info frame, reads two encoders' counts
and drives the DC motor by voltage, with the observer, the friction estimator (LuGre) and the
controller as separate processes, real time at 500 Hz, at SCHED_FIFO where the machine allows
it (the device at 60, above the loop, as a board keeps its own time). The clock starts at the
release, after 1 s of commands, as in test_node_graph's closed loop through the thesis board.
``firmware_sim --simavr`` runs the Mega 2560 image itself under simavr (firmware/simavr), at the
image's own 1 kHz, with the composed loop.
"""

from __future__ import annotations

import os
import pathlib
import signal
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from graph import Graph, launch, read_lines_in_background, spin_until, started_pids  # noqa: E402

from furuta_interfaces.msg import FurutaState  # noqa: E402

DEVICES = {
    'native firmware': ('firmware_sim', '--watchdog-ms', '50'),
    'emulated encoder board': ('device_emulator', '--board', 'encoder', '--watchdog', '0.05'),
}


@pytest.mark.parametrize('device', DEVICES)
def test_the_loop_holds_the_pendulum_through_an_encoder_board(
        device: str, ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """Released at θ0 = 0.1 rad, the pendulum is caught and held for 6 s.

    The bridge says which board it found; with the firmware, the e-stop zeroes the output and
    the status says so.
    """
    assert os.access(ros_env.get('FURUTA_FIRMWARE_HOST', ''), os.X_OK), 'run `make setup` first'
    thetas: list[tuple[float, float]] = []
    status: list[tuple[str, str, list[str]]] = []
    monitor.create_subscription(FurutaState, '/furuta/measured_state', lambda m: thetas.append(
        (time.monotonic(), m.theta)), 100)
    monitor.create_subscription(DiagnosticArray, '/furuta/status', lambda m: status.extend(
        (s.message, s.hardware_id, [v.key for v in s.values]) for s in m.status
        if s.name == 'hw_bridge'), 100)
    link = tmp_path / 'tty'
    T, RT = 'sample_time:=0.002', 'realtime_priority:=50'
    with Graph(ros_env, tmp_path) as graph:
        board = graph.start_tool('furuta_hw_bridge', *DEVICES[device], '--rate', '500', '--theta0', '0.1',
                                 '--release-after', '500', '--link', str(link), '--realtime-priority', '60')
        assert board.stdout.readline().startswith('/dev/pts/')
        lines = read_lines_in_background(board.stdout)
        graph.start('furuta_controller', 'observer', T, RT)
        graph.start('furuta_friction', 'friction_estimator', T, 'model:=lugre_freidovich', RT)
        graph.start('furuta_controller', 'controller', T, 'friction_sync:=latest', RT)
        graph.start('furuta_hw_bridge', 'hw_bridge', f'port:={link}', 'board:=auto', RT)
        assert spin_until(monitor, lambda: 'released' in lines, 90), (lines, graph.logs())
        released = time.monotonic()
        assert spin_until(monitor, lambda: bool(thetas) and thetas[-1][0] - released > 6.0, 30), graph.logs()
        late = np.abs([th for t, th in thetas if t > released])
        if device == 'native firmware':
            os.kill(board.pid, signal.SIGUSR2)  # the e-stop pressed
            assert spin_until(monitor, lambda: bool(status) and any(
                'device e-stop pressed: output zero' in m for m, _, _ in status[-3:]), 10), status[-3:]
    last_second = np.median(late[-500:])
    print(f'{device}: max |theta| {late.max():.3f}, median of the last second {last_second:.4f}; '
          f'{lines[-2:] if lines else "no device report"}')
    assert any('encoder board, firmware' in hw for _, hw, _ in status), status[:1]
    assert late.max() < 0.5, (late.max(), lines, graph.logs())
    # caught and held near upright; a pendulum still held would stay at θ0 = 0.100
    assert last_second < 0.05, (last_second, lines, graph.logs())


def hold_through_composed_graph(ros_env: dict[str, str], monitor, tmp_path: pathlib.Path,
                                board_args: tuple[str, ...], launch_args: tuple[str, ...],
                                rate_hz: int, hold_s: float) -> tuple[np.ndarray, list[str], list[str]]:
    """firmware_sim with ``board_args``, hw_graph composed on its pty; |θ| after the release.

    Returns |θ| of /furuta/measured_state from the release on (held ``hold_s``), the board's
    lines and the launch's.
    """
    thetas: list[tuple[float, float]] = []
    monitor.create_subscription(FurutaState, '/furuta/measured_state', lambda m: thetas.append(
        (time.monotonic(), m.theta)), 100)
    link = tmp_path / 'tty'
    with Graph(ros_env, tmp_path) as graph:
        board = graph.start_tool('furuta_hw_bridge', 'firmware_sim', *board_args, '--theta0', '0.1',
                                 '--release-after', str(rate_hz), '--link', str(link))
        assert board.stdout.readline().startswith('/dev/pts/')
        lines = read_lines_in_background(board.stdout)
        proc = launch(ros_env, tmp_path / 'logs', 'furuta_bench', 'hw_graph.launch.yaml', 'composed:=true',
                      f'port:={link}', 'model:=lugre_freidovich', f'sample_time:={1 / rate_hz:g}',
                      *launch_args)
        graph.procs.append(proc)
        launched = read_lines_in_background(proc.stdout)
        assert spin_until(monitor, lambda: 'released' in lines, 90), (lines, launched[-30:])
        released = time.monotonic()
        held = lambda: bool(thetas) and thetas[-1][0] - released > hold_s  # noqa: E731
        assert spin_until(monitor, held, 30 + 3 * hold_s), launched[-30:]
    return np.abs([th for t, th in thetas if t > released]), lines, launched


def test_the_composed_hardware_graph_holds_the_pendulum_through_the_firmware(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """hw_graph.launch.yaml composed:=true: hw_bridge and the loop in one process on firmware_sim.

    Released at θ0 = 0.1 rad at 500 Hz, the pendulum is caught and held for 6 s; the launch
    started one loop process, not four.
    """
    late, lines, launched = hold_through_composed_graph(
        ros_env, monitor, tmp_path, ('--watchdog-ms', '50', '--rate', '500'), (), 500, 6.0)
    print(f'composed on the firmware: max |theta| {late.max():.3f}, median of the last second '
          f'{np.median(late[-500:]):.4f}; {lines[-2:]}')
    assert sorted(started_pids(launched)) == ['composed_graph'], launched[:10]
    assert late.max() < 0.5 and np.median(late[-500:]) < 0.05, (late.max(), lines, launched[-30:])


def test_the_composed_loop_holds_the_pendulum_through_the_mega_image_under_simavr(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """The image that gets flashed, in the loop: firmware_sim --simavr and hw_graph composed at 1 kHz.

    The image's own rate (config.h); opening the port resets the simulated Mega, so the pendulum
    hangs until commands come, is lifted to θ0 = 0.1 rad over 0.5 s (the encoders count the way
    up) and released 1 s after the first command; caught, it is held for 10 s. The board runs
    in real time where the simulated MCU keeps up and on its simulated clock where it does not
    (its report says how often); the loop's sample time is the device's period either way.
    """
    assert os.access(ros_env.get('FURUTA_FIRMWARE_AVR', ''), os.X_OK), 'run `make setup` first'
    late, lines, launched = hold_through_composed_graph(
        ros_env, monitor, tmp_path, ('--simavr', '--realtime-priority', '60'),
        ('baud:=1000000', 'realtime_priority:=50'), 1000, 10.0)
    print(f'composed on the Mega image: max |theta| {late.max():.3f}, median of the last second '
          f'{np.median(late[-1000:]):.4f}; {lines[-2:]}')
    assert late.max() < 0.5 and np.median(late[-1000:]) < 0.05, (late.max(), lines, launched[-30:])
