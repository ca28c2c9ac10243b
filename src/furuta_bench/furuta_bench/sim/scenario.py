"""Experiment scenarios: what one run of the loop is made of.

Plant, its friction and effects, sensors, observer, controller, estimator, reference cycle,
duration and seed. Pure data with validation; YAML I/O at the bottom.

A scenario file mirrors these dataclasses; every key is optional (defaults: the thesis's setup of
chapter 5: Table C.2, discrete LQ, state feedback, θ0 = 0.1 rad, plant friction = Table C.2)::

    name: step_observer
    duration: 20.0
    initial_state: [0, 0, 0.1, 0]
    plant_friction: {F_c_pos: 0.014}
    effects: {position_friction_amplitude: 0.3}
    sensor: {quantization: 1.0e-4}
    controller: {feedback: observer}
    estimator: {model: lugre_freidovich}
    cycle: {kind: step}

``controller_plant:`` (a ``plant:``-like section) is the plant the loop was designed for, when it
is not the plant that runs: the LQ gains, the observer's model, the swing-up's energy and the
controller's torque limit come from it, as the controller and observer nodes take theirs from
their own ``params_file``. Left out, the loop is designed for ``plant``.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Mapping
from typing import Any

import yaml

from furuta_controller.references import CYCLES, Reference
from furuta_friction.config import ConfigError, read_yaml_section
from furuta_friction.estimators import MODEL_NAMES, model_code
from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams
from furuta_plant_sim.plant import PlantEffects


class ScenarioError(ValueError):
    """A scenario value was refused; names the field (dotted path) and the value."""

    def __init__(self, field: str, value: Any, reason: str) -> None:
        self.field = field
        self.value = value
        super().__init__(f'{field} = {value!r}: {reason}')


def _finite(field: str, value: Any, *, positive: bool = False, non_negative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(field, value, 'must be a finite number')
    if positive and value <= 0:
        raise ScenarioError(field, value, 'must be > 0')
    if non_negative and value < 0:
        raise ScenarioError(field, value, 'must be >= 0')
    return float(value)


def _vector4(field: str, value: Any) -> tuple[float, float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 4:
        raise ScenarioError(field, value, 'must be a list of 4 numbers (φ, φ̇, θ, θ̇)')
    return tuple(_finite(f'{field}[{i}]', x) for i, x in enumerate(value))  # type: ignore[return-value]


@dataclasses.dataclass(frozen=True)
class SensorSpec:
    """Sensor model (appendix B.2.3).

    Attributes
    ----------
    quantization : float
        Angle resolution of φ and θ [rad]; 0 is off (1e-4 when on, section 4.2.3).
    noise_std : tuple of 4 floats
        Standard deviation of white measurement noise per state [rad, rad/s].
    velocity : str
        Velocity measurement: ``'exact'``, ``'analog_filter'`` (first-order low-pass of the true
        velocity, the thesis device's built-in reconstruction, section 2.1) or ``'difference'``
        (what a digital board does with encoders: the first difference of the measured angles
        each period, through the same first-order low-pass; the velocity noise is then what the
        quantisation and the angle noise make of it).
    analog_filter_hz : float
        Cut-off of that filter [Hz].
    applied_torque : str
        What the bag's /furuta/applied_torque reports: ``'actual'`` (the torque the simulated
        motor applied, after delay, lag and gain error) or ``'commanded'`` (the command, all a
        bridge without a torque sensor knows).
    """

    quantization: float = 0.0
    noise_std: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    velocity: str = 'exact'
    analog_filter_hz: float = 100.0
    applied_torque: str = 'actual'

    def __post_init__(self) -> None:
        """Validate."""
        _finite('sensor.quantization', self.quantization, non_negative=True)
        object.__setattr__(self, 'noise_std', _vector4('sensor.noise_std', self.noise_std))
        for i, s in enumerate(self.noise_std):
            _finite(f'sensor.noise_std[{i}]', s, non_negative=True)
        if self.velocity not in ('exact', 'analog_filter', 'difference'):
            raise ScenarioError('sensor.velocity', self.velocity,
                                "must be 'exact', 'analog_filter' or 'difference'")
        _finite('sensor.analog_filter_hz', self.analog_filter_hz, positive=True)
        if self.applied_torque not in ('actual', 'commanded'):
            raise ScenarioError('sensor.applied_torque', self.applied_torque,
                                "must be 'actual' or 'commanded'")


@dataclasses.dataclass(frozen=True)
class ObserverSpec:
    """High-gain observer (section 3.1.3, Table C.2) and its initial error (section 5.1.1)."""

    roots_arm: tuple[float, float] = (-1.0, -1.0)
    roots_pendulum: tuple[float, float] = (-1.0, -1.0)
    eps_arm: float = 1e-2
    eps_pendulum: float = 1e-2
    initial_error: tuple[float, float, float, float] = (0.0, 0.0, -0.1, 0.0)

    def __post_init__(self) -> None:
        """Validate."""
        for name in ('roots_arm', 'roots_pendulum'):
            roots = getattr(self, name)
            if not isinstance(roots, (list, tuple)) or len(roots) != 2 or \
                    not all(_finite(f'observer.{name}', r) < 0 for r in roots):
                raise ScenarioError(f'observer.{name}', roots, 'must be two negative numbers')
            object.__setattr__(self, name, tuple(float(r) for r in roots))
        _finite('observer.eps_arm', self.eps_arm, positive=True)
        _finite('observer.eps_pendulum', self.eps_pendulum, positive=True)
        object.__setattr__(self, 'initial_error',
                           _vector4('observer.initial_error', self.initial_error))


@dataclasses.dataclass(frozen=True)
class ControllerSpec:
    """Controller (section 3.1.3, Table C.2).

    Attributes
    ----------
    kind : str
        ``'discrete'`` or ``'continuous'`` LQ design.
    Q_diag : tuple of 4 floats
        Diagonal of the state weight (Table C.2: 1/0.1², 1/1², 1/0.3², 1/2²).
    R : float
        Input weight (5000).
    feedback : str
        ``'state'``: the controller sees the measured state; ``'observer'``: the states marked in
        ``observed`` come from the high-gain observer (output feedback, section 5.1.2).
    observed : tuple of 4 bool or None
        Per state, True to use the observer's estimate (appendix B.2.3); None: velocities observed
        with ``feedback: observer``, nothing with ``feedback: state``.
    filter_hz : float
        Low-pass on the control signal [Hz] (section 3.1.3); 0 is off. Off by default here: it
        guards the real device's structural resonance (250 Hz, on in the lab, appendix B.2.3),
        which the simulated plant has only with ``effects.resonance_gain > 0``; its lag also keeps
        open-loop compensation from cancelling the friction exactly (7.5e-4 rad of limit cycle
        remain with 250 Hz in the chapter-5 setup, none without).
    swing_up : bool
        Energy swing-up with switch to LQ (furuta_controller.swingup).
    arm_limit : float
        Travel limit of the arm during the swing-up, ±arm_limit around φ_ref [rad], for a rig
        with a cable; 0 (default) is none (the thesis's rig has slip rings).
    dither_amplitude : float
        A pseudo-random binary dither ±amplitude added to the command [Nm] (0: off): it keeps the
        loop excited for identification (chapter 4) without changing the reference.
    dither_period : float
        Clock of the dither: each level is held this long [s].
    drive_gain, drive_lag_s, drive_dead_band_nm : float
        The drive as the loop believes it to be: its gain g [-], first-order lag τ [s] and dead
        band b [Nm]; the command u is corrected to ``(1 + τ s/(1 + τ s/4)) (u + b sgn u) / g``
        after the low-pass (furuta_controller.filters.DriveCompensation). 1, 0 and 0 (default)
        are no correction.
    """

    kind: str = 'discrete'
    Q_diag: tuple[float, float, float, float] = (1 / 0.1 ** 2, 1.0, 1 / 0.3 ** 2, 1 / 2.0 ** 2)
    R: float = 5000.0
    feedback: str = 'state'
    observed: tuple[bool, bool, bool, bool] | None = None
    filter_hz: float = 0.0
    swing_up: bool = False
    arm_limit: float = 0.0
    dither_amplitude: float = 0.0
    dither_period: float = 0.01
    drive_gain: float = 1.0
    drive_lag_s: float = 0.0
    drive_dead_band_nm: float = 0.0

    def __post_init__(self) -> None:
        """Validate and resolve ``observed``."""
        if self.kind not in ('discrete', 'continuous'):
            raise ScenarioError('controller.kind', self.kind, "must be 'discrete' or 'continuous'")
        object.__setattr__(self, 'Q_diag', _vector4('controller.Q_diag', self.Q_diag))
        _finite('controller.R', self.R, positive=True)
        _finite('controller.filter_hz', self.filter_hz, non_negative=True)
        _finite('controller.dither_amplitude', self.dither_amplitude, non_negative=True)
        _finite('controller.dither_period', self.dither_period, positive=True)
        _finite('controller.drive_gain', self.drive_gain, positive=True)
        _finite('controller.drive_lag_s', self.drive_lag_s, non_negative=True)
        _finite('controller.drive_dead_band_nm', self.drive_dead_band_nm, non_negative=True)
        _finite('controller.arm_limit', self.arm_limit, non_negative=True)
        if self.feedback not in ('state', 'observer'):
            raise ScenarioError('controller.feedback', self.feedback, "must be 'state' or 'observer'")
        if self.observed is not None:
            if not isinstance(self.observed, (list, tuple)) or len(self.observed) != 4 or \
                    not all(isinstance(b, bool) for b in self.observed):
                raise ScenarioError('controller.observed', self.observed, 'must be 4 booleans')
            object.__setattr__(self, 'observed', tuple(self.observed))
        if not isinstance(self.swing_up, bool):
            raise ScenarioError('controller.swing_up', self.swing_up, 'must be true or false')

    @property
    def observed_mask(self) -> tuple[bool, bool, bool, bool]:
        """Per state, True where the controller uses the observer's estimate."""
        if self.observed is not None:
            return self.observed  # type: ignore[return-value]
        return (False, True, False, True) if self.feedback == 'observer' else (False,) * 4


@dataclasses.dataclass(frozen=True)
class EstimatorSpec:
    """Friction estimator used for compensation.

    Attributes
    ----------
    model : str
        One of furuta_friction.MODEL_NAMES.
    params : FrictionParams
        Its parameters (defaults: Table C.2, i.e. the plant's own set).
    velocity_source : str
        ``'controller'``: the velocity of the state the controller uses (appendix B.2.3 default);
        ``'measured'``: the measured velocity.
    """

    model: str = 'none'
    params: FrictionParams = dataclasses.field(default_factory=FrictionParams)
    velocity_source: str = 'controller'

    def __post_init__(self) -> None:
        """Validate."""
        try:
            model_code(self.model)
        except ValueError as exc:
            raise ScenarioError('estimator.model', self.model, f'one of {", ".join(MODEL_NAMES)}') \
                from exc
        if self.velocity_source not in ('controller', 'measured'):
            raise ScenarioError('estimator.velocity_source', self.velocity_source,
                                "must be 'controller' or 'measured'")


@dataclasses.dataclass(frozen=True)
class CycleSpec:
    """Reference cycle and its evaluation window (sections 3.2.1, 3.2.2).

    The reference is zero before ``start``; from ``start`` it is the cycle's reference at cycle
    time ``t - start`` and the window [start, start + duration] is what Q (eq. 3.20) scores.
    """

    kind: str = 'zero'
    start: float = 0.0
    duration: float = 20.0
    reference: Reference = dataclasses.field(default_factory=Reference)

    def __post_init__(self) -> None:
        """Validate and align the reference's kind with the cycle's."""
        if self.kind not in CYCLES + ('sinusoid',):
            raise ScenarioError('cycle.kind', self.kind, f'one of {", ".join(CYCLES)}, sinusoid')
        _finite('cycle.start', self.start, non_negative=True)
        _finite('cycle.duration', self.duration, positive=True)
        if self.reference.kind != self.kind:
            object.__setattr__(self, 'reference', dataclasses.replace(self.reference, kind=self.kind))


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One run of the loop; see the module docstring for the file format."""

    name: str = 'thesis'
    sample_time: float = 1e-4
    duration: float = 20.0
    seed: int = 0
    initial_state: tuple[float, float, float, float] = (0.0, 0.0, 0.1, 0.0)
    plant: FurutaParams = dataclasses.field(default_factory=FurutaParams)
    plant_friction: FrictionParams = dataclasses.field(default_factory=FrictionParams)
    effects: PlantEffects = dataclasses.field(default_factory=PlantEffects)
    sensor: SensorSpec = dataclasses.field(default_factory=SensorSpec)
    observer: ObserverSpec = dataclasses.field(default_factory=ObserverSpec)
    controller: ControllerSpec = dataclasses.field(default_factory=ControllerSpec)
    estimator: EstimatorSpec = dataclasses.field(default_factory=EstimatorSpec)
    cycle: CycleSpec = dataclasses.field(default_factory=CycleSpec)
    controller_plant: FurutaParams | None = None

    def __post_init__(self) -> None:
        """Validate the top-level fields."""
        _finite('sample_time', self.sample_time, positive=True)
        _finite('duration', self.duration, positive=True)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ScenarioError('seed', self.seed, 'must be a whole number >= 0')
        object.__setattr__(self, 'initial_state', _vector4('initial_state', self.initial_state))
        if self.controller_plant is not None and not isinstance(self.controller_plant, FurutaParams):
            raise ScenarioError('controller_plant', self.controller_plant,
                                'must be a plant section (FurutaParams) or left out')

    @property
    def design_plant(self) -> FurutaParams:
        """The plant the loop is designed for: ``controller_plant``, else ``plant``."""
        return self.plant if self.controller_plant is None else self.controller_plant

    @property
    def n_samples(self) -> int:
        """Number of control periods in the run."""
        return int(round(self.duration / self.sample_time))

    def with_changes(self, **changes: Any) -> Scenario:
        """Copy with fields changed by dotted path, e.g. ``{'estimator.params.sigma_0': 3400}``.

        Every level is rebuilt through its constructor, so the copy is validated like a new one.
        """
        return _replace_path(self, changes)


def _replace_path(obj: Any, changes: Mapping[str, Any], prefix: str = '') -> Any:
    direct: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for key, value in changes.items():
        head, _, rest = key.partition('.')
        if not dataclasses.is_dataclass(obj) or head not in {f.name for f in dataclasses.fields(obj)}:
            raise ScenarioError(prefix + key, value, f'no such field in {type(obj).__name__}')
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            direct[head] = value
    for head, sub in nested.items():
        direct[head] = _replace_path(getattr(obj, head), sub, f'{prefix}{head}.')
    return dataclasses.replace(obj, **direct)


# ---------------------------------------------------------------------------------------- YAML I/O

_PARTS = {'sensor': SensorSpec, 'observer': ObserverSpec, 'controller': ControllerSpec}


def _known(section: str, cls: type, values: Mapping[str, Any]) -> dict[str, Any]:
    names = {f.name for f in dataclasses.fields(cls)}
    for key in values:
        if key not in names:
            raise ScenarioError(f'{section}.{key}', values[key], 'unknown key')
    return dict(values)


def scenario_from_mapping(doc: Mapping[str, Any]) -> Scenario:
    """Build a scenario from a parsed YAML document; errors name the dotted field."""
    if not isinstance(doc, Mapping):
        raise ScenarioError('scenario', doc, 'must be a mapping')
    top = _known('scenario', Scenario, doc)
    kwargs: dict[str, Any] = {}
    for key, value in top.items():
        if value is None:
            continue
        if key in ('plant', 'controller_plant', 'plant_friction', 'effects', 'estimator',
                   'cycle') or key in _PARTS:
            if not isinstance(value, Mapping):
                raise ScenarioError(key, value, 'must be a mapping')
        if key in ('plant', 'controller_plant'):
            kwargs[key] = FurutaParams.from_mapping(value)
        elif key == 'plant_friction':
            kwargs[key] = FrictionParams.from_mapping(value)
        elif key == 'effects':
            kwargs[key] = PlantEffects.from_mapping(value)
        elif key in _PARTS:
            kwargs[key] = _PARTS[key](**_known(key, _PARTS[key], value))
        elif key == 'estimator':
            est = _known('estimator', EstimatorSpec, value)
            if 'params' in est:
                est['params'] = FrictionParams.from_mapping(est['params'] or {})
            kwargs[key] = EstimatorSpec(**est)
        elif key == 'cycle':
            cyc = _known('cycle', CycleSpec, value)
            if 'reference' in cyc:
                ref = _known('cycle.reference', Reference, cyc['reference'] or {})
                cyc['reference'] = Reference(kind=cyc.get('kind', 'zero'), **ref)
            kwargs[key] = CycleSpec(**cyc)
        else:
            kwargs[key] = value
    return Scenario(**kwargs)


def load_scenario(path: str | pathlib.Path) -> Scenario:
    """Read a scenario YAML file."""
    path = pathlib.Path(path)
    try:
        doc = yaml.safe_load(path.read_text()) or {}
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read: {exc.strerror}') from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML: {exc}') from exc
    return scenario_from_mapping(doc)


#: the sections of a plant_sim parameters file the runner simulates
PLANT_FILE_SECTIONS = {'plant': FurutaParams, 'plant_friction': FrictionParams, 'effects': PlantEffects}


def with_plant_file(scenario: Scenario, path: str | pathlib.Path) -> Scenario:
    """``scenario`` on the plant of a plant_sim parameters file (``furuta identify --plant-out``).

    Its ``plant:``, ``plant_friction:`` and ``effects:`` sections replace the scenario's, read as
    plant_sim reads them (what a section leaves out, or a section left out: Table C.2, no
    effects); the LQ is designed for that plant, as the controller node given the same
    ``params_file``. Errors name the file, and the field where one is refused.
    """
    changes = {}
    for section, kind in PLANT_FILE_SECTIONS.items():
        try:
            changes[section] = kind.from_mapping(read_yaml_section(path, section))
        except ConfigError:
            raise  # names the file already
        except ValueError as exc:
            raise ConfigError(f'{path}: {section}: {exc}') from exc
    return dataclasses.replace(scenario, **changes)


def scenario_to_mapping(scenario: Scenario) -> dict[str, Any]:
    """Plain-data form of a scenario (YAML, JSON, bag metadata).

    Round-trips through :func:`scenario_from_mapping`.
    """
    def plain(value: Any) -> Any:
        if dataclasses.is_dataclass(value):
            return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        return value
    doc = plain(scenario)
    doc['cycle']['reference'].pop('kind')
    return doc
