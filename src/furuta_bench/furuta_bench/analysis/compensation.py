"""Which part of the loop takes up each effect the residual search finds, and with what values.

:func:`extended_model` turns a residual report (``furuta residual``) into the parameters of the
nodes that compensate what was found, as one ROS 2 parameters file (``--model-out``):

* ``friction_estimator``: friction-like effects and torques that depend on the arm's state,
  added to every model's estimate (furuta_friction.kernels.extended_estimate): friction in φ
  (a harmonic, a local spot), quadratic drag, a torque ripple, friction levels other than the
  model's, viscous friction (or a voltage-driven motor's back-EMF);
* ``controller``: the drive, corrected on the command (furuta_controller.filters.DriveCompensation):
  a gain error (``drive_gain``), a lag or a dead time (``drive_lag_s``, a dead time taken as the
  lag of the same length), a dead band (``drive_dead_band_nm``, its inverse b sgn(u) added);
* not compensated, with the reason: pendulum-joint friction (no actuator on that joint), a slow
  drift of the friction (a fixed model cannot follow it), an offset or a spring of the arm.

``compensation`` lists, per effect found, the part and the parameters it set; ``plant_effects``
gives the same effects as the simulated plant's (so that a run can be made with what was found);
``arm_effects`` the arm simulator's (the arm-alone kinds).
"""

from __future__ import annotations

import math

import yaml

from furuta_friction.params import FrictionParams

ESTIMATOR = 'friction_estimator'
CONTROLLER = 'controller'
NOT_COMPENSATED = 'not compensated'

#: why an effect has no part of the loop to take it
REASONS = {
    'pendulum_joint_friction': 'the pendulum joint has no actuator: the arm cannot cancel its '
                               'friction torque',
    'friction_drift': 'a fixed model cannot follow a drift of the friction; an estimator that '
                      'adapts its levels online would',
    'constant_offset': 'no loop parameter carries a constant arm torque',
    'position_spring': 'no loop parameter carries a spring of the arm',
}


def _estimator_values(name: str, ph: dict, friction: FrictionParams) -> dict:
    """The friction estimator's parameters that carry effect ``name`` (empty: not its part)."""
    if name == 'position_friction':
        a, psi = ph['friction_harmonic'], ph['friction_phase_rad']
        return {'pos_amplitude': float(abs(a)), 'pos_harmonic': float(ph['friction_per_rev']),
                'pos_phase': float((psi + (math.pi if a < 0 else 0.0)) % (2 * math.pi))}
    if name == 'friction_bump':
        return {'bump_amplitude': float(ph['bump_amplitude']),
                'bump_centre': float(ph['bump_centre_rad']), 'bump_width': float(ph['bump_width_rad'])}
    if name == 'quadratic_drag':
        return {'drag_nm_s2': max(0.0, float(ph['drag_nm_s2_per_rad2']))}
    if name == 'torque_ripple':
        return {'ripple_nm': float(ph['ripple_nm']), 'ripple_harmonic': float(ph['ripple_per_rev']),
                'ripple_phase': float(ph['ripple_phase_rad'])}
    if name == 'viscous_friction':
        b = float(ph['viscous_nm_s_per_rad'])
        return {f'F_v_{side}': max(0.0, getattr(friction, f'F_v_{side}') + b) for side in ('pos', 'neg')}
    if name in ('friction_level', 'friction_level_per_direction'):
        out = {}
        for side in ('pos', 'neg'):
            dc = float(ph[f'dF_c_{side}'])
            f_c = max(0.0, getattr(friction, f'F_c_{side}') + dc)
            out[f'F_c_{side}'] = f_c
            # per direction, stiction moves with the Coulomb level it sits on
            ds = float(ph.get(f'dF_s_{side}', dc))
            out[f'F_s_{side}'] = max(f_c, getattr(friction, f'F_s_{side}') + ds, 1e-9)
            out[f'F_v_{side}'] = max(0.0, getattr(friction, f'F_v_{side}') + float(ph[f'dF_v_{side}']))
        return out
    return {}


def _controller_values(name: str, ph: dict) -> dict:
    """The controller's drive correction that carries effect ``name`` (empty: not its part)."""
    if name == 'motor_gain_error':
        return {'drive_gain': 1.0 + float(ph['gain_error'])}
    if name == 'input_lag':
        return {'drive_lag_s': float(ph['lag_s'])}
    if name == 'input_delay' and math.isfinite(ph.get('delay_s', math.nan)):
        return {'drive_lag_s': float(ph['delay_s'])}
    if name == 'drive_dead_band':
        return {'drive_dead_band_nm': float(ph['dead_band_nm'])}
    return {}


def effect_as_plant_effects(name: str, ph: dict) -> dict:
    """Effect ``name`` as the simulated plant's ``effects:`` (furuta_plant_sim.plant.PlantEffects)."""
    table = {
        'position_friction': {'position_friction_amplitude': 'friction_harmonic',
                              'position_friction_harmonic': 'friction_per_rev',
                              'position_friction_phase': 'friction_phase_rad'},
        'friction_bump': {'friction_bump_amplitude': 'bump_amplitude',
                          'friction_bump_center': 'bump_centre_rad', 'friction_bump_width': 'bump_width_rad'},
        'quadratic_drag': {'quadratic_drag': 'drag_nm_s2_per_rad2'},
        'torque_ripple': {'ripple_amplitude': 'ripple_nm', 'ripple_harmonic': 'ripple_per_rev',
                          'ripple_phase': 'ripple_phase_rad'},
        'motor_gain_error': {'motor_gain_error': 'gain_error'},
        'input_lag': {'actuator_lag': 'lag_s'},
        'friction_drift': {'friction_drift_rate': 'drift_per_s'},
        'pendulum_joint_friction': {'pendulum_viscous': 'viscous_nm_s_per_rad',
                                    'pendulum_coulomb': 'coulomb_nm'},
        'drive_dead_band': {'drive_dead_band_nm': 'dead_band_nm'},
    }
    return {k: float(ph[v]) for k, v in table.get(name, {}).items() if v in ph}


def _arm_effects(name: str, ph: dict) -> dict:
    """Effect ``name`` as the arm simulator's (furuta_plant_sim.arm.ArmEffects)."""
    keys = {'position_friction': ('friction_harmonic', 'friction_per_rev', 'friction_phase_rad'),
            'position_spring': ('spring_nm_per_rad', 'spring_zero_rad'),
            'constant_offset': ('offset_nm',), 'torque_ripple': ('ripple_nm', 'ripple_per_rev',
                                                                 'ripple_phase_rad'),
            'motor_gain_error': ('gain_error',), 'input_lag': ('lag_s',),
            'friction_drift': ('drift_per_s',)}.get(name, ())
    return {k: float(ph[k]) for k in keys if k in ph}


def extended_model(report: dict, model: dict | None, *, estimator_model: str = 'lugre_freidovich') -> dict:
    """The effects of ``report`` as the loop's parameters (see the module docstring).

    ``model`` is the model the search started from (``{'friction': FrictionParams}``; Table C.2
    without it); the estimator's section starts from its friction and ``estimator_model``.
    """
    friction = (model or {}).get('friction') or FrictionParams()
    estimator: dict = {}
    controller: dict = {}
    compensation, plant_effects, arm_effects, not_mapped = [], {}, {}, []
    for e in report['added']:
        name, ph = e['effect'], e['physical']
        est = _estimator_values(name, ph, friction)
        ctrl = {} if est else _controller_values(name, ph)
        estimator.update(est)
        controller.update(ctrl)
        if est or ctrl:
            compensation.append({'effect': name, 'part': ESTIMATOR if est else CONTROLLER,
                                 'parameters': est or ctrl})
        else:
            compensation.append({'effect': name, 'part': NOT_COMPENSATED,
                                 'why': REASONS.get(name, 'no loop parameter carries it')})
        plant_effects.update(effect_as_plant_effects(name, ph))
        arm = _arm_effects(name, ph)
        arm_effects.update(arm)
        if not (arm or est or ctrl):
            not_mapped.append(name)
    params = friction.replace(**estimator) if estimator else friction
    out = {ESTIMATOR: {'ros__parameters': {'model': estimator_model, **params.as_dict()}}}
    if controller:
        out[CONTROLLER] = {'ros__parameters': controller}
    return {**out, 'compensation': compensation, 'plant_effects': plant_effects,
            'arm_effects': arm_effects, 'not_representable': not_mapped}


def loop_parameters(doc: dict) -> tuple[FrictionParams, str, dict]:
    """The estimator's parameters, its model and the controller's values from an extended model.

    ``doc`` is what :func:`extended_model` returns (or its YAML read back); a value the node
    would refuse is refused here by name (FrictionParameterError).
    """
    values = dict(doc[ESTIMATOR]['ros__parameters'])
    model = values.pop('model', None) or 'lugre_freidovich'
    controller = dict((doc.get(CONTROLLER) or {}).get('ros__parameters') or {})
    return FrictionParams.from_mapping(values), model, controller


def parameters_file_text(doc: dict) -> str:
    """An extended model as a ROS 2 parameters file: the nodes' sections, the rest as comments.

    ``--params-file`` accepts node sections only, so which part took each effect and the effects
    as the simulators' are written as comments above them.
    """
    lines = ['# Extended by `furuta residual` (furuta_bench.analysis.compensation): the parameters',
             '# of the nodes that compensate what was found; give it to friction_estimator and',
             '# controller with --ros-args --params-file.']
    for c in doc['compensation']:
        what = (', '.join(f'{k} = {v:.5g}' for k, v in c['parameters'].items())
                if 'parameters' in c else c['why'])
        lines.append(f'#   {c["effect"]} -> {c["part"]}: {what}')
    if doc['plant_effects']:
        lines.append('# as plant_sim effects: ' + ', '.join(f'{k}: {v:.5g}'
                                                           for k, v in doc['plant_effects'].items()))
    nodes = {k: v for k, v in doc.items() if isinstance(v, dict) and 'ros__parameters' in v}
    return '\n'.join(lines) + '\n' + yaml.safe_dump(nodes, sort_keys=False)
