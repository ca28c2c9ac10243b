"""ParamSpec.check: every refusal names the parameter and the value; what is valid passes."""

from __future__ import annotations

import array

import pytest

from furuta_ros_support.parameter_spec import ParamSpec

MODEL = ParamSpec('model', 'none', 'friction model', choices=('none', 'lugre'))
SIGMA = ParamSpec('sigma_0', 340.0, 'bristle stiffness', 0.0, 1e12)
PERIODS = ParamSpec('stale_periods', 1000, 'periods', 1, 100000)
FLAG = ParamSpec('swing_up', False, 'swing-up')
WEIGHTS = ParamSpec('Q_diag', [100.0, 1.0], 'weights')
OBSERVED = ParamSpec('observed', [False, False], 'per state')
PATH = ParamSpec('params_file', '', 'a YAML file')


@pytest.mark.parametrize(('spec', 'value', 'says'), [
    (MODEL, 3, 'must be a string'),
    (MODEL, 'bogus', 'must be one of none, lugre'),
    (SIGMA, 'x', 'must be a number'),
    (SIGMA, float('nan'), 'must be finite'),
    (SIGMA, -1.0, 'must be >= 0.0'),
    (SIGMA, True, 'must be float'),
    (PERIODS, 3.5, 'must be an integer'),
    (PERIODS, 0, 'must be >= 1'),
    (FLAG, 1, 'must be bool'),
    (WEIGHTS, 'a', 'must be a list'),
    (WEIGHTS, ['a', 'b'], 'every entry must be float'),
    (WEIGHTS, [True, False], 'every entry must be float'),
    (OBSERVED, [1.0, 0.0], 'every entry must be bool'),
    (PATH, 5, 'must be a string'),
])
def test_a_refused_value_is_named_with_its_parameter(spec: ParamSpec, value: object, says: str) -> None:
    """The reason starts with ``name = value`` and says what is wrong."""
    reason = spec.check(value)
    assert reason is not None and reason.startswith(f'{spec.name} = {value!r}: '), reason
    assert says in reason


@pytest.mark.parametrize(('spec', 'value'), [
    (MODEL, 'lugre'), (SIGMA, 5), (SIGMA, 1e3), (PERIODS, 10), (FLAG, True),
    (WEIGHTS, [1, 2.5]), (WEIGHTS, array.array('d', [1.0, 2.0])), (OBSERVED, [True, False]),
    (PATH, '/tmp/x.yaml'),
])
def test_a_valid_value_passes(spec: ParamSpec, value: object) -> None:
    """Integers for a float, and any sequence for a list (rclpy hands arrays over as either)."""
    assert spec.check(value) is None


@pytest.mark.parametrize('spec', [MODEL, SIGMA, PERIODS, FLAG, WEIGHTS, PATH])
def test_the_type_is_left_to_check(spec: ParamSpec) -> None:
    """dynamic_typing: rclpy's own refusal ("Wrong parameter type") names neither field nor value."""
    assert spec.descriptor().dynamic_typing
