# The loop nodes shared by the simulated and the hardware graph: observer, friction_estimator,
# controller. Included by sim_graph.launch.yaml and hw_graph.launch.yaml, which declare the
# arguments used here; with composed:=true the including file's composed_graph runs them instead.
# Any of them ending ends the launch (on_exit: shutdown). The display nodes behind joint_states
# and robot_state_publisher read the loop and write nothing it reads; their end does not end the
# launch.
launch:
- node:
    pkg: furuta_controller
    exec: observer
    name: observer
    unless: $(var composed)
    on_exit: shutdown
    param:
    - {name: sample_time, value: $(var sample_time)}
    - {name: params_file, value: $(var params_file)}
    - {name: realtime_priority, value: $(var realtime_priority)}
- node:
    pkg: furuta_friction
    exec: friction_estimator
    name: friction_estimator
    unless: $(var composed)
    on_exit: shutdown
    param:
    - {name: model, value: $(var model)}
    - {name: sample_time, value: $(var sample_time)}
    - {name: realtime_priority, value: $(var realtime_priority)}
- node:
    pkg: furuta_controller
    exec: controller
    name: controller
    unless: $(var composed)
    on_exit: shutdown
    param:
    - {name: sample_time, value: $(var sample_time)}
    - {name: friction_sync, value: $(var friction_sync)}
    - {name: reference_sync, value: $(var reference_sync)}
    - {name: use_sim_time, value: $(var lockstep)}
    - {name: params_file, value: $(var params_file)}
    - {name: realtime_priority, value: $(var realtime_priority)}
- node:
    pkg: furuta_bench
    exec: joint_states
    name: joint_states
    if: $(var joint_states)
- node:
    pkg: robot_state_publisher
    exec: robot_state_publisher
    name: robot_state_publisher
    if: $(var robot_state_publisher)
    param:
    - {name: robot_description, value: "$(file-content '$(find-pkg-share furuta_bench)/urdf/furuta_pendulum.urdf')"}
    - {name: use_sim_time, value: $(var lockstep)}
