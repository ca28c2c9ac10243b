"""Validation shared by the parameter dataclasses of the cores (friction, plant, plant effects).

Each error names the field and the value; the error class is the caller's, so a plant parameter
is refused as a PlantParameterError and a friction parameter as a FrictionParameterError.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

ErrorFactory = Callable[[str, Any, str], Exception]


def value_error(field: str, value: Any, reason: str) -> ValueError:
    """A plain ValueError naming the field and the value (for cores without an error class)."""
    return ValueError(f'{field} = {value!r}: {reason}')


def build_from_mapping(cls: type, values: Mapping[str, Any], error: ErrorFactory, what: str) -> Any:
    """``cls(**values)``, refusing any key that is not a field of ``cls`` by name."""
    known = {f.name for f in dataclasses.fields(cls)}
    for key in values:
        if key not in known:
            raise error(str(key), values[key], f'unknown {what}')
    return cls(**dict(values))


def require_finite_numbers(obj: Any, error: ErrorFactory, skip: Iterable[str] = ()) -> None:
    """Every field (but ``skip``) must be a real, finite number; ints become floats in place."""
    skipped = set(skip)
    for field in dataclasses.fields(obj):
        if field.name in skipped:
            continue
        value = getattr(obj, field.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise error(field.name, value, 'must be a real number')
        if not math.isfinite(value):
            raise error(field.name, value, 'must be finite')
        object.__setattr__(obj, field.name, float(value))


def require_positive_numbers(obj: Any, error: ErrorFactory) -> None:
    """Every field must be a real, finite number > 0 (lengths, masses, scales)."""
    require_finite_numbers(obj, error)
    for field in dataclasses.fields(obj):
        if not getattr(obj, field.name) > 0.0:
            raise error(field.name, getattr(obj, field.name), 'must be > 0')
