"""The display's cores: the URDF (read by ROS's urdf_parser_py), its kinematics, the Foxglove messages."""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
from conftest import WORKSPACE
from protobuf_wire import decode, message_types
from urdf_parser_py import urdf

from furuta_bench.cli.view import refusal
from furuta_bench.display.foxglove_messages import frame_transforms, scene_update, signals_record
from furuta_bench.display.pendulum_geometry import (
    JOINT_NAMES,
    PendulumGeometry,
    display_bodies,
    link_transforms,
    urdf_xml,
)
from furuta_plant_sim.model import FurutaParams

SOURCE_URDF = WORKSPACE / 'src/furuta_bench/urdf/furuta_pendulum.urdf'
ANGLES = [(0.0, 0.0), (0.3, 0.0), (0.0, 0.4), (-1.2, 2.5), (2.0, math.pi), (0.7, -0.9)]


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def rpy_matrix(rpy: list[float]) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    ex, ey, ez = np.eye(3)
    return rotation(ez, rpy[2]) @ rotation(ey, rpy[1]) @ rotation(ex, rpy[0])


def quaternion_matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def urdf_pose(robot: urdf.Robot, link: str, positions: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """(rotation, translation) of ``link`` in the root, from the parsed URDF's joints alone."""
    chain = robot.get_chain(robot.get_root(), link, links=False)
    rot, trans = np.eye(3), np.zeros(3)
    for name in chain:
        joint = robot.joint_map[name]
        r_joint = rpy_matrix(joint.origin.rpy) @ rotation(np.array(joint.axis, float), positions[name])
        trans = trans + rot @ np.array(joint.origin.xyz)
        rot = rot @ r_joint
    return rot, trans


@pytest.fixture(scope='module')
def robot() -> urdf.Robot:
    """The checked-in URDF, parsed by urdf_parser_py (ros/urdf_parser_py)."""
    return urdf.Robot.from_xml_string(SOURCE_URDF.read_text())


def test_the_urdf_is_what_the_plant_parameters_write() -> None:
    """The checked-in file is tools/write_urdf.py's output for Table C.2 (no hand edits drift)."""
    geometry = PendulumGeometry.from_params(FurutaParams())
    assert geometry == PendulumGeometry()  # the display's defaults are the plant's
    assert SOURCE_URDF.read_text() == urdf_xml(geometry)


def test_the_urdf_has_the_table_c2_pendulum(robot: urdf.Robot) -> None:
    """Two continuous joints named as /joint_states names them, Table C.2's lengths and masses."""
    assert [j.name for j in robot.joints] == list(JOINT_NAMES)
    assert all(j.type == 'continuous' for j in robot.joints)
    arm, pendulum = (robot.joint_map[n] for n in JOINT_NAMES)
    assert (arm.parent, arm.child, pendulum.parent, pendulum.child) == (
        'base_link', 'arm_link', 'arm_link', 'pendulum_link')
    assert arm.axis == [0, 0, 1] and pendulum.axis == [1, 0, 0]
    np.testing.assert_allclose(pendulum.origin.xyz, [0.254, 0, 0])  # l_a
    links = robot.link_map
    (rod, tip) = links['pendulum_link'].visuals
    assert rod.geometry.length == pytest.approx(0.421) and tip.origin.xyz[2] == pytest.approx(0.421)  # l_p
    assert links['arm_link'].inertial.mass == pytest.approx(0.165)  # m_a
    assert links['pendulum_link'].inertial.mass == pytest.approx(0.02 + 0.015)  # m_2 + m_p
    # the common centre of gravity: (m_2 l_2 + m_p l_p) / (m_2 + m_p)
    assert links['pendulum_link'].inertial.origin.xyz[2] == pytest.approx(
        (0.02 * 0.2105 + 0.015 * 0.421) / 0.035)


@pytest.mark.parametrize('phi, theta', ANGLES)
def test_link_transforms_are_the_urdfs_kinematics(robot: urdf.Robot, phi: float, theta: float) -> None:
    """Composed, the view's two transforms place every link where the URDF's joints put it."""
    g = PendulumGeometry()
    rot, trans = np.eye(3), np.zeros(3)
    for t in link_transforms(g, phi, theta):
        trans = trans + rot @ np.array(t.translation_m)
        rot = rot @ quaternion_matrix(t.rotation_xyzw)
        positions = dict(zip(JOINT_NAMES, (phi, theta), strict=True))
        expected_rot, expected_trans = urdf_pose(robot, t.child, positions)
        np.testing.assert_allclose(rot, expected_rot, atol=1e-12)
        np.testing.assert_allclose(trans, expected_trans, atol=1e-12)
    tip = trans + rot @ np.array([0.0, 0.0, g.pendulum_length_m])
    # θ = 0 upright, θ = π hanging (eq. 2.28); the arm's end turns with φ
    height = g.column_height_m + g.pendulum_length_m * math.cos(theta)
    np.testing.assert_allclose(tip[2], height, atol=1e-12)
    radial = np.array([math.cos(phi), math.sin(phi)])
    np.testing.assert_allclose(tip[:2] @ radial, g.arm_length_m, atol=1e-12)


def test_the_drawn_bodies_are_the_urdfs_visuals(robot: urdf.Robot) -> None:
    """Foxglove's primitives and the URDF's visuals: same links, places, turns and sizes."""
    visuals = {v.name: (link.name, v) for link in robot.links for v in link.visuals}
    bodies = display_bodies(PendulumGeometry())
    assert sorted(visuals) == sorted(b.name for b in bodies)
    for body in bodies:
        link, visual = visuals[body.name]
        assert link == body.frame
        np.testing.assert_allclose(visual.origin.xyz, body.center_m, atol=1e-9)
        np.testing.assert_allclose(rpy_matrix(visual.origin.rpy), quaternion_matrix(body.rotation_xyzw),
                                   atol=1e-8)
        if body.shape == 'cylinder':
            size = (2 * visual.geometry.radius, 2 * visual.geometry.radius, visual.geometry.length)
        else:
            size = (2 * visual.geometry.radius,) * 3
        np.testing.assert_allclose(size, body.size_m, atol=1e-9)


@pytest.mark.parametrize('phi, theta', ANGLES[:3])
def test_frame_transforms_encode_the_link_transforms(phi: float, theta: float) -> None:
    """foxglove.FrameTransforms, decoded by its own schema, carries link_transforms and the stamp."""
    msg = frame_transforms(PendulumGeometry(), 12_345_678_901, phi, theta)
    schema = msg.get_schema()
    decoded = decode(msg.encode(), schema.name, message_types(schema.data))
    for sent, t in zip(decoded['transforms'], link_transforms(PendulumGeometry(), phi, theta), strict=True):
        assert (sent['parent_frame_id'], sent['child_frame_id']) == (t.parent, t.child)
        q = sent['rotation']
        np.testing.assert_allclose([q.get(k, 0.0) for k in 'xyzw'], t.rotation_xyzw, atol=0)
        v = sent['translation']
        np.testing.assert_allclose([v.get(k, 0.0) for k in 'xyz'], t.translation_m, atol=0)
        assert (sent['timestamp'].get('seconds', 0), sent['timestamp'].get('nanos', 0)) == (12, 345_678_901)


def test_the_scene_has_one_entity_per_body_locked_to_its_link() -> None:
    """SceneUpdate: the column, arm, rod and tip, frame_locked, in their links' frames."""
    msg = scene_update(PendulumGeometry(), 0)
    schema = msg.get_schema()
    entities = decode(msg.encode(), schema.name, message_types(schema.data))['entities']
    assert {(e['id'], e['frame_id']) for e in entities} == {
        (b.name, b.frame) for b in display_bodies(PendulumGeometry())}
    assert all(e['frame_locked'] for e in entities)


def test_signals_record_leaves_out_what_has_not_come() -> None:
    """The plot record: the state always, a torque or estimate once one has arrived."""
    bare = signals_record(2_000_000_000, (0.1, 0.2, 0.3, 0.4), None, None, None)
    assert bare == {'stamp_s': 2.0, 'phi_rad': 0.1, 'theta_rad': 0.3, 'phi_dot_rad_s': 0.2,
                    'theta_dot_rad_s': 0.4}
    full = signals_record(0, (0, 0, 0, 0), (0, 0.5), (0, 0.25), (0, 'lugre_freidovich', 0.0125, 0.0, 0.0))
    assert (full['arm_torque_nm'], full['applied_torque_nm'], full['friction_estimate_nm'],
            full['friction_model']) == (0.5, 0.25, 0.0125, 'lugre_freidovich')


@pytest.mark.parametrize('field, value', [('arm_length_m', 0.0), ('tip_mass_kg', -1.0),
                                          ('rod_radius_m', float('nan'))])
def test_a_bad_geometry_is_refused_by_name(field: str, value: float) -> None:
    """A non-positive or non-finite length, mass or inertia names the field and the value."""
    with pytest.raises(ValueError, match=f'{field} = {value!r}'):
        PendulumGeometry(**{field: value})


@pytest.mark.parametrize('port, rate, message', [(70000, 50.0, '--port = 70000'),
                                                 (8765, 0.5, '--rate-hz = 0.5'), (8765, 50.0, None)])
def test_view_arguments_are_checked(port: int, rate: float, message: str | None) -> None:
    """`furuta view` refuses a port or rate out of range, naming it."""
    reason = refusal(port, rate)
    assert reason == message or (message and message in reason)


def test_the_installed_urdf_is_the_source(tmp_path: pathlib.Path) -> None:
    """share/furuta_bench/urdf holds the same file (what robot_state_publisher is given)."""
    from ament_index_python.packages import get_package_share_directory
    installed = pathlib.Path(get_package_share_directory('furuta_bench')) / 'urdf/furuta_pendulum.urdf'
    assert installed.read_text() == SOURCE_URDF.read_text()
