"""The contract's messages in their CDR wire form, packed and unpacked with :mod:`struct`.

The loop nodes take and publish raw CDR bytes instead of rclpy message objects: a message object
costs its conversion to and from C on every delivery, which at 1 kHz over eight deliveries a
period was about a third of what the node graph spent on messages (benchmarks/bench_graph.py).
The layouts are those rosidl generates (XCDR1, little endian as Fast DDS writes on x86):

=================  ==================================================================
FurutaState        Header, float64 phi, phi_dot, theta, theta_dot
WrenchStamped      Header, Wrench (Vector3 force, Vector3 torque: six float64)
FrictionEstimate   Header, string model, float64 torque, z, velocity_used
=================  ==================================================================

with Header = int32 sec, uint32 nanosec, string frame_id, a string being uint32 length
(counting its NUL), the bytes and NUL, and every float64 aligned to 8 from the end of the
4-byte encapsulation header. Decoders raise :class:`WireError` naming the message and what is
wrong; tests compare every layout with rclpy's own serialisation.
"""

from __future__ import annotations

import struct

#: XCDR1 little endian encapsulation, as rclpy/Fast DDS write it
CDR_LE = b'\x00\x01\x00\x00'
_HEAD = struct.Struct('<iII')  # sec, nanosec, frame_id length
_U32 = struct.Struct('<I')


class WireError(ValueError):
    """A payload that is not the message it was taken for."""


def align(offset: int, size: int) -> int:
    """``offset`` rounded up to a multiple of ``size``: CDR alignment, counted from the body.

    The body starts after the 4-byte encapsulation header; :func:`payload_align` does the same
    for offsets counted from the start of the payload.
    """
    return (offset + size - 1) // size * size


def payload_align(offset: int, size: int) -> int:
    """A payload offset (counted from the encapsulation header) aligned as :func:`align` says."""
    return 4 + align(offset - 4, size)


def _encode(ns: int, strings: tuple[str, ...], doubles: tuple[float, ...]) -> bytes:
    """Header stamp, then each string (the first is frame_id), then the float64 fields."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    body = bytearray(CDR_LE + struct.pack('<iI', sec, nanosec))
    for text in strings:
        body += bytes(payload_align(len(body), 4) - len(body))
        raw = text.encode()
        body += _U32.pack(len(raw) + 1) + raw + b'\x00'
    body += bytes(payload_align(len(body), 8) - len(body))
    return bytes(body) + struct.pack(f'<{len(doubles)}d', *doubles)


def read_string(name: str, payload: bytes, offset: int) -> tuple[str, int]:
    """The CDR string at payload ``offset`` (its length aligned to 4) and the offset after it.

    ``name`` (the message type) starts the :class:`WireError` raised for a string that does not
    fit the payload.
    """
    offset = payload_align(offset, 4)
    if offset + 4 > len(payload):
        raise WireError(f'{name}: payload of {len(payload)} bytes ends inside a string length')
    (n,) = _U32.unpack_from(payload, offset)
    end = offset + 4 + n
    if n == 0 or end > len(payload):
        raise WireError(f'{name}: string length {n} at byte {offset} does not fit the payload '
                        f'of {len(payload)} bytes')
    return payload[offset + 4:end - 1].decode(errors='replace'), end


def _decode(name: str, payload: bytes, n_doubles: int, with_model: bool
            ) -> tuple[int, str, str, tuple[float, ...]]:
    if len(payload) < 16 or payload[:2] != CDR_LE[:2]:
        raise WireError(f'{name}: not a little-endian CDR payload (first bytes '
                        f'{bytes(payload[:4])!r}, {len(payload)} bytes)')
    sec, nanosec, _ = _HEAD.unpack_from(payload, 4)
    frame_id, offset = read_string(name, payload, 12)
    model = ''
    if with_model:
        model, offset = read_string(name, payload, offset)
    offset = payload_align(offset, 8)
    if offset + 8 * n_doubles > len(payload):
        raise WireError(f'{name}: payload of {len(payload)} bytes is too short for its '
                        f'{n_doubles} float64 fields')
    values = struct.unpack_from(f'<{n_doubles}d', payload, offset)
    return sec * 1_000_000_000 + nanosec, frame_id, model, values


def encode_state(ns: int, x: tuple[float, float, float, float], frame_id: str = '') -> bytes:
    """FurutaState stamped ``ns`` [ns] with (φ, φ̇, θ, θ̇) [rad, rad/s]."""
    return _encode(ns, (frame_id,), (float(x[0]), float(x[1]), float(x[2]), float(x[3])))


def decode_state(payload: bytes) -> tuple[int, tuple[float, float, float, float]]:
    """(stamp [ns], (φ, φ̇, θ, θ̇)) of a FurutaState payload."""
    ns, _, _, values = _decode('FurutaState', payload, 4, False)
    return ns, values  # type: ignore[return-value]


def encode_torque(ns: int, torque_nm: float, frame_id: str = '') -> bytes:
    """WrenchStamped stamped ``ns`` carrying ``torque_nm`` about the motor axis (torque.z)."""
    return _encode(ns, (frame_id,), (0.0, 0.0, 0.0, 0.0, 0.0, float(torque_nm)))


def decode_torque(payload: bytes) -> tuple[int, float]:
    """(stamp [ns], wrench.torque.z [Nm]) of a WrenchStamped payload."""
    ns, _, _, values = _decode('WrenchStamped', payload, 6, False)
    return ns, values[5]


def encode_friction(ns: int, model: str, torque_nm: float, z_nm: float, velocity_used: float,
                    frame_id: str = '') -> bytes:
    """FrictionEstimate stamped ``ns`` (the state it was computed from)."""
    return _encode(ns, (frame_id, model), (float(torque_nm), float(z_nm), float(velocity_used)))


def decode_friction(payload: bytes) -> tuple[int, str, float, float, float]:
    """(stamp [ns], model, torque [Nm], z [Nm], velocity_used [rad/s]) of a FrictionEstimate."""
    ns, _, model, (torque, z, velocity) = _decode('FrictionEstimate', payload, 3, True)
    return ns, model, torque, z, velocity
