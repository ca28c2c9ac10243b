"""Friction parameters of the arm joint, validated once at construction.

Units are rotational: the thesis writes σ0 in Nm/m and velocities in m/s (Table C.2), but every
quantity acts about the motor axis, so here velocities are rad/s, σ0 is Nm/rad and σ1, F_v are
Nm s/rad. Friction levels (F_c, F_s) are positive magnitudes per direction of motion (eq. 3.14):
the ``_pos`` value applies for φ̇ > 0 and the ``_neg`` value for φ̇ < 0.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from .fields import build_from_mapping, require_finite_numbers


class FrictionParameterError(ValueError):
    """A friction parameter was refused; names the parameter and the value."""

    def __init__(self, field: str, value: Any, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f'{field} = {value!r}: {reason}')


@dataclasses.dataclass(frozen=True)
class FrictionParams:
    """Parameters of every friction model of the thesis; defaults are Table C.2.

    Attributes
    ----------
    F_c_pos, F_c_neg : float
        Coulomb friction level for φ̇ > 0 and φ̇ < 0 [Nm] (eq. 3.14).
    F_s_pos, F_s_neg : float
        Stiction level per direction [Nm], ``F_s >= F_c`` (eq. 3.14).
    v_s : float
        Stribeck velocity [rad/s] (eq. 1.3).
    sigma_0 : float
        Bristle stiffness [Nm/rad] (eq. 1.1).
    sigma_1 : float
        Bristle damping [Nm s/rad] (eq. 1.2).
    v_d : float
        Velocity scale of the damping decay σ1(v) = σ1 exp(-|v/v_d|^δ_d) [rad/s] (eq. 5.4).
    delta_d : float
        Exponent of the damping decay (eq. 5.4); 2 gives eq. 1.4.
    F_v_pos, F_v_neg : float
        Viscous coefficient per direction [Nm s/rad] (eq. 1.2).
    dahl_F_c, dahl_sigma_0, dahl_exponent, dahl_F_v : float
        Dahl model (section 3.1.6): level [Nm], stiffness [Nm/rad], exponent i [-], optional
        viscous coefficient [Nm s/rad] (0 in Table C.2).
    thres_coul_vel : float
        Dead zone of the static Coulomb maps around zero velocity [rad/s] (Fig. 3.5).
    thres_coul_cont : float
        Dead zone around zero control signal [Nm] (Fig. 3.5).
    coulomb_reg_vel : float
        Half width of the linear transition of the regularised Coulomb map [rad/s] (Fig. 3.6).
        Not given in the thesis; 1e-3 rad/s is ten encoder-resolution steps per 0.1 ms sample.
    rho_obs1 : float
        Design constant ρ of friction observer 1, eq. 5.2 [-].
    pos_amplitude, pos_harmonic, pos_phase : float
        Position-dependent friction (section 4.2.1: friction varies with φ): every model's
        estimate is scaled by 1 + a cos(n φ + ψ) [-, 1/rev, rad]; a = 0 (default) is off. The
        simulated plant's ``effects.position_friction_amplitude`` et al. are the same law.
    bump_amplitude, bump_centre, bump_width : float
        A local friction spot: the estimate is also scaled by 1 + a_b b(φ), b a raised cosine
        over centre ± width/2 [-, rad, rad] (kernels.raised_cosine_bump; the plant's
        ``effects.friction_bump_*``); a_b = 0 (default) is off, a_b > -1.
    drag_nm_s2 : float
        Quadratic (aerodynamic) drag of the arm c_d v|v| added to the estimate [Nm s²/rad²].
    ripple_nm, ripple_harmonic, ripple_phase : float
        A torque ripple (cogging) A sin(n φ + ψ) that pushes the arm [Nm, 1/rev, rad] (the plant's
        ``effects.ripple_*``): the estimate subtracts it, so the compensation cancels it.
    rho_obs2, rho2_obs2 : float
        Design constants ρ [-] and ρ2 [s] of friction observer 2, eq. 5.3.
    adapt_gain : float
        lugre_adaptive's adaptation gain γ [Nm/(rad s)] (kernels.lugre_adaptive_step); 0 makes it
        lugre_freidovich exactly. The forces F_c±, F_s± above are its nominal (starting) values.
        15 (with the Table C.2 observer, ε = 1e-2): forces ±30 % off are learnt within 20 s,
        and with 2π/4096 encoders they wander < 10 % on a matching plant (docs/adaptation.md).
    adapt_dead_zone : float
        No adaptation while its error, the observer's innovation |φ - φ̂|, is <= δ [rad].
    adapt_leakage : float
        σ-modification λ pulling the forces back to their nominal values [1/s]; 0 is off.
    adapt_min_factor, adapt_max_factor : float
        Projection bounds: each adapted force stays in [f_min, f_max] × its nominal value [-].
    adapt_min_speed : float
        No adaptation while |φ̇| <= this [rad/s]; 0 (default): the slow stick-slip of a zero
        cycle is where F_s is learnt (0.01 stopped the adaptation to a drift altogether).
    """

    F_c_pos: float = 0.014
    F_c_neg: float = 0.012
    F_s_pos: float = 0.019
    F_s_neg: float = 0.017
    v_s: float = 0.04
    sigma_0: float = 3.4e2
    sigma_1: float = 1.0
    v_d: float = 0.006
    delta_d: float = 2.0
    F_v_pos: float = 0.00023
    F_v_neg: float = 0.00022
    dahl_F_c: float = 0.014
    dahl_sigma_0: float = 3.4e2
    dahl_exponent: float = 1.0
    dahl_F_v: float = 0.0
    thres_coul_vel: float = 1e-4
    thres_coul_cont: float = 1e-4
    coulomb_reg_vel: float = 1e-3
    rho_obs1: float = 1e4
    rho_obs2: float = 1e5
    rho2_obs2: float = 2.0
    pos_amplitude: float = 0.0
    pos_harmonic: float = 1.0
    pos_phase: float = 0.0
    bump_amplitude: float = 0.0
    bump_centre: float = 0.0
    bump_width: float = 0.5
    drag_nm_s2: float = 0.0
    ripple_nm: float = 0.0
    ripple_harmonic: float = 1.0
    ripple_phase: float = 0.0
    adapt_gain: float = 15.0
    adapt_dead_zone: float = 0.0
    adapt_leakage: float = 0.0
    adapt_min_factor: float = 0.5
    adapt_max_factor: float = 2.0
    adapt_min_speed: float = 0.0

    def __post_init__(self) -> None:
        """Refuse any value the models cannot use, naming the field."""
        require_finite_numbers(self, FrictionParameterError)
        positive = ('v_s', 'sigma_0', 'v_d', 'delta_d', 'dahl_F_c', 'dahl_sigma_0',
                    'dahl_exponent', 'coulomb_reg_vel', 'rho_obs1', 'rho_obs2', 'bump_width')
        non_negative = ('F_c_pos', 'F_c_neg', 'sigma_1', 'F_v_pos', 'F_v_neg', 'dahl_F_v',
                        'thres_coul_vel', 'thres_coul_cont', 'rho2_obs2', 'drag_nm_s2',
                        'ripple_nm', 'ripple_harmonic', 'adapt_gain', 'adapt_dead_zone',
                        'adapt_leakage', 'adapt_min_speed')
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise FrictionParameterError(name, getattr(self, name), 'must be > 0')
        for name in non_negative:
            if getattr(self, name) < 0.0:
                raise FrictionParameterError(name, getattr(self, name), 'must be >= 0')
        if not 0.0 <= self.pos_amplitude < 1.0:
            raise FrictionParameterError('pos_amplitude', self.pos_amplitude, 'must be in [0, 1)')
        if not 0.0 < self.adapt_min_factor <= 1.0:
            raise FrictionParameterError('adapt_min_factor', self.adapt_min_factor,
                                         'must be in (0, 1] (the nominal force lies in the bounds)')
        if self.adapt_max_factor < 1.0:
            raise FrictionParameterError('adapt_max_factor', self.adapt_max_factor, 'must be >= 1')
        if self.pos_harmonic < 0.0:
            raise FrictionParameterError('pos_harmonic', self.pos_harmonic, 'must be >= 0')
        if self.bump_amplitude <= -1.0:
            raise FrictionParameterError('bump_amplitude', self.bump_amplitude,
                                         'must be > -1 (friction cannot reverse)')
        for side in ('pos', 'neg'):
            f_s, f_c = getattr(self, f'F_s_{side}'), getattr(self, f'F_c_{side}')
            if f_s < f_c:
                raise FrictionParameterError(
                    f'F_s_{side}', f_s, f'must be >= F_c_{side} = {f_c!r} (stiction below Coulomb)')
            if f_s <= 0.0:
                raise FrictionParameterError(f'F_s_{side}', f_s, 'must be > 0')
        vector = np.array([getattr(self, f.name) for f in dataclasses.fields(self)], dtype=float)
        vector.flags.writeable = False
        object.__setattr__(self, '_vector', vector)

    @classmethod
    def value_range(cls, name: str) -> tuple[float, float]:
        """The range a parameter's declaration gives (``__post_init__`` checks the rest) [lo, hi]."""
        return SIGNED_RANGES.get(name, (0.0, 1e12))

    @property
    def vector(self) -> np.ndarray:
        """All parameters as a read-only float vector in field order (the kernels' ``pv``)."""
        return self._vector

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of all parameters, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> FrictionParams:
        """Build from a mapping (e.g. a YAML section); unknown keys are refused by name."""
        return build_from_mapping(cls, values, FrictionParameterError, 'friction parameter')

    def replace(self, **changes: Any) -> FrictionParams:
        """Return a validated copy with some fields changed."""
        unknown = set(changes) - set(self.field_names())
        for key in sorted(unknown):
            raise FrictionParameterError(key, changes[key], 'unknown friction parameter')
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        """All parameters as a plain dict (for YAML and ROS parameters)."""
        return dataclasses.asdict(self)

    def scaled_forces(self, factor: float) -> FrictionParams:
        """Copy with F_c and F_s of both directions multiplied by ``factor`` (section 6.1.1)."""
        return self.replace(F_c_pos=self.F_c_pos * factor, F_c_neg=self.F_c_neg * factor,
                            F_s_pos=self.F_s_pos * factor, F_s_neg=self.F_s_neg * factor)


#: the parameters that may be negative, with the range a ROS declaration gives them
SIGNED_RANGES = {'bump_amplitude': (-1.0, 1e12), 'bump_centre': (-1e3, 1e3),
                 'ripple_phase': (-1e3, 1e3), 'pos_phase': (-1e3, 1e3)}


def symmetric(F_c: float, F_s: float, v_s: float, sigma_0: float, sigma_1: float,
              F_v: float = 0.0, v_d: float = 1e9, **others: float) -> FrictionParams:
    """Parameters with equal levels in both directions (convenience for examples and tests).

    ``v_d = 1e9`` makes σ1(v) constant in any realistic velocity range (Table 5.1 uses 2000).
    """
    return FrictionParams(F_c_pos=F_c, F_c_neg=F_c, F_s_pos=F_s, F_s_neg=F_s, v_s=v_s,
                          sigma_0=sigma_0, sigma_1=sigma_1, v_d=v_d, F_v_pos=F_v, F_v_neg=F_v,
                          **others)
