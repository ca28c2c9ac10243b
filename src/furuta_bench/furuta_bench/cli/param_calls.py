"""The parameter service calls behind `furuta param`, from one rclpy node.

Used by the command itself (``--no-daemon``, :func:`execute_here`) and by its daemon
(:mod:`furuta_bench.cli.param_daemon`), which keeps one :class:`ServiceCalls` for its life.
"""

from __future__ import annotations

from typing import Any

import yaml


def to_parameter_value(value: Any):
    """ParameterValue of a Python value (bool, int, float, str or a homogeneous list)."""
    from rcl_interfaces.msg import ParameterType, ParameterValue

    pv = ParameterValue()
    if isinstance(value, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, list) and value and all(isinstance(v, bool) for v in value):
        pv.type, pv.bool_array_value = ParameterType.PARAMETER_BOOL_ARRAY, value
    elif isinstance(value, list) and value and all(isinstance(v, int) for v in value):
        pv.type, pv.integer_array_value = ParameterType.PARAMETER_INTEGER_ARRAY, value
    elif isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value):
        pv.type, pv.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, [float(v) for v in value]
    elif isinstance(value, list) and all(isinstance(v, str) for v in value):
        pv.type, pv.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, value
    else:
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, str(value)
    return pv


def from_parameter_value(pv) -> Any:
    """Python value of a ParameterValue."""
    from rclpy.parameter import parameter_value_to_python
    return parameter_value_to_python(pv)


class ServiceCalls:
    """Parameter service calls from one rclpy node, its clients kept for the next call."""

    def __init__(self, node) -> None:
        self.node = node
        self._clients: dict[str, object] = {}

    def call(self, srv_type, name: str, request, timeout: float):
        """Call a service and wait for the answer; LookupError when the node does not answer."""
        import rclpy
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            raise LookupError(name)
        future = client.call_async(request)
        rclpy.spin_until_future_complete(self.node, future, timeout_sec=timeout)
        if future.result() is None:
            raise LookupError(name)
        return future.result()


def execute(calls: ServiceCalls, verb: str, node: str, name: str | None, value: str | None,
            timeout: float) -> tuple[int, str, str]:
    """Run one verb against ``node``'s parameter services: (exit code, stdout, stderr)."""
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
    from rclpy.exceptions import NameValidationException

    target = node if node.startswith('/') else '/' + node
    try:
        if verb == 'set':
            request = SetParameters.Request(parameters=[Parameter(
                name=name, value=to_parameter_value(yaml.safe_load(value)))])
            result = calls.call(SetParameters, f'{target}/set_parameters', request, timeout).results[0]
            if not result.successful:
                return 1, '', f'Setting parameter failed: {result.reason}\n'
            return 0, 'Set parameter successful\n', ''
        if verb == 'get':
            response = calls.call(GetParameters, f'{target}/get_parameters',
                                  GetParameters.Request(names=[name]), timeout)
            if not response.values or response.values[0].type == 0:
                return 1, '', f'Parameter not set: {name}\n'
            return 0, f'{from_parameter_value(response.values[0])}\n', ''
        if verb == 'list':
            response = calls.call(ListParameters, f'{target}/list_parameters',
                                  ListParameters.Request(), timeout)
            return 0, ''.join(f'  {n}\n' for n in sorted(response.result.names)), ''
        d = calls.call(DescribeParameters, f'{target}/describe_parameters',
                       DescribeParameters.Request(names=[name]), timeout).descriptors[0]
        lines = [f'Parameter name: {d.name}', f'  Description: {d.description}']
        lines += [f'  Range: {r.from_value} .. {r.to_value}'
                  for r in [*d.floating_point_range, *d.integer_range]]
        if d.additional_constraints:
            lines.append(f'  Constraints: {d.additional_constraints}')
        return 0, ''.join(line + '\n' for line in lines), ''
    except LookupError:
        return 1, '', f'furuta param: node {target} not found\n'
    except NameValidationException as exc:
        why = str(exc).splitlines()[0]
        return 2, '', f'furuta param: node = {node!r}: not a valid ROS node name ({why})\n'
    except yaml.YAMLError as exc:
        return 2, '', f'furuta param set: value {value!r} is not YAML: {exc}\n'


def execute_here(verb: str, node: str, name: str | None, value: str | None,
                 timeout: float) -> tuple[int, str, str]:
    """:func:`execute` from a node of this process, created and destroyed around the call."""
    import rclpy
    rclpy.init()
    ros_node = rclpy.create_node('furuta_param_client')
    try:
        return execute(ServiceCalls(ros_node), verb, node, name, value, timeout)
    finally:
        ros_node.destroy_node()
        rclpy.try_shutdown()
