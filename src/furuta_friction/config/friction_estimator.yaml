# Parameters of the friction_estimator node, written by tools/write_param_files.py from its
# declarations (the defaults are the built-in ones):
#   ros2 run furuta_friction friction_estimator --ros-args --params-file friction_estimator.yaml
friction_estimator:
  ros__parameters:
    model: none  # friction model (furuta_friction.MODEL_NAMES) one of: none, coulomb, coulomb_stiction, coulomb_stribeck, coulomb_viscous, coulomb_regularized, dahl, lugre, lugre_freidovich, lugre_euler, lugre_observer_shiriaev, lugre_observer_freidovich
    sample_time: 0.001  # estimator sample time T [s]: the graph period [1e-05 .. 1.0]
    velocity_source: measured  # velocity the estimator uses one of: measured, estimated
    realtime_priority: 0  # SCHED_FIFO priority of the node process, 1-99, for a real-time run (0: normal scheduling); read at start [0 .. 99]
    F_c_pos: 0.014  # F_c_pos (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    F_c_neg: 0.012  # F_c_neg (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    F_s_pos: 0.019  # F_s_pos (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    F_s_neg: 0.017  # F_s_neg (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    v_s: 0.04  # v_s (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    sigma_0: 340.0  # sigma_0 (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    sigma_1: 1.0  # sigma_1 (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    v_d: 0.006  # v_d (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    delta_d: 2.0  # delta_d (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    F_v_pos: 0.00023  # F_v_pos (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    F_v_neg: 0.00022  # F_v_neg (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    dahl_F_c: 0.014  # dahl_F_c (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    dahl_sigma_0: 340.0  # dahl_sigma_0 (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    dahl_exponent: 1.0  # dahl_exponent (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    dahl_F_v: 0.0  # dahl_F_v (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    thres_coul_vel: 0.0001  # thres_coul_vel (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    thres_coul_cont: 0.0001  # thres_coul_cont (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    coulomb_reg_vel: 0.001  # coulomb_reg_vel (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    rho_obs1: 10000.0  # rho_obs1 (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    rho_obs2: 100000.0  # rho_obs2 (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    rho2_obs2: 2.0  # rho2_obs2 (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    pos_amplitude: 0.0  # pos_amplitude (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    pos_harmonic: 1.0  # pos_harmonic (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
    pos_phase: 0.0  # pos_phase (FrictionParams; rotational units, Table C.2 default) [0.0 .. 1000000000000.0]
