"""The hw_bridge node's ROS parameters, kept apart from the node for tools/write_param_files.py."""

from __future__ import annotations

from furuta_ros_support.ros_plumbing import REALTIME_PRIORITY, ParamSpec

from .scaling import DeviceScaling

_D = DeviceScaling()

SPECS = [
    ParamSpec('port', '/dev/ttyUSB0', 'serial device of the interface board'),
    ParamSpec('port_wait_s', 10.0, 'wait this long for the port to appear (plugged in late, an '
              'emulator starting beside the bridge) [s]', 0.0, 600.0),
    ParamSpec('baud', 921600, 'baud rate (the reference firmware: 1000000)', 9600, 12_000_000),
    ParamSpec('board', 'auto', 'interface board: thesis (potentiometers, ±10 V amplifier), encoder '
              '(the reference firmware: info frame, two encoders, H-bridge) or auto (ask; no answer '
              'within info_wait_s is thesis)', choices=('auto', 'thesis', 'encoder'), read_only=True),
    ParamSpec('info_wait_s', 3.0, 'wait this long for the board\'s info frame (an Arduino spends '
              'about 1 s in its bootloader after the port opens) [s]', 0.0, 60.0, read_only=True),
    ParamSpec('theta_source', 'auto', 'θ potentiometer (appendix B.2.3), thesis board',
              choices=('360', 'top', 'auto')),
    ParamSpec('watchdog_ms', 50.0, 'zero the command / report a fault after this silence [ms]',
              1.0, 10000.0),
    ParamSpec('k_u', _D.k_u, 'voltage constant [V/Nm] (section 4.1), thesis board', 1e-6, 1e6),
    ParamSpec('u_max', _D.u_max, 'voltage limit at the motor [V] (the thesis board\'s socket takes '
              '±10 V, an H-bridge at most its supply)', 0.0, 32.0),
    ParamSpec('encoder_counts_per_rev', _D.encoder_counts_per_rev, 'arm encoder resolution, thesis '
              'board (an encoder board says its own)', 1, 1 << 30),
    ParamSpec('motor_r_ohm', _D.motor_r_ohm, 'armature resistance R_m [Ω], encoder board: '
              'V = (R_m / k_t) M + k_m φ̇', 1e-6, 1e6),
    ParamSpec('motor_k_t', _D.motor_k_t_nm_per_a, 'torque constant k_t at the arm [Nm/A], encoder '
              'board', 1e-6, 1e6),
    ParamSpec('motor_k_m', _D.motor_k_m_v_s_per_rad, 'back-EMF constant k_m at the arm [V s/rad], '
              'encoder board', 1e-6, 1e6),
    ParamSpec('velocity_window_ms', 5.0, 'encoder board: speeds are the counts\' difference over '
              'this much device time [ms]', 0.1, 100.0, read_only=True),
    REALTIME_PRIORITY,
]
