"""The bench node's parameters: the plan (cycles, schemes, repeats, windows) or an identification run.

Kept apart from the node so that tools (tools/write_param_files.py) read them without a node.
"""

from __future__ import annotations

import math

from furuta_bench import sequencer as seq
from furuta_ros_support.ros_plumbing import ParamSpec

SPECS = [
    ParamSpec('cycles', ['zero', 'step', 'chirp'], 'test cycles of each scheme, in order'),
    ParamSpec('schemes', ['none', 'coulomb', 'dahl', 'lugre_freidovich', 'lugre_observer_freidovich'],
              'friction models compared (furuta_friction.MODEL_NAMES)'),
    ParamSpec('repeats', 3, 'repeats of every cycle and scheme (eq. 3.21)', 1, 1000),
    ParamSpec('duration_s', 20.0, 'length of each evaluation window [s]', 0.01, 3600.0),
    ParamSpec('settle_s', 2.0, 'zero reference before each window [s]', 0.0, 600.0),
    ParamSpec('step_amplitude_rad', math.pi / 4, 'step height and chirp amplitude [rad]', 0.0, 3.2),
    ParamSpec('step_period_s', 10.0, 'step period [s]', 0.01, 3600.0),
    ParamSpec('chirp_c1', 0.0075, 'chirp coefficient c1 of eq. 3.18 [1/s²]', 0.0, 100.0),
    ParamSpec('friction_node', '/friction_estimator', 'node whose `model` parameter is switched'),
    ParamSpec('experiment', 'cycles', 'cycles: the test cycles through the controller; or an '
              'identification experiment driving /furuta/arm_torque itself (pendulum detached, '
              'no controller)', choices=('cycles', *seq.ID_EXPERIMENTS)),
    ParamSpec('levels', [0.02], 'identification: moment [Nm], ramp amplitude [Nm], K_p [V/rad] or '
              'velocity reference [rad/s] per run'),
    ParamSpec('k_u', 10.96, 'identification: voltage constant for P control [V/Nm]', 0.01, 1000.0),
    ParamSpec('record_bag', '', 'bag directory to record the run into ("" = do not record)'),
    ParamSpec('shutdown_when_done', True, 'exit after the last window'),
    ParamSpec('wait_for_catch', False, 'start the plan once the controller reports the balance '
              'phase on /furuta/status (a swing-up stays out of the windows)'),
]

