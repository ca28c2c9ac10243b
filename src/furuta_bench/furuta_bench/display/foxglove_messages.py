"""The pendulum's state as Foxglove messages: transforms, drawn bodies, plotted signals.

Pure conversions (foxglove-sdk's message classes, no rclpy) used by ``furuta view``
(:mod:`furuta_bench.display.view_node`), which serves them to the Foxglove app:

* foxglove.FrameTransforms: base_link → arm_link → pendulum_link at (φ, θ), the transforms of
  :func:`~furuta_bench.display.pendulum_geometry.link_transforms`, as robot_state_publisher
  computes them from the URDF and /joint_states;
* foxglove.SceneUpdate: the column, arm, rod and tip (the URDF's visuals), each locked to its link;
* a JSON record of φ, θ, the torques and the friction estimate for the Plot panel (:data:`SIGNALS_SCHEMA`).
"""

from __future__ import annotations

from foxglove.messages import (
    Color,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from furuta_bench.display.pendulum_geometry import Body, PendulumGeometry, display_bodies, link_transforms

#: JSON schema of /furuta/signals (what the Plot panel offers)
SIGNALS_SCHEMA = {'type': 'object', 'properties': {
    'stamp_s': {'type': 'number', 'description': "the state's stamp [s]"},
    'phi_rad': {'type': 'number'}, 'theta_rad': {'type': 'number'},
    'phi_dot_rad_s': {'type': 'number'}, 'theta_dot_rad_s': {'type': 'number'},
    'arm_torque_nm': {'type': 'number', 'description': "controller's command, friction estimate added"},
    'applied_torque_nm': {'type': 'number', 'description': 'torque the plant applied'},
    'friction_estimate_nm': {'type': 'number'}, 'friction_model': {'type': 'string'}}}


def signals_record(ns: int, state: tuple[float, float, float, float], command: tuple | None,
                   applied: tuple | None, friction: tuple | None) -> dict:
    """The /furuta/signals record of one display tick: the state and the newest of the others.

    ``command`` and ``applied`` are decoded torques (stamp, Nm), ``friction`` a decoded estimate
    (stamp, model, Nm, ...); one that has not come yet is left out.
    """
    phi, phi_dot, theta, theta_dot = state
    record = {'stamp_s': ns * 1e-9, 'phi_rad': phi, 'theta_rad': theta, 'phi_dot_rad_s': phi_dot,
              'theta_dot_rad_s': theta_dot}
    if command is not None:
        record['arm_torque_nm'] = command[1]
    if applied is not None:
        record['applied_torque_nm'] = applied[1]
    if friction is not None:
        record['friction_model'], record['friction_estimate_nm'] = friction[1], friction[2]
    return record


def _timestamp(ns: int) -> Timestamp:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Timestamp(sec=sec, nsec=nsec)


def _vector3(v: tuple[float, float, float]) -> Vector3:
    return Vector3(x=v[0], y=v[1], z=v[2])


def _quaternion(q: tuple[float, float, float, float]) -> Quaternion:
    return Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])


def frame_transforms(geometry: PendulumGeometry, ns: int, phi: float, theta: float) -> FrameTransforms:
    """foxglove.FrameTransforms of the two joints at (φ, θ), stamped ``ns``."""
    return FrameTransforms(transforms=[
        FrameTransform(timestamp=_timestamp(ns), parent_frame_id=t.parent, child_frame_id=t.child,
                       translation=_vector3(t.translation_m), rotation=_quaternion(t.rotation_xyzw))
        for t in link_transforms(geometry, phi, theta)])


def _primitive(body: Body) -> CylinderPrimitive | SpherePrimitive:
    pose = Pose(position=_vector3(body.center_m), orientation=_quaternion(body.rotation_xyzw))
    size = _vector3(body.size_m)
    color = Color(r=body.rgba[0], g=body.rgba[1], b=body.rgba[2], a=body.rgba[3])
    if body.shape == 'cylinder':
        return CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=color)
    return SpherePrimitive(pose=pose, size=size, color=color)


def scene_update(geometry: PendulumGeometry, ns: int) -> SceneUpdate:
    """foxglove.SceneUpdate with one entity per drawn body, locked to its link's frame."""
    entities = []
    for body in display_bodies(geometry):
        kind = 'cylinders' if body.shape == 'cylinder' else 'spheres'
        entities.append(SceneEntity(timestamp=_timestamp(ns), frame_id=body.frame, id=body.name,
                                    frame_locked=True, **{kind: [_primitive(body)]}))
    return SceneUpdate(entities=entities)
