"""Scalar kernels of every friction model, shared by the estimator classes and the fast runner.

The functions take plain floats and a parameter vector ``pv`` (``FrictionParams.vector``, fields in
declaration order, indices below) so that numba can compile them; with ``NUMBA_DISABLE_JIT=1``
they run as the plain Python they are written in. The estimator classes
(:mod:`furuta_friction.estimators`) and the lockstep runner call these same functions, so there is
one implementation of each equation. Equation numbers refer to the thesis.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit

# parameter vector layout: the field order of FrictionParams
(F_C_POS, F_C_NEG, F_S_POS, F_S_NEG, V_S, SIGMA_0, SIGMA_1, V_D, DELTA_D, F_V_POS, F_V_NEG,
 DAHL_F_C, DAHL_SIGMA_0, DAHL_EXPONENT, DAHL_F_V, THRES_COUL_VEL, THRES_COUL_CONT,
 COULOMB_REG_VEL, RHO_OBS1, RHO_OBS2, RHO2_OBS2, POS_AMPLITUDE, POS_HARMONIC, POS_PHASE,
 BUMP_AMPLITUDE, BUMP_CENTRE, BUMP_WIDTH, DRAG_NM_S2, RIPPLE_NM, RIPPLE_HARMONIC,
 RIPPLE_PHASE, ADAPT_GAIN, ADAPT_DEAD_ZONE, ADAPT_LEAKAGE, ADAPT_MIN_FACTOR, ADAPT_MAX_FACTOR,
 ADAPT_MIN_SPEED) = range(37)
N_PARAMS = 37
#: the forces lugre_adaptive adapts: F_c+, F_c-, F_s+, F_s- (the first four parameters)
N_ADAPTED = 4

# model codes: the index in furuta_friction.estimators.MODEL_NAMES
(NONE, COULOMB, COULOMB_STICTION, COULOMB_STRIBECK, COULOMB_VISCOUS, COULOMB_REGULARIZED, DAHL,
 LUGRE, LUGRE_FREIDOVICH, LUGRE_EULER, OBSERVER_SHIRIAEV, OBSERVER_FREIDOVICH,
 LUGRE_ADAPTIVE) = range(13)

# estimator state vector layout: z_F, the previous velocity (continuous LuGre), and for
# lugre_adaptive a flag (forces set), the adapted forces and their sensitivities dz_F/dF
Z_NM, V_PREV, HAS_PREV, ADAPT_READY = range(4)
ADAPT_FORCES = 4
ADAPT_SENSITIVITIES = ADAPT_FORCES + N_ADAPTED
N_STATE = ADAPT_SENSITIVITIES + N_ADAPTED
LUGRE_SUBSTEPS = 16


@njit
def stribeck_level(v: float, pv: np.ndarray) -> float:
    """g(v) of eq. 3.14 [Nm]: F_c± + (F_s± - F_c±) exp(-(v/v_s)²); mean of both limits at 0."""
    if v > 0.0:
        return pv[F_C_POS] + (pv[F_S_POS] - pv[F_C_POS]) * math.exp(-(v / pv[V_S]) ** 2)
    if v < 0.0:
        return pv[F_C_NEG] + (pv[F_S_NEG] - pv[F_C_NEG]) * math.exp(-(v / pv[V_S]) ** 2)
    return 0.5 * (pv[F_S_POS] + pv[F_S_NEG])


@njit
def damping(v: float, pv: np.ndarray) -> float:
    """σ1(v) = σ1 exp(-|v/v_d|^δ_d) [Nm s/rad] (eq. 5.4)."""
    x = v / pv[V_D]
    if pv[DELTA_D] == 2.0:  # eq. 1.4, the common case: a product instead of pow()
        return pv[SIGMA_1] * math.exp(-x * x)
    return pv[SIGMA_1] * math.exp(-abs(x) ** pv[DELTA_D])


@njit
def viscous(v: float, pv: np.ndarray) -> float:
    """F_v± v [Nm] (eq. 1.2)."""
    if v >= 0.0:
        return pv[F_V_POS] * v
    return pv[F_V_NEG] * v


@njit
def exact_linear_step(z: float, a: float, b: float, dt: float) -> float:
    """Exact solution over dt of dz/dt = b - a z with a, b held (eqs. 3.16, 3.17)."""
    if a == 0.0:
        return z + b * dt
    decay = -math.expm1(-a * dt)  # 1 - e^{-a dt} without cancellation for small a dt
    return z - decay * z + b / a * decay


@njit
def freidovich_rate(z_nm: float, v: float, pv: np.ndarray) -> float:
    """(1/σ0) dz_F/dt = v - |v|/g(v) z_F [rad/s] (eq. 3.12)."""
    return v - abs(v) / stribeck_level(v, pv) * z_nm


@njit
def lugre_force(z_nm: float, v: float, pv: np.ndarray, extra_rate: float) -> float:
    """F = z_F + σ1(v) ((1/σ0) dz_F/dt + K) + F_v± v [Nm] (eq. 3.13, with eq. 5.1's K)."""
    return z_nm + damping(v, pv) * (freidovich_rate(z_nm, v, pv) + extra_rate) + viscous(v, pv)


@njit
def lugre_exact_step(z_nm: float, v: float, pv: np.ndarray, dt: float, extra_rate: float) -> float:
    """Eqs. 3.16/3.17 with a_k = σ0|v_k|/g(v_k), b_k = σ0 (v_k + K_k) [Nm]."""
    a = pv[SIGMA_0] * abs(v) / stribeck_level(v, pv)
    return exact_linear_step(z_nm, a, pv[SIGMA_0] * (v + extra_rate), dt)


@njit
def lugre_euler_step(z_nm: float, v: float, pv: np.ndarray, dt: float) -> float:
    """Forward Euler on eq. 3.12: z + dt σ0 (v - |v|/g z) [Nm]."""
    return z_nm + dt * pv[SIGMA_0] * freidovich_rate(z_nm, v, pv)


@njit
def lugre_ramp_advance(z_nm: float, v0: float, v1: float, pv: np.ndarray, dt: float,
                       substeps: int) -> float:
    """Continuous LuGre over dt with v going linearly from v0 to v1 (first-order hold) [Nm].

    ``substeps`` exact exponential steps at the sub-interval midpoint velocities; second order in
    dt/substeps and unconditionally stable. State in the Freidovich form (σ0 z).
    """
    h = dt / substeps
    z = z_nm
    for j in range(substeps):
        v_mid = v0 + (v1 - v0) * (j + 0.5) / substeps
        a = pv[SIGMA_0] * abs(v_mid) / stribeck_level(v_mid, pv)
        z = exact_linear_step(z, a, pv[SIGMA_0] * v_mid, h)
    return z


@njit
def dahl_step(z_nm: float, v: float, pv: np.ndarray, dt: float) -> float:
    """Dahl state (σ0 z, Nm) over dt with v held, exact for any exponent i (section 3.1.6).

    With w = 1 - σ0 sgn(v) z / F_c: dw/dt = -c w^i, c = σ0 |v| / F_c; i = 1 is eq. 3.16 with
    a = c; otherwise w+^(1-i) = w^(1-i) + (i - 1) c dt, clipped at w = 0 (saturated bristles).
    """
    if v == 0.0:
        return z_nm
    i = pv[DAHL_EXPONENT]
    f_c = pv[DAHL_F_C]
    c = pv[DAHL_SIGMA_0] * abs(v) / f_c
    if i == 1.0:
        return exact_linear_step(z_nm, c, pv[DAHL_SIGMA_0] * v, dt)
    sign = 1.0 if v > 0.0 else -1.0
    w = 1.0 - sign * z_nm / f_c
    if w <= 0.0:
        w_next = 0.0
    else:
        base = w ** (1.0 - i) + (i - 1.0) * c * dt
        w_next = 0.0 if base <= 0.0 else base ** (1.0 / (1.0 - i))
    return sign * (1.0 - w_next) * f_c


@njit
def coulomb_static(code: int, v: float, u: float, pv: np.ndarray) -> float:
    """Static Coulomb maps, approach 1 of section 3.1.5 (Figs. 3.4, 3.5) [Nm].

    Moving (|v| > thres_coul_vel): F_c± sgn(v) (plain, +stiction), g(v) sgn(v) (+Stribeck),
    g(v) sgn(v) + F_v± v (+viscous). At rest: F_s± sgn(u) (F_c± for the plain map), 0 inside
    the control dead zone |u| <= thres_coul_cont.
    """
    if abs(v) > pv[THRES_COUL_VEL]:
        if code == COULOMB or code == COULOMB_STICTION:
            return pv[F_C_POS] if v > 0.0 else -pv[F_C_NEG]
        level = stribeck_level(v, pv)
        force = level if v > 0.0 else -level
        if code == COULOMB_VISCOUS:
            force += viscous(v, pv)
        return force
    if abs(u) <= pv[THRES_COUL_CONT]:
        return 0.0
    if code == COULOMB:
        return pv[F_C_POS] if u > 0.0 else -pv[F_C_NEG]
    return pv[F_S_POS] if u > 0.0 else -pv[F_S_NEG]


@njit
def coulomb_regularized(v: float, pv: np.ndarray) -> float:
    """Regularised Coulomb, approach 2 (Fig. 3.6): F_c± clip(v / coulomb_reg_vel, -1, 1) [Nm]."""
    level = pv[F_C_POS] if v >= 0.0 else pv[F_C_NEG]
    return level * max(-1.0, min(1.0, v / pv[COULOMB_REG_VEL]))


@njit
def observer_injection(code: int, v: float, position_error: float, velocity_error: float,
                       pv: np.ndarray) -> float:
    """Friction-observer gain K [rad/s]: eq. 5.2 (Shiriaev) or 5.3 (Freidovich); 0 otherwise."""
    if code == OBSERVER_SHIRIAEV:
        scale = -(pv[SIGMA_0] / pv[RHO_OBS1]) * (1.0 + pv[SIGMA_1] * abs(v) / stribeck_level(v, pv))
        return scale * position_error
    if code == OBSERVER_FREIDOVICH:
        scale = -(pv[SIGMA_0] / pv[RHO_OBS2]) * (1.0 + pv[SIGMA_1] * abs(v) / stribeck_level(v, pv))
        return scale * (position_error + pv[RHO2_OBS2] * velocity_error)
    return 0.0


@njit
def raised_cosine_bump(phi: float, center: float, width: float) -> float:
    """``½ (1 + cos(2π (φ − c)/w))`` for ``|φ − c| < w/2``, else 0: a local bump of span w [-]."""
    d = phi - center
    if abs(d) >= 0.5 * width:
        return 0.0
    return 0.5 * (1.0 + math.cos(2.0 * math.pi * d / width))


@njit
def position_scale(phi: float, pv: np.ndarray) -> float:
    """``(1 + a cos(n φ + ψ)) (1 + a_b b(φ))``: the estimate's scale for friction that varies with φ.

    Section 4.2.1: friction varies with the arm's position, as a harmonic and as a local spot b
    of :func:`raised_cosine_bump` [-]; the simulated plant's effects are the same laws.
    """
    scale = 1.0
    if pv[POS_AMPLITUDE] != 0.0:
        scale = 1.0 + pv[POS_AMPLITUDE] * math.cos(pv[POS_HARMONIC] * phi + pv[POS_PHASE])
    if pv[BUMP_AMPLITUDE] != 0.0:
        scale *= 1.0 + pv[BUMP_AMPLITUDE] * raised_cosine_bump(phi, pv[BUMP_CENTRE], pv[BUMP_WIDTH])
    return scale


@njit
def extended_estimate(friction_nm: float, phi: float, v: float, pv: np.ndarray) -> float:
    """The torque to compensate [Nm]: a model's F_F with the arm effects the residual search adds.

    ``F_F (1 + a cos(n φ + ψ)) (1 + a_b b(φ)) + c_d v |v| − A_r sin(n_r φ + ψ_r)``: friction
    that varies with φ (section 4.2.1), quadratic drag of the arm, and a torque ripple (cogging)
    that pushes the arm, which the compensation takes away. All terms are 0 by default.
    """
    out = friction_nm * position_scale(phi, pv) + pv[DRAG_NM_S2] * v * abs(v)
    if pv[RIPPLE_NM] != 0.0:
        out -= pv[RIPPLE_NM] * math.sin(pv[RIPPLE_HARMONIC] * phi + pv[RIPPLE_PHASE])
    return out


@njit
def stribeck_gradient(v: float, pv: np.ndarray) -> tuple[float, float, float, float]:
    """∂g/∂(F_c+, F_c-, F_s+, F_s-) at v: g of eq. 3.14 is linear in the forces [-].

    ``(1 - e, 0, e, 0)`` for v > 0 and ``(0, 1 - e, 0, e)`` for v < 0, e = exp(-(v/v_s)²);
    ``(0, 0, ½, ½)`` at v = 0, where g is the mean of both stiction levels.
    """
    if v == 0.0:
        return 0.0, 0.0, 0.5, 0.5
    e = math.exp(-(v / pv[V_S]) ** 2)
    if v > 0.0:
        return 1.0 - e, 0.0, e, 0.0
    return 0.0, 1.0 - e, 0.0, e


@njit
def lugre_adaptive_step(state: np.ndarray, v: float, innovation: float, pv: np.ndarray,
                        dt: float) -> float:
    """Freidovich LuGre (eqs. 3.12-3.17) with F_c± and F_s± adapted on-line: F_F at t_k [Nm].

    The forces θ = (F_c+, F_c-, F_s+, F_s-) live in ``state`` (started at the nominal ``pv``);
    the estimate and z_F use them as eq. 3.16 uses the fixed ones. The error is the arm's
    innovation ``s = φ_k - φ̂_k`` [rad] of the high-gain observer (section 3.1.3), which is fed
    the controller's torque without compensation: its model is the plant with friction exactly
    compensated, so what it cannot explain is the compensation error. In the observer's steady
    state ``s ≈ ε² (M⁻¹)₁₁ (F_F - F)`` (ε = eps_arm, M the inertia matrix of eq. 2.25), of the
    sign of F_F - F whatever the controller and the reference do. The update is the gradient
    law, with leakage λ towards the nominal θ0, a dead zone δ on s and none at |v| <= v_min::

        θ_{k+1} = Π[θ_k - T (γ s_δ ψ_k + λ (θ_k - θ0))],   ψ = ∂F_F/∂θ

    s_δ = sgn(s) max(|s| - δ, 0); Π clips each force to [f_min θ0, f_max θ0] and then keeps
    F_s >= F_c per direction (both set to their mean when not). The regressor ψ is the exact
    sensitivity of the estimate: with x_j = ∂z_F/∂θ_j, a = σ0|v|/g and g_j = ∂g/∂θ_j
    (:func:`stribeck_gradient`), differentiating eq. 3.12 and 3.13 gives::

        dx_j/dt = -a x_j + σ0 |v| z_F g_j / g²        (stepped exactly like eq. 3.16)
        ψ_j = x_j (1 - σ1(v)|v|/g) + σ1(v) |v| z_F g_j / g²

    In steady sliding ψ → sgn(v) g_j: the law raises the force of the direction the arm moves
    in when the arm moves less than the observer predicts (s sgn(v) < 0). While the arm sticks,
    the innovation also holds the controller's torque that stiction takes (the estimate acts
    through z alone then, ψ = x); v_min > 0 leaves those samples out. With γ = 0 and λ = 0 the
    forces stay θ0 and every number equals :data:`LUGRE_FREIDOVICH`'s.
    """
    if state[ADAPT_READY] == 0.0:
        for j in range(N_ADAPTED):
            state[ADAPT_FORCES + j] = pv[j]
            state[ADAPT_SENSITIVITIES + j] = 0.0
        state[ADAPT_READY] = 1.0
    pa = np.empty(pv.shape[0])
    for i in range(pv.shape[0]):
        pa[i] = pv[i]
    for j in range(N_ADAPTED):
        pa[j] = state[ADAPT_FORCES + j]
    z = state[Z_NM]
    force = lugre_force(z, v, pa, 0.0)
    g = stribeck_level(v, pa)
    speed = abs(v)
    a = pa[SIGMA_0] * speed / g
    sigma_1_v = damping(v, pa)
    slip = sigma_1_v * speed / g
    grad = stribeck_gradient(v, pa)
    dead = pv[ADAPT_DEAD_ZONE]
    drive = 0.0
    if speed > pv[ADAPT_MIN_SPEED] and abs(innovation) > dead:
        drive = innovation - dead if innovation > 0.0 else innovation + dead
    for j in range(N_ADAPTED):
        shape = speed * z * grad[j] / (g * g)
        x = state[ADAPT_SENSITIVITIES + j]
        psi = x * (1.0 - slip) + sigma_1_v * shape
        state[ADAPT_SENSITIVITIES + j] = exact_linear_step(x, a, pa[SIGMA_0] * shape, dt)
        theta = pa[j] - dt * (pv[ADAPT_GAIN] * drive * psi + pv[ADAPT_LEAKAGE] * (pa[j] - pv[j]))
        if not math.isfinite(theta):  # a non-finite input: keep what was learnt
            theta = pa[j]
            state[ADAPT_SENSITIVITIES + j] = 0.0
        state[ADAPT_FORCES + j] = min(pv[ADAPT_MAX_FACTOR] * pv[j],
                                      max(pv[ADAPT_MIN_FACTOR] * pv[j], theta))
    for side in range(2):  # F_s >= F_c per direction (eq. 3.14's Stribeck curve falls)
        c, s = ADAPT_FORCES + side, ADAPT_FORCES + 2 + side
        if state[s] < state[c]:
            mean = 0.5 * (state[s] + state[c])
            state[s] = mean
            state[c] = mean
    state[Z_NM] = lugre_exact_step(z, v, pa, dt, 0.0)
    return force


@njit
def estimator_step(code: int, state: np.ndarray, v: float, u: float, position_error: float,
                   velocity_error: float, innovation: float, pv: np.ndarray, dt: float) -> float:
    """One sample of the estimator ``code``: return F_F at t_k and advance ``state`` in place.

    ``innovation`` is φ - φ̂ of the high-gain observer [rad] (lugre_adaptive only). ``state``
    is (z_F [Nm], previous velocity [rad/s], 1 if a previous velocity exists, then
    lugre_adaptive's flag, forces [Nm] and sensitivities [-]; see the layout above).
    """
    z = state[Z_NM]
    if code == NONE:
        return 0.0
    if code <= COULOMB_VISCOUS:
        return coulomb_static(code, v, u, pv)
    if code == COULOMB_REGULARIZED:
        return coulomb_regularized(v, pv)
    if code == DAHL:
        state[Z_NM] = dahl_step(z, v, pv, dt)
        return z + pv[DAHL_F_V] * v
    if code == LUGRE:
        # the state is brought to t_k along the velocity ramp from the previous sample
        if state[HAS_PREV] != 0.0:
            z = lugre_ramp_advance(z, state[V_PREV], v, pv, dt, LUGRE_SUBSTEPS)
        state[Z_NM] = z
        state[V_PREV] = v
        state[HAS_PREV] = 1.0
        return lugre_force(z, v, pv, 0.0)
    if code == LUGRE_EULER:
        # the state is left to diverge where Euler does (that is what the model is kept to
        # show); its output is held to twice the stiction level, so a loop using it stays bounded
        state[Z_NM] = lugre_euler_step(z, v, pv, dt)
        bound = 2.0 * max(pv[F_S_POS], pv[F_S_NEG])
        force = lugre_force(z, v, pv, 0.0)
        return max(-bound, min(bound, force)) if math.isfinite(force) else 0.0
    if code == LUGRE_ADAPTIVE:
        return lugre_adaptive_step(state, v, innovation, pv, dt)
    k = observer_injection(code, v, position_error, velocity_error, pv)
    state[Z_NM] = lugre_exact_step(z, v, pv, dt, k)
    return lugre_force(z, v, pv, k)
