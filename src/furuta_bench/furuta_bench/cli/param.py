"""Get, set and list parameters of a running node through the rcl_interfaces services.

Exactly what `ros2 param` does: /NODE/set_parameters, /NODE/get_parameters and
/NODE/list_parameters (and describe_parameters for the ranges). VALUE is read as YAML, like
ros2cli: ``true`` is a bool, ``3`` an integer, ``3.0`` a double, ``[1, 2]`` an array, else a
string. A refused set prints the node's reason and exits 1.

    furuta param set /friction_estimator model lugre_freidovich
    furuta param get /friction_estimator sigma_0
    furuta param list /friction_estimator
"""

from __future__ import annotations

import argparse
import sys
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


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta param``."""
    parser.add_argument('verb', choices=('set', 'get', 'list', 'describe'))
    parser.add_argument('node', help='node name, e.g. /friction_estimator')
    parser.add_argument('name', nargs='?', help='parameter name (set, get, describe)')
    parser.add_argument('value', nargs='?', help='new value (set), read as YAML')
    parser.add_argument('--timeout', type=float, default=10.0, help='seconds to wait for the node')


def call(node, srv_type, name: str, request, timeout: float):
    """Call a service and wait for the answer; LookupError when the node does not answer."""
    import rclpy
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=timeout):
        raise LookupError(name)
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if future.result() is None:
        raise LookupError(name)
    return future.result()


def main(args: argparse.Namespace) -> int:
    """Run the verb against the node's parameter services."""
    import rclpy
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters

    if args.verb in ('set', 'get', 'describe') and not args.name:
        print(f'furuta param {args.verb}: a parameter name is needed', file=sys.stderr)
        return 2
    if args.verb == 'set' and args.value is None:
        print('furuta param set: a value is needed', file=sys.stderr)
        return 2
    target = args.node if args.node.startswith('/') else '/' + args.node
    rclpy.init()
    node = rclpy.create_node('furuta_param_client')
    try:
        if args.verb == 'set':
            request = SetParameters.Request(parameters=[Parameter(
                name=args.name, value=to_parameter_value(yaml.safe_load(args.value)))])
            response = call(node, SetParameters, f'{target}/set_parameters', request, args.timeout)
            result = response.results[0]
            if not result.successful:
                print(f'Setting parameter failed: {result.reason}', file=sys.stderr)
                return 1
            print('Set parameter successful')
        elif args.verb == 'get':
            response = call(node, GetParameters, f'{target}/get_parameters',
                            GetParameters.Request(names=[args.name]), args.timeout)
            if not response.values or response.values[0].type == 0:
                print(f'Parameter not set: {args.name}', file=sys.stderr)
                return 1
            print(from_parameter_value(response.values[0]))
        elif args.verb == 'list':
            response = call(node, ListParameters, f'{target}/list_parameters',
                            ListParameters.Request(), args.timeout)
            for name in sorted(response.result.names):
                print(f'  {name}')
        else:
            response = call(node, DescribeParameters, f'{target}/describe_parameters',
                            DescribeParameters.Request(names=[args.name]), args.timeout)
            d = response.descriptors[0]
            print(f'Parameter name: {d.name}\n  Description: {d.description}')
            for r in d.floating_point_range:
                print(f'  Range: {r.from_value} .. {r.to_value}')
            for r in d.integer_range:
                print(f'  Range: {r.from_value} .. {r.to_value}')
            if d.additional_constraints:
                print(f'  Constraints: {d.additional_constraints}')
        return 0
    except LookupError:
        print(f'furuta param: node {target} not found', file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
