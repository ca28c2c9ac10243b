# The bench's test cycles on the simulated or the hardware graph, included from its own file; the
# launch ends when the bench has run its plan (and recorded it into record_bag).
#   ros2 launch furuta_bench bench.launch.yaml graph:=sim lockstep:=true cycles:='[zero,step]'
launch:
- arg: {name: graph, default: sim, description: 'sim (sim_graph.launch.yaml) or hw (hw_graph.launch.yaml)'}
- arg: {name: cycles, default: '[zero, step, chirp]', description: 'test cycles of each scheme'}
- arg: {name: schemes, default: '[none, lugre_freidovich]', description: 'friction models compared'}
- arg: {name: repeats, default: '1', description: 'repeats of every cycle and scheme (eq. 3.21)'}
- arg: {name: duration_s, default: '20.0', description: 'length of each window [s]'}
- arg: {name: settle_s, default: '2.0', description: 'zero reference before each window [s]'}
- arg: {name: record_bag, default: '', description: 'bag directory to record into ("" = none)'}
- include:
    file: $(find-pkg-share furuta_bench)/launch/$(var graph)_graph.launch.yaml
- node:
    pkg: furuta_bench
    exec: bench
    name: bench
    on_exit: shutdown
    param:
    - {name: cycles, value: $(var cycles)}
    - {name: schemes, value: $(var schemes)}
    - {name: repeats, value: $(var repeats)}
    - {name: duration_s, value: $(var duration_s)}
    - {name: settle_s, value: $(var settle_s)}
    - {name: record_bag, value: $(var record_bag)}
