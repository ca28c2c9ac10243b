"""The plant integrator against scipy Radau (rtol 1e-10) through sticking and slipping."""

import math

import numpy as np
from scipy.integrate import solve_ivp

from furuta_friction.params import FrictionParams
from furuta_plant_sim import kernels
from furuta_plant_sim.model import FurutaParams
from furuta_plant_sim.plant import FurutaPlant, PlantEffects

T = 1e-4
HOLD = 100  # the torque changes every 10 ms and is held in between (ZOH)


def torque_profile(n: int) -> np.ndarray:
    """Held torque around the stiction level: the arm sticks, breaks away, slips and sticks again."""
    t = np.arange(n) * T
    torque = 0.035 * np.sin(2 * math.pi * 1.0 * t) + 0.01 * np.sin(2 * math.pi * 7.0 * t)
    return torque[(np.arange(n) // HOLD) * HOLD]


def test_phi_within_1e_5_rad_of_radau_over_2_s_with_sticking_and_slipping() -> None:
    """Issue: fast runner, accuracy. Pendulum hanging, Table C.2 friction, 2 s."""
    p, fp, effects = FurutaParams(), FrictionParams(), PlantEffects()
    n = 20000
    torque = torque_profile(n)
    x0 = (0.0, 0.0, math.pi, 0.0)
    plant = FurutaPlant(p, fp, effects, x0=x0)
    phi = [0.0]
    for k in range(n):
        plant.advance(torque[k], T)
        phi.append(plant.y[0])

    dv, fv, ev = np.array(p.dynamics_vector), np.array(fp.vector), effects.vector
    scratch = np.zeros(kernels.N_PLANT_STATE)

    def rhs(t: float, y: np.ndarray, m: float) -> np.ndarray:
        kernels.plant_rhs(y, t, m, dv, fv, ev, scratch)
        return scratch.copy()

    y = np.zeros(kernels.N_PLANT_STATE)
    y[:4] = x0
    ref_phi, ref_v = [0.0], [0.0]
    for seg in range(n // HOLD):
        t_eval = seg * HOLD * T + np.arange(1, HOLD + 1) * T
        sol = solve_ivp(rhs, (seg * HOLD * T, t_eval[-1]), y, method='Radau', rtol=1e-10,
                        atol=1e-12, t_eval=t_eval, args=(torque[seg * HOLD],))
        y = sol.y[:, -1]
        ref_phi.extend(sol.y[0])
        ref_v.extend(sol.y[1])
    ref_v = np.abs(np.array(ref_v))
    assert np.mean(ref_v < 1e-3) > 0.01 and ref_v.max() > 1.0  # sticks, and slips fast
    assert np.abs(np.array(phi) - np.array(ref_phi)).max() <= 1e-5
