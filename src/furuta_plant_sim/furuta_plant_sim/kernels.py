"""Scalar kernels of the plant: eqs. 2.25/2.26 and the plant carrying its own LuGre friction.

Shared by :mod:`furuta_plant_sim.model` (pure-Python API), the fast runner and the plant_sim
node; compiled by numba when available (``NUMBA_DISABLE_JIT=1`` runs them as plain Python).

Plant state with friction, ``y`` (7,): ``(φ, φ̇, θ, θ̇, z_F, q, q̇)``: the mechanical state of eq. 2.28,
the arm joint's LuGre state in the Freidovich form [Nm] (eq. 3.12), and a structural mode q [rad]
seen by the θ sensor (section 3.1.3: resonance near 250 Hz).

Integration (the fast runner's choice, justified in :func:`plant_advance`): integrating-factor
("Lawson") RK4 on fixed sub-steps. The bristle equation ``dz_F/dt = σ0 v - a(v) z_F`` with
``a = σ0|v|/g(v)`` up to 1e5 1/s while slipping is stiff; its linear decay is integrated exactly with
a frozen at the sub-step start, and the remainder (mechanics, spring of the bristles in stick,
change of a within the sub-step) by classical RK4, which those non-stiff parts allow at 25 µs.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_friction import kernels as fk
from furuta_friction._jit import njit

# dynamics vector layout (FurutaParams.dynamics_vector)
C1, C2, C3, J, R, G = range(6)
N_DYNAMICS = 6

# plant state layout
PHI, PHI_DOT, THETA, THETA_DOT, Z_F, Q, Q_DOT = range(7)
N_PLANT_STATE = 7

# plant-effects vector layout (furuta_bench.sim.scenario.PlantEffects.vector)
(POS_AMPLITUDE, POS_HARMONIC, POS_PHASE, DRIFT_RATE, PEND_VISCOUS, PEND_COULOMB, PEND_WIDTH,
 RES_OMEGA, RES_ZETA, RES_GAIN, FRICTION_ON, RIPPLE_AMPLITUDE, RIPPLE_HARMONIC, RIPPLE_PHASE,
 BUMP_AMPLITUDE, BUMP_CENTER, BUMP_WIDTH, QUADRATIC_DRAG, BACK_EMF_DAMPING, STEP_TIME,
 STEP_FACTOR, ARM_SPRING, DRIVE_OFFSET_TORQUE, THETA_FRICTION) = range(24)
N_EFFECTS = 24


@njit
def accelerations(phi_dot: float, theta: float, theta_dot: float, arm_torque: float,
                  pendulum_friction: float, dv: np.ndarray) -> tuple[float, float]:
    """(φ̈, θ̈) of eqs. 2.25/2.26 [rad/s²] for the net arm torque ``M_M - M_F`` and M_FP [Nm]."""
    s = math.sin(theta)
    c = math.cos(theta)
    c1 = dv[C1]
    c2r = dv[C2] * dv[R]
    arm = -2.0 * c1 * phi_dot * theta_dot * s * c - c2r * theta_dot * theta_dot * s + arm_torque
    pend = c1 * phi_dot * phi_dot * s * c + dv[G] * dv[C2] * s - pendulum_friction
    inertia_arm = c1 * s * s + dv[C3] + dv[J]
    inv_den = 1.0 / (c1 * inertia_arm - (c2r * c) ** 2)  # one division for both (inner loop)
    return (c1 * arm + c2r * c * pend) * inv_den, (inertia_arm * pend + c2r * c * arm) * inv_den


@njit
def dead_band(torque: float, band: float) -> float:
    """A drive's dead band [Nm]: torques within ±band are lost, larger ones come out band less."""
    return torque - max(-band, min(band, torque))


@njit
def quantize(x: float, q: float) -> float:
    """Angle sensor of resolution q [rad] (round half up); q <= 0 is an ideal sensor."""
    if q <= 0.0:
        return x
    return q * math.floor(x / q + 0.5)


@njit
def friction_scale(phi: float, theta: float, t: float, ev: np.ndarray) -> float:
    """Multiplier of the plant's arm friction: position terms, slow drift and a step in time.

    ``(1 + A cos(n φ + ψ)) (1 + a_b b(φ)) (1 + r t) c(t) max(0, 1 + k_θ sin θ)``: section 4.2.1
    (friction varies with φ, as a harmonic and as a local spot b of
    :func:`furuta_friction.kernels.raised_cosine_bump`), section 3.2.1 (friction changes with
    operation time: a drift r, and c(t) = 1 before ``friction_step_time``,
    ``friction_step_factor`` from then on), and with the pendulum's tilt (the moment the bob
    puts on the arm's bearing as it leans, which changes the bearing's load).
    """
    scale = 1.0 + ev[DRIFT_RATE] * t
    if ev[THETA_FRICTION] != 0.0:
        scale *= max(0.0, 1.0 + ev[THETA_FRICTION] * math.sin(theta))
    if t >= ev[STEP_TIME]:
        scale *= ev[STEP_FACTOR]
    if ev[POS_AMPLITUDE] != 0.0:
        scale *= 1.0 + ev[POS_AMPLITUDE] * math.cos(ev[POS_HARMONIC] * phi + ev[POS_PHASE])
    if ev[BUMP_AMPLITUDE] != 0.0:
        scale *= 1.0 + ev[BUMP_AMPLITUDE] * fk.raised_cosine_bump(phi, ev[BUMP_CENTER], ev[BUMP_WIDTH])
    return scale


@njit
def arm_extra_torque(phi: float, phi_dot: float, ev: np.ndarray) -> float:
    """Torques on the arm besides motor and friction [Nm]: ripple, drag, back-EMF, drive, spring.

    ``A_r sin(n_r φ + ψ_r) − c_d φ̇ |φ̇| − b_emf φ̇ + M_off − k_s φ``: cogging / torque ripple of
    the motor (the arm simulator's convention), quadratic drag of the arm moving through air, the
    back-EMF of a voltage-driven motor (plant.PlantEffects.motor_resistance_ohm et al.), the
    torque of its drive's voltage offset ``k_t V_off / R_m``, and a spring about φ = 0 (a rig's
    encoder cable).
    """
    extra = (-ev[QUADRATIC_DRAG] * phi_dot * abs(phi_dot) - ev[BACK_EMF_DAMPING] * phi_dot
             + ev[DRIVE_OFFSET_TORQUE] - ev[ARM_SPRING] * phi)
    if ev[RIPPLE_AMPLITUDE] != 0.0:
        extra += ev[RIPPLE_AMPLITUDE] * math.sin(ev[RIPPLE_HARMONIC] * phi + ev[RIPPLE_PHASE])
    return extra


#: ev[FRICTION_ON]: no arm friction, LuGre (eqs. 3.12/3.13), or the tanh-regularised Coulomb
#: and viscous levels that a rig's identification fits (furuta_bench.analysis.rig_loop)
FRICTION_OFF, FRICTION_LUGRE, FRICTION_COULOMB_TANH = 0.0, 1.0, 2.0


@njit
def coulomb_tanh_force(v: float, fv: np.ndarray) -> float:
    """F_c± tanh(v/ε) + F_v± v [Nm], ε the parameters' coulomb_reg_vel: no state, no stiffness."""
    level = fv[fk.F_C_POS] if v >= 0.0 else fv[fk.F_C_NEG]
    return level * math.tanh(v / fv[fk.COULOMB_REG_VEL]) + fk.viscous(v, fv)


@njit
def arm_friction(y: np.ndarray, t: float, fv: np.ndarray, ev: np.ndarray) -> float:
    """Friction torque of the plant's arm joint, eq. 3.13 times the effects' scale [Nm]."""
    if ev[FRICTION_ON] == FRICTION_OFF:
        return 0.0
    if ev[FRICTION_ON] == FRICTION_COULOMB_TANH:
        return friction_scale(y[PHI], y[THETA], t, ev) * coulomb_tanh_force(y[PHI_DOT], fv)
    return friction_scale(y[PHI], y[THETA], t, ev) * fk.lugre_force(y[Z_F], y[PHI_DOT], fv, 0.0)


@njit
def pendulum_joint_friction(theta_dot: float, ev: np.ndarray) -> float:
    """M_FP: viscous plus Coulomb regularised over ±PEND_WIDTH [Nm] (off by default)."""
    coulomb = ev[PEND_COULOMB] * max(-1.0, min(1.0, theta_dot / ev[PEND_WIDTH]))
    return ev[PEND_VISCOUS] * theta_dot + coulomb


@njit
def plant_rhs(y: np.ndarray, t: float, motor_torque: float, dv: np.ndarray, fv: np.ndarray,
              ev: np.ndarray, out: np.ndarray) -> float:
    """``dy/dt`` of the plant with friction into ``out`` (7,); returns the arm friction [Nm].

    The friction terms are :func:`arm_friction` and eq. 3.12 written out with g(v) evaluated once
    (this is the innermost function of the fast runner).
    """
    v = y[PHI_DOT]
    friction = 0.0
    out[Z_F] = 0.0
    if ev[FRICTION_ON] == FRICTION_LUGRE:
        rate = v - abs(v) / fk.stribeck_level(v, fv) * y[Z_F]          # eq. 3.12 / σ0
        friction = friction_scale(y[PHI], y[THETA], t, ev) * (
            y[Z_F] + fk.damping(v, fv) * rate + fk.viscous(v, fv))     # eq. 3.13
        out[Z_F] = fv[fk.SIGMA_0] * rate
    elif ev[FRICTION_ON] == FRICTION_COULOMB_TANH:
        friction = friction_scale(y[PHI], y[THETA], t, ev) * coulomb_tanh_force(v, fv)
    phi_ddot, theta_ddot = accelerations(v, y[THETA], y[THETA_DOT],
                                         motor_torque - friction + arm_extra_torque(y[PHI], v, ev),
                                         pendulum_joint_friction(y[THETA_DOT], ev), dv)
    out[PHI] = v
    out[PHI_DOT] = phi_ddot
    out[THETA] = y[THETA_DOT]
    out[THETA_DOT] = theta_ddot
    w = ev[RES_OMEGA]
    out[Q] = y[Q_DOT]
    out[Q_DOT] = -2.0 * ev[RES_ZETA] * w * y[Q_DOT] - w * w * y[Q] + ev[RES_GAIN] * motor_torque
    return friction


#: largest a0·h of a sub-step: the coupling of the fast bristle mode with the arm is integrated
#: by RK4 and needs a0·h small; 0.25 keeps φ within 3e-6 rad of Radau over 2 s (test: 1e-5)
STIFF_STEP = 0.25
MAX_SUBSTEPS = 512


@njit
def substeps_for(y: np.ndarray, dt: float, min_substeps: int, fv: np.ndarray,
                 ev: np.ndarray) -> int:
    """Sub-steps for one period: at least ``min_substeps``, and a·h <= STIFF_STEP.

    a is the bristles' relaxation rate σ0|v|/g(v), raised by the direct term σ1(v), which feeds
    the fast bristle mode back into the arm (the stiffness of a constant σ1, section 5.2).
    """
    if ev[FRICTION_ON] != FRICTION_LUGRE:
        return min_substeps
    v = y[PHI_DOT]
    ratio = abs(v) / fk.stribeck_level(v, fv)
    a = fv[fk.SIGMA_0] * ratio * (1.0 + fk.damping(v, fv) * ratio)
    n = int(math.ceil(a * dt / STIFF_STEP))
    return max(min_substeps, min(n, MAX_SUBSTEPS))


@njit
def plant_advance(y: np.ndarray, t0: float, dt: float, min_substeps: int, motor_torque: float,
                  dv: np.ndarray, fv: np.ndarray, ev: np.ndarray,
                  work: np.ndarray) -> tuple[int, float]:
    """Advance the plant state ``y`` in place from t0 to t0 + dt with the motor torque held (ZOH).

    Returns the number of sub-steps taken and the arm friction at t0 [Nm].

    Integrating-factor RK4 (Lawson 1967) on equal sub-steps, as many as :func:`substeps_for`
    asks: the bristle state's decay ``-a0 z_F`` with ``a0 = σ0|φ̇|/g(φ̇)`` frozen at the sub-step
    start is integrated exactly (factor e^{-a0 h}); everything else is classical RK4.

    Why this scheme: while slipping a0 reaches 1e5 1/s (σ0 = 340 Nm/rad, |φ̇| = 5 rad/s), beyond
    plain RK4's stability at any practical step, whereas sticking is governed by the bristle
    spring (ω ≈ 440 rad/s with Table C.2) and the σ1 damping, which RK4 resolves at 0.1 ms. The
    integrating factor removes the stiff decay; what remains (the coupling of the fast bristle
    mode with the arm) is kept accurate by sub-stepping to a·h <= STIFF_STEP while slipping. No
    Newton iteration, no event detection at velocity reversals (the LuGre right-hand side is
    continuous in φ̇); checked against scipy's Radau at rtol 1e-10 (test_plant_accuracy).

    ``work`` is scratch space of shape (6, 7).
    """
    substeps = substeps_for(y, dt, min_substeps, fv, ev)
    h = dt / substeps
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    ys = work[4]
    y0 = work[5]
    n = y.shape[0]
    t = t0
    friction_t0 = 0.0
    for j in range(substeps):
        v = y[PHI_DOT]
        a0 = 0.0
        if ev[FRICTION_ON] == FRICTION_LUGRE:
            a0 = fv[fk.SIGMA_0] * abs(v) / fk.stribeck_level(v, fv)
        e_half = math.exp(-0.5 * a0 * h)
        for i in range(n):
            y0[i] = y[i]
        # stage 1
        friction = plant_rhs(y0, t, motor_torque, dv, fv, ev, k1)
        if j == 0:
            friction_t0 = friction
        k1[Z_F] += a0 * y0[Z_F]
        for i in range(n):
            ys[i] = y0[i] + 0.5 * h * k1[i]
        ys[Z_F] = e_half * (y0[Z_F] + 0.5 * h * k1[Z_F])
        # stage 2
        plant_rhs(ys, t + 0.5 * h, motor_torque, dv, fv, ev, k2)
        k2[Z_F] += a0 * ys[Z_F]
        for i in range(n):
            ys[i] = y0[i] + 0.5 * h * k2[i]
        ys[Z_F] = e_half * y0[Z_F] + 0.5 * h * k2[Z_F]
        # stage 3
        plant_rhs(ys, t + 0.5 * h, motor_torque, dv, fv, ev, k3)
        k3[Z_F] += a0 * ys[Z_F]
        for i in range(n):
            ys[i] = y0[i] + h * k3[i]
        ys[Z_F] = e_half * e_half * y0[Z_F] + h * e_half * k3[Z_F]
        # stage 4
        plant_rhs(ys, t + h, motor_torque, dv, fv, ev, k4)
        k4[Z_F] += a0 * ys[Z_F]
        for i in range(n):
            y[i] = y0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        y[Z_F] = e_half * e_half * y0[Z_F] + h / 6.0 * (
            e_half * e_half * k1[Z_F] + 2.0 * e_half * (k2[Z_F] + k3[Z_F]) + k4[Z_F])
        t += h
    return substeps, friction_t0
