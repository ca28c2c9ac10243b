"""The contract's messages in their CDR wire form: one layout per message, two access paths.

Each fixed-layout message of the topic contract is described once, in :data:`LAYOUTS`: its
strings (the first is the header's frame_id) and its float64 fields. From that one description

* the **per-message** path packs and unpacks a single payload with :mod:`struct`
  (:func:`encode_state`, :func:`decode_torque`, ...). The loop nodes take and publish raw CDR
  bytes: a message object costs its conversion to and from C on every delivery, about a third
  of what the node graph spent on messages at 1 kHz (benchmarks/bench_graph.py);
* the **column** path builds a numpy structured dtype for one set of string values and packs or
  reads whole topics at once (:func:`furuta_state_dtype`, :func:`encode_furuta_states`, ...):
  a 10 kHz run has hundreds of thousands of messages, which a generic serialiser takes one by one.

The layouts are those rosidl generates (XCDR1, little endian as Fast DDS writes on x86):

=================  ==================================================================
FurutaState        Header, float64 phi, phi_dot, theta, theta_dot
WrenchStamped      Header, Wrench (Vector3 force, Vector3 torque: six float64)
FrictionEstimate   Header, string model, float64 torque, z, velocity_used
=================  ==================================================================

with Header = int32 sec, uint32 nanosec, string frame_id, a string being uint32 length
(counting its NUL), the bytes and NUL, and every field aligned to its size from the end of the
4-byte encapsulation header. Decoders raise :class:`WireError` naming the message and what is
wrong; tests compare both paths with rclpy's and rosbags' own serialisation.
"""

from __future__ import annotations

import dataclasses
import functools
import struct
from collections.abc import Sequence

import numpy as np

#: XCDR1 little endian encapsulation, as rclpy/Fast DDS write it
CDR_LE = b'\x00\x01\x00\x00'
_HEAD = struct.Struct('<iII')  # sec, nanosec, frame_id length
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')  # sec, nanosec


class WireError(ValueError):
    """A payload that is not the message it was taken for."""


@dataclasses.dataclass(frozen=True)
class MessageLayout:
    """A stamped message of fixed layout: header, then strings, then float64 fields."""

    name: str
    strings: tuple[str, ...]   # the first is the header's frame_id
    doubles: tuple[str, ...]


STATE = MessageLayout('FurutaState', ('frame_id',), ('phi', 'phi_dot', 'theta', 'theta_dot'))
WRENCH = MessageLayout('WrenchStamped', ('frame_id',),
                       ('force_x', 'force_y', 'force_z', 'torque_x', 'torque_y', 'torque_z'))
FRICTION = MessageLayout('FrictionEstimate', ('frame_id', 'model'), ('torque', 'z', 'velocity_used'))
LAYOUTS = {layout.name: layout for layout in (STATE, WRENCH, FRICTION)}
_DOUBLES = {n: struct.Struct(f'<{n}d') for n in {len(layout.doubles) for layout in LAYOUTS.values()}}


def align(offset: int, size: int) -> int:
    """``offset`` rounded up to a multiple of ``size``: CDR alignment, counted from the body.

    The body starts after the 4-byte encapsulation header; :func:`payload_align` does the same
    for offsets counted from the start of the payload.
    """
    return (offset + size - 1) // size * size


def payload_align(offset: int, size: int) -> int:
    """A payload offset (counted from the encapsulation header) aligned as :func:`align` says."""
    return 4 + align(offset - 4, size)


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


# --- the per-message path -------------------------------------------------------------------------

def _encode_generic(layout: MessageLayout, ns: int, strings: tuple[str, ...],
                    doubles: tuple[float, ...]) -> bytes:
    """One payload of ``layout``, built field by field (what :func:`_packer` compiles)."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    body = bytearray(CDR_LE + _STAMP.pack(sec, nanosec))
    for text in strings:
        body += bytes(payload_align(len(body), 4) - len(body))
        raw = text.encode()
        body += _U32.pack(len(raw) + 1) + raw + b'\x00'
    body += bytes(payload_align(len(body), 8) - len(body))
    return bytes(body) + _DOUBLES[len(doubles)].pack(*doubles)


@functools.lru_cache(maxsize=256)
def _packer(layout: MessageLayout, strings: tuple[str, ...]) -> tuple[struct.Struct, bytes]:
    """A struct packing a whole payload of ``layout`` with these strings, and their bytes.

    Its fields are the encapsulation, the stamp, the strings' bytes with their padding (the
    second element: bytes 12 to the float64s) and the float64s: one ``pack`` a message. A
    publisher's strings are constant, so this is built once per publisher and layout.
    """
    template = _encode_generic(layout, 0, strings, (0.0,) * len(layout.doubles))
    between = template[12:len(template) - 8 * len(layout.doubles)]
    return struct.Struct(f'<4siI{len(between)}s{len(layout.doubles)}d'), between


def encode(layout: MessageLayout, ns: int, strings: tuple[str, ...], doubles: Sequence[float]
           ) -> bytes:
    """One payload of ``layout`` stamped ``ns`` [ns]."""
    if len(strings) != len(layout.strings) or len(doubles) != len(layout.doubles):
        raise WireError(f'{layout.name}: {len(strings)} strings and {len(doubles)} numbers given '
                        f'for {len(layout.strings)} and {len(layout.doubles)}')
    packer, between = _packer(layout, strings)
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return packer.pack(CDR_LE, sec, nanosec, between, *doubles)


#: per layout, the last payload read field by field: (its length, its first two bytes, its bytes
#: from 12 to the float64s), its strings, the float64s' struct and offset (see :func:`decode`)
_LAST_READ: dict[str, tuple[tuple[int, bytes, bytes], tuple[str, ...], struct.Struct, int]] = {}


def _decode_generic(layout: MessageLayout, payload: bytes
                    ) -> tuple[int, tuple[str, ...], tuple[float, ...], int]:
    """:func:`decode` field by field, checking each; also the float64s' offset."""
    name, n_doubles = layout.name, len(layout.doubles)
    if len(payload) < 16 or payload[:2] != CDR_LE[:2]:
        raise WireError(f'{name}: not a little-endian CDR payload (first bytes '
                        f'{bytes(payload[:4])!r}, {len(payload)} bytes)')
    sec, nanosec, _ = _HEAD.unpack_from(payload, 4)
    offset, strings = 12, []  # payload offset after the encapsulation and the stamp
    for _ in layout.strings:
        text, offset = read_string(name, payload, offset)
        strings.append(text)
    offset = payload_align(offset, 8)
    if offset + 8 * n_doubles > len(payload):
        raise WireError(f'{name}: payload of {len(payload)} bytes is too short for its '
                        f'{n_doubles} float64 fields')
    values = _DOUBLES[n_doubles].unpack_from(payload, offset)
    return sec * 1_000_000_000 + nanosec, tuple(strings), values, offset


def decode(layout: MessageLayout, payload: bytes) -> tuple[int, tuple[str, ...], tuple[float, ...]]:
    """(stamp [ns], strings, float64 fields) of one payload of ``layout``.

    A payload whose length, encapsulation and bytes up to the float64s (the strings and their
    padding) equal those of the last one read field by field parses as that one did, and is
    read with one unpack: a topic's messages differ only in their stamps and numbers.
    """
    last = _LAST_READ.get(layout.name)
    if last is not None:
        (length, head, between), strings, doubles, offset = last
        if len(payload) == length and payload[12:offset] == between and payload[:2] == head:
            sec, nanosec = _STAMP.unpack_from(payload, 4)
            return sec * 1_000_000_000 + nanosec, strings, doubles.unpack_from(payload, offset)
    ns, strings, values, offset = _decode_generic(layout, payload)
    _LAST_READ[layout.name] = ((len(payload), bytes(payload[:2]), bytes(payload[12:offset])), strings,
                               _DOUBLES[len(layout.doubles)], offset)
    return ns, strings, values


def encode_state(ns: int, x: tuple[float, float, float, float], frame_id: str = '') -> bytes:
    """FurutaState stamped ``ns`` [ns] with (φ, φ̇, θ, θ̇) [rad, rad/s]."""
    # an array's items would be numpy scalars, each converted on its own
    return encode(STATE, ns, (frame_id,), x[:4].tolist() if isinstance(x, np.ndarray) else x[:4])


def decode_state(payload: bytes) -> tuple[int, tuple[float, float, float, float]]:
    """(stamp [ns], (φ, φ̇, θ, θ̇)) of a FurutaState payload."""
    ns, _, values = decode(STATE, payload)
    return ns, values  # type: ignore[return-value]


def encode_torque(ns: int, torque_nm: float, frame_id: str = '') -> bytes:
    """WrenchStamped stamped ``ns`` carrying ``torque_nm`` about the motor axis (torque.z)."""
    return encode(WRENCH, ns, (frame_id,), (0.0, 0.0, 0.0, 0.0, 0.0, torque_nm))


def decode_torque(payload: bytes) -> tuple[int, float]:
    """(stamp [ns], wrench.torque.z [Nm]) of a WrenchStamped payload."""
    ns, _, values = decode(WRENCH, payload)
    return ns, values[5]


def encode_friction(ns: int, model: str, torque_nm: float, z_nm: float, velocity_used: float,
                    frame_id: str = '') -> bytes:
    """FrictionEstimate stamped ``ns`` (the state it was computed from)."""
    return encode(FRICTION, ns, (frame_id, model), (torque_nm, z_nm, velocity_used))


def decode_friction(payload: bytes) -> tuple[int, str, float, float, float]:
    """(stamp [ns], model, torque [Nm], z [Nm], velocity_used [rad/s]) of a FrictionEstimate."""
    ns, (_, model), (torque, z, velocity) = decode(FRICTION, payload)
    return ns, model, torque, z, velocity


def encode_clock(ns: int) -> bytes:
    """rosgraph_msgs/Clock at ``ns`` [ns]: its one field, a builtin_interfaces/Time (sec, nanosec).

    The /clock of lockstep, published raw by plant_sim once a step: a message object would cost
    its construction and its conversion to C each time.
    """
    return CDR_LE + _STAMP.pack(*divmod(int(ns), 1_000_000_000))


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


# --- the column path --------------------------------------------------------------------------------

def record_dtype(layout: MessageLayout, strings: tuple[str, ...]) -> np.dtype:
    """Numpy record of ``layout`` for fixed string values (``{name}_len``/``{name}_chars``)."""
    names, formats, offsets = ['encapsulation', 'sec', 'nanosec'], ['S4', '<i4', '<u4'], [0, 4, 8]
    end = 8  # counted from the body, after the encapsulation header
    for name, text in zip(layout.strings, strings, strict=True):
        end = align(end, 4)
        data = text.encode() + b'\0'
        names += [f'{name}_len', f'{name}_chars']
        formats += ['<u4', f'S{len(data)}']
        offsets += [4 + end, 4 + end + 4]
        end += 4 + len(data)
    end = align(end, 8)
    for name in layout.doubles:
        names.append(name)
        formats.append('<f8')
        offsets.append(4 + end)
        end += 8
    return np.dtype({'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': 4 + end})


def furuta_state_dtype(frame_id: str = '') -> np.dtype:
    """Record layout of furuta_interfaces/msg/FurutaState."""
    return record_dtype(STATE, (frame_id,))


def friction_estimate_dtype(model: str, frame_id: str = '') -> np.dtype:
    """Record layout of furuta_interfaces/msg/FrictionEstimate for one model name."""
    return record_dtype(FRICTION, (frame_id, model))


def wrench_stamped_dtype(frame_id: str = '') -> np.dtype:
    """Record layout of geometry_msgs/msg/WrenchStamped."""
    return record_dtype(WRENCH, (frame_id,))


def encode_records(layout: MessageLayout, stamps_ns: np.ndarray, strings: tuple[str, ...],
                   columns: dict[str, np.ndarray]) -> np.ndarray:
    """Records of ``layout`` (bytes via ``rec[i].tobytes()``); float64 fields not given are 0."""
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    rec = np.zeros(len(stamps_ns), dtype=record_dtype(layout, strings))
    rec['encapsulation'] = CDR_LE
    rec['sec'] = stamps_ns // 1_000_000_000
    rec['nanosec'] = stamps_ns % 1_000_000_000
    for name, text in zip(layout.strings, strings, strict=True):
        rec[f'{name}_len'] = len(text.encode()) + 1
        rec[f'{name}_chars'] = text.encode()
    for name, values in columns.items():
        rec[name] = values
    return rec


def encode_furuta_states(stamps_ns: np.ndarray, states: np.ndarray, frame_id: str = '') -> np.ndarray:
    """Records of FurutaState for states (n, 4)."""
    return encode_records(STATE, stamps_ns, (frame_id,),
                          {name: states[:, i] for i, name in enumerate(STATE.doubles)})


def encode_friction_estimates(stamps_ns: np.ndarray, model: str, torque: np.ndarray, z: np.ndarray,
                              velocity: np.ndarray, frame_id: str = '') -> np.ndarray:
    """Records of FrictionEstimate."""
    return encode_records(FRICTION, stamps_ns, (frame_id, model),
                          {'torque': torque, 'z': z, 'velocity_used': velocity})


def encode_wrench_torques(stamps_ns: np.ndarray, torque_z: np.ndarray, frame_id: str = '') -> np.ndarray:
    """Records of WrenchStamped carrying a torque about the motor axis (wrench.torque.z) [Nm]."""
    return encode_records(WRENCH, stamps_ns, (frame_id,), {'torque_z': torque_z})


def decode_records(blob: bytes | np.ndarray, dtype: np.ndarray | np.dtype) -> np.ndarray:
    """Decode concatenated records of one layout (all messages of a topic with fixed strings)."""
    return np.frombuffer(blob, dtype=dtype)
