"""The YAML launch files' subset that ``furuta launch`` runs, read into a list of node actions.

The files are ROS 2 YAML launch files, run unchanged by ``ros2 launch`` on a stock Jazzy. Where
ros2launch cannot be installed, :func:`load_launch_file` reads them into :class:`NodeAction`
values that :mod:`.supervisor` starts. Keys and forms follow the YAML front end of ros2/launch and
ros2/launch_ros:

* a file is ``launch:`` with a list of actions, each a one-key mapping
  (launch_yaml ``Parser``: the root entity ``launch``, children by their single key);
* ``arg``: ``name``, ``default``, ``description`` (launch ``DeclareLaunchArgument.parse``);
* ``let``: ``name``, ``value`` (launch ``SetLaunchConfiguration.parse``);
* ``include``: ``file`` and ``arg`` entries of ``name``/``value``
  (launch ``IncludeLaunchDescription.parse``);
* ``node``: ``pkg``, ``exec``, ``name``, ``namespace``, ``param`` (``name``/``value`` or
  ``from``), ``remap`` (``from``/``to``), ``args``, ``ros_args`` (launch_ros ``Node.parse``),
  ``output``, ``respawn``, ``respawn_delay``, ``on_exit`` (only ``shutdown``), ``sigterm_timeout``,
  ``sigkill_timeout`` (launch ``ExecuteProcess.parse``);
* ``if`` / ``unless`` on every action (launch ``Action.parse``), true for ``true``/``1``, false
  for ``false``/``0``, anything else refused (launch ``evaluate_condition_expression``);
* substitutions ``$(var NAME)``, ``$(find-pkg-share PKG)`` and ``$(file-content PATH)`` (launch
  ``FileContent``, which ros2/demos' dummy_robot_bringup uses for robot_state_publisher's
  ``robot_description``), nested innermost first.

Anything else is refused by name with the file it is in: a key this reader does not know would
otherwise be silently dropped, and the graph would run with a setting nobody asked for.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import shlex
from collections.abc import Callable, Mapping
from typing import Any

import yaml

CONDITIONS = ('if', 'unless')
ACTION_KEYS: dict[str, frozenset[str]] = {
    'arg': frozenset({'name', 'default', 'description', *CONDITIONS}),
    'let': frozenset({'name', 'value', *CONDITIONS}),
    'include': frozenset({'file', 'arg', *CONDITIONS}),
    'node': frozenset({'pkg', 'exec', 'name', 'namespace', 'param', 'remap', 'args', 'ros_args',
                       'output', 'respawn', 'respawn_delay', 'on_exit', 'sigterm_timeout',
                       'sigkill_timeout', *CONDITIONS}),
}
OUTPUTS = ('screen', 'log', 'both')


class LaunchFileError(ValueError):
    """A launch file (or an argument given to it) that cannot be run; the message names it."""


@dataclasses.dataclass(frozen=True)
class NodeAction:
    """One process to start: an executable of a package with its ROS arguments.

    ``params`` are ``(name, value)`` with the value as YAML text (``-p name:=value``);
    ``param_files`` go to ``--params-file``; ``remaps`` to ``-r from:=to``.
    """

    package: str
    executable: str
    name: str | None = None
    namespace: str | None = None
    params: tuple[tuple[str, str], ...] = ()
    param_files: tuple[str, ...] = ()
    remaps: tuple[tuple[str, str], ...] = ()
    args: tuple[str, ...] = ()
    ros_args: tuple[str, ...] = ()
    output: str = 'screen'
    respawn: bool = False
    respawn_delay: float = 0.0
    shutdown_on_exit: bool = False
    sigterm_timeout: float = 5.0
    sigkill_timeout: float = 5.0

    @property
    def label(self) -> str:
        """The name its output and reports go by."""
        return self.name or self.executable

    def arguments(self) -> list[str]:
        """The command-line arguments after the executable (``--ros-args`` only when needed)."""
        ros: list[str] = []
        if self.name:
            ros += ['-r', f'__node:={self.name}']
        if self.namespace:
            ros += ['-r', f'__ns:={self.namespace}']
        for path in self.param_files:
            ros += ['--params-file', path]
        for key, value in self.params:
            ros += ['-p', f'{key}:={value}']
        for source, target in self.remaps:
            ros += ['-r', f'{source}:={target}']
        ros += list(self.ros_args)
        return [*self.args, *(['--ros-args', *ros] if ros else [])]


@dataclasses.dataclass
class LaunchPlan:
    """What a launch file asks for: the nodes in order, and every argument its files declare."""

    nodes: list[NodeAction]
    declared: dict[str, str]  # argument name -> description


def package_share(package: str) -> pathlib.Path:
    """``share/<package>`` under the package's ament prefix (``$(find-pkg-share PKG)``)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        return pathlib.Path(get_package_share_directory(package))
    except PackageNotFoundError as exc:
        raise LaunchFileError(f'$(find-pkg-share {package}): package {package!r} not found in '
                              'the ament index') from exc


def parse_launch_arguments(items: list[str]) -> dict[str, str]:
    """``name:=value`` items of the command line; anything else refused by its text."""
    given: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition(':=')
        if not sep or not name:
            raise LaunchFileError(f'launch argument {item!r}: expected name:=value')
        given[name] = value
    return given


def load_launch_file(path: str | pathlib.Path, arguments: Mapping[str, str] | None = None, *,
                     find_share: Callable[[str], pathlib.Path] = package_share) -> LaunchPlan:
    """Read ``path`` (and what it includes) with ``arguments`` into a :class:`LaunchPlan`.

    Raises
    ------
    LaunchFileError
        Unknown action or key, a missing argument, an argument no file declares, an unknown
        substitution or package, a condition that is not a boolean; the message names them.
    """
    given = dict(arguments or {})
    plan = LaunchPlan([], {})
    _Reader(find_share, plan).read(pathlib.Path(path), dict(given))
    unknown = sorted(set(given) - set(plan.declared))
    if unknown:
        raise LaunchFileError(f'{path}: no argument {", ".join(unknown)} (declared: '
                              f'{", ".join(sorted(plan.declared)) or "none"})')
    return plan


class _Reader:
    def __init__(self, find_share: Callable[[str], pathlib.Path], plan: LaunchPlan) -> None:
        self.find_share, self.plan = find_share, plan

    def read(self, path: pathlib.Path, context: dict[str, str]) -> None:
        try:
            document = yaml.safe_load(path.read_text())
        except OSError as exc:
            raise LaunchFileError(f'launch file {path}: {exc.strerror}') from exc
        except yaml.YAMLError as exc:
            raise LaunchFileError(f'launch file {path}: not YAML ({exc})') from exc
        if not isinstance(document, dict) or list(document) != ['launch'] or \
                not isinstance(document['launch'], list):
            raise LaunchFileError(f'{path}: expected one key `launch` with a list of actions')
        for index, entry in enumerate(document['launch']):
            where = f'{path}: action {index + 1}'
            if not isinstance(entry, dict) or len(entry) != 1:
                raise LaunchFileError(f'{where}: expected a mapping of one action name')
            (kind, body), = entry.items()
            if kind not in ACTION_KEYS:
                raise LaunchFileError(f'{where}: unknown action {kind!r} (known: '
                                      f'{", ".join(ACTION_KEYS)})')
            if not isinstance(body, dict):
                raise LaunchFileError(f'{where} ({kind}): expected a mapping')
            extra = sorted(set(body) - ACTION_KEYS[kind])
            if extra:
                raise LaunchFileError(f'{where} ({kind}): unknown key {", ".join(extra)}')
            if self._enabled(body, context, where):
                getattr(self, f'_{kind}')(body, context, f'{where} ({kind})', path)

    def substitute(self, text: Any, context: Mapping[str, str], where: str) -> str:
        if isinstance(text, bool):
            return 'true' if text else 'false'
        if not isinstance(text, str | int | float):
            raise LaunchFileError(f'{where}: expected text, got {text!r}')
        out, _ = self._expand(str(text), 0, context, where, inside=False)
        return out

    def _expand(self, text: str, i: int, context: Mapping[str, str], where: str, *,
                inside: bool) -> tuple[str, int]:
        """``text`` from ``i`` with each ``$(...)`` replaced, innermost first.

        As launch's frontend nests them (``$(file-content '$(find-pkg-share P)/f')``); a value
        substituted is never read again for substitutions.
        """
        out: list[str] = []
        while i < len(text):
            if text.startswith('$(', i):
                inner, i = self._expand(text, i + 2, context, where, inside=True)
                out.append(self._evaluate(inner, context, where))
            elif inside and text[i] == ')':
                return ''.join(out), i + 1
            else:
                out.append(text[i])
                i += 1
        if inside:
            raise LaunchFileError(f'{where}: unclosed substitution in {text!r}')
        return ''.join(out), i

    def _evaluate(self, inner: str, context: Mapping[str, str], where: str) -> str:
        try:
            words = shlex.split(inner)  # quoted words, as launch's: $(file-content 'PATH')
        except ValueError as exc:
            raise LaunchFileError(f'{where}: $({inner}): {exc}') from None
        if len(words) == 2 and words[0] == 'var':
            if words[1] not in context:
                raise LaunchFileError(f'{where}: $(var {words[1]}): no such argument')
            return context[words[1]]
        if len(words) == 2 and words[0] == 'find-pkg-share':
            return str(self.find_share(words[1]))
        if len(words) == 2 and words[0] == 'file-content':  # launch's FileContent (Iron and later)
            try:
                return pathlib.Path(words[1]).read_text()
            except OSError as exc:
                raise LaunchFileError(f'{where}: $(file-content {words[1]}): {exc.strerror}') from None
        raise LaunchFileError(f'{where}: unknown substitution $({inner}) '
                              '(known: var, find-pkg-share, file-content)')

    def _boolean(self, value: Any, context: Mapping[str, str], where: str) -> bool:
        text = self.substitute(value, context, where).strip().lower()
        if text in ('true', '1'):
            return True
        if text in ('false', '0'):
            return False
        raise LaunchFileError(f'{where}: {value!r} = {text!r} is not a boolean (true/false/1/0)')

    def _enabled(self, body: dict, context: Mapping[str, str], where: str) -> bool:
        if 'if' in body and not self._boolean(body['if'], context, f'{where} if'):
            return False
        return not ('unless' in body and self._boolean(body['unless'], context, f'{where} unless'))

    @staticmethod
    def _required(body: dict, key: str, where: str) -> Any:
        if key not in body:
            raise LaunchFileError(f'{where}: missing key {key!r}')
        return body[key]

    def _arg(self, body: dict, context: dict[str, str], where: str, path: pathlib.Path) -> None:
        name = str(self._required(body, 'name', where))
        self.plan.declared.setdefault(name, str(body.get('description', '')))
        if name in context:
            return
        if 'default' not in body:
            raise LaunchFileError(f'{path}: missing argument {name!r} (give {name}:=VALUE)')
        context[name] = self.substitute(body['default'], context, f'{where} {name}')

    def _let(self, body: dict, context: dict[str, str], where: str, path: pathlib.Path) -> None:
        name = str(self._required(body, 'name', where))
        context[name] = self.substitute(self._required(body, 'value', where), context, where)

    def _include(self, body: dict, context: dict[str, str], where: str, path: pathlib.Path) -> None:
        target = pathlib.Path(self.substitute(self._required(body, 'file', where), context, where))
        child = dict(context)  # the included file sees this one's arguments and its own
        for item in body.get('arg') or []:
            if not isinstance(item, dict) or set(item) != {'name', 'value'}:
                raise LaunchFileError(f'{where}: each arg needs exactly name and value, got {item!r}')
            child[str(item['name'])] = self.substitute(item['value'], context, where)
        self.read(target if target.is_absolute() else path.parent / target, child)

    def _node(self, body: dict, context: dict[str, str], where: str, path: pathlib.Path) -> None:
        def text(key: str, default: str | None = None) -> str | None:
            return self.substitute(body[key], context, f'{where} {key}') if key in body else default

        params, files = [], []
        for item in body.get('param') or []:
            if isinstance(item, dict) and set(item) == {'from'}:
                files.append(self.substitute(item['from'], context, f'{where} param'))
            elif isinstance(item, dict) and set(item) == {'name', 'value'}:
                params.append((str(item['name']), self._param_value(item['value'], context, where)))
            else:
                raise LaunchFileError(f'{where}: each param needs name and value, or from; '
                                      f'got {item!r}')
        remaps = []
        for item in body.get('remap') or []:
            if not isinstance(item, dict) or set(item) != {'from', 'to'}:
                raise LaunchFileError(f'{where}: each remap needs exactly from and to, got {item!r}')
            remaps.append((self.substitute(item['from'], context, where),
                           self.substitute(item['to'], context, where)))
        output = text('output', 'screen')
        if output not in OUTPUTS:
            raise LaunchFileError(f'{where}: output = {output!r}: one of {", ".join(OUTPUTS)}')
        on_exit = text('on_exit')
        if on_exit not in (None, 'shutdown'):
            raise LaunchFileError(f'{where}: on_exit = {on_exit!r}: only shutdown is supported')
        self.plan.nodes.append(NodeAction(
            package=text('pkg') or self._required(body, 'pkg', where),
            executable=text('exec') or self._required(body, 'exec', where),
            name=text('name'), namespace=text('namespace'), params=tuple(params),
            param_files=tuple(files), remaps=tuple(remaps),
            args=tuple(shlex.split(text('args', ''))), ros_args=tuple(shlex.split(text('ros_args', ''))),
            output=output,
            respawn='respawn' in body and self._boolean(body['respawn'], context, f'{where} respawn'),
            respawn_delay=self._seconds(body, 'respawn_delay', 0.0, context, where),
            shutdown_on_exit=on_exit == 'shutdown',
            sigterm_timeout=self._seconds(body, 'sigterm_timeout', 5.0, context, where),
            sigkill_timeout=self._seconds(body, 'sigkill_timeout', 5.0, context, where)))

    def _param_value(self, value: Any, context: Mapping[str, str], where: str) -> str:
        if isinstance(value, list):  # a YAML list: each item substituted, written back as YAML
            items = [self.substitute(v, context, f'{where} param') for v in value]
            return '[' + ', '.join(items) + ']'
        text = self.substitute(value, context, f'{where} param')
        if '\n' in text:  # a file's content (a URDF): one YAML double-quoted string, as JSON writes it
            return json.dumps(text)
        return text if text else "''"  # `-p name:=` would be null, not the empty string

    def _seconds(self, body: dict, key: str, default: float, context: Mapping[str, str],
                 where: str) -> float:
        if key not in body:
            return default
        text = self.substitute(body[key], context, f'{where} {key}')
        try:
            value = float(text)
        except ValueError:
            value = -1.0
        if not value >= 0.0:
            raise LaunchFileError(f'{where}: {key} = {text!r}: expected seconds >= 0')
        return value
