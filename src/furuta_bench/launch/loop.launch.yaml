# The loop nodes shared by the simulated and the hardware graph: observer, friction_estimator,
# controller. Included by sim_graph.launch.yaml and hw_graph.launch.yaml, which declare the
# arguments used here. Any of them ending ends the launch (on_exit: shutdown).
launch:
- node:
    pkg: furuta_controller
    exec: observer
    name: observer
    on_exit: shutdown
    param:
    - {name: sample_time, value: $(var sample_time)}
    - {name: realtime_priority, value: $(var realtime_priority)}
- node:
    pkg: furuta_friction
    exec: friction_estimator
    name: friction_estimator
    on_exit: shutdown
    param:
    - {name: model, value: $(var model)}
    - {name: sample_time, value: $(var sample_time)}
    - {name: realtime_priority, value: $(var realtime_priority)}
- node:
    pkg: furuta_controller
    exec: controller
    name: controller
    on_exit: shutdown
    param:
    - {name: sample_time, value: $(var sample_time)}
    - {name: friction_sync, value: $(var friction_sync)}
    - {name: reference_sync, value: $(var reference_sync)}
    - {name: use_sim_time, value: $(var lockstep)}
    - {name: realtime_priority, value: $(var realtime_priority)}
