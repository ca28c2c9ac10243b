"""Plant model known answers: linearisation, energy conservation, parameters (issue: Cores, 6)."""

import math
import pathlib

import numpy as np
import pytest

from furuta_friction.config import ConfigError
from furuta_plant_sim.config import load_plant_params
from furuta_plant_sim.model import (
    FurutaParams,
    PlantParameterError,
    accelerations,
    linearization,
    pendulum_energy,
    rk4_step,
    state_derivative,
    total_energy,
)

P = FurutaParams()


def test_table_c2_constants() -> None:
    """C1, C2, C3 and J_P of Table C.2 with a uniform rod; torque limit ±10 V / k_u."""
    J_P = 0.02 * 0.421 ** 2 / 12
    np.testing.assert_allclose(P.J_P, J_P)
    np.testing.assert_allclose(P.C1, 0.015 * 0.421 ** 2 + 0.02 * 0.2105 ** 2 + J_P)
    np.testing.assert_allclose(P.C2, 0.015 * 0.421 + 0.02 * 0.2105)
    np.testing.assert_allclose(P.C3, 0.035 * 0.254 ** 2)
    np.testing.assert_allclose(P.torque_limit, 10.0 / 10.96)
    np.testing.assert_allclose(P.voltage_to_torque(P.torque_to_voltage(0.3)), 0.3)


def test_upright_and_hanging_are_equilibria() -> None:
    """Section 2.2.1: no torque, at rest, θ = 0 or π: zero accelerations."""
    for theta in (0.0, math.pi):
        # sin(π) = 1.2e-16 in floating point: accelerations of order 1e-14
        np.testing.assert_allclose(accelerations((0.3, 0.0, theta, 0.0), 0, 0, 0, P), 0, atol=1e-13)


def test_linearization_matches_numerical_jacobian() -> None:
    """Eqs. 2.29/2.31 against central differences of 2.25/2.26 (relative 1e-6)."""
    A, B = linearization(P)
    x0 = np.zeros(4)
    h = 1e-6
    A_num = np.column_stack([(state_derivative(x0 + h * e, 0, 0, 0, P)
                              - state_derivative(x0 - h * e, 0, 0, 0, P)) / (2 * h)
                             for e in np.eye(4)])
    B_num = np.column_stack([
        (state_derivative(x0, h, 0, 0, P) - state_derivative(x0, -h, 0, 0, P)) / (2 * h),
        # second input is -M_FP
        (state_derivative(x0, 0, 0, -h, P) - state_derivative(x0, 0, 0, h, P)) / (2 * h),
    ])
    np.testing.assert_allclose(A_num, A, rtol=1e-6, atol=1e-9 * np.abs(A).max())
    np.testing.assert_allclose(B_num, B, rtol=1e-6, atol=1e-9 * np.abs(B).max())
    # net arm torque: friction enters with the opposite sign of the motor torque
    np.testing.assert_allclose(state_derivative(x0, 0, h, 0, P), -state_derivative(x0, h, 0, 0, P))


def test_frictionless_plant_conserves_energy_with_rk4() -> None:
    """Issue test 6: total energy (arm included) constant to 1e-6 relative over 10 s at 0.1 ms."""
    x = np.array([0.0, 2.0, 1.0, -1.5])
    e0 = total_energy(x, P)
    energies, thetas = [], []
    for k in range(100_000):
        x = rk4_step(x, 1e-4, 0.0, 0.0, 0.0, P)
        if k % 100 == 0:
            energies.append(total_energy(x, P))
            thetas.append(x[2])
    assert np.ptp([e0] + energies) <= 1e-6 * abs(e0)
    assert np.ptp(thetas) > 2.0  # a large, nonlinear motion, not a state at rest


def test_pendulum_energy_zero_hanging_and_2_c2_g_upright() -> None:
    """Eq. 3.1: E = 0 hanging at rest, 2 C2 g upright at rest."""
    assert pendulum_energy(math.pi, 0.0, P) == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(pendulum_energy(0.0, 0.0, P), 2 * P.C2 * P.g)


@pytest.mark.parametrize(('field', 'value'), [('J', 0.0), ('R', -0.1), ('m', float('nan')),
                                              ('k_u', float('inf')), ('J_P', -1e-5)])
def test_bad_plant_parameters_are_refused(field: str, value: float) -> None:
    """The error names the parameter and its value."""
    with pytest.raises(PlantParameterError) as info:
        FurutaParams(**{field: value})
    assert info.value.field == field and field in str(info.value)


def test_parameters_load_from_yaml(tmp_path: pathlib.Path) -> None:
    """The shipped Table C.2 file loads to the defaults; bad files name what is wrong."""
    shipped = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'table_c2.yaml'
    assert load_plant_params(shipped) == P
    custom = tmp_path / 'p.yaml'
    custom.write_text('plant:\n  J: 0.002\n')
    assert load_plant_params(custom).J == 0.002
    custom.write_text('plant:\n  J2: 0.002\n')
    with pytest.raises(PlantParameterError, match='J2'):
        load_plant_params(custom)
    custom.write_text('plant: [1, 2]\n')
    with pytest.raises(ConfigError, match="section 'plant' must be a mapping"):
        load_plant_params(custom)
