"""The controller node's ROS parameters, kept apart from the node for tools/write_param_files.py."""

from __future__ import annotations

from furuta_ros_support.ros_plumbing import REALTIME_PRIORITY, ParamSpec

SPECS = [
    ParamSpec('kind', 'discrete', 'LQ design', choices=('discrete', 'continuous')),
    ParamSpec('sample_time', 1e-3, 'controller period T [s] (the graph period)', 1e-5, 1.0),
    ParamSpec('Q_diag', [100.0, 1.0, 1 / 0.09, 0.25], 'LQ state weights (Table C.2)'),
    ParamSpec('R', 5000.0, 'LQ input weight (Table C.2)', 1e-9, 1e12),
    ParamSpec('observed', [False] * 4, 'per state, feed back the observer estimate (B.2.3)', read_only=True),
    ParamSpec('use_friction', True, 'add the friction estimate to the torque'),
    ParamSpec('friction_sync', 'same_stamp', 'same_stamp: wait for the estimate of this state '
              '(exact, as the lockstep runner); latest: use the newest estimate, at most a period '
              'old (one hop less in real time)', choices=('same_stamp', 'latest')),
    ParamSpec('reference_sync', 'latest', 'same_stamp: wait for the reference of this state while '
              'references come (lockstep: exact); latest: the newest', choices=('same_stamp', 'latest')),
    ParamSpec('filter_hz', 0.0, 'control-signal low-pass [Hz], 0 = off (250 on the device)', 0.0, 1e5),
    ParamSpec('drive_gain', 1.0, 'the drive gives drive_gain times its command: the command is '
              'divided by it (furuta residual: 1 + gain_error)', 1e-3, 1e3),
    ParamSpec('drive_lag_s', 0.0, 'first-order lag of the drive [s], corrected by a lead '
              '(1 + τs/(1 + τs/4)); 0 = off (furuta residual: input_lag)', 0.0, 1.0),
    ParamSpec('drive_dead_band_nm', 0.0, 'dead band b of the drive [Nm]: b sgn(u) added '
              '(furuta residual: drive_dead_band)', 0.0, 10.0),
    ParamSpec('swing_up', False, 'energy swing-up with switch to LQ'),
    ParamSpec('arm_limit', 0.0, 'swing-up: arm travel limit ±arm_limit around the reference for '
              'a cabled rig [rad], 0 = none (docs/swing_up.md: held from 0.8 rad)', 0.0, 10.0),
    ParamSpec('stale_periods', 1000, 'periods an input may be missing before the fault', 1, 100000),
    ParamSpec('params_file', '', "plant_sim's parameters file: LQ, swing-up for it", read_only=True),
    ParamSpec('k_u', 10.96, 'voltage constant [V/Nm] (section 4.1; params_file may set it)', 1e-6, 1e6),
    ParamSpec('u_max', 10.0, 'voltage limit at the socket [V] (params_file may set it)', 0.0, 10.0),
    REALTIME_PRIORITY,
]
