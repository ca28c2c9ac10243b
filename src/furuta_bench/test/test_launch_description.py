"""The YAML launch subset: the project's launch files read into nodes; everything else refused by name."""

from __future__ import annotations

import pathlib

import pytest
import yaml

from furuta_bench.launching.description import (
    LaunchFileError,
    load_launch_file,
    parse_launch_arguments,
)

LAUNCH = pathlib.Path(__file__).resolve().parents[1] / 'launch'


def share(package: str) -> pathlib.Path:
    """$(find-pkg-share) over the source tree: furuta_bench's launch folder is here."""
    if package == 'furuta_bench':
        return LAUNCH.parent
    raise LaunchFileError(f'$(find-pkg-share {package}): package {package!r} not found')


def load(name: str, **arguments: str):
    """The launch file ``name`` of furuta_bench with ``arguments``."""
    return load_launch_file(LAUNCH / name, arguments, find_share=share)


def params(plan, executable: str) -> dict[str, str]:
    """The one ``executable``'s parameters, name -> YAML text."""
    (node,) = [n for n in plan.nodes if n.executable == executable]
    return dict(node.params)


def test_the_simulated_graph_in_lockstep() -> None:
    """lockstep:=true: plant_sim on lockstep, the controller on /clock, every node ends the launch."""
    plan = load('sim_graph.launch.yaml', model='lugre_freidovich', lockstep='true')
    assert [n.executable for n in plan.nodes] == ['plant_sim', 'observer', 'friction_estimator',
                                                   'controller']
    assert params(plan, 'plant_sim')['clock_mode'] == 'lockstep'
    assert params(plan, 'controller')['use_sim_time'] == 'true'
    assert params(plan, 'friction_estimator')['model'] == 'lugre_freidovich'
    assert all(n.shutdown_on_exit for n in plan.nodes)  # a loop node that ends ends the launch
    plant = plan.nodes[0]
    assert plant.arguments()[:3] == ['--ros-args', '-r', '__node:=plant_sim']
    assert '-p' in plant.arguments() and 'clock_mode:=lockstep' in plant.arguments()


def test_real_time_is_the_default() -> None:
    """Without arguments: real time."""
    plan = load('sim_graph.launch.yaml')
    assert params(plan, 'plant_sim')['clock_mode'] == 'realtime'
    assert params(plan, 'controller')['use_sim_time'] == 'false'


@pytest.mark.parametrize('graph, readers', [
    ('sim_graph.launch.yaml', ['plant_sim', 'observer', 'controller']),
    ('hw_graph.launch.yaml', ['observer', 'controller'])])
def test_a_plant_file_reaches_every_node_that_models_the_plant(graph: str, readers: list[str]) -> None:
    """params_file:=F: the plant simulates F, the controller's LQ and the observer's model are F's."""
    plan = load(graph, params_file='/rigs/qube/plant.yaml')
    given = [n.executable for n in plan.nodes if 'params_file' in dict(n.params)]
    assert given == readers
    assert {yaml.safe_load(params(plan, n)['params_file']) for n in readers} == {'/rigs/qube/plant.yaml'}
    assert params(load(graph), readers[0])['params_file'] in ("''", '""', '')  # default: Table C.2


@pytest.mark.parametrize('graph, first, own_argument', [('sim', 'plant_sim', 'lockstep'),
                                                        ('hw', 'hw_bridge', 'port')])
def test_the_bench_includes_either_graph(graph: str, first: str, own_argument: str) -> None:
    """graph:=sim|hw includes that graph's file; the bench comes last."""
    plan = load('bench.launch.yaml', graph=graph, cycles='[zero]', record_bag='')
    assert plan.nodes[0].executable == first
    assert plan.nodes[-1].executable == 'bench'
    bench = params(plan, 'bench')
    assert bench['cycles'] == '[zero]'
    assert bench['record_bag'] == "''"  # the empty string, not YAML's null
    assert own_argument in plan.declared  # the included file's arguments are the launch's


def test_the_hardware_graph_takes_the_port() -> None:
    """Port, baud, board and realtime_priority reach hw_bridge; the controller on wall time."""
    plan = load('hw_graph.launch.yaml', port='/dev/ttyACM3', realtime_priority='50', baud='1000000')
    assert params(plan, 'hw_bridge') == {'port': '/dev/ttyACM3', 'baud': '1000000', 'board': 'auto',
                                         'realtime_priority': '50'}
    assert params(plan, 'controller')['use_sim_time'] == 'false'


@pytest.mark.parametrize('graph', ['sim_graph.launch.yaml', 'hw_graph.launch.yaml'])
def test_the_display_nodes_are_behind_their_arguments(graph: str) -> None:
    """joint_states:=true adds /joint_states; robot_state_publisher:=true adds it with the URDF.

    robot_description is the file's content ($(file-content '$(find-pkg-share ...)/urdf/...'),
    nested as ros2/demos' dummy_robot_bringup writes it), handed over as one YAML string; neither
    display node ends the launch when it ends.
    """
    assert {'joint_states', 'robot_state_publisher'} & {n.executable for n in load(graph).nodes} == set()
    plan = load(graph, joint_states='true', robot_state_publisher='true')
    display = plan.nodes[-2:]
    assert [n.executable for n in display] == ['joint_states', 'robot_state_publisher']
    assert not any(n.shutdown_on_exit for n in display)
    urdf_text = (LAUNCH.parent / 'urdf' / 'furuta_pendulum.urdf').read_text()
    description = params(plan, 'robot_state_publisher')['robot_description']
    assert yaml.safe_load(description) == urdf_text  # what `-p robot_description:=...` parses to
    assert params(plan, 'robot_state_publisher')['use_sim_time'] == params(plan, 'controller')['use_sim_time']


def write(tmp_path: pathlib.Path, text: str) -> pathlib.Path:
    """A launch file in ``tmp_path`` with ``text``."""
    path = tmp_path / 'x.launch.yaml'
    path.write_text(text)
    return path


@pytest.mark.parametrize('text, arguments, message', [
    ('launch:\n- node: {pkg: a, exec: b, colour: red}\n', {}, 'unknown key colour'),
    ('launch:\n- group: {}\n', {}, "unknown action 'group'"),
    ('launch:\n- arg: {name: port}\n', {}, "missing argument 'port' (give port:=VALUE)"),
    ('launch:\n- arg: {name: a, default: x}\n', {'b': '1'}, 'no argument b (declared: a)'),
    ('launch:\n- node: {pkg: $(find-pkg-share nope), exec: b}\n', {}, "package 'nope' not found"),
    ('launch:\n- node: {pkg: $(env HOME), exec: b}\n', {}, 'unknown substitution $(env HOME)'),
    ('launch:\n- node: {pkg: a, exec: b, if: maybe}\n', {}, "'maybe' is not a boolean"),
    ('launch:\n- node: {pkg: a, exec: b, on_exit: restart}\n', {}, "on_exit = 'restart'"),
    ('launch:\n- node: {pkg: a, exec: b, respawn_delay: -1}\n', {}, "respawn_delay = '-1'"),
    ('launch:\n- node: {exec: b}\n', {}, "missing key 'pkg'"),
    ('launch:\n- node: {pkg: a, exec: b, param: [{name: x}]}\n', {}, 'each param needs name and value'),
    ('nodes: []\n', {}, 'expected one key `launch`'),
    ("launch:\n- node: {pkg: a, exec: b, param: [{name: d, value: \"$(file-content '/nope/x.urdf')\"}]}\n",
     {},
     '$(file-content /nope/x.urdf): No such file or directory'),
    ('launch:\n- node: {pkg: $(var a, exec: b}\n', {}, 'unclosed substitution'),
    ("launch:\n- node: {pkg: \"$(var 'a)\", exec: b}\n", {}, 'No closing quotation'),
])
def test_refusals_name_what_is_wrong(tmp_path: pathlib.Path, text: str, arguments: dict,
                                     message: str) -> None:
    """Each refusal is one line naming the key, action, argument, substitution or value."""
    with pytest.raises(LaunchFileError) as refused:
        load_launch_file(write(tmp_path, text), arguments, find_share=share)
    assert message in str(refused.value)
    assert '\n' not in str(refused.value)  # one line


def test_conditions_and_let(tmp_path: pathlib.Path) -> None:
    """if/unless take booleans, let sets a value, args go before any --ros-args."""
    path = write(tmp_path, 'launch:\n'
                 '- arg: {name: view, default: "false"}\n'
                 '- let: {name: who, value: rsp}\n'
                 '- node: {pkg: robot_state_publisher, exec: $(var who), if: $(var view)}\n'
                 '- node: {pkg: a, exec: b, unless: $(var view), respawn: "true", args: "--rate 5"}\n')
    (node,) = load_launch_file(path, {}, find_share=share).nodes
    assert node.respawn and node.arguments() == ['--rate', '5']  # no --ros-args when none needed
    both = load_launch_file(path, {'view': 'true'}, find_share=share).nodes
    assert [n.executable for n in both] == ['rsp']


def test_command_line_arguments() -> None:
    """name:=value items; anything else refused with its text."""
    assert parse_launch_arguments(['model:=dahl', 'cycles:=[zero, step]']) == {
        'model': 'dahl', 'cycles': '[zero, step]'}
    with pytest.raises(LaunchFileError, match="'model=dahl': expected name:=value"):
        parse_launch_arguments(['model=dahl'])


def test_substitutions_nest_and_values_are_not_read_again(tmp_path: pathlib.Path) -> None:
    """Innermost first ($(file-content '$(var dir)/f')); a value that looks like one stays text."""
    (tmp_path / 'f').write_text('inside\n')
    path = write(tmp_path, 'launch:\n'
                 '- arg: {name: dir}\n- arg: {name: raw}\n'
                 "- node: {pkg: a, exec: b, name: \"$(var raw)\", "
                 "param: [{name: d, value: \"<$(file-content '$(var dir)/f')>\"}]}\n")
    (node,) = load_launch_file(path, {'dir': str(tmp_path), 'raw': '$(var dir)'}, find_share=share).nodes
    assert node.name == '$(var dir)'
    assert yaml.safe_load(dict(node.params)['d']) == '<inside\n>'


@pytest.mark.parametrize('graph, arguments', [
    ('sim_graph.launch.yaml', {'lockstep': 'true', 'model': 'coulomb'}),
    ('sim_graph.launch.yaml', {'rate_hz': '500.0', 'sample_time': '0.002', 'realtime_priority': '50'}),
    ('hw_graph.launch.yaml', {'port': '/dev/ttyACM0', 'baud': '1000000'})])
def test_composed_is_one_process_with_the_parameters_of_the_four(graph: str, arguments: dict) -> None:
    """composed:=true: one composed_graph with every parameter the four processes get, none else.

    ``-p`` reaches every node in the process that declares the name, so no two of the four may
    be given one name with two values; the display nodes stay their own processes.
    """
    apart = load(graph, **arguments, joint_states='true')
    together = load(graph, **arguments, joint_states='true', composed='true')
    loop = [n for n in apart.nodes if n.executable != 'joint_states']
    assert len(loop) == 4 and [n.executable for n in together.nodes] == ['composed_graph', 'joint_states']
    merged: dict[str, str] = {}
    for node in loop:
        for key, value in node.params:
            assert merged.setdefault(key, value) == value, (key, node.executable)
    composed = together.nodes[0]
    assert dict(composed.params) == merged and composed.name is None  # four names, not one
    assert composed.args == ('--plant', 'sim' if graph.startswith('sim') else 'hw')
    assert composed.shutdown_on_exit
