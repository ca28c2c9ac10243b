"""The struct codec against rclpy's own serialisation of the contract's messages.

rclpy leaves its alignment padding uninitialised, so bytes are compared through rclpy's own
deserialiser (our bytes read back by rclpy equal the message) and by length, not byte for byte.
"""

from __future__ import annotations

import pytest

rclpy_serialization = pytest.importorskip('rclpy.serialization')

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from furuta_interfaces.msg import FrictionEstimate, FurutaState  # noqa: E402
from furuta_ros_support import cdr  # noqa: E402
from furuta_ros_support.ros_plumbing import set_stamp, state_message, torque_message  # noqa: E402

serialize, deserialize = rclpy_serialization.serialize_message, rclpy_serialization.deserialize_message
# frame_id and model lengths 0-9 cover every alignment of what follows them
TEXTS = ['', 'a', 'ab', 'abc', 'base', 'frame', 'link_0', 'encoder', 'arm_link', 'pendulum']
STAMPS = [0, 1, 999_999_999, 1_000_000_000, 1_797_274_488_805_205_408]


@pytest.mark.parametrize('frame_id', TEXTS)
@pytest.mark.parametrize('ns', STAMPS)
def test_state_bytes_equal_rclpy_and_decode_back(frame_id: str, ns: int) -> None:
    """Rclpy reads encode_state's bytes as the message; decode_state reads rclpy's bytes."""
    x = (0.1, -2.5e-3, 3.14159, -7.0)
    msg = state_message(ns, x)
    msg.header.frame_id = frame_id
    ours = cdr.encode_state(ns, x, frame_id)
    assert deserialize(ours, FurutaState) == msg and len(ours) == len(serialize(msg))
    assert cdr.decode_state(serialize(msg)) == (ns, x)


@pytest.mark.parametrize('frame_id', TEXTS)
def test_torque_bytes_equal_rclpy_and_decode_back(frame_id: str) -> None:
    """Only torque.z is carried; force and the other torque axes are zero."""
    msg = torque_message(123_456_789, -0.0421)
    msg.header.frame_id = frame_id
    ours = cdr.encode_torque(123_456_789, -0.0421, frame_id)
    assert deserialize(ours, WrenchStamped) == msg and len(ours) == len(serialize(msg))
    assert cdr.decode_torque(serialize(msg)) == (123_456_789, -0.0421)
    msg.wrench.force.x = 5.0  # a foreign publisher's other components are ignored, not misread
    msg.wrench.torque.y = -3.0
    assert cdr.decode_torque(serialize(msg)) == (123_456_789, -0.0421)


@pytest.mark.parametrize('frame_id', TEXTS)
@pytest.mark.parametrize('model', TEXTS + ['lugre_freidovich', 'friction_observer_2'])
def test_friction_estimate_bytes_equal_rclpy_and_decode_back(frame_id: str, model: str) -> None:
    """Two strings before the doubles: every combination of their alignments."""
    msg = FrictionEstimate(model=model, torque=0.0123, z=-0.004, velocity_used=1.5)
    set_stamp(msg.header, 42_000_001)
    msg.header.frame_id = frame_id
    ours = cdr.encode_friction(42_000_001, model, 0.0123, -0.004, 1.5, frame_id)
    assert deserialize(ours, FrictionEstimate) == msg and len(ours) == len(serialize(msg))
    assert cdr.decode_friction(serialize(msg)) == (42_000_001, model, 0.0123, -0.004, 1.5)


@pytest.mark.parametrize('ns', STAMPS[:-1] + [2_147_483_647_999_999_999])
def test_clock_bytes_are_rclpy_s(ns: int) -> None:
    """/clock's payload is what rclpy serialises for the same time (no padding to differ)."""
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
    assert cdr.encode_clock(ns) == serialize(msg)
    assert deserialize(cdr.encode_clock(ns), Clock) == msg


@pytest.mark.parametrize('payload, words', [
    (b'', 'not a little-endian CDR payload'),
    (b'\x00\x00\x00\x00' + bytes(60), 'not a little-endian CDR payload'),  # big endian
    (serialize(FurutaState())[:20], 'too short'),
    (cdr.CDR_LE + bytes(8) + b'\xff\x00\x00\x00' + bytes(40), 'string length 255'),
])
def test_a_bad_payload_is_refused_naming_the_message(payload: bytes, words: str) -> None:
    """Garbage raises WireError (a ValueError) that says which message and what is wrong."""
    with pytest.raises(cdr.WireError, match=f'FurutaState: .*{words}'):
        cdr.decode_state(payload)


def test_payloads_read_one_after_another_each_parse_as_their_own() -> None:
    """A payload like the last one read (same length, other strings or numbers) is not read as it."""
    sent = [(1, 'ab', 'lugre', 0.5), (2, 'cd', 'lugre', -0.5), (3, 'cd', 'dahl_', 0.25),
            (4, '', 'lugre_freidovich', 1.0), (5, 'cd', 'dahl_', -1.0)]
    for ns, frame_id, model, torque in sent:
        payload = cdr.encode_friction(ns, model, torque, 0.0, 2.0, frame_id)
        assert cdr.decode_friction(payload) == (ns, model, torque, 0.0, 2.0)
        assert deserialize(payload, FrictionEstimate).header.frame_id == frame_id


@pytest.mark.parametrize('damage', ['string length', 'encapsulation', 'cut'])
def test_a_bad_payload_after_a_good_one_is_still_refused(damage: str) -> None:
    """The quick read of a payload like the last one does not let a damaged one through."""
    good = cdr.encode_state(7, (0.1, 0.2, 0.3, 0.4))
    assert cdr.decode_state(good) == (7, (0.1, 0.2, 0.3, 0.4))
    bad = {'string length': good[:12] + b'\xff' + good[13:],
           'encapsulation': b'\x00\x00' + good[2:], 'cut': good[:-8]}[damage]
    with pytest.raises(cdr.WireError, match='FurutaState: '):
        cdr.decode_state(bad)
