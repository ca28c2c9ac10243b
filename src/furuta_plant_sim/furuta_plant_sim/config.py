"""YAML input of the plant parameters (section ``plant`` of a parameters file)."""

from __future__ import annotations

import pathlib

from furuta_friction.config import read_yaml_section

from .model import FurutaParams


def load_plant_params(path: str | pathlib.Path, section: str = 'plant') -> FurutaParams:
    """Plant parameters from ``section`` of a YAML file (defaults: Table C.2, section 4.1)."""
    return FurutaParams.from_mapping(read_yaml_section(path, section))
