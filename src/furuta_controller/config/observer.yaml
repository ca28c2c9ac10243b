# Parameters of the observer node, written by tools/write_param_files.py from its
# declarations (the defaults are the built-in ones):
#   ros2 run furuta_controller observer --ros-args --params-file observer.yaml
observer:
  ros__parameters:
    sample_time: 0.001  # observer period T [s] (the graph period) [1e-05 .. 1.0]
    roots_arm: [-1.0, -1.0]  # roots of s² + α1 s + α2 (Table C.2)
    roots_pendulum: [-1.0, -1.0]  # roots of s² + β1 s + β2 (Table C.2)
    eps_arm: 0.01  # ε1 of the arm chain [1e-06 .. 10.0]
    eps_pendulum: 0.01  # ε2 of the pendulum chain [1e-06 .. 10.0]
    params_file: ''  # plant_sim's parameters file: the observer's model is its plant (empty: Table C.2)
    realtime_priority: 0  # SCHED_FIFO priority of the node process, 1-99, for a real-time run (0: normal scheduling); read at start [0 .. 99]
