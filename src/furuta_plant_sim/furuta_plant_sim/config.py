"""YAML input of the plant parameters (section ``plant`` of a parameters file)."""

from __future__ import annotations

import pathlib
from collections.abc import Mapping
from typing import Any

from furuta_friction.config import read_yaml_section

from .model import FurutaParams


def load_plant_params(path: str | pathlib.Path, section: str = 'plant') -> FurutaParams:
    """Plant parameters from ``section`` of a YAML file (defaults: Table C.2, section 4.1)."""
    return FurutaParams.from_mapping(read_yaml_section(path, section))


def plant_of_params_file(path: str, defaults: Mapping[str, Any] | None = None) -> FurutaParams:
    """The plant a node is designed for: ``plant:`` of the plant_sim parameters file at ``path``.

    What the section leaves out comes from ``defaults`` (a node's own ``k_u`` and ``u_max``),
    then Table C.2. An empty ``path`` is ``defaults`` over Table C.2, the plant_sim default. The
    file is the one ``furuta identify --plant-out`` writes and plant_sim reads (``params_file``),
    so the controller's LQ and the observer's model are those of the plant simulated or identified.
    A file that cannot be used is refused as ``params_file = '...': what is wrong``.
    """
    try:
        section = read_yaml_section(path, 'plant') if path else {}
        return FurutaParams.from_mapping({**(defaults or {}), **section})
    except ValueError as exc:
        raise ValueError(f'params_file = {path!r}: {exc}') from exc
