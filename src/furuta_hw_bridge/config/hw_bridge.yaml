# Parameters of the hw_bridge node, written by tools/write_param_files.py from its
# declarations (the defaults are the built-in ones):
#   ros2 run furuta_hw_bridge hw_bridge --ros-args --params-file hw_bridge.yaml
hw_bridge:
  ros__parameters:
    port: /dev/ttyUSB0  # serial device of the interface board
    port_wait_s: 10.0  # wait this long for the port to appear (plugged in late, an emulator starting beside the bridge) [s] [0.0 .. 600.0]
    baud: 921600  # baud rate (the reference firmware: 1000000) [9600 .. 12000000]
    board: auto  # interface board: thesis (potentiometers, ±10 V amplifier), encoder (the reference firmware: info frame, two encoders, H-bridge) or auto (ask; no answer within info_wait_s is thesis) one of: auto, thesis, encoder
    info_wait_s: 3.0  # wait this long for the board's info frame (an Arduino spends about 1 s in its bootloader after the port opens) [s] [0.0 .. 60.0]
    theta_source: auto  # θ potentiometer (appendix B.2.3), thesis board one of: 360, top, auto
    watchdog_ms: 50.0  # zero the command / report a fault after this silence [ms] [1.0 .. 10000.0]
    k_u: 10.96  # voltage constant [V/Nm] (section 4.1), thesis board [1e-06 .. 1000000.0]
    u_max: 10.0  # voltage limit at the motor [V] (the thesis board's socket takes ±10 V, an H-bridge at most its supply) [0.0 .. 32.0]
    encoder_counts_per_rev: 65536.0  # arm encoder resolution, thesis board (an encoder board says its own) [1 .. 1073741824]
    motor_r_ohm: 2.6  # armature resistance R_m [Ω], encoder board: V = (R_m / k_t) M + k_m φ̇ [1e-06 .. 1000000.0]
    motor_k_t: 0.24  # torque constant k_t at the arm [Nm/A], encoder board [1e-06 .. 1000000.0]
    motor_k_m: 0.24  # back-EMF constant k_m at the arm [V s/rad], encoder board [1e-06 .. 1000000.0]
    velocity_window_ms: 5.0  # encoder board: speeds are the counts' difference over this much device time [ms] [0.1 .. 100.0]
    realtime_priority: 0  # SCHED_FIFO priority of the node process, 1-99, for a real-time run (0: normal scheduling); read at start [0 .. 99]
