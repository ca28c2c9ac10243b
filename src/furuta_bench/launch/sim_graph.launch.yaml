# The simulated graph: plant_sim, observer, friction_estimator, controller (docs/node_graph.md).
#   ros2 launch furuta_bench sim_graph.launch.yaml model:=lugre_freidovich lockstep:=true
#   furuta launch furuta_bench sim_graph.launch.yaml model:=lugre_freidovich lockstep:=true
launch:
- arg: {name: model, default: none, description: 'friction model of the estimator (furuta_friction.MODEL_NAMES), switchable live with a parameter set'}
- arg: {name: lockstep, default: 'false', description: 'true: plant_sim steps on each command and publishes /clock (exact, as fast as the machine goes); false: real time'}
- arg: {name: rate_hz, default: '1000.0', description: 'plant_sim control periods per second'}
- arg: {name: sample_time, default: '0.001', description: 'the loop period of observer, estimator and controller [s]: 1 / rate_hz'}
- arg: {name: realtime_priority, default: '0', description: 'SCHED_FIFO priority of every loop process, 1-99 (0: normal scheduling; ignored in lockstep)'}
- arg: {name: friction_sync, default: same_stamp, description: 'same_stamp: the controller waits for the estimate of each state; latest: takes the newest'}
- arg: {name: params_file, default: '', description: 'plant_sim parameters file (plant:, plant_friction:, effects:; furuta identify --plant-out writes one): plant_sim simulates it, the controller designs its LQ and the observer its model for its plant: section (empty: Table C.2)'}
- arg: {name: composed, default: 'false', description: 'true: the plant and the three loop nodes in one process (furuta_bench composed_graph; same names, parameters and topics): on a 2-core machine the graph that holds 1 kHz (docs/graph_cost.md)'}
- arg: {name: joint_states, default: 'false', description: 'true: /joint_states at 50 Hz for a display (furuta_bench joint_states), off the loop path'}
- arg: {name: robot_state_publisher, default: 'false', description: 'true: robot_state_publisher with the URDF of share/furuta_bench/urdf (needs joint_states:=true; for rviz2 or Foxglove)'}
- let: {name: clock_mode, value: lockstep, if: $(var lockstep)}
- let: {name: clock_mode, value: realtime, unless: $(var lockstep)}
# in lockstep the controller also waits for the bench's reference of each state: exact, as the runner
- let: {name: reference_sync, value: same_stamp, if: $(var lockstep)}
- let: {name: reference_sync, value: latest, unless: $(var lockstep)}
- node:
    pkg: furuta_plant_sim
    exec: plant_sim
    name: plant_sim
    unless: $(var composed)
    on_exit: shutdown
    param:
    - {name: clock_mode, value: $(var clock_mode)}
    - {name: rate_hz, value: $(var rate_hz)}
    - {name: params_file, value: $(var params_file)}
    - {name: realtime_priority, value: $(var realtime_priority)}
# composed: one process; each -p reaches every node that declares it (no name collides here)
- node:
    pkg: furuta_bench
    exec: composed_graph
    if: $(var composed)
    on_exit: shutdown
    args: --plant sim
    param:
    - {name: clock_mode, value: $(var clock_mode)}
    - {name: rate_hz, value: $(var rate_hz)}
    - {name: sample_time, value: $(var sample_time)}
    - {name: params_file, value: $(var params_file)}
    - {name: realtime_priority, value: $(var realtime_priority)}
    - {name: model, value: $(var model)}
    - {name: friction_sync, value: $(var friction_sync)}
    - {name: reference_sync, value: $(var reference_sync)}
    - {name: use_sim_time, value: $(var lockstep)}
- include:
    file: $(find-pkg-share furuta_bench)/launch/loop.launch.yaml
