# Parameters of the joint_states node, written by tools/write_param_files.py from its
# declarations (the defaults are the built-in ones):
#   ros2 run furuta_bench joint_states --ros-args --params-file joint_states.yaml
joint_states:
  ros__parameters:
    rate_hz: 50.0  # JointState messages per second (steady clock); read at start [1.0 .. 200.0]
    state_topic: /furuta/measured_state  # FurutaState topic shown (/furuta/estimated_state: the observer's)
