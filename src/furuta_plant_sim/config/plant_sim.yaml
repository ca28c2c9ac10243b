# Parameters of the plant_sim node, written by tools/write_param_files.py from its
# declarations (the defaults are the built-in ones):
#   ros2 run furuta_plant_sim plant_sim --ros-args --params-file plant_sim.yaml
plant_sim:
  ros__parameters:
    rate_hz: 1000.0  # graph rate: control periods per second [1.0 .. 20000.0]
    clock_mode: realtime  # realtime timer or lockstep over /clock one of: realtime, lockstep
    initial_state: [0.0, 0.0, 0.1, 0.0]  # initial (φ, φ̇, θ, θ̇) [rad, rad/s]
    params_file: ''  # YAML with plant:, plant_friction:, effects: sections (empty: Table C.2, no effects)
    watchdog_periods: 50  # periods a command is held before the plant zeroes it [1 .. 100000]
    quantization: 0.0  # angle resolution of φ and θ [rad], 0 = off [0.0 .. 1.0]
    missed_share_tolerance: 0.1  # real time: the share of missed periods over the last 5 s above which the status warns (and the log, once) that the loop does not keep its rate [0.001 .. 1.0]
    pendulum: attached  # attached: the Furuta pendulum; detached: the arm alone (identification, section 4.1), θ reported as 0 one of: attached, detached
    realtime_priority: 0  # SCHED_FIFO priority of the node process, 1-99, for a real-time run (0: normal scheduling); read at start [0 .. 99]
