"""Block on a surface with LuGre friction (Figs. 1.2-1.4): hunting and stick-slip.

A mass m [kg] on a surface, pushed by a force F [N] from a P or PI controller, with continuous
LuGre friction (eqs. 1.1-1.4, linear units: m, m/s, N). The same :class:`FrictionParams` carry the
parameters; here F is in N and velocities in m/s.

Default parameters are those of Canudas de Wit, Olsson, Åström and Lischinsky (1995), the paper
that introduced the model: m = 1 kg, σ0 = 1e5 N/m, σ1 = sqrt(1e5) N s/m, F_v = 0.4 N s/m,
F_c = 1 N, F_s = 1.5 N, v_s = 1e-3 m/s (σ1 constant).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.integrate import solve_ivp

from . import lugre
from .params import FrictionParams, symmetric


def canudas_1995_params() -> FrictionParams:
    """LuGre parameters of the block example of Canudas de Wit et al. (1995)."""
    return symmetric(F_c=1.0, F_s=1.5, v_s=1e-3, sigma_0=1e5, sigma_1=math.sqrt(1e5), F_v=0.4)


@dataclasses.dataclass(frozen=True)
class BlockController:
    """Force law ``F = kp (x_ref - x) + ki ∫(x_ref - x) dt`` with ``x_ref = x_ref0 + ramp_rate t``.

    Attributes
    ----------
    kp : float
        Proportional gain [N/m].
    ki : float
        Integral gain [N/(m s)]; 0 for P control.
    x_ref0 : float
        Reference at t = 0 [m].
    ramp_rate : float
        Slope of the reference [m/s]; 0 for a constant reference.
    """

    kp: float
    ki: float = 0.0
    x_ref0: float = 0.0
    ramp_rate: float = 0.0

    def reference(self, t: np.ndarray | float) -> np.ndarray | float:
        """Position reference at time t [m]."""
        return self.x_ref0 + self.ramp_rate * t


@dataclasses.dataclass(frozen=True)
class BlockTape:
    """Time histories of a block simulation, sampled every ``dt``."""

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    z: np.ndarray
    friction: np.ndarray
    force: np.ndarray
    x_ref: np.ndarray


def simulate_block(*, controller: BlockController, params: FrictionParams | None = None,
                   mass: float = 1.0, x0: float = 0.0, t_final: float = 20.0,
                   dt: float = 1e-3) -> BlockTape:
    """Simulate the block with continuous LuGre friction (eqs. 1.1-1.4) and a P/PI force.

    State ``(x, v, z, ∫e)``; ``m dv/dt = F - F_F``. Integrated by scipy's Radau (the bristle
    dynamics are stiff: σ0/m = 1e5 1/s²) with tight tolerances and sampled every ``dt``.
    """
    p = params if params is not None else canudas_1995_params()

    def rhs(t: float, s: np.ndarray) -> list[float]:
        x, v, z, integ = s
        e = float(controller.reference(t)) - x
        force = controller.kp * e + controller.ki * integ
        friction = lugre.lugre_force_original(z, v, p)
        return [v, (force - friction) / mass, lugre.lugre_rhs_original(z, v, p), e]

    t_eval = np.arange(0.0, t_final + 0.5 * dt, dt)
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), [x0, 0.0, 0.0, 0.0], method='Radau', t_eval=t_eval,
                    rtol=1e-8, atol=1e-10, max_step=0.01)
    if not sol.success:
        raise RuntimeError(f'block simulation failed: {sol.message}')
    x, v, z, integ = sol.y
    x_ref = np.asarray(controller.reference(sol.t), dtype=float) * np.ones_like(sol.t)
    force = controller.kp * (x_ref - x) + controller.ki * integ
    friction = np.array([lugre.lugre_force_original(zi, vi, p) for zi, vi in zip(z, v, strict=True)])
    return BlockTape(t=sol.t, x=x, v=v, z=z, friction=friction, force=force, x_ref=x_ref)


def stick_intervals(t: np.ndarray, v: np.ndarray, v_stick: float,
                    min_duration: float) -> list[tuple[int, int]]:
    """Index ranges [i0, i1) where |v| < v_stick for at least ``min_duration`` seconds."""
    stuck = np.abs(v) < v_stick
    intervals: list[tuple[int, int]] = []
    i = 0
    n = len(v)
    while i < n:
        if stuck[i]:
            j = i
            while j < n and stuck[j]:
                j += 1
            if t[j - 1] - t[i] >= min_duration:
                intervals.append((i, j))
            i = j
        else:
            i += 1
    return intervals
