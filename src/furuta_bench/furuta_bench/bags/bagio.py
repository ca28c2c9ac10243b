"""Bags in rosbag2 layout (rosbags): the topic contract, type registration, writing tapes.

The same topics and types are written by the node graph's recorder and by ``furuta sim``, so one
scorer reads both. furuta_interfaces types are registered from the installed ``.msg`` files (ament
index), so the RIHS01 hashes match what rclpy publishes.
"""

from __future__ import annotations

import functools
import pathlib
from typing import TYPE_CHECKING

import numpy as np
import yaml
from ament_index_python.packages import get_package_share_directory
from rosbags.rosbag2 import StoragePlugin
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from furuta_bench.bags.mcap_storage import CrcBagWriter
from furuta_ros_support import cdr

if TYPE_CHECKING:  # the runner pulls in python-control and scipy.signal: not for a recorder
    from furuta_bench.sim.lockstep import Tape

#: The topic contract (README): topic -> message type.
CONTRACT: dict[str, str] = {
    '/furuta/measured_state': 'furuta_interfaces/msg/FurutaState',
    '/furuta/estimated_state': 'furuta_interfaces/msg/FurutaState',
    '/furuta/reference': 'furuta_interfaces/msg/FurutaState',
    '/furuta/friction_estimate': 'furuta_interfaces/msg/FrictionEstimate',
    '/furuta/arm_torque': 'geometry_msgs/msg/WrenchStamped',
    '/furuta/applied_torque': 'geometry_msgs/msg/WrenchStamped',
    '/furuta/cycle': 'furuta_interfaces/msg/CycleMarker',
    '/furuta/status': 'diagnostic_msgs/msg/DiagnosticArray',
}
#: Written by the simulators only: the plant's true state, which no sensor gives a real device.
SIM_TRUE_STATE = '/furuta/sim/true_state'
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


@functools.cache
def typestore() -> Typestore:
    """Jazzy typestore with furuta_interfaces registered from the installed .msg files."""
    store = get_typestore(Stores.ROS2_JAZZY)
    msg_dir = pathlib.Path(get_package_share_directory('furuta_interfaces')) / 'msg'
    types = {}
    for path in sorted(msg_dir.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'furuta_interfaces/msg/{path.stem}'))
    store.register(types)
    return store


def cycle_marker(event: int, stamp_ns: int, cycle: str, scheme: str, repeat: int,
                 duration_s: float) -> bytes:
    """Serialised CycleMarker (few per run: through the generic serialiser)."""
    store = typestore()
    marker = store.types['furuta_interfaces/msg/CycleMarker']
    header = store.types['std_msgs/msg/Header']
    time = store.types['builtin_interfaces/msg/Time']
    msg = marker(header=header(stamp=time(sec=stamp_ns // 10 ** 9, nanosec=stamp_ns % 10 ** 9),
                               frame_id=''),
                 event=event, cycle=cycle, scheme=scheme, repeat=repeat, duration_s=duration_s)
    return bytes(store.serialize_cdr(msg, 'furuta_interfaces/msg/CycleMarker'))


def write_streams(path: pathlib.Path, stamps: np.ndarray, streams: dict[str, np.ndarray], *,
                  storage: str = 'mcap', events: list[tuple[int, str, bytes]] = (),
                  custom_data: dict[str, str] | None = None) -> None:
    """Write columns of fixed-layout records (cdr.encode_*) as a bag, one message per stamp each.

    ``events`` are (stamp [ns], topic, payload) of sparse messages (cycle markers), each written
    before the first sample at or after its stamp, or after the last one. Types come from the
    contract (FurutaState for topics outside it, such as the simulators' true state).
    """
    store = typestore()
    with CrcBagWriter(path, version=9, storage_plugin=STORAGES[storage]) as writer:
        for key, value in (custom_data or {}).items():
            writer.set_custom_data(key, value)
        topics = list(dict.fromkeys([*streams, *(topic for _, topic, _ in events)]))
        connections = {topic: writer.add_connection(
            topic, CONTRACT.get(topic, 'furuta_interfaces/msg/FurutaState'), typestore=store)
            for topic in topics}
        columns = [(connections[topic], rec.view(np.uint8).reshape(len(rec), rec.dtype.itemsize))
                   for topic, rec in streams.items()]
        stamps = np.asarray(stamps, np.int64)
        done = 0
        for ev_ns, topic, payload in sorted(events, key=lambda e: e[0]):
            # an event goes before the first sample at or after its stamp
            upto = max(done, int(np.searchsorted(stamps, ev_ns, side='left')))
            writer.write_rows(stamps[done:upto], [(c, p[done:upto]) for c, p in columns])
            writer.write(connections[topic], ev_ns, payload)
            done = upto
        writer.write_rows(stamps[done:], [(c, p[done:]) for c, p in columns])


def write_tape(tape: Tape, path: str | pathlib.Path, *, decimate: int = 1, storage: str = 'mcap',
               repeat: int = 0) -> pathlib.Path:
    """Write a lockstep tape as a rosbag2 bag with the contract's topics.

    Every ``decimate``-th sample is written (1: the full control rate). Stamps are the simulated
    time in ns from 0. The cycle window is marked on /furuta/cycle; the scenario goes into the
    bag's custom metadata (``furuta.scenario``, YAML).
    """
    from furuta_bench.sim.scenario import scenario_to_mapping

    if not isinstance(decimate, int) or decimate < 1:
        raise ValueError(f'decimate = {decimate!r}: must be a whole number >= 1')
    if storage not in STORAGES:
        raise ValueError(f'storage = {storage!r}: must be one of {", ".join(STORAGES)}')
    path = pathlib.Path(path)
    s = tape.scenario
    idx = np.arange(0, len(tape.t), decimate)
    stamps = np.round(tape.t[idx] * 1e9).astype(np.int64)
    streams = {
        '/furuta/measured_state': cdr.encode_furuta_states(stamps, tape.measured_state[idx]),
        '/furuta/estimated_state': cdr.encode_furuta_states(stamps, tape.estimated_state[idx]),
        '/furuta/reference': cdr.encode_furuta_states(stamps, tape.reference[idx]),
        SIM_TRUE_STATE: cdr.encode_furuta_states(stamps, tape.true_state[idx]),
        '/furuta/friction_estimate': cdr.encode_friction_estimates(
            stamps, s.estimator.model, tape.friction_estimate[idx], tape.friction_z[idx],
            tape.velocity_used[idx]),
        '/furuta/arm_torque': cdr.encode_wrench_torques(stamps, tape.arm_torque[idx]),
        '/furuta/applied_torque': cdr.encode_wrench_torques(
            stamps, (tape.arm_torque if s.sensor.applied_torque == 'commanded'
                     else tape.applied_torque)[idx]),
    }
    start_ns = int(round(s.cycle.start * 1e9))
    end_ns = int(round(min(s.cycle.start + s.cycle.duration, s.duration) * 1e9))
    markers = [(ev_ns, '/furuta/cycle', cycle_marker(event, ev_ns, s.cycle.kind, s.estimator.model,
                                                      repeat, s.cycle.duration))
               for ev_ns, event in ((start_ns, 0), (end_ns, 1))]
    write_streams(path, stamps, streams, storage=storage, events=markers, custom_data={
        'furuta.scenario': yaml.safe_dump(scenario_to_mapping(s)),
        'furuta.source': 'furuta sim (lockstep runner)'})
    return path
