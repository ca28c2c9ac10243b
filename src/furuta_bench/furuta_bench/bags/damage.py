"""Damage for the bag fuzz: bytes changed, a file cut short, a range zeroed; and a bag to damage.

Used by the suite's fuzz (``test_bag_damage.py``) and by ``benchmarks/fuzz_bags.py N``: a damaged
bag must never raise, and every window the scorer still scores must equal its undamaged value.
"""

from __future__ import annotations

import pathlib

import numpy as np

from furuta_bench.bags import bagio
from furuta_ros_support import cdr

#: the kinds of damage :func:`damage` applies
KINDS = ('changed', 'truncated', 'zeroed')
#: the windows of :func:`write_three_window_bag`: (cycle, start [s], end [s])
WINDOWS = (('zero', 0.2, 1.2), ('step', 1.4, 2.4), ('chirp', 2.6, 3.6))


def damage(blob: bytes, kind: str, rng: np.random.Generator) -> bytes:
    """``blob`` with one damage of ``kind``, at a place and of a size drawn from ``rng``.

    changed: 1-20 bytes anywhere set to random values; truncated: the file cut at a random byte;
    zeroed: a run of 1-4096 bytes set to 0. The first 8 bytes (the magic) are left alone, since a
    bad magic is refused before any record is read (tested on its own).
    """
    if kind not in KINDS:
        raise ValueError(f'kind = {kind!r}: must be one of {", ".join(KINDS)}')
    data = bytearray(blob)
    n = len(data)
    if kind == 'changed':
        at = rng.integers(8, n, size=int(rng.integers(1, 21)))
        data_np = np.frombuffer(data, np.uint8).copy()
        data_np[at] = rng.integers(0, 256, size=len(at), dtype=np.uint8)
        return data_np.tobytes()
    if kind == 'truncated':
        return bytes(data[:int(rng.integers(8, n))])
    length = int(rng.integers(1, 4097))
    at = int(rng.integers(8, max(9, n - 1)))
    data[at:at + length] = bytes(len(data[at:at + length]))
    return bytes(data)


def write_three_window_bag(path: str | pathlib.Path, *, rate_hz: float = 1000.0,
                           seed: int = 0) -> pathlib.Path:
    """A 3.8 s bag at ``rate_hz``: states, reference, torque and the markers of :data:`WINDOWS`."""
    rng = np.random.default_rng(seed)
    n = int(round(3.8 * rate_hz))
    stamps = np.round(np.arange(n) / rate_hz * 1e9).astype(np.int64)
    t = stamps * 1e-9
    reference = np.zeros((n, 4))
    reference[:, 0] = np.where((t >= 1.4) & (t < 2.4), 0.5, 0.0) + np.where(
        t >= 2.6, 0.3 * np.sin(2 * np.pi * (0.5 + t) * t), 0.0)
    states = reference + rng.normal(scale=0.01, size=(n, 4))
    streams = {'/furuta/measured_state': cdr.encode_furuta_states(stamps, states),
               '/furuta/reference': cdr.encode_furuta_states(stamps, reference),
               '/furuta/arm_torque': cdr.encode_wrench_torques(stamps, rng.normal(scale=0.05, size=n))}
    events = []
    for cycle, start_s, end_s in WINDOWS:
        for event, at_s in ((0, start_s), (1, end_s)):
            ns = int(round(at_s * 1e9))
            events.append((ns, '/furuta/cycle', bagio.cycle_marker(event, ns, cycle, 'none', 0,
                                                                   end_s - start_s)))
    path = pathlib.Path(path)
    bagio.write_streams(path, stamps, streams, events=events)
    return path
