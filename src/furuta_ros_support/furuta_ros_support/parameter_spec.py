"""A node parameter's declaration: name, default, description, range or choices, and its check.

Plain data with rcl_interfaces' descriptor (no rclpy), so that cores and tools read a node's
parameters without starting one (the bench's plan in furuta_bench.sequencer,
tools/write_param_files.py).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default, description and its allowed range or choices."""

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: Sequence[str] | None = None
    read_only: bool = False  # read at start; ``param set`` is refused by rclpy itself

    def descriptor(self) -> ParameterDescriptor:
        """ParameterDescriptor with the range (ros2 param describe shows it)."""
        d = ParameterDescriptor(name=self.name, description=self.description,
                                read_only=self.read_only)
        if self.choices:
            d.additional_constraints = 'one of: ' + ', '.join(self.choices)
        elif self.low is not None and self.high is not None:
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high),
                                                step=0)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(self.low),
                                                             to_value=float(self.high), step=0.0)]
        # the type is checked by :meth:`check`, whose reason names the parameter and the value
        # (rclpy's own says only "Wrong parameter type"); `param set x 3400` sends an integer,
        # which a float parameter takes as a number
        d.dynamic_typing = True
        return d

    def check(self, value: Any) -> str | None:
        """Reason the value is refused, or None."""
        if isinstance(self.default, bool) != isinstance(value, bool):
            return f'{self.name} = {value!r}: must be {type(self.default).__name__}'
        for kind, label in ((str, 'a string'), (int, 'an integer')):
            if isinstance(self.default, kind) and not isinstance(value, kind):
                return f'{self.name} = {value!r}: must be {label}'
        if isinstance(self.default, (list, tuple)):
            if isinstance(value, str) or not isinstance(value, Sequence):
                return f'{self.name} = {value!r}: must be a list'
            if self.default and not all(_same_kind(v, self.default[0]) for v in value):
                return f'{self.name} = {value!r}: every entry must be {type(self.default[0]).__name__}'
        if isinstance(self.default, (int, float)) and not isinstance(self.default, bool):
            if not isinstance(value, (int, float)):
                return f'{self.name} = {value!r}: must be a number'
            if not math.isfinite(value):
                return f'{self.name} = {value!r}: must be finite'
            if self.low is not None and value < self.low:
                return f'{self.name} = {value!r}: must be >= {self.low}'
            if self.high is not None and value > self.high:
                return f'{self.name} = {value!r}: must be <= {self.high}'
        if self.choices and value not in self.choices:
            return f'{self.name} = {value!r}: must be one of {", ".join(self.choices)}'
        return None


def _same_kind(value: Any, like: Any) -> bool:
    """``value`` is of ``like``'s kind: bool, number (int or float), or str."""
    if isinstance(like, bool) or isinstance(value, bool):
        return isinstance(like, bool) and isinstance(value, bool)
    if isinstance(like, (int, float)):
        return isinstance(value, (int, float))
    return isinstance(value, type(like))
