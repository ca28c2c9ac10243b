"""Linear-quadratic stabiliser of the upright pendulum (section 3.1.3, Table C.2).

The design model is the linearisation 2.29-2.31 with the net arm torque as the only input
(first column of B_lin). The law is ``M = -K (x - x_ref)`` with x in the order of eq. 2.28.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import control
import numpy as np

from furuta_plant_sim.model import FurutaParams, linearization

#: Table C.2 weights: Q = diag(1/0.1², 1/1², 1/0.3², 1/2²), R = 5000; T = 0.1 ms.
TABLE_C2_Q = np.diag([1 / 0.1 ** 2, 1 / 1.0 ** 2, 1 / 0.3 ** 2, 1 / 2.0 ** 2])
TABLE_C2_R = 5000.0
TABLE_C2_SAMPLE_TIME = 1e-4


@dataclasses.dataclass(frozen=True)
class LQDesign:
    """Result of an LQ design.

    Attributes
    ----------
    K : numpy.ndarray
        Gain row (4,) [Nm/rad, Nm s/rad, Nm/rad, Nm s/rad]; ``M = -K (x - x_ref)``.
    kind : str
        ``'continuous'`` or ``'discrete'``.
    sample_time : float
        T of the discrete design [s] (also the period the continuous law is sampled at).
    closed_loop_poles : numpy.ndarray
        Eigenvalues of A - B K (continuous, 1/s) or of Φ - Γ K (discrete, z-plane).
    """

    K: np.ndarray
    kind: str
    sample_time: float
    closed_loop_poles: np.ndarray

    def torque(self, x: np.ndarray, x_ref: np.ndarray) -> float:
        """LQ torque ``-K (x - x_ref)`` [Nm].

        Summed term by term in state order, the same arithmetic as the compiled loop of the fast
        runner, so both give bit-identical torques.
        """
        u = 0.0
        for k, x_k, ref_k in zip(self.gains, x, x_ref, strict=False):  # the first four of each
            u -= k * (float(x_k) - float(ref_k))
        return u

    @functools.cached_property
    def gains(self) -> tuple[float, ...]:
        """K as four floats: the law reads them per sample, and a numpy item costs more."""
        return tuple(self.K.tolist())


def arm_input_model(p: FurutaParams) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of eq. 2.29/2.31 keeping only the arm-torque input, B of shape (4, 1)."""
    A, B = linearization(p)
    return A, B[:, :1]


def discretize_zoh(A: np.ndarray, B: np.ndarray, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (Φ, Γ) of dx/dt = A x + B u at T (python-control c2d)."""
    sys_d = control.c2d(control.ss(A, B, np.eye(A.shape[0]), np.zeros((A.shape[0], B.shape[1]))),
                        sample_time, method='zoh')
    return np.asarray(sys_d.A), np.asarray(sys_d.B)


def design_lq(p: FurutaParams, *, kind: str = 'discrete', Q: np.ndarray | None = None,
              R: float = TABLE_C2_R, sample_time: float = TABLE_C2_SAMPLE_TIME) -> LQDesign:
    """LQ gain for the upright pendulum, continuous (``lqr``) or discrete (``dlqr``).

    Parameters
    ----------
    p : FurutaParams
        Plant parameters.
    kind : {'discrete', 'continuous'}
        Design in discrete time on the ZOH model at ``sample_time`` (Table C.2's controller type)
        or in continuous time.
    Q : array (4, 4), optional
        State weight; Table C.2 by default.
    R : float
        Input weight [1/Nm²]; 5000 in Table C.2.
    sample_time : float
        T [s].
    """
    Q = TABLE_C2_Q if Q is None else np.asarray(Q, dtype=float)
    if Q.shape != (4, 4):
        raise ValueError(f'Q: shape {Q.shape} is not (4, 4)')
    if not (math.isfinite(R) and R > 0):
        raise ValueError(f'R = {R!r}: must be a finite number > 0')
    if not (math.isfinite(sample_time) and sample_time > 0):
        raise ValueError(f'sample_time = {sample_time!r}: must be a finite number > 0')
    A, B = arm_input_model(p)
    if kind == 'continuous':
        K, _, poles = control.lqr(A, B, Q, R)
    elif kind == 'discrete':
        Phi, Gamma = discretize_zoh(A, B, sample_time)
        K, _, poles = control.dlqr(Phi, Gamma, Q, R)
    else:
        raise ValueError(f"kind = {kind!r}: must be 'discrete' or 'continuous'")
    return LQDesign(K=np.asarray(K, dtype=float).reshape(4), kind=kind,
                    sample_time=float(sample_time), closed_loop_poles=np.asarray(poles))
