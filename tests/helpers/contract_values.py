"""Known values sent by the two-process interface test."""

VALUES = {
    'state': {'phi': 0.125, 'phi_dot': -1.5, 'theta': 3.0e-4, 'theta_dot': 2.25},
    'friction': {'model': 'lugre_freidovich', 'torque': 0.0171, 'z': -0.0123,
                 'velocity_used': 0.031},
    'torque_z': -0.4375,
}
