"""The whole Furuta plant from closed-loop runs with a known torque input, in the weak form.

For runs whose input is the arm torque [Nm] (bags of the topic contract: /furuta/applied_torque;
or CSV/MAT files mapped onto phi, theta, torque), every parameter of eqs. 2.25/2.26 that the
motion depends on is identifiable, scale included: the torque fixes it. The two rows in their
momentum form (Lagrangian 2.16),

    d/dt [(I0 + C1 sin²θ) φ̇ − C2R cosθ θ̇] = M − F_arm(φ̇),
    d/dt [C1 θ̇ − C2R cosθ φ̇] = C1 sinθ cosθ φ̇² + C2R sinθ φ̇ θ̇ + g C2 sinθ − D_P θ̇,

with ``I0 = C3 + J``, are tested against smooth windows ψ (:func:`weakform.test_functions`),
which moves the time derivative onto ψ, so quantised angles need no second derivative. Both are
linear in (I0, C1, C2R, g C2, F_c±, F_v±, D_P). The pendulum row is homogeneous, so it is solved
first for (C1, C2R, D_P) per unit of g C2 (least squares with ``ψ sinθ`` on the right: the angle
itself, the least noisy signal); the arm row then gives I0, g C2 and the arm's Coulomb and viscous
levels per direction over the windows in which the arm slides. Solving both at once shrinks the
pendulum's parameters toward zero (the homogeneous row's residual falls with their scale): the
two stages avoid that bias.

Windows of ±0.2 s: with 2π/4096 encoders shorter windows bias C1 by tens of percent (±0.03 s:
−30 to −90 %; ±0.1 s: within 2 %; ±0.2 s: within 0.4 %, measured on the Table C.2 loop at 1 kHz).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from furuta_plant_sim.model import GRAVITY, FurutaParams, PlantParameterError

from . import residual as rs
from . import weakform as wf
from .dataio import DataError, Run

HALF_WIDTH_S = 0.2
SMOOTH_S = 0.02
MIN_WINDOWS = 20
#: parameter names of :func:`identify_torque_runs`, in order, with units
NAMES = (('I0', 'kg m²'), ('C1', 'kg m²'), ('C2R', 'kg m²'), ('GC2', 'N m'), ('F_c_pos', 'Nm'),
         ('F_c_neg', 'Nm'), ('F_v_pos', 'Nm s/rad'), ('F_v_neg', 'Nm s/rad'), ('D_P', 'Nm s/rad'))


def _rows(run: Run, half_width_s: float, smooth_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(arm regressors, arm torque integrals, pendulum regressors) of one run's windows."""
    for name in ('phi', 'theta', 'torque'):
        run[name]  # noqa: B018 -- raises DataError naming the missing column
    t, phi, theta, u = run.t, run['phi'], run['theta'], run['torque']
    if t[-1] - t[0] < 10 * half_width_s:
        raise DataError(f'{run.source}: {t[-1] - t[0]:.3g} s is too short to identify the plant '
                        f'from (at least {10 * half_width_s:.3g} s)')
    dt = float(np.median(np.diff(t)))
    phi_c, theta_c = np.gradient(phi, t), np.gradient(theta, t)
    phi_s = rs.smoothed_derivatives(t, phi, smooth_s)[0]
    theta_s = rs.smoothed_derivatives(t, theta, smooth_s)[0]
    s, c = np.sin(theta), np.cos(theta)
    q = max(wf.angle_quantum(phi), wf.angle_quantum(theta))
    _, psi, psi_in, dpsi = wf.test_functions(t, half_width_s, input_shift_s=0.5 * dt)
    slow = (np.abs(phi_s) < wf.stick_threshold(q, dt, smooth_s)).astype(float)
    sliding = np.asarray((psi != 0).astype(float) @ slow) == 0
    pos = (phi_s > 0).astype(float)
    arm = np.column_stack([-dpsi @ phi_c, -dpsi @ (s * s * phi_c), dpsi @ (c * theta_c),
                           psi @ pos, psi @ (pos - 1.0), psi @ (phi_s * pos),
                           psi @ (phi_s * (1.0 - pos))])[sliding]
    pend = np.column_stack([dpsi @ theta_c + psi @ (s * c * phi_s ** 2),
                            dpsi @ (-c * phi_c) + psi @ (s * phi_s * theta_s),
                            -(psi @ theta_s), psi @ s])
    return arm, np.asarray(psi_in @ u)[sliding], pend


def identify_torque_runs(runs: Sequence[Run], *, half_width_s: float = HALF_WIDTH_S,
                         smooth_s: float = SMOOTH_S) -> dict:
    """The plant's lumped parameters from torque-driven runs (module docstring).

    Returns ``{'values': {name: value}, 'std': {name: std}, 'windows': (arm, pendulum),
    'relative_residual': (arm, pendulum)}``; standard errors of the two least-squares stages
    (windows overlap by half, so they are taken as independent twice over: optimistic by about
    √2). Refused, naming the runs: too few sliding arm windows, or a non-physical result.
    """
    if not runs:
        raise DataError('no runs to identify from')
    parts = [_rows(r, half_width_s, smooth_s) for r in runs]
    arm = np.vstack([p[0] for p in parts])
    u = np.concatenate([p[1] for p in parts])
    pend = np.vstack([p[2] for p in parts])
    sources = ', '.join(r.source for r in runs)
    if len(arm) < MIN_WINDOWS or len(pend) < MIN_WINDOWS:
        raise DataError(f'{sources}: {len(arm)} arm windows in which the arm slides and '
                        f'{len(pend)} pendulum windows (at least {MIN_WINDOWS} each): too short or '
                        'too still to identify from')
    ratio, std_ratio, res_p = _lstsq(pend[:, :3], -pend[:, 3])
    if ratio[0] <= 0 or ratio[1] <= 0:
        raise DataError(f'{sources}: the pendulum row gives C1/gC2 = {ratio[0]:.3g}, C2R/gC2 = '
                        f'{ratio[1]:.3g}: not physical (is θ = 0 upright, eq. 2.28?)')
    coupling = arm[:, 1] * ratio[0] + arm[:, 2] * ratio[1]
    a, std_a, res_a = _lstsq(np.column_stack([arm[:, 0], coupling, arm[:, 3:]]), u)
    i0, g_c2 = a[0], a[1]
    if i0 <= 0 or g_c2 <= 0:
        raise DataError(f'{sources}: the arm row gives I0 = {i0:.3g} kg m², g C2 = {g_c2:.3g} N m: '
                        'not physical (is the torque the one applied to the arm?)')
    values = [i0, ratio[0] * g_c2, ratio[1] * g_c2, g_c2, a[2], a[3], a[4], a[5], ratio[2] * g_c2]
    # first-order propagation of both stages' errors into the products
    rel_g = std_a[1] / g_c2
    stds = [std_a[0], abs(values[1]) * math.hypot(std_ratio[0] / ratio[0], rel_g),
            abs(values[2]) * math.hypot(std_ratio[1] / ratio[1], rel_g), std_a[1], std_a[2],
            std_a[3], std_a[4], std_a[5], abs(g_c2) * std_ratio[2]]
    names = [n for n, _ in NAMES]
    return {'values': dict(zip(names, map(float, values), strict=True)),
            'std': dict(zip(names, map(float, stds), strict=True)),
            'windows': (len(arm), len(pend)),
            'relative_residual': (res_a, res_p)}


def _lstsq(a: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Solution, standard errors (σ² (AᵀA)⁻¹) and relative RMS residual of a least-squares fit."""
    x, *_ = np.linalg.lstsq(a, y, rcond=None)
    r = y - a @ x
    dof = max(len(y) - a.shape[1], 1)
    cov = np.linalg.pinv(a.T @ a) * float(r @ r) / dof
    return x, np.sqrt(np.clip(np.diag(cov), 0, None)), float(np.sqrt(np.mean(r ** 2) / np.mean(y ** 2)))


def furuta_params(values: dict, *, k_u: float = 10.96, u_max: float = 10.0) -> FurutaParams:
    """FurutaParams with the identified lumped values (the split of the pendulum is a choice).

    The motion depends on C1, C2 = gC2/g, R = C2R/C2 and C3 + J only, so the pendulum is written
    as its equivalent point mass ``m + m2 = C2²/C1`` at ``L = L2 = C1/C2`` (J_P = 0), which
    keeps C1 and C2 exact, and ``J = I0 − (m + m2) R²``.
    """
    c2 = values['GC2'] / GRAVITY
    mass = c2 * c2 / values['C1']
    length = values['C1'] / c2
    arm = values['C2R'] / c2
    try:
        return FurutaParams(R=arm, L=length, L2=length, m=mass / 2, m2=mass / 2, J_P=0.0,
                            J=values['I0'] - mass * arm ** 2, k_u=k_u, u_max=u_max)
    except PlantParameterError as exc:
        raise DataError(f'identified plant is not physical: {exc}') from exc


def plant_document(values: dict, *, k_u: float = 10.96, u_max: float = 10.0) -> dict:
    """The identified values as a plant_sim parameters file: plant, arm friction, pendulum joint."""
    fp = furuta_params(values, k_u=k_u, u_max=u_max)
    friction = {k: float(values[k]) for k in ('F_c_pos', 'F_c_neg', 'F_v_pos', 'F_v_neg')}
    friction.update(F_s_pos=friction['F_c_pos'], F_s_neg=friction['F_c_neg'])
    plant = {k: float(v) for k, v in fp.as_dict().items() if k != 'g'}
    return {'plant': plant, 'plant_friction': friction,
            'effects': {'pendulum_viscous': max(float(values['D_P']), 0.0)}}
