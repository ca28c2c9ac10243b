"""A rig in one folder: its columns and signs, its controller, its identified plant (``rig.yaml``).

``rig.yaml`` says how a rig's episode files map onto the plant of eqs. 2.25/2.26::

    columns: {t: t, arm: theta, pendulum: alpha, target_arm: target_theta,
              target_pendulum: target_alpha, feedforward: feedforward, input: plant_input}
    signs: {arm: 1, pendulum: -1}     # thesis φ = sign · arm column, θ = sign · pendulum column
    encoder_counts: [2048, 2048]      # counts per revolution of the arm and pendulum encoders
    controller: {file: controller.toml, channels: [theta, alpha], sample_time_s: 0.002, u_max: 10}
    skip_samples: 500                 # the start transient the score leaves out
    nominal: {pendulum_mass_kg: 0.024, pendulum_first_moment_kg_m: 1.548e-3, motor_resistance_ohm: 8.4}
    plant: plant.yaml                 # the identified plant (a plant_sim parameters file)

The plant file is a plant_sim parameters file (``plant:``, ``effects:``, ``plant_friction:``):
plant_sim, the lockstep runner, the controller and the observer (``params_file``) and `furuta
residual --plant` read it as it is. Its ``effects:`` carry the drive's voltage offset and dead
time and the arm spring beside the motor constants, and the arm's friction model (the tanh
Coulomb the identification fits), so that :func:`plant_vector` rebuilds the lumped vector
exactly and plant_sim simulates the same drive and friction.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np
import yaml

from furuta_plant_sim.model import GRAVITY, FurutaParams, PlantParameterError

from . import rig_loop as rl
from .dataio import DataError, read_csv_table

COLUMN_ROLES = ('t', 'arm', 'pendulum', 'target_arm', 'target_pendulum', 'feedforward', 'input')


@dataclasses.dataclass(frozen=True)
class Rig:
    """What a rig's folder says (see the module docstring); paths resolved against the folder."""

    folder: pathlib.Path
    columns: dict[str, str]
    signs: tuple[float, float]
    quantum: tuple[float, float]
    law: rl.LinearFeedback
    skip_samples: int
    velocity_samples: int
    pendulum_mass_kg: float
    pendulum_first_moment_kg_m: float
    motor_resistance_ohm: float
    plant_file: pathlib.Path | None


def _number(doc: dict, key: str, where: str, *, positive: bool = True) -> float:
    value = doc.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or (positive and value <= 0):
        raise DataError(f'{where}: {key} = {value!r}: must be a {"positive " if positive else ""}number')
    return float(value)


def _yaml_mapping(path: pathlib.Path, what: str) -> dict:
    """A YAML file that must hold a mapping; refusals name ``what`` and the file."""
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise DataError(f'{what}: cannot read {path}: {exc.strerror}') from exc
    except yaml.YAMLError as exc:
        raise DataError(f'{what} {path}: not valid YAML: {exc}') from exc
    if not isinstance(doc, dict):
        raise DataError(f'{what} {path}: expected a mapping')
    return doc


def load_rig(folder: str | pathlib.Path) -> Rig:
    """Read ``rig.yaml`` of a folder; every refusal names the file and the key."""
    folder = pathlib.Path(folder)
    path = folder / 'rig.yaml'
    doc = _yaml_mapping(path, f'--rig {folder}')
    columns = doc.get('columns') or {}
    missing = [r for r in COLUMN_ROLES if not isinstance(columns.get(r), str)]
    if missing:
        raise DataError(f'{path}: columns.{missing[0]} is missing (needs {", ".join(COLUMN_ROLES)})')
    signs = doc.get('signs') or {}
    sign = []
    for role in ('arm', 'pendulum'):
        if signs.get(role) not in (1, -1):
            raise DataError(f'{path}: signs.{role} = {signs.get(role)!r}: must be 1 or -1')
        sign.append(float(signs[role]))
    counts = doc.get('encoder_counts', [0, 0])
    if not isinstance(counts, list) or len(counts) != 2 or any(
            isinstance(c, bool) or not isinstance(c, (int, float)) or c < 0 for c in counts):
        raise DataError(f'{path}: encoder_counts = {counts!r}: two counts per revolution (0: ideal)')
    ctl = doc.get('controller') or {}
    if not isinstance(ctl.get('file'), str):
        raise DataError(f'{path}: controller.file is missing')
    channels = ctl.get('channels')
    if not isinstance(channels, list) or len(channels) != 2:
        raise DataError(f'{path}: controller.channels = {channels!r}: the arm and pendulum names')
    law = rl.load_controller(folder / ctl['file'], (str(channels[0]), str(channels[1])),
                             sample_time_s=_number(ctl, 'sample_time_s', f'{path}: controller'),
                             u_max=_number(ctl, 'u_max', f'{path}: controller'))
    nominal = doc.get('nominal') or {}
    plant = doc.get('plant')
    return Rig(folder=folder, columns={r: columns[r] for r in COLUMN_ROLES},
               signs=(sign[0], sign[1]),
               quantum=tuple(2 * math.pi / c if c else 0.0 for c in counts),
               law=law, skip_samples=int(_number(doc, 'skip_samples', str(path), positive=False)),
               velocity_samples=int(_number(doc, 'velocity_samples', str(path))
                                    if 'velocity_samples' in doc else 10),
               pendulum_mass_kg=_number(nominal, 'pendulum_mass_kg', f'{path}: nominal'),
               pendulum_first_moment_kg_m=_number(nominal, 'pendulum_first_moment_kg_m',
                                                  f'{path}: nominal'),
               motor_resistance_ohm=_number(nominal, 'motor_resistance_ohm', f'{path}: nominal'),
               plant_file=folder / plant if isinstance(plant, str) else None)


def read_columns(path: str | pathlib.Path, rig: Rig) -> tuple[list[str], np.ndarray, dict[str, int]]:
    """The episode file's header, its numbers, and the index of each role's column."""
    path = pathlib.Path(path)
    if not path.exists():
        raise DataError(f'{path}: no such file')
    header, data = read_csv_table(path)
    index = {}
    for role, name in rig.columns.items():
        if name not in header:
            raise DataError(f'{path}: column {name!r} (columns.{role} of the rig) not found; '
                            f'header: {", ".join(header)}')
        index[role] = header.index(name)
    if data.shape[1] != len(header):
        raise DataError(f'{path}: {data.shape[1]} values a row, {len(header)} header names')
    bad = ~np.isfinite(data[:, list(index.values())])
    if bad.any():
        raise DataError(f'{path}: {int(bad.sum())} non-finite values in the rig\'s columns')
    return header, data, index


def load_episode(path: str | pathlib.Path, rig: Rig) -> rl.Episode:
    """One episode file of the rig, ready for :func:`rig_loop.simulate_episode`."""
    _, data, index = read_columns(path, rig)
    return episode_from_table(str(path), data, index, rig)


def episode_from_table(source: str, data: np.ndarray, index: dict[str, int], rig: Rig) -> rl.Episode:
    """An episode from the rows and role indices :func:`read_columns` gave."""
    col = {role: data[:, k] for role, k in index.items()}
    return rl.prepare_episode(source, col['t'], np.column_stack([col['arm'], col['pendulum']]),
                              np.column_stack([col['target_arm'], col['target_pendulum']]),
                              col['feedforward'], col['input'], rig.law, rig.signs,
                              start=rig.skip_samples, velocity_samples=rig.velocity_samples)


def plant_document(p: np.ndarray, rig: Rig) -> dict:
    """The lumped vector as a plant_sim parameters file (see the module docstring).

    The scale of the vector is fixed by the rig's nominal pendulum first moment C2 (g C2 = GC2);
    the pendulum is written as half its nominal mass at C2/m for each of m and m2 with J_P what
    C1 leaves, the arm inertia J as I0 − (m + m2) R². Refused when those come out non-physical.
    """
    c2 = p[rl.GC2] / GRAVITY
    mass = rig.pendulum_mass_kg
    length = c2 / mass
    arm_length = p[rl.C2R] / c2
    j_p = p[rl.C1] - mass * length ** 2
    j_arm = p[rl.I0] - mass * arm_length ** 2
    if j_p < 0 or j_arm <= 0:
        raise DataError(f'identified plant is not physical with the nominal pendulum mass {mass} kg: '
                        f'J_P = {j_p:.4g}, J = {j_arm:.4g} kg m²')
    k_t = p[rl.K_V] * rig.motor_resistance_ohm
    try:
        FurutaParams(R=arm_length, L=length, L2=length, m=mass / 2, m2=mass / 2, J_P=j_p, J=j_arm,
                     k_u=1.0 / p[rl.K_V], u_max=rig.law.u_max)
    except PlantParameterError as exc:
        raise DataError(f'identified plant refused: {exc}') from exc
    return {
        'plant': {'R': float(arm_length), 'L': float(length), 'L2': float(length),
                  'm': mass / 2, 'm2': mass / 2, 'J_P': float(j_p), 'J': float(j_arm),
                  'k_u': float(1.0 / p[rl.K_V]), 'u_max': rig.law.u_max},
        'effects': {'motor_resistance_ohm': rig.motor_resistance_ohm,
                    'motor_torque_constant': float(k_t),
                    'motor_emf_constant': float(p[rl.B] / p[rl.K_V]),
                    'pendulum_viscous': float(p[rl.D_P]),
                    'motor_voltage_offset_v': float(p[rl.V_OFF]),
                    'drive_dead_time_s': float(p[rl.DELAY]),
                    'arm_spring_nm_per_rad': float(p[rl.K_S]),
                    'arm_friction_model': 'coulomb_tanh'},
        'plant_friction': {'F_c_pos': float(p[rl.F_C]), 'F_c_neg': float(p[rl.F_C]),
                           'F_s_pos': float(p[rl.F_C]), 'F_s_neg': float(p[rl.F_C]),
                           'F_v_pos': 0.0, 'F_v_neg': 0.0, 'coulomb_reg_vel': float(p[rl.EPS])},
    }


def plant_vector(path: str | pathlib.Path) -> np.ndarray:
    """The lumped vector of a plant file written by :func:`plant_document` (or by hand).

    ``plant:`` is required; ``effects:`` (motor constants, pendulum_viscous, the drive's offset
    and dead time, the arm spring) and ``plant_friction:`` (F_c_pos, coulomb_reg_vel) default to none.
    """
    path = pathlib.Path(path)
    doc = _yaml_mapping(path, '--plant')
    if not isinstance(doc.get('plant'), dict):
        raise DataError(f'--plant {path}: no plant: section (plant_sim parameters YAML)')
    try:
        fp = FurutaParams.from_mapping(doc['plant'])
    except (PlantParameterError, TypeError, ValueError) as exc:
        raise DataError(f'--plant {path}: plant.{exc}') from exc
    effects = doc.get('effects') or {}
    friction = doc.get('plant_friction') or {}
    p = np.zeros(rl.N_PARAMETERS)
    p[rl.I0] = fp.C3 + fp.J
    p[rl.C1] = fp.C1
    p[rl.C2R] = fp.C2 * fp.R
    p[rl.GC2] = fp.g * fp.C2
    p[rl.K_V] = 1.0 / fp.k_u
    r_m = effects.get('motor_resistance_ohm', 0.0)
    p[rl.B] = (effects.get('motor_torque_constant', 0.0) * effects.get('motor_emf_constant', 0.0)
               / r_m) if r_m else 0.0
    p[rl.F_C] = friction.get('F_c_pos', 0.0)
    p[rl.EPS] = friction.get('coulomb_reg_vel', 0.05)
    p[rl.D_P] = effects.get('pendulum_viscous', 0.0)
    p[rl.V_OFF] = effects.get('motor_voltage_offset_v', 0.0)
    p[rl.DELAY] = effects.get('drive_dead_time_s', 0.0)
    p[rl.K_S] = effects.get('arm_spring_nm_per_rad', 0.0)
    for (name, _, _), value in zip(rl.PARAMETERS, p, strict=True):
        if not math.isfinite(value):
            raise DataError(f'--plant {path}: {name} = {value!r} is not finite')
    if p[rl.EPS] <= 0:
        raise DataError(f'--plant {path}: plant_friction.coulomb_reg_vel = {p[rl.EPS]!r}: must be > 0')
    return p
