# Parameters of the controller node, written by tools/write_param_files.py from its
# declarations (the defaults are the built-in ones):
#   ros2 run furuta_controller controller --ros-args --params-file controller.yaml
controller:
  ros__parameters:
    kind: discrete  # LQ design one of: discrete, continuous
    sample_time: 0.001  # controller period T [s] (the graph period) [1e-05 .. 1.0]
    Q_diag: [100.0, 1.0, 11.11111111111111, 0.25]  # LQ state weights (Table C.2)
    R: 5000.0  # LQ input weight (Table C.2) [1e-09 .. 1000000000000.0]
    observed: [false, false, false, false]  # per state, feed back the observer estimate (B.2.3)
    use_friction: true  # add the friction estimate to the torque
    friction_sync: same_stamp  # same_stamp: wait for the estimate of this state (exact, as the lockstep runner); latest: use the newest estimate, at most a period old (one hop less in real time) one of: same_stamp, latest
    reference_sync: latest  # same_stamp: wait for the reference of this state while references come (lockstep: exact); latest: the newest one of: same_stamp, latest
    filter_hz: 0.0  # control-signal low-pass [Hz], 0 = off (250 on the device) [0.0 .. 100000.0]
    drive_gain: 1.0  # the drive gives drive_gain times its command: the command is divided by it (furuta residual: 1 + gain_error) [0.001 .. 1000.0]
    drive_lag_s: 0.0  # first-order lag of the drive [s], corrected by a lead (1 + τs/(1 + τs/4)); 0 = off (furuta residual: input_lag) [0.0 .. 1.0]
    drive_dead_band_nm: 0.0  # dead band b of the drive [Nm]: b sgn(u) added (furuta residual: drive_dead_band) [0.0 .. 10.0]
    swing_up: false  # energy swing-up with switch to LQ
    arm_limit: 0.0  # swing-up: arm travel limit ±arm_limit around the reference for a cabled rig [rad], 0 = none (docs/swing_up.md: held from 0.8 rad) [0.0 .. 10.0]
    stale_periods: 1000  # periods an input may be missing before the fault [1 .. 100000]
    params_file: ''  # plant_sim's parameters file: LQ, swing-up for it
    k_u: 10.96  # voltage constant [V/Nm] (section 4.1; params_file may set it) [1e-06 .. 1000000.0]
    u_max: 10.0  # voltage limit at the socket [V] (params_file may set it) [0.0 .. 10.0]
    realtime_priority: 0  # SCHED_FIFO priority of the node process, 1-99, for a real-time run (0: normal scheduling); read at start [0 .. 99]
