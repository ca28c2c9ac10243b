"""hw_bridge node: the topic contract against a real pendulum over a serial line (pyserial).

At start it asks the board what it is (``board``: an encoder board running the reference
firmware answers with an info frame; a thesis-style board does not). Reads sensor frames
(furuta_hw_bridge.frames), scales them (furuta_hw_bridge.scaling: encoder counts, θ potentiometer
360° / top / automatic, analog velocities; or two encoders' counts) and publishes
/furuta/measured_state; turns /furuta/arm_torque into command frames, u = k_u M (thesis board) or
the DC motor's V = (R_m / k_t) M + k_m φ̇ (H-bridge) clamped to ±u_max volts, and publishes
/furuta/applied_torque (what the clamped voltage asks of the motor).
Watchdogs on both sides: the device zeroes its output when commands stop; the bridge sends zero
when /furuta/arm_torque stops for ``watchdog_ms`` (an error on /furuta/status at once, until the
next command) and reports a fault when sensor frames stop or the line is lost, latched until
``~/clear_fault``. Frames with a bad CRC are counted and dropped; of several frames read at once
only the newest is published (the rest are counted as skipped), so a backlog cannot turn into a
standing delay. Those decisions are :class:`~furuta_hw_bridge.bridge.BridgeCore`'s; this node
owns the port, its reader thread and the topics.
"""

from __future__ import annotations

import threading

import serial
from rclpy.node import Node
from std_srvs.srv import Trigger

from furuta_ros_support.ros_plumbing import (
    CONTRACT_QOS,
    NodeClock,
    ParameterSnapshot,
    StatePublisher,
    StatusPublisher,
    TorquePublisher,
    spin,
    subscribe_raw,
)

from .bridge import BridgeCore, PortError, board_description, build_settings, open_with_retry, select_board
from .frames import CommandFrame, VoltageCommandFrame
from .ros_parameters import SPECS


class HwBridgeNode(Node):
    """Thin adapter: serial frames <-> contract topics, over BridgeCore."""

    def __init__(self, **node_options: object) -> None:
        super().__init__('hw_bridge', **node_options)
        self.settings = ParameterSnapshot(self, SPECS, build_settings)
        values = self.settings.values
        # reads block for at most 10 ms, so the reader thread sleeps until bytes arrive
        try:
            self.port = open_with_retry(lambda: serial.Serial(values['port'], values['baud'], timeout=0.01),
                                        values['port'], values['port_wait_s'])
            board = select_board(values['board'], self._read, self.port.write, values['info_wait_s'],
                                 values['port'])
        except PortError as exc:
            self.get_logger().fatal(str(exc))
            raise SystemExit(1) from None
        self.get_logger().info(board_description(board))
        self.port.reset_input_buffer()  # frames queued before we opened are history, not state
        self.core = BridgeCore(values['theta_source'], int(values['watchdog_ms'] * 1e6), board,
                               int(values['velocity_window_ms'] * 1e3))
        self._state_pub = StatePublisher(self, '/furuta/measured_state')
        self._applied_pub = TorquePublisher(self, '/furuta/applied_torque')
        self._status = StatusPublisher(self, 'hw_bridge', f'{self.port.port}: {board_description(board)}')
        subscribe_raw(self, 'torque', '/furuta/arm_torque', self._on_command, CONTRACT_QOS)
        self._now = NodeClock(self).now_ns  # read per frame, in the reader thread too
        self._running = True
        self._reader = threading.Thread(target=self._read_loop, name='serial_reader', daemon=True)
        self._reader.start()  # wakes on incoming bytes: no polling timer competing for the CPU
        self.create_timer(values['watchdog_ms'] / 1e3 / 2, self._watchdog)
        self.create_timer(0.5, self._publish_status)
        self.create_service(Trigger, '~/clear_fault', self._on_clear)

    def _on_clear(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Forget the latched faults; one still true comes back at the next watchdog check."""
        cleared = self.core.clear()
        response.success, response.message = True, 'cleared: ' + (', '.join(cleared) or 'nothing')
        return response

    def _write(self, frame: CommandFrame | VoltageCommandFrame) -> bool:
        """One frame to the device; a lost line is a fault on the status, not a crash."""
        try:
            self.port.write(frame.encode())
        except (serial.SerialException, OSError):
            self.core.fault('serial line lost')
            return False
        return True

    def _send(self, torque: float, stamp: int, now: int | None = None) -> None:
        frame, applied = self.core.command(torque, self.settings.current, now)
        if self._write(frame):
            self.core.sent()
            self._applied_pub.publish(stamp, applied)

    def _on_command(self, stamp: int, torque: float) -> None:
        self._send(torque, stamp, self._now())

    def _read(self) -> bytes:
        return self.port.read(max(1, self.port.in_waiting))

    def _read_loop(self) -> None:
        while self._running:
            try:
                data = self._read()
            except (serial.SerialException, OSError, TypeError):
                if self._running:
                    self.get_logger().error('serial line lost')
                return
            if data:
                now = self._now()
                x = self.core.newest_state(data, self.settings.current, now)
                if x is not None:
                    self._state_pub.publish(now, x)

    def _watchdog(self) -> None:
        now, stopped = self._now(), self.core.commands_stopped
        if self.core.watchdog(now):
            self._send(0.0, now)  # the controller went quiet: no torque
            if not stopped:
                self._publish_status()  # at once, not at the next 2 Hz status

    def _publish_status(self) -> None:
        self._status.publish(*self.core.status())

    def destroy_node(self) -> None:
        """Leave the motor without torque, then close the port."""
        self._running = False
        try:
            # zero straight to the line: publishing is no longer possible during shutdown
            self._write(self.core.zero_frame())
            self._reader.join(timeout=1.0)
            self.port.close()
        finally:
            super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run furuta_hw_bridge hw_bridge``."""
    spin(HwBridgeNode, args)
