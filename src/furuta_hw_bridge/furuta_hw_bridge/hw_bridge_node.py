"""hw_bridge node: the topic contract against a real pendulum over a serial line (pyserial).

Reads sensor frames (furuta_hw_bridge.frames), scales them (furuta_hw_bridge.scaling: encoder
counts, θ potentiometer 360° / top / automatic, analog velocities) and publishes
/furuta/measured_state; turns /furuta/arm_torque into command frames, u = k_u M clamped to
±u_max volts, and publishes /furuta/applied_torque (what the clamped voltage asks of the motor).
Watchdogs on both sides: the device zeroes its output when commands stop; the bridge sends zero
when /furuta/arm_torque stops for ``watchdog_ms`` and reports a fault on /furuta/status when
sensor frames stop or the line is lost, latched until ``~/clear_fault``. Frames with a bad CRC
are counted and dropped; of several frames read at once only the newest is published (the rest
are counted as skipped), so a backlog cannot turn into a standing delay.
"""

from __future__ import annotations

import dataclasses
import threading

import serial
from rclpy.node import Node
from std_srvs.srv import Trigger

from furuta_friction.ros_support import (
    CONTRACT_QOS,
    REALTIME_PRIORITY,
    ParameterSnapshot,
    ParamSpec,
    StatePublisher,
    StatusPublisher,
    TorquePublisher,
    spin,
    subscribe_raw,
)

from .frames import FLAG_ENABLE, FLAG_WATCHDOG, CommandFrame, FrameParser, SensorFrame, counts_to_volts
from .scaling import DeviceScaling, ThetaSelector

SPECS = [
    ParamSpec('port', '/dev/ttyUSB0', 'serial device of the interface board'),
    ParamSpec('baud', 921600, 'baud rate', 9600, 12_000_000),
    ParamSpec('theta_source', 'auto', 'θ potentiometer (appendix B.2.3)', choices=('360', 'top', 'auto')),
    ParamSpec('watchdog_ms', 50.0, 'zero the command / report a fault after this silence [ms]',
              1.0, 10000.0),
    ParamSpec('k_u', 10.96, 'voltage constant [V/Nm] (section 4.1)', 1e-6, 1e6),
    ParamSpec('u_max', 10.0, 'voltage limit at the socket [V]', 0.0, 10.0),
    ParamSpec('encoder_counts_per_rev', 65536, 'arm encoder resolution', 1, 1 << 30),
    REALTIME_PRIORITY,
]


def build_settings(v: dict) -> DeviceScaling:
    """Scaling snapshot; refusals name the parameter."""
    return dataclasses.replace(DeviceScaling(), k_u=float(v['k_u']), u_max=float(v['u_max']),
                               encoder_counts_per_rev=int(v['encoder_counts_per_rev']))


class HwBridgeNode(Node):
    """Thin adapter: serial frames <-> contract topics."""

    def __init__(self) -> None:
        super().__init__('hw_bridge')
        self.settings = ParameterSnapshot(self, SPECS, build_settings)
        values = self.settings.values
        # reads block for at most 10 ms, so the reader thread sleeps until bytes arrive
        self.port = serial.Serial(values['port'], values['baud'], timeout=0.01)
        self.port.reset_input_buffer()  # frames queued before we opened are history, not state
        self.frames_skipped = 0
        self.parser = FrameParser()
        self.theta = ThetaSelector(values['theta_source'])
        self.watchdog_ns = int(values['watchdog_ms'] * 1e6)
        self._seq = 0
        self._last_frame_ns = self._last_command_ns = None
        self._device_flags = 0
        self._faults: list[str] = []
        self._watchdog_armed = False
        self._state_pub = StatePublisher(self, '/furuta/measured_state')
        self._applied_pub = TorquePublisher(self, '/furuta/applied_torque')
        self._status = StatusPublisher(self, 'hw_bridge', self.port.port)
        subscribe_raw(self, 'torque', '/furuta/arm_torque', self._on_command, CONTRACT_QOS)
        self._running = True
        self._reader = threading.Thread(target=self._read_loop, name='serial_reader', daemon=True)
        self._reader.start()  # wakes on incoming bytes: no polling timer competing for the CPU
        self.create_timer(values['watchdog_ms'] / 1e3 / 2, self._watchdog)
        self.create_timer(0.5, self._publish_status)
        self.create_service(Trigger, '~/clear_fault', self._on_clear)

    def _on_clear(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Forget the latched faults; one still true comes back at the next watchdog check."""
        cleared, self._faults = self._faults, []
        response.success, response.message = True, 'cleared: ' + (', '.join(cleared) or 'nothing')
        return response

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _write(self, frame: CommandFrame) -> bool:
        """One frame to the device; a lost line is a fault on the status, not a crash."""
        try:
            self.port.write(frame.encode())
        except (serial.SerialException, OSError):
            if 'serial line lost' not in self._faults:
                self._faults.append('serial line lost')
            return False
        return True

    def _send(self, torque: float, stamp: int) -> None:
        counts, volts = self.settings.current.torque_to_command(torque)
        if not self._write(CommandFrame(self._seq, counts, FLAG_ENABLE)):
            return
        self._seq += 1
        self._applied_pub.publish(stamp, volts / self.settings.current.k_u)

    def _on_command(self, stamp: int, torque: float) -> None:
        self._last_command_ns = self._now()
        self._send(torque, stamp)

    def _read_loop(self) -> None:
        while self._running:
            try:
                data = self.port.read(max(1, self.port.in_waiting))
            except (serial.SerialException, OSError, TypeError):
                if self._running:
                    self.get_logger().error('serial line lost')
                return
            if data:
                self._handle(data)

    def _handle(self, data: bytes) -> None:
        s = self.settings.current
        sensors = [f for f in self.parser.feed(data) if isinstance(f, SensorFrame)]
        # the loop must act on the newest sample: older frames in the same read would only add
        # delay (a backlog never drains when read at the rate it is written)
        self.frames_skipped += max(0, len(sensors) - 1)
        for frame in sensors[-1:]:
            now = self._now()
            self._last_frame_ns = now
            self._device_flags = frame.flags
            theta = self.theta.select(counts_to_volts(frame.pot_360) * s.pot_360_rad_per_volt,
                                      counts_to_volts(frame.pot_top) * s.pot_top_rad_per_volt)
            self._state_pub.publish(now, (
                s.encoder_to_phi(frame.encoder),
                counts_to_volts(frame.vel_arm) * s.arm_velocity_rad_s_per_volt,
                theta,
                counts_to_volts(frame.vel_pendulum) * s.pendulum_velocity_rad_s_per_volt))

    def _watchdog(self) -> None:
        now = self._now()
        if not self._watchdog_armed:
            # the frame watchdog counts from its first check: a gap while the node was still
            # starting is not the device's, and a device that never sends a frame trips it too
            # (before, with no frame ever, nothing was checked)
            self._watchdog_armed = True
            self._last_frame_ns = now
        if self._last_command_ns is not None and now - self._last_command_ns > self.watchdog_ns:
            self._send(0.0, now)  # the controller went quiet: no torque
        if now - self._last_frame_ns > self.watchdog_ns:  # set when the watchdog armed
            if 'no sensor frames' not in self._faults:
                self._faults.append('no sensor frames')

    def _publish_status(self) -> None:
        faults = self._faults + (['device watchdog tripped'] if
                                 self._device_flags & FLAG_WATCHDOG else [])
        self._status.publish(faults, {'frames_ok': str(self.parser.frames_ok),
                                      'bad_crc': str(self.parser.bad_crc),
                                      'frames_skipped': str(self.frames_skipped),
                                      'theta_from_top': str(self.theta.using_top).lower()})

    def destroy_node(self) -> None:
        """Leave the motor without torque, then close the port."""
        self._running = False
        try:
            # zero straight to the line: publishing is no longer possible during shutdown
            self._write(CommandFrame(self._seq, 0, FLAG_ENABLE))
            self._reader.join(timeout=1.0)
            self.port.close()
        finally:
            super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run furuta_hw_bridge hw_bridge``."""
    spin(HwBridgeNode, args)
