# Parameters of the hw_bridge node, written by tools/write_param_files.py from its
# declarations (the defaults are the built-in ones):
#   ros2 run furuta_hw_bridge hw_bridge --ros-args --params-file hw_bridge.yaml
hw_bridge:
  ros__parameters:
    port: /dev/ttyUSB0  # serial device of the interface board
    port_wait_s: 10.0  # wait this long for the port to appear (plugged in late, an emulator starting beside the bridge) [s] [0.0 .. 600.0]
    baud: 921600  # baud rate [9600 .. 12000000]
    theta_source: auto  # θ potentiometer (appendix B.2.3) one of: 360, top, auto
    watchdog_ms: 50.0  # zero the command / report a fault after this silence [ms] [1.0 .. 10000.0]
    k_u: 10.96  # voltage constant [V/Nm] (section 4.1) [1e-06 .. 1000000.0]
    u_max: 10.0  # voltage limit at the socket [V] [0.0 .. 10.0]
    encoder_counts_per_rev: 65536  # arm encoder resolution [1 .. 1073741824]
    realtime_priority: 0  # SCHED_FIFO priority of the node process, 1-99, for a real-time run (0: normal scheduling); read at start [0 .. 99]
