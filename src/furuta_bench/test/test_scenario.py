"""Scenario files: defaults, round trip, and errors that name the dotted field."""

import pathlib

import pytest
import yaml

from furuta_bench.sim.scenario import (
    Scenario,
    ScenarioError,
    load_scenario,
    scenario_from_mapping,
    scenario_to_mapping,
)
from furuta_friction.params import FrictionParameterError
from furuta_plant_sim.model import PlantParameterError


def test_defaults_are_the_thesis_setup() -> None:
    """Table C.2, discrete LQ, state feedback, θ0 = 0.1 rad, plant friction = Table C.2."""
    s = Scenario()
    assert s.sample_time == 1e-4 and s.initial_state == (0.0, 0.0, 0.1, 0.0)
    assert s.controller.kind == 'discrete' and s.controller.observed_mask == (False,) * 4
    assert s.plant_friction.F_c_pos == 0.014 and s.estimator.model == 'none'


def test_round_trip_through_yaml(tmp_path: pathlib.Path) -> None:
    """to-mapping, YAML, load gives the same scenario."""
    s = Scenario(name='x', duration=3.0).with_changes(**{
        'estimator.model': 'dahl', 'cycle.kind': 'chirp', 'effects.actuator_delay': 2,
        'controller.feedback': 'observer', 'plant_friction': Scenario().plant_friction.replace(
            F_c_pos=0.015)})
    path = tmp_path / 's.yaml'
    path.write_text(yaml.safe_dump(scenario_to_mapping(s)))
    assert load_scenario(path) == s


@pytest.mark.parametrize(('doc', 'error', 'match'), [
    ({'estimator': {'model': 'lugre2'}}, ScenarioError, 'estimator.model'),
    ({'cycle': {'kind': 'square'}}, ScenarioError, 'cycle.kind'),
    ({'sensor': {'quantisation': 1e-4}}, ScenarioError, 'sensor.quantisation'),
    ({'duration': -1}, ScenarioError, 'duration = -1'),
    ({'initial_state': [0, 0, 0.1]}, ScenarioError, 'initial_state'),
    ({'plant_friction': {'sigma_0': 0}}, FrictionParameterError, 'sigma_0 = 0'),
    ({'plant': {'J': 'heavy'}}, PlantParameterError, "J = 'heavy'"),
    ({'effects': {'actuator_delay': 1.5}}, PlantParameterError, 'actuator_delay'),
    ({'controller': {'observed': [True, False]}}, ScenarioError, 'controller.observed'),
])
def test_bad_values_name_the_field(doc: dict, error: type, match: str) -> None:
    """Each refusal names the field and the value."""
    with pytest.raises(error, match=match):
        scenario_from_mapping(doc)
