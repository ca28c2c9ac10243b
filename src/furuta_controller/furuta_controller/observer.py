"""High-gain observer of the full state from φ and θ (section 3.1.3; Khalil, section 14.5)."""

from __future__ import annotations

import math

import numpy as np

from furuta_plant_sim.model import FurutaParams

from .kernels import high_gain_observer_advance


def high_gain_matrix(roots_arm: tuple[float, float] = (-1.0, -1.0),
                     roots_pendulum: tuple[float, float] = (-1.0, -1.0),
                     eps_arm: float = 1e-2, eps_pendulum: float = 1e-2) -> np.ndarray:
    """Observer gain H (4 x 2) of section 3.1.3.

    ``s² + α1 s + α2`` has the roots ``roots_arm`` and ``s² + β1 s + β2`` the roots
    ``roots_pendulum``; then ``H = [[α1/ε1, 0], [α2/ε1², 0], [0, β1/ε2], [0, β2/ε2²]]``
    (columns: φ and θ innovations). Table C.2: roots [-1, -1] and ε1 = ε2 = 1e-2.
    """
    for name, eps in (('eps_arm', eps_arm), ('eps_pendulum', eps_pendulum)):
        if not (math.isfinite(eps) and eps > 0):
            raise ValueError(f'{name} = {eps!r}: must be a finite number > 0')
    H = np.zeros((4, 2))
    for col, roots, eps in ((0, roots_arm, eps_arm), (1, roots_pendulum, eps_pendulum)):
        r1, r2 = roots
        if not (r1 < 0 and r2 < 0):
            raise ValueError(f'roots = {roots!r}: both must be negative real numbers')
        a1, a2 = -(r1 + r2), r1 * r2  # (s - r1)(s - r2) = s² + a1 s + a2
        H[2 * col, col] = a1 / eps
        H[2 * col + 1, col] = a2 / eps ** 2
    return H


#: an angle innovation no running observer sees [rad]: after a 0.1 rad initial error (section
#: 5.1.1) it stays below 0.1; the measured angle jumped (a simulated plant reset, a glitch)
JUMP_RAD = 1.0


class HighGainObserver:
    """``dx̂/dt = f0(x̂, u) + H (y - C x̂)``, integrated by forward Euler at T.

    f0 is the frictionless model 2.25/2.26 and u the control torque *without* friction
    compensation, so the observer does not depend on the friction estimator (section 3.1.3).
    ``y = (φ, θ)`` are the measured angles.

    Parameters
    ----------
    params : FurutaParams
        Model of the plant used inside the observer.
    sample_time : float
        T [s].
    H : array (4, 2), optional
        Gain; :func:`high_gain_matrix` with Table C.2 values by default.
    x0 : array (4,), optional
        Initial estimate.
    """

    def __init__(self, params: FurutaParams, sample_time: float, H: np.ndarray | None = None,
                 x0: np.ndarray | None = None) -> None:
        if not (math.isfinite(sample_time) and sample_time > 0):
            raise ValueError(f'sample_time = {sample_time!r}: must be a finite number > 0')
        self.params = params
        self.sample_time = float(sample_time)
        self.H = high_gain_matrix() if H is None else np.asarray(H, dtype=float)
        self.x_hat = np.zeros(4) if x0 is None else np.array(x0, dtype=float)
        self._dv = np.array(params.dynamics_vector)
        self.restarts = 0

    def reset(self, x0: np.ndarray) -> None:
        """Set the estimate."""
        self.x_hat = np.array(x0, dtype=float)

    @property
    def estimate(self) -> np.ndarray:
        """Estimate x̂ at the current sample (φ, φ̇, θ, θ̇)."""
        return self.x_hat.copy()

    def update(self, phi: float, theta: float, control: float) -> None:
        """Advance x̂ one period with this sample's angles and control torque (no compensation)."""
        high_gain_observer_advance(self.x_hat, float(phi), float(theta), float(control), self.H,
                                   self._dv, self.sample_time)


    def restart_on_jump(self, phi: float, theta: float) -> bool:
        """Restart at the measured angles, velocities zero, when x̂ is off them by over JUMP_RAD.

        Also when x̂ is not finite (NaN stays NaN). In the node graph's loop, a plant reset
        from θ = -4.5 to 0.1 rad under saturated torques sent the estimate to NaN within
        30 ms and the controller latched on it. Restarting is what the observer does at start
        (velocities unknown); True when it did.
        """
        phi_hat, phi_dot_hat, theta_hat, theta_dot_hat = self.x_hat.tolist()  # floats: no numpy per element
        if (math.isfinite(phi_dot_hat) and math.isfinite(theta_dot_hat)
                and abs(phi - phi_hat) <= JUMP_RAD and abs(theta - theta_hat) <= JUMP_RAD):
            return False  # a NaN angle fails its comparison
        self.x_hat = np.array([phi, 0.0, theta, 0.0])
        self.restarts += 1
        return True


def load_kernels() -> None:
    """Update a throwaway observer once: numba's first call in a process took 0.12 s here."""
    HighGainObserver(FurutaParams(), 1e-3).update(0.0, 0.1, 0.0)
