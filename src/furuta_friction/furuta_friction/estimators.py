"""Friction estimators for compensation (sections 3.1.4-3.1.6, 5.1.3), one interface for all.

Every estimator is stepped once per sample period T::

    est = make_estimator('lugre_freidovich', FrictionParams(), sample_time=1e-4)
    est.reset()
    F_k = est.step(v_k, control=u_k, position_error=e_k, velocity_error=de_k)

``step`` returns the estimate F_F at t_k [Nm] from the state at t_k and the inputs at t_k, then
advances the internal state to t_{k+1}. ``z`` is the internal state in the Freidovich form
(eq. 3.12) [Nm]; static models report 0. The controller adds the returned F_F to its torque
(section 3.1.3: M_M = M_controller + F_F).

Inputs
------
velocity : float
    Arm velocity the estimator uses [rad/s] (measured or observed, appendix B.2.3).
control : float
    Controller torque without compensation [Nm]; signs the stiction of the static maps (Fig. 3.5).
position_error, velocity_error : float
    φ - φ_ref [rad] and φ̇ - φ̇_ref [rad/s] for the closed-loop observers (eqs. 5.2, 5.3).
"""

from __future__ import annotations

import math
from typing import ClassVar

from . import lugre
from .params import FrictionParameterError, FrictionParams


class FrictionEstimator:
    """Base class: holds the parameters and the sample time, defines the interface."""

    name: ClassVar[str] = ''
    dynamic: ClassVar[bool] = False

    def __init__(self, params: FrictionParams, sample_time: float) -> None:
        if not isinstance(params, FrictionParams):
            raise TypeError(f'params must be FrictionParams, got {type(params).__name__}')
        if not (isinstance(sample_time, (int, float)) and math.isfinite(sample_time)
                and sample_time > 0.0):
            raise FrictionParameterError('sample_time', sample_time, 'must be a finite number > 0')
        self.params = params
        self.sample_time = float(sample_time)
        self._z = 0.0

    @property
    def z(self) -> float:
        """Internal friction state in the Freidovich form (eq. 3.12) [Nm]."""
        return self._z

    def reset(self, z0: float = 0.0) -> None:
        """Reset the internal state to ``z0`` [Nm] (ignored by static models)."""
        self._z = float(z0) if self.dynamic else 0.0

    def step(self, velocity: float, *, control: float = 0.0, position_error: float = 0.0,
             velocity_error: float = 0.0) -> float:
        """Return F_F at this sample [Nm] and advance the state one period."""
        raise NotImplementedError


class NoFriction(FrictionEstimator):
    """No compensation: F_F = 0 (the benchmark runs of section 3.2.2)."""

    name = 'none'

    def step(self, velocity: float, *, control: float = 0.0, position_error: float = 0.0,
             velocity_error: float = 0.0) -> float:
        """Return 0."""
        return 0.0


class CoulombApproach1(FrictionEstimator):
    """Static Coulomb maps, approach 1 of section 3.1.5 with the dead zones of Fig. 3.5.

    Moving (|v| > thres_coul_vel): the sliding map of the variant (Fig. 3.4). At rest: the stiction
    level signed by the control signal, ``F_s± sgn(u)`` (the plain variant has no stiction and uses
    ``F_c±``), and 0 when |u| <= thres_coul_cont. The variants build on each other:

    * ``coulomb``: ``F_c± sgn(v)``;
    * ``coulomb_stiction``: the same, ``F_s±`` at rest;
    * ``coulomb_stribeck``: ``g(v) sgn(v)`` with g of eq. 3.14;
    * ``coulomb_viscous``: ``g(v) sgn(v) + F_v± v``.
    """

    def __init__(self, params: FrictionParams, sample_time: float, variant: str) -> None:
        super().__init__(params, sample_time)
        if variant not in ('coulomb', 'coulomb_stiction', 'coulomb_stribeck', 'coulomb_viscous'):
            raise FrictionParameterError('model', variant, 'not a Coulomb approach-1 variant')
        self.variant = variant
        self.name = variant  # type: ignore[misc]  # instance name per variant

    def sliding(self, v: float) -> float:
        """Sliding friction of the variant at velocity v [Nm]."""
        p = self.params
        if self.variant in ('coulomb', 'coulomb_stiction'):
            return (p.F_c_pos if v > 0 else -p.F_c_neg)
        level = lugre.stribeck_level(v, p)
        force = level if v > 0 else -level
        if self.variant == 'coulomb_viscous':
            force += lugre.viscous(v, p)
        return force

    def step(self, velocity: float, *, control: float = 0.0, position_error: float = 0.0,
             velocity_error: float = 0.0) -> float:
        """Return the static map at (v, u)."""
        p = self.params
        if abs(velocity) > p.thres_coul_vel:
            return self.sliding(velocity)
        if abs(control) <= p.thres_coul_cont:
            return 0.0
        plain = self.variant == 'coulomb'
        if control > 0:
            return p.F_c_pos if plain else p.F_s_pos
        return -(p.F_c_neg if plain else p.F_s_neg)


class CoulombRegularized(FrictionEstimator):
    """Regularised Coulomb map, approach 2 of section 3.1.5 (Fig. 3.6).

    ``F = F_c± v / coulomb_reg_vel`` for |v| < coulomb_reg_vel and ``F_c± sgn(v)`` outside: a
    linear transition through zero instead of the jump (it lets the arm drift under tiny loads).
    """

    name = 'coulomb_regularized'

    def step(self, velocity: float, *, control: float = 0.0, position_error: float = 0.0,
             velocity_error: float = 0.0) -> float:
        """Return the regularised map at v."""
        p = self.params
        level = p.F_c_pos if velocity >= 0 else p.F_c_neg
        return level * max(-1.0, min(1.0, velocity / p.coulomb_reg_vel))


class Dahl(FrictionEstimator):
    """Dahl model with exponent i (section 3.1.6), discretised exactly with v held.

    ``dz/dt = v (1 - σ0/F_c sgn(v) z)^i`` (z in rad), ``F = σ0 z + F_v v``. With
    ``w = 1 - σ0 sgn(v) z / F_c`` one has ``dw/dt = -(σ0 |v|/F_c) w^i``, solved over a period:
    i = 1 gives eqs. 3.16/3.17 with ``a = σ0 |v| / F_c`` (section 3.1.6);
    i != 1 gives ``w+^(1-i) = w^(1-i) + (i-1) c T`` with ``c = σ0 |v| / F_c``, clipped at w = 0
    where the bristles saturate. State reported in Nm (σ0 z).
    """

    name = 'dahl'
    dynamic = True

    def step(self, velocity: float, *, control: float = 0.0, position_error: float = 0.0,
             velocity_error: float = 0.0) -> float:
        """Return σ0 z + F_v v and advance z one period."""
        p = self.params
        force = self._z + p.dahl_F_v * velocity
        self._z = dahl_step(self._z, velocity, p, self.sample_time)
        return force


def dahl_step(z_nm: float, v: float, p: FrictionParams, dt: float) -> float:
    """Advance the Dahl state (in Nm, σ0 z) one period with v held; see :class:`Dahl`."""
    if v == 0.0:
        return z_nm
    i = p.dahl_exponent
    c = p.dahl_sigma_0 * abs(v) / p.dahl_F_c
    sign = 1.0 if v > 0 else -1.0
    if i == 1.0:
        return lugre.exact_linear_step(z_nm, c, p.dahl_sigma_0 * v, dt)
    w = 1.0 - sign * z_nm / p.dahl_F_c
    if w <= 0.0:
        w_next = 0.0
    else:
        base = w ** (1.0 - i) + (i - 1.0) * c * dt
        w_next = 0.0 if base <= 0.0 else base ** (1.0 / (1.0 - i))
    return sign * (1.0 - w_next) * p.dahl_F_c


class LugreFreidovich(FrictionEstimator):
    """Open-loop LuGre compensation in the Freidovich form, discretised exactly (eqs. 3.12-3.17).

    ``F_k = z_k + σ1(v_k)(v_k - |v_k|/g(v_k) z_k) + F_v± v_k``, then z advances with eq. 3.16
    (a_k = σ0|v_k|/g(v_k), b_k = σ0 v_k), or 3.17 when v_k = 0. Stable for any T and any σ0.
    """

    name = 'lugre_freidovich'
    dynamic = True

    def injection(self, velocity: float, position_error: float, velocity_error: float) -> float:
        """Observer gain K of eq. 5.1 [rad/s]; 0 for the open-loop model."""
        return 0.0

    def step(self, velocity: float, *, control: float = 0.0, position_error: float = 0.0,
             velocity_error: float = 0.0) -> float:
        """Return F_k and advance z with the exact exponential step."""
        k = self.injection(velocity, position_error, velocity_error)
        force = lugre.lugre_force_freidovich(self._z, velocity, self.params, k)
        self._z = lugre.lugre_freidovich_step(self._z, velocity, self.params, self.sample_time, k)
        return force


class LugreEuler(FrictionEstimator):
    """LuGre (eq. 3.12) discretised by forward Euler, kept to show why not to (section 3.1.4)."""

    name = 'lugre_euler'
    dynamic = True

    def step(self, velocity: float, *, control: float = 0.0, position_error: float = 0.0,
             velocity_error: float = 0.0) -> float:
        """Return F_k and advance z with one Euler step."""
        force = lugre.lugre_force_freidovich(self._z, velocity, self.params)
        self._z = lugre.lugre_euler_step(self._z, velocity, self.params, self.sample_time)
        return force


class LugreContinuous(FrictionEstimator):
    """Continuous LuGre (eqs. 1.1-1.4) driven by the velocity samples joined linearly.

    Between t_{k-1} and t_k the velocity is the straight line from v_{k-1} to v_k (first-order
    hold, so the model sees a continuous velocity, unlike the held velocity of eq. 3.16); the
    bristle state z [rad] is integrated over that interval with ``substeps`` exact exponential steps
    at the sub-interval midpoint velocities, which is second order in T/substeps and, like 3.16,
    unconditionally stable. F_k is eq. 1.2 at (z(t_k), v_k). Because the interval ends at the
    current sample, the state uses v_k one period earlier than the Freidovich scheme does.
    """

    name = 'lugre'
    dynamic = True
    substeps: ClassVar[int] = 16

    def __init__(self, params: FrictionParams, sample_time: float) -> None:
        super().__init__(params, sample_time)
        self._z_rad = 0.0
        self._v_prev: float | None = None

    @property
    def z(self) -> float:
        """State in the Freidovich form, σ0 z [Nm]."""
        return self.params.sigma_0 * self._z_rad

    def reset(self, z0: float = 0.0) -> None:
        """Reset to ``z0`` [Nm] and forget the previous velocity sample."""
        self._z_rad = float(z0) / self.params.sigma_0
        self._v_prev = None

    def step(self, velocity: float, *, control: float = 0.0, position_error: float = 0.0,
             velocity_error: float = 0.0) -> float:
        """Integrate over the last period with the velocity ramp, return eq. 1.2 at t_k."""
        p = self.params
        v_prev = velocity if self._v_prev is None else self._v_prev
        if self._v_prev is not None:
            h = self.sample_time / self.substeps
            z = self._z_rad
            for j in range(self.substeps):
                v_mid = v_prev + (velocity - v_prev) * (j + 0.5) / self.substeps
                a = p.sigma_0 * abs(v_mid) / lugre.stribeck_level(v_mid, p)
                z = lugre.exact_linear_step(z, a, v_mid, h)
            self._z_rad = z
        self._v_prev = float(velocity)
        return lugre.lugre_force_original(self._z_rad, velocity, p)


class LugreObserverShiriaev(LugreFreidovich):
    """Closed-loop LuGre friction observer 1, gain eq. 5.2 (Shiriaev) on eq. 5.1.

    ``K = -(σ0/ρ)(1 + σ1 |v|/g(v)) y`` with ``y = φ - φ_ref``. The thesis writes 5.1 with K added
    to ``dz/dt`` of the state equation; here K [rad/s] is added to the velocity input of the
    Freidovich form, ``(1/σ0) dz_F/dt = v + K - |v|/g z_F``, which is 5.1 in the original form.
    """

    name = 'lugre_observer_shiriaev'

    def injection(self, velocity: float, position_error: float, velocity_error: float) -> float:
        """Eq. 5.2."""
        p = self.params
        level = lugre.stribeck_level(velocity, p)
        return -(p.sigma_0 / p.rho_obs1) * (1.0 + p.sigma_1 * abs(velocity) / level) * position_error


class LugreObserverFreidovich(LugreFreidovich):
    """Closed-loop LuGre friction observer 2, gain eq. 5.3 (Freidovich).

    ``K = -(σ0/ρ)(1 + σ1 |v̂|/g(v̂)) ((φ - φ_ref) + ρ2 (φ̇ - φ̇_ref))``, injected as in
    :class:`LugreObserverShiriaev`.
    """

    name = 'lugre_observer_freidovich'

    def injection(self, velocity: float, position_error: float, velocity_error: float) -> float:
        """Eq. 5.3."""
        p = self.params
        level = lugre.stribeck_level(velocity, p)
        return (-(p.sigma_0 / p.rho_obs2) * (1.0 + p.sigma_1 * abs(velocity) / level)
                * (position_error + p.rho2_obs2 * velocity_error))


_SIMPLE: dict[str, type[FrictionEstimator]] = {
    'none': NoFriction,
    'coulomb_regularized': CoulombRegularized,
    'dahl': Dahl,
    'lugre': LugreContinuous,
    'lugre_freidovich': LugreFreidovich,
    'lugre_euler': LugreEuler,
    'lugre_observer_shiriaev': LugreObserverShiriaev,
    'lugre_observer_freidovich': LugreObserverFreidovich,
}

#: Model names, used unchanged by the CLI, the scenarios and the ``model`` parameter.
MODEL_NAMES: tuple[str, ...] = (
    'none', 'coulomb', 'coulomb_stiction', 'coulomb_stribeck', 'coulomb_viscous',
    'coulomb_regularized', 'dahl', 'lugre', 'lugre_freidovich', 'lugre_euler',
    'lugre_observer_shiriaev', 'lugre_observer_freidovich',
)


def make_estimator(model: str, params: FrictionParams, sample_time: float) -> FrictionEstimator:
    """Build the estimator called ``model`` (one of :data:`MODEL_NAMES`)."""
    if model in _SIMPLE:
        return _SIMPLE[model](params, sample_time)
    if isinstance(model, str) and model.startswith('coulomb') and model in MODEL_NAMES:
        return CoulombApproach1(params, sample_time, model)
    raise FrictionParameterError('model', model, f'unknown model; known: {", ".join(MODEL_NAMES)}')
