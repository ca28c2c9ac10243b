"""Vectorised CDR (XCDR1, little endian) encoding and decoding of the contract's fixed-layout messages.

A 10 kHz run has hundreds of thousands of FurutaState, FrictionEstimate and WrenchStamped messages;
serialising them one by one through a generic serialiser dominates the time. Their layout is
fixed once the header's frame_id (and the estimate's model name) is known, so whole columns are
packed into a numpy structured array at once. The bytes are identical to rosbags'
``serialize_cdr`` (tested), so any ROS 2 tool reads them.

Layout rules used: a 4-byte encapsulation header (00 01 00 00), then fields aligned to their size
relative to the end of that header; a string is a uint32 length (including the trailing NUL),
its bytes and the NUL.
"""

from __future__ import annotations

import struct

import numpy as np

# one alignment rule and one string reader for both codecs: this one (columns of messages) and
# the loop nodes' per-message one
from furuta_friction.wire import CDR_LE as ENCAPSULATION
from furuta_friction.wire import align as _align
from furuta_friction.wire import payload_align, read_string


def _string_field(name: str, text: str, offset: int) -> tuple[list[tuple[str, str, int]], int]:
    """Fields (name, dtype, offset) for a CDR string at ``offset``; returns them and the end."""
    offset = _align(offset, 4)
    data = text.encode() + b'\0'
    fields = [(f'{name}_len', '<u4', offset), (f'{name}_chars', f'S{len(data)}', offset + 4)]
    return fields, offset + 4 + len(data)


def _header_fields(frame_id: str) -> tuple[list[tuple[str, str, int]], int]:
    fields = [('sec', '<i4', 0), ('nanosec', '<u4', 4)]
    string, end = _string_field('frame_id', frame_id, 8)
    return fields + string, end


def _dtype(fields: list[tuple[str, str, int]], end: int) -> np.dtype:
    return np.dtype({'names': ['encapsulation'] + [f[0] for f in fields],
                     'formats': ['S4'] + [f[1] for f in fields],
                     'offsets': [0] + [4 + f[2] for f in fields],
                     'itemsize': 4 + end})


def furuta_state_dtype(frame_id: str = '') -> np.dtype:
    """Record layout of furuta_interfaces/msg/FurutaState."""
    fields, end = _header_fields(frame_id)
    end = _align(end, 8)
    for name in ('phi', 'phi_dot', 'theta', 'theta_dot'):
        fields.append((name, '<f8', end))
        end += 8
    return _dtype(fields, end)


def friction_estimate_dtype(model: str, frame_id: str = '') -> np.dtype:
    """Record layout of furuta_interfaces/msg/FrictionEstimate for one model name."""
    fields, end = _header_fields(frame_id)
    string, end = _string_field('model', model, end)
    fields += string
    end = _align(end, 8)
    for name in ('torque', 'z', 'velocity_used'):
        fields.append((name, '<f8', end))
        end += 8
    return _dtype(fields, end)


def wrench_stamped_dtype(frame_id: str = '') -> np.dtype:
    """Record layout of geometry_msgs/msg/WrenchStamped."""
    fields, end = _header_fields(frame_id)
    end = _align(end, 8)
    for name in ('force_x', 'force_y', 'force_z', 'torque_x', 'torque_y', 'torque_z'):
        fields.append((name, '<f8', end))
        end += 8
    return _dtype(fields, end)


def _stamped(dtype: np.dtype, stamps_ns: np.ndarray, frame_id: str) -> np.ndarray:
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    rec = np.zeros(len(stamps_ns), dtype=dtype)
    rec['encapsulation'] = ENCAPSULATION
    rec['sec'] = stamps_ns // 1_000_000_000
    rec['nanosec'] = stamps_ns % 1_000_000_000
    rec['frame_id_len'] = len(frame_id.encode()) + 1
    rec['frame_id_chars'] = frame_id.encode()
    return rec


def encode_furuta_states(stamps_ns: np.ndarray, states: np.ndarray, frame_id: str = '') -> np.ndarray:
    """Records (bytes via ``rec[i].tobytes()``) of FurutaState for states (n, 4)."""
    rec = _stamped(furuta_state_dtype(frame_id), stamps_ns, frame_id)
    for i, name in enumerate(('phi', 'phi_dot', 'theta', 'theta_dot')):
        rec[name] = states[:, i]
    return rec


def encode_friction_estimates(stamps_ns: np.ndarray, model: str, torque: np.ndarray, z: np.ndarray,
                              velocity: np.ndarray, frame_id: str = '') -> np.ndarray:
    """Records of FrictionEstimate."""
    rec = _stamped(friction_estimate_dtype(model, frame_id), stamps_ns, frame_id)
    rec['model_len'] = len(model.encode()) + 1
    rec['model_chars'] = model.encode()
    rec['torque'], rec['z'], rec['velocity_used'] = torque, z, velocity
    return rec


def encode_wrench_torques(stamps_ns: np.ndarray, torque_z: np.ndarray, frame_id: str = '') -> np.ndarray:
    """Records of WrenchStamped carrying a torque about the motor axis (wrench.torque.z) [Nm]."""
    rec = _stamped(wrench_stamped_dtype(frame_id), stamps_ns, frame_id)
    rec['torque_z'] = torque_z
    return rec


def decode_records(blob: bytes | np.ndarray, dtype: np.ndarray | np.dtype) -> np.ndarray:
    """Decode concatenated records of one layout (all messages of a topic with fixed strings)."""
    return np.frombuffer(blob, dtype=dtype)


def decode_cycle_marker(payload: bytes) -> dict:
    """Fields of one furuta_interfaces/msg/CycleMarker (few per run: a plain parse).

    Returns ``stamp_ns``, ``event``, ``cycle``, ``scheme``, ``repeat`` and ``duration_s``; raises
    ValueError for a payload that is not one.
    """
    payload = bytes(payload)
    try:
        sec, nanosec = struct.unpack_from('<iI', payload, 4)
        _, pos = read_string('CycleMarker', payload, 12)  # frame_id
        event = payload[pos]
        cycle, pos = read_string('CycleMarker', payload, pos + 1)
        scheme, pos = read_string('CycleMarker', payload, pos)
        pos = payload_align(pos, 4)
        (repeat,) = struct.unpack_from('<I', payload, pos)
        (duration,) = struct.unpack_from('<d', payload, payload_align(pos + 4, 8))
    except (ValueError, IndexError, struct.error) as exc:
        raise ValueError(f'not a CycleMarker payload ({len(payload)} bytes): {exc}') from exc
    return {'stamp_ns': sec * 1_000_000_000 + nanosec, 'event': int(event),
            'cycle': cycle, 'scheme': scheme, 'repeat': repeat, 'duration_s': duration}
