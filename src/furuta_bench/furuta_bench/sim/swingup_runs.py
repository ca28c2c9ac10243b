"""Swing-up runs from the pendulum hanging at rest, and what each shows: catch time, arm travel, energy.

A run is the thesis's plant and friction (Table C.2) on the fast runner, the pendulum hanging
still (θ = π), the controller in swing-up mode (furuta_controller.swingup) with a friction model
compensating; exactly at rest, or with the sensor noise of the main job and 2π/4096 encoders.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_bench.sim.closedloop_runs import ENCODER_4096
from furuta_bench.sim.scenario import Scenario

#: sensor noise of the main job (tools/demo.py), std of (φ, φ̇, θ, θ̇) [rad, rad/s]
NOISE_STD = (1e-4, 5e-3, 1e-4, 5e-3)


@dataclasses.dataclass(frozen=True)
class SwingUpResult:
    """What a swing-up run shows.

    Attributes
    ----------
    catch_s : float
        From when on |θ| < ``within`` rad for the rest of the run [s]; NaN if it was not held
        for ``hold_s`` at the end.
    peak_arm_rad : float
        Largest |φ| over the run [rad].
    control_energy : float
        ∫ u² dt of the command over the run [N² m² s].
    """

    catch_s: float
    peak_arm_rad: float
    control_energy: float


def swing_up_scenario(model: str, *, noisy: bool, seed: int = 0, duration_s: float = 15.0,
                      arm_limit: float = 0.0) -> Scenario:
    """The run of the module docstring with friction model ``model``, arm travel limit ``arm_limit`` [rad]."""
    changes = {'controller.swing_up': True, 'controller.arm_limit': arm_limit,
               'estimator.model': model, 'cycle.kind': 'zero',
               'initial_state': (0.0, 0.0, math.pi, 0.0), 'duration': duration_s, 'seed': seed,
               'cycle.duration': duration_s}
    if noisy:
        changes.update({'sensor.noise_std': NOISE_STD, 'sensor.quantization': ENCODER_4096})
    return Scenario().with_changes(**changes)


def swing_up_result(tape, *, within: float = 0.1, hold_s: float = 5.0) -> SwingUpResult:
    """Catch time, peak arm excursion and control energy of a tape (true states)."""
    T = tape.scenario.sample_time
    theta = np.arctan2(np.sin(tape.true_state[:, 2]), np.cos(tape.true_state[:, 2]))
    outside = np.flatnonzero(np.abs(theta) >= within)
    catch = (outside[-1] + 1) * T if len(outside) else 0.0
    held = len(theta) * T - catch >= hold_s - 0.5 * T
    return SwingUpResult(catch if held else math.nan, float(np.max(np.abs(tape.true_state[:, 0]))),
                         float(np.sum(tape.arm_torque ** 2) * T))
