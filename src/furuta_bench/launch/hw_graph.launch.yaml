# The hardware graph: hw_bridge on the interface board's serial port instead of plant_sim, with
# observer, friction_estimator and controller in real time (docs/node_graph.md).
#   ros2 launch furuta_bench hw_graph.launch.yaml port:=/dev/ttyUSB0 realtime_priority:=50
#   ros2 launch furuta_bench hw_graph.launch.yaml port:=/dev/ttyACM0 baud:=1000000   # the reference firmware
launch:
- arg: {name: port, default: /dev/ttyUSB0, description: 'serial device of the interface board'}
- arg: {name: baud, default: '921600', description: 'baud rate (the reference firmware: 1000000)'}
- arg: {name: board, default: auto, description: 'thesis, encoder (the reference firmware) or auto: ask for its info frame'}
- arg: {name: model, default: none, description: 'friction model of the estimator (furuta_friction.MODEL_NAMES)'}
- arg: {name: sample_time, default: '0.002', description: 'the loop period [s]: the board sends a frame every period'}
- arg: {name: realtime_priority, default: '0', description: 'SCHED_FIFO priority of every loop process, 1-99 (0: normal scheduling)'}
- arg: {name: friction_sync, default: latest, description: 'same_stamp or latest (one hop less in real time)'}
- arg: {name: params_file, default: '', description: 'plant_sim parameters file of the rig (furuta identify --plant-out): the controller designs its LQ and the observer its model for its plant: section (empty: Table C.2)'}
- arg: {name: composed, default: 'false', description: 'true: the plant and the three loop nodes in one process (furuta_bench composed_graph; same names, parameters and topics): on a 2-core machine the graph that holds 1 kHz (docs/graph_cost.md)'}
- arg: {name: joint_states, default: 'false', description: 'true: /joint_states at 50 Hz for a display (furuta_bench joint_states), off the loop path'}
- arg: {name: robot_state_publisher, default: 'false', description: 'true: robot_state_publisher with the URDF of share/furuta_bench/urdf (needs joint_states:=true; for rviz2 or Foxglove)'}
- let: {name: lockstep, value: 'false'}
- let: {name: reference_sync, value: latest}
- node:
    pkg: furuta_hw_bridge
    exec: hw_bridge
    name: hw_bridge
    unless: $(var composed)
    on_exit: shutdown
    param:
    - {name: port, value: $(var port)}
    - {name: baud, value: $(var baud)}
    - {name: board, value: $(var board)}
    - {name: realtime_priority, value: $(var realtime_priority)}
# composed: one process; each -p reaches every node that declares it (no name collides here)
- node:
    pkg: furuta_bench
    exec: composed_graph
    if: $(var composed)
    on_exit: shutdown
    args: --plant hw
    param:
    - {name: port, value: $(var port)}
    - {name: baud, value: $(var baud)}
    - {name: board, value: $(var board)}
    - {name: sample_time, value: $(var sample_time)}
    - {name: params_file, value: $(var params_file)}
    - {name: realtime_priority, value: $(var realtime_priority)}
    - {name: model, value: $(var model)}
    - {name: friction_sync, value: $(var friction_sync)}
    - {name: reference_sync, value: $(var reference_sync)}
    - {name: use_sim_time, value: $(var lockstep)}
- include:
    file: $(find-pkg-share furuta_bench)/launch/loop.launch.yaml
