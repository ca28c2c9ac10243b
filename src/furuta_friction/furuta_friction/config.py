"""YAML input of parameter files, kept apart from the models.

A parameters file has one mapping per part of the loop, for example::

    plant:     {R: 0.254, J: 0.0014}
    friction:  {F_c_pos: 0.014, F_s_pos: 0.019}

Missing keys take the Table C.2 defaults; unknown keys are refused by name.
"""

from __future__ import annotations

import pathlib
from typing import Any

import yaml

from .params import FrictionParams


class ConfigError(ValueError):
    """A parameters file could not be used; says which file and what is wrong."""


def read_yaml_section(path: str | pathlib.Path, section: str) -> dict[str, Any]:
    """Return the mapping ``section`` of the YAML file at ``path`` ({} when absent)."""
    path = pathlib.Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read: {exc.strerror}') from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML: {exc}') from exc
    if document is None:
        return {}
    if not isinstance(document, dict):
        raise ConfigError(f'{path}: top level must be a mapping, got {type(document).__name__}')
    value = document.get(section, {})
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(f'{path}: section {section!r} must be a mapping, '
                          f'got {type(value).__name__}')
    return value


def load_friction_params(path: str | pathlib.Path, section: str = 'friction') -> FrictionParams:
    """Friction parameters from ``section`` of a YAML file (defaults: Table C.2)."""
    return FrictionParams.from_mapping(read_yaml_section(path, section))
