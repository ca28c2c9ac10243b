"""A rig's drive in the plant: dead time, voltage offset, an arm spring, a tilt-dependent friction.

The terms a rig's identified plant file carries in ``effects:``; FurutaPlant (plant_sim, the
lockstep runner, the emulated devices) simulates them. No ROS.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_friction.params import FrictionParams
from furuta_plant_sim import model
from furuta_plant_sim.model import FurutaParams, PlantParameterError
from furuta_plant_sim.plant import FurutaPlant, PlantEffects

X0 = (0.1, 0.5, 0.2, -0.3)
TORQUES = (0.02, -0.01, 0.015, 0.0, -0.02, 0.01)
MOTOR = {'motor_resistance_ohm': 8.4, 'motor_torque_constant': 0.042, 'motor_emf_constant': 0.042}


@pytest.mark.parametrize('periods', [0.35, 1.0, 1.5, 2.7])
def test_a_dead_time_holds_the_previous_torque_for_its_span(periods: float) -> None:
    """With dead time d the torque applied at t acts over [t + d, ...): the plant integrated by hand.

    The reference plant has no dead time and is advanced piecewise over the spans where each
    torque acts (zero before the first): the same kernel on the same spans, so equal to rounding.
    """
    dt = 1e-3
    d = periods * dt
    delayed = FurutaPlant(FurutaParams(), FrictionParams(), PlantEffects(drive_dead_time_s=d), x0=X0)
    by_hand = FurutaPlant(FurutaParams(), FrictionParams(), PlantEffects(), x0=X0)
    changes = [(k * dt + d, u) for k, u in enumerate(TORQUES)]  # (when it starts acting, torque)
    acting, t = 0.0, 0.0
    for k, u in enumerate(TORQUES):
        delayed.advance(u, dt)
        end = (k + 1) * dt
        for start, torque in changes:
            if t < start < end - 1e-12:
                by_hand.advance(acting, start - t)
                t = start
            if abs(start - t) < 1e-12:
                acting = torque
        by_hand.advance(acting, end - t)
        t = end
        np.testing.assert_allclose(delayed.y, by_hand.y, rtol=0, atol=1e-12, err_msg=f'period {k}')


def test_a_reset_forgets_the_torques_still_in_the_dead_time() -> None:
    """After reset_state nothing applied before it acts: as a fresh plant from that state."""
    effects = PlantEffects(drive_dead_time_s=2.5e-3)
    plant = FurutaPlant(FurutaParams(), FrictionParams(), effects, x0=X0)
    for u in TORQUES:
        plant.advance(u, 1e-3)
    plant.reset_state(X0)
    fresh = FurutaPlant(FurutaParams(), FrictionParams(), effects, x0=X0)
    fresh.t = plant.t
    for u in TORQUES:
        plant.advance(u, 1e-3)
        fresh.advance(u, 1e-3)
    np.testing.assert_allclose(plant.y, fresh.y, rtol=0, atol=1e-15)


def test_a_voltage_offset_acts_as_its_torque_added_to_the_command() -> None:
    """V_off on a voltage-driven motor adds k_t V_off / R_m to every torque, and nothing else."""
    offset_v = 0.07
    with_offset = FurutaPlant(FurutaParams(), FrictionParams(),
                              PlantEffects(**MOTOR, motor_voltage_offset_v=offset_v), x0=X0)
    added = FurutaPlant(FurutaParams(), FrictionParams(), PlantEffects(**MOTOR), x0=X0)
    extra = MOTOR['motor_torque_constant'] * offset_v / MOTOR['motor_resistance_ohm']
    assert with_offset.effects.drive_offset_torque == pytest.approx(extra)
    for u in TORQUES:
        with_offset.advance(u, 1e-3)
        added.advance(u + extra, 1e-3)
    np.testing.assert_allclose(with_offset.y, added.y, rtol=0, atol=1e-14)


def test_an_arm_spring_keeps_its_energy_and_pulls_the_arm_back_through_its_centre() -> None:
    """No friction, pendulum hanging still, arm 0.2 rad off centre, no torque.

    The mechanical energy (eq. 2.16's) plus the spring's ½ k_s φ² stays within 1e-9 J over 4 s,
    which holds for the torque −k_s φ alone; and the arm swings through φ = 0 to the other side.
    """
    params = FurutaParams()
    k_s = 0.05
    plant = FurutaPlant(params, FrictionParams(),
                        PlantEffects(arm_friction=False, arm_spring_nm_per_rad=k_s),
                        x0=(0.2, 0.0, math.pi, 0.0))
    def energy() -> float:
        return model.total_energy(plant.state, params) + 0.5 * k_s * plant.state[0] ** 2
    e0 = energy()
    phi, energies = [], []
    for _ in range(40000):
        plant.advance(0.0, 1e-4)
        phi.append(plant.state[0])
        energies.append(energy())
    assert np.max(np.abs(np.array(energies) - e0)) < 1e-9
    assert min(phi) < -0.1


@pytest.mark.parametrize(('fields', 'named'), [
    ({'motor_voltage_offset_v': 0.05}, 'motor_voltage_offset_v = 0.05'),
    ({'drive_dead_time_s': -1e-3}, 'drive_dead_time_s = -0.001'),
    ({'arm_spring_nm_per_rad': -2.0}, 'arm_spring_nm_per_rad = -2.0'),
    ({'drive_dead_time_s': math.inf}, 'drive_dead_time_s'),
])
def test_a_drive_value_the_plant_cannot_use_is_refused_by_name(fields: dict, named: str) -> None:
    """An offset without a voltage-driven motor, a negative dead time or spring, a non-finite one."""
    with pytest.raises(PlantParameterError, match=named):
        PlantEffects.from_mapping(fields)


@pytest.mark.parametrize('v', [0.8, 0.02, -0.03, -1.5])
def test_the_tanh_coulomb_arm_friction_is_the_identified_rigs(v: float) -> None:
    """arm_friction_model coulomb_tanh: F_c± tanh(v/ε) + F_v± v, no bristle state, no sub-steps.

    The friction a rig's closed-loop identification fits (furuta_bench.analysis.rig_loop); the
    plant then advances one period in as few sub-steps as asked, where LuGre at these levels
    needs hundreds.
    """
    friction = FrictionParams(F_c_pos=3e-4, F_c_neg=2e-4, F_s_pos=3e-4, F_s_neg=2e-4, F_v_pos=1e-5,
                              F_v_neg=2e-5, coulomb_reg_vel=0.05)
    x0 = (0.0, v, 0.0, 0.0)
    plant = FurutaPlant(FurutaParams(), friction, PlantEffects(arm_friction_model='coulomb_tanh'), x0=x0)
    level, viscous = (3e-4, 1e-5) if v >= 0 else (2e-4, 2e-5)
    np.testing.assert_allclose(plant.arm_friction(), level * math.tanh(v / 0.05) + viscous * v, rtol=1e-12)
    assert plant.advance(0.0, 0.002) == 1
    lugre = FurutaPlant(FurutaParams(), friction, PlantEffects(), x0=x0)
    assert lugre.advance(0.0, 0.002) > 50 or abs(v) < 0.05
    with pytest.raises(PlantParameterError, match='arm_friction_model'):
        PlantEffects(arm_friction_model='tanh')


@pytest.mark.parametrize('theta', [0.0, 0.08, -0.08, 0.3])
def test_a_tilt_dependent_arm_friction_scales_the_friction_by_one_plus_k_sin_theta(theta: float) -> None:
    """theta_friction_slope k: the arm's friction times max(0, 1 + k sin θ), at any sliding state.

    The same plant without it, its friction scaled by hand, at θ = 0 (unchanged), ±0.08 rad
    (±40 % at k = 5) and 0.3 rad (the factor clamped at zero for k = −5).
    """
    for k in (5.0, -5.0):
        x0 = (0.1, 0.4, theta, 0.0)
        plain = FurutaPlant(FurutaParams(), FrictionParams(), PlantEffects(), x0=x0)
        tilted = FurutaPlant(FurutaParams(), FrictionParams(), PlantEffects(theta_friction_slope=k), x0=x0)
        np.testing.assert_allclose(tilted.arm_friction(), max(0.0, 1.0 + k * math.sin(theta))
                                   * plain.arm_friction(), rtol=1e-12, atol=1e-15)
    assert plain.arm_friction() != 0.0
