"""The friction_estimator node's ROS parameters: declarations and the immutable snapshot.

Kept apart from the node so that tools/write_param_files.py and the tests read them without a
node; the node declares them (ParameterSnapshot) and reads one snapshot per state.
"""

from __future__ import annotations

import dataclasses

from furuta_ros_support.ros_plumbing import REALTIME_PRIORITY, ParamSpec

from .estimators import MODEL_NAMES
from .params import FrictionParams


@dataclasses.dataclass(frozen=True)
class EstimatorSettings:
    """The immutable parameter snapshot of the node."""

    model: str
    sample_time: float
    velocity_source: str
    adapted_file: str
    params: FrictionParams


def parameter_specs() -> list[ParamSpec]:
    """Every parameter of the node with its description and range."""
    defaults = FrictionParams()
    specs = [
        ParamSpec('model', 'none', 'friction model (furuta_friction.MODEL_NAMES)',
                  choices=MODEL_NAMES),
        ParamSpec('sample_time', 1e-3, 'estimator sample time T [s]: the graph period', 1e-5, 1.0),
        ParamSpec('velocity_source', 'measured', 'velocity the estimator uses',
                  choices=('measured', 'estimated')),
        ParamSpec('adapted_file', 'friction_adapted.yaml', 'where ~/write_adapted writes the forces'),
        REALTIME_PRIORITY,
    ]
    for field in dataclasses.fields(FrictionParams):
        specs.append(ParamSpec(field.name, getattr(defaults, field.name),
                               f'{field.name} (FrictionParams; rotational units, Table C.2 default)',
                               *FrictionParams.value_range(field.name)))
    return specs


def build_settings(values: dict) -> EstimatorSettings:
    """Snapshot from parameter values; the core refuses bad combinations by name."""
    friction = {f.name: float(values[f.name]) for f in dataclasses.fields(FrictionParams)}
    return EstimatorSettings(values['model'], float(values['sample_time']), values['velocity_source'],
                             values['adapted_file'], FrictionParams(**friction))
