"""Friction estimators for compensation (sections 3.1.4-3.1.6, 5.1.3), one interface for all.

The equations live in :mod:`furuta_friction.kernels` (shared with the fast runner); the classes
here hold parameters and state and document each model.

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
innovation : float
    φ_k - φ̂_k [rad]: the measured arm angle less the high-gain observer's estimate for the same
    sample (lugre_adaptive's error; kernels.lugre_adaptive_step).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from . import kernels
from .params import FrictionParameterError, FrictionParams


class FrictionEstimator:
    """Base class: parameters, sample time and state; ``step`` runs the shared kernel."""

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
        self.code = MODEL_NAMES.index(self.name)
        self._pv = np.array(params.vector)
        self._state = np.zeros(kernels.N_STATE)

    @property
    def z(self) -> float:
        """Internal friction state in the Freidovich form (eq. 3.12) [Nm]; 0 for static maps."""
        return float(self._state[kernels.Z_NM])

    @property
    def nominal_forces(self) -> tuple[float, float, float, float]:
        """The parameters' (F_c+, F_c-, F_s+, F_s-) [Nm]."""
        return tuple(float(f) for f in self._pv[:kernels.N_ADAPTED])  # type: ignore[return-value]

    @property
    def forces(self) -> tuple[float, float, float, float]:
        """The (F_c+, F_c-, F_s+, F_s-) in use [Nm]: the nominal ones, adapted by lugre_adaptive."""
        return self.nominal_forces

    def reset(self, z0: float = 0.0) -> None:
        """Reset the internal state to ``z0`` [Nm] (static models stay at 0)."""
        self._state[:] = 0.0
        if self.dynamic:
            self._state[kernels.Z_NM] = float(z0)

    def step(self, velocity: float, *, control: float = 0.0, position_error: float = 0.0,
             velocity_error: float = 0.0, position: float = 0.0, innovation: float = 0.0) -> float:
        """Return F_F at this sample [Nm] and advance the state one period.

        ``position`` (φ [rad]) matters only with the position terms of
        :func:`~furuta_friction.kernels.extended_estimate` (``pos_*``, ``bump_*``, ``ripple_*``).
        """
        friction = kernels.estimator_step(self.code, self._state, float(velocity), float(control),
                                          float(position_error), float(velocity_error),
                                          float(innovation), self._pv, self.sample_time)
        return kernels.extended_estimate(friction, float(position), float(velocity), self._pv)


class NoFriction(FrictionEstimator):
    """No compensation: F_F = 0 (the benchmark runs of section 3.2.2)."""

    name = 'none'


class Coulomb(FrictionEstimator):
    """Static Coulomb map, approach 1 of section 3.1.5 with the dead zones of Fig. 3.5.

    Moving (|v| > thres_coul_vel): ``F_c± sgn(v)``. At rest: ``F_c± sgn(u)`` signed by the control
    signal without compensation, 0 when |u| <= thres_coul_cont (kernels.coulomb_static).
    """

    name = 'coulomb'


class CoulombStiction(FrictionEstimator):
    """Approach 1 with stiction (Fig. 3.4 upper right): moving ``F_c± sgn(v)``, at rest ``F_s± sgn(u)``."""

    name = 'coulomb_stiction'


class CoulombStribeck(FrictionEstimator):
    """Approach 1 with Stribeck effect (Fig. 3.4 lower left): moving ``g(v) sgn(v)`` (eq. 3.14)."""

    name = 'coulomb_stribeck'


class CoulombViscous(FrictionEstimator):
    """Approach 1 with viscous friction (Fig. 3.4 lower right): ``g(v) sgn(v) + F_v± v``."""

    name = 'coulomb_viscous'


class CoulombRegularized(FrictionEstimator):
    """Regularised Coulomb map, approach 2 of section 3.1.5 (Fig. 3.6).

    ``F = F_c± v / coulomb_reg_vel`` for |v| < coulomb_reg_vel and ``F_c± sgn(v)`` outside: a
    linear transition through zero instead of the jump (it lets the arm drift under tiny loads).
    """

    name = 'coulomb_regularized'


class Dahl(FrictionEstimator):
    """Dahl model with exponent i (section 3.1.6), discretised exactly with v held.

    ``dz/dt = v (1 - σ0/F_c sgn(v) z)^i`` (z in rad), ``F = σ0 z + F_v v``; i = 1 is eqs. 3.16/3.17
    with ``a = σ0 |v| / F_c``; other i use the closed form of kernels.dahl_step. State in Nm (σ0 z).
    """

    name = 'dahl'
    dynamic = True


class LugreFreidovich(FrictionEstimator):
    """Open-loop LuGre compensation in the Freidovich form, discretised exactly (eqs. 3.12-3.17).

    ``F_k = z_k + σ1(v_k)(v_k - |v_k|/g(v_k) z_k) + F_v± v_k``, then z advances with eq. 3.16
    (a_k = σ0|v_k|/g(v_k), b_k = σ0 v_k), or 3.17 when v_k = 0. Stable for any T and any σ0.
    """

    name = 'lugre_freidovich'
    dynamic = True


class LugreEuler(FrictionEstimator):
    """LuGre (eq. 3.12) discretised by forward Euler, kept to show why not to (section 3.1.4).

    Unstable once ``σ0 |v|/g(v) · T > 2`` (a swing-up reaches that): the state is left to diverge,
    the estimate is held within twice the stiction level (0 once the state is no longer finite),
    so that a loop using it stays bounded.
    """

    name = 'lugre_euler'
    dynamic = True


class LugreContinuous(FrictionEstimator):
    """Continuous LuGre (eqs. 1.1-1.4) driven by the velocity samples joined linearly.

    Between t_{k-1} and t_k the velocity is the straight line from v_{k-1} to v_k (first-order
    hold, so the model sees a continuous velocity, unlike the held velocity of eq. 3.16); the state
    is integrated over that interval with 16 exact exponential sub-steps at the midpoint velocities
    (second order, unconditionally stable). F_k is eq. 1.2 at (z(t_k), v_k): the state uses v_k
    one period earlier than the Freidovich scheme does.
    """

    name = 'lugre'
    dynamic = True


class LugreObserverShiriaev(FrictionEstimator):
    """Closed-loop LuGre friction observer 1, gain eq. 5.2 (Shiriaev) on eq. 5.1.

    ``K = -(σ0/ρ)(1 + σ1 |v|/g(v)) y`` with ``y = φ - φ_ref``. The thesis writes 5.1 with K added
    to the state equation; here K [rad/s] is added to the velocity input of the Freidovich form,
    ``(1/σ0) dz_F/dt = v + K - |v|/g z_F``, which is 5.1 in the original form, and the direct term
    σ1(v) sees the same derivative.
    """

    name = 'lugre_observer_shiriaev'
    dynamic = True


class LugreObserverFreidovich(FrictionEstimator):
    """Closed-loop LuGre friction observer 2, gain eq. 5.3 (Freidovich).

    ``K = -(σ0/ρ)(1 + σ1 |v̂|/g(v̂)) ((φ - φ_ref) + ρ2 (φ̇ - φ̇_ref))``, injected as in
    :class:`LugreObserverShiriaev`.
    """

    name = 'lugre_observer_freidovich'
    dynamic = True


class LugreAdaptive(FrictionEstimator):
    """Freidovich LuGre whose forces F_c±, F_s± adapt on-line (the thesis's outlook, section 7.2).

    Section 6.1.1 finds the forces the parameters that matter most; v_s and σ0 cannot be
    identified from the rig's measurements and stay fixed (section 7.2). The update law, its
    regressor and the projection are in :func:`kernels.lugre_adaptive_step`; its parameters are
    ``adapt_*`` of :class:`FrictionParams`, whose forces are the nominal (starting) values.

    Why it converges, and where the argument stops. With θ̃ = θ - θ* (θ* the forces that match
    the plant), V = θ̃ᵀθ̃ / (2γ) and, in sliding, F_F - F ≈ ψᵀθ̃, the update without projection
    and leakage gives ``dV/dt = -s ψᵀθ̃``. The error s is the observer's innovation, which in the
    observer's quasi-steady state is c (F_F - F) with c = ε² (M⁻¹)₁₁ > 0 (M positive definite):
    ``dV/dt ≈ -c (ψᵀθ̃)² <= 0``, a gradient descent on the squared compensation error, whatever
    the LQ loop does; θ̃ → 0 along the directions ψ the run excites (the forces of the
    directions and speeds it moves at: a zero cycle that slides slowly teaches F_s more than
    F_c). The approximation needs the adaptation slow against the observer (poles at -1/ε,
    -100 1/s with Table C.2), and it fails while the arm sticks (adapt_min_speed > 0 leaves
    those samples out; by default they count, as the slow stick-slip is where F_s shows).
    What holds regardless: the projection keeps every force within its bounds, the leakage
    (λ > 0) keeps θ̃ ultimately bounded against noise and unmodelled effects (σ-modification),
    the dead zone stops the drift that quantisation alone could drive, and γ = 0 is
    :class:`LugreFreidovich` exactly. Every adapted set is checked for eq. 1.5 and
    dissipativity (:func:`furuta_friction.adaptation.checks`), reported, not enforced (Table C.2
    itself violates eq. 1.5 at small |v|).
    """

    name = 'lugre_adaptive'
    dynamic = True

    @property
    def forces(self) -> tuple[float, float, float, float]:
        """The adapted (F_c+, F_c-, F_s+, F_s-) [Nm]; the nominal ones before the first step."""
        if self._state[kernels.ADAPT_READY] == 0.0:
            return self.nominal_forces
        start = kernels.ADAPT_FORCES
        return tuple(float(f) for f in self._state[start:start + kernels.N_ADAPTED])  # type: ignore

    def resume(self, forces: tuple[float, float, float, float]) -> None:
        """Continue from ``forces`` (F_c+, F_c-, F_s+, F_s-) [Nm]: a switch back, a handover."""
        start = kernels.ADAPT_FORCES
        self._state[start:start + kernels.N_ADAPTED] = forces
        self._state[kernels.ADAPT_SENSITIVITIES:] = 0.0
        self._state[kernels.ADAPT_READY] = 1.0


#: Model names, used unchanged by the CLI, the scenarios and the ``model`` parameter; the index
#: of a name is its kernel code (kernels.NONE ... kernels.OBSERVER_FREIDOVICH).
MODEL_NAMES: tuple[str, ...] = (
    'none', 'coulomb', 'coulomb_stiction', 'coulomb_stribeck', 'coulomb_viscous',
    'coulomb_regularized', 'dahl', 'lugre', 'lugre_freidovich', 'lugre_euler',
    'lugre_observer_shiriaev', 'lugre_observer_freidovich', 'lugre_adaptive',
)

_CLASSES: dict[str, type[FrictionEstimator]] = {
    cls.name: cls for cls in (NoFriction, Coulomb, CoulombStiction, CoulombStribeck, CoulombViscous,
                              CoulombRegularized, Dahl, LugreContinuous, LugreFreidovich, LugreEuler,
                              LugreObserverShiriaev, LugreObserverFreidovich, LugreAdaptive)
}


def model_code(model: str) -> int:
    """Kernel code of a model name; refuses unknown names, listing the known ones."""
    if model not in MODEL_NAMES:
        raise FrictionParameterError('model', model,
                                     f'unknown model; known: {", ".join(MODEL_NAMES)}')
    return MODEL_NAMES.index(model)


def load_kernels(params: FrictionParams | None = None) -> None:
    """Step every model once on throwaway estimators.

    numba loads a cached kernel from disk on its first call in a process (0.3 s here): a node
    that has not done it before its first message stalls its loop that long, and drops what
    queues meanwhile. Nodes call this at start instead.
    """
    p = params or FrictionParams()
    for name in MODEL_NAMES:
        make_estimator(name, p, 1e-3).step(0.0, position=0.0)


def make_estimator(model: str, params: FrictionParams, sample_time: float) -> FrictionEstimator:
    """Build the estimator called ``model`` (one of :data:`MODEL_NAMES`)."""
    model_code(model)
    return _CLASSES[model](params, sample_time)


def handover_state(old: FrictionEstimator, last_output: float, new: FrictionEstimator) -> None:
    """Start ``new`` from ``old``'s state so that a live switch adds no transient of its own.

    ``new`` starts from ``old``'s z [Nm] if ``old`` is dynamic, else from the static map's last
    estimate ``last_output`` [Nm]; either clipped to the new stiction levels [-F_s-, F_s+]
    (non-finite: 0). The clip matters after forward-Euler LuGre, whose state is left to diverge
    (z of 4e25 Nm was handed to Dahl that way, and its estimate with it), and after an observer,
    whose injection can hold z beyond the stiction level while the arm sticks.
    """
    p = new.params
    z0 = old.z if old.dynamic else last_output
    new.reset(max(-p.F_s_neg, min(p.F_s_pos, z0)) if math.isfinite(z0) else 0.0)


class AdaptedMemory:
    """What lugre_adaptive had learnt, kept across live switches (the friction_estimator node).

    :meth:`switch` hands the state over (:func:`handover_state`) and, when the new estimator is
    lugre_adaptive, resumes its forces from the last adaptive one, so that switching away and
    back, or changing a parameter such as the gain, keeps what was learnt. Not when the nominal
    forces changed: a new nominal set (a parameters file written from the adapted values, say)
    is where the adaptation starts.
    """

    def __init__(self) -> None:
        self.nominal: tuple[float, ...] | None = None
        self.forces: tuple[float, float, float, float] | None = None

    def switch(self, old: FrictionEstimator, last_output: float,
               new: FrictionEstimator) -> None:
        """Start ``new`` from ``old``: its state, and what the adaptation had learnt."""
        if isinstance(old, LugreAdaptive):
            self.nominal, self.forces = old.nominal_forces, old.forces
        handover_state(old, last_output, new)
        if isinstance(new, LugreAdaptive) and self.forces is not None \
                and new.nominal_forces == self.nominal:
            new.resume(self.forces)
