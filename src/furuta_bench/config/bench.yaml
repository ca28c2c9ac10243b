# Parameters of the bench node, written by tools/write_param_files.py from its
# declarations (the defaults are the built-in ones):
#   ros2 run furuta_bench bench --ros-args --params-file bench.yaml
bench:
  ros__parameters:
    cycles: [zero, step, chirp]  # test cycles of each scheme, in order
    schemes: [none, coulomb, dahl, lugre_freidovich, lugre_observer_freidovich]  # friction models compared (furuta_friction.MODEL_NAMES)
    repeats: 3  # repeats of every cycle and scheme (eq. 3.21) [1 .. 1000]
    duration_s: 20.0  # length of each evaluation window [s] [0.01 .. 3600.0]
    settle_s: 2.0  # zero reference before each window [s] [0.0 .. 600.0]
    reference_lead_s: 0.005  # the reference and markers answering a state are stamped this much after it, so the controller has each reference before the state of its stamp, as the lockstep runner (a bench late by a few periods changes nothing); 0 = the state's own stamp [0.0 .. 0.1]
    step_amplitude_rad: 0.7853981633974483  # step height and chirp amplitude [rad] [0.0 .. 3.2]
    step_period_s: 10.0  # step period [s] [0.01 .. 3600.0]
    chirp_c1: 0.0075  # chirp coefficient c1 of eq. 3.18 [1/s²] [0.0 .. 100.0]
    friction_node: /friction_estimator  # node whose `model` parameter is switched
    switch_timeout_s: 10.0  # state time a model switch waits for the friction node's answer [s]; unanswered, that scheme's runs are skipped and logged [0.01 .. 3600.0]
    experiment: cycles  # cycles: the test cycles through the controller; or an identification experiment driving /furuta/arm_torque itself (pendulum detached, no controller) one of: cycles, ramp, constant, presliding, p_oscillation, velocity
    levels: [0.02]  # identification: moment [Nm], ramp amplitude [Nm], K_p [V/rad] or velocity reference [rad/s] per run
    k_u: 10.96  # identification: voltage constant for P control [V/Nm] [0.01 .. 1000.0]
    record_bag: ''  # bag directory to record the run into ("" = do not record)
    shutdown_when_done: true  # exit after the last window
    score_bags: ''  # bags to score instead of running the plan, separated by ":" ("": run it; the bag it records is scored at its end, score.json and the Q11 plot beside the bag)
    wait_for_catch: false  # start the plan once the controller reports the balance phase on /furuta/status (a swing-up stays out of the windows)
    nice: 5  # nice value of the bench and the recorder it starts, 0-19: when the machine is short of CPU the loop nodes (at 0) come first (docs/graph_cost.md) [0 .. 19]
