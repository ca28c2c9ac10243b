"""The controller's per-sample logic on the graph, without rclpy: match, compute, guard.

On the node graph the state, the observer's estimate and the friction estimate of one sample
arrive as separate messages, in any order. :class:`StampedControlLoop` keeps them by stamp and,
once everything the law needs for a stamp is in, computes the torque of section 3.1.3,

    M = controller(x − x_ref) + F_F,

low-pass filtered (``filter_hz``, 0 = off), corrected for the drive (``drive_gain``,
``drive_lag_s``, ``drive_dead_band_nm``: :class:`~furuta_controller.filters.DriveCompensation`) and clamped to
±u_max/k_u; a non-finite input or output latches a fault
(:class:`~furuta_controller.safety.FaultLatch`) and the torque is zero until it is cleared.
The node only converts messages and publishes what this returns.

A sample whose other inputs (the friction estimate with ``friction_sync: same_stamp``, the
observer's estimate) are not in when the next measured state arrives is dropped, and the new
state is answered at once with the newest of each input (counted in :attr:`late_samples`):
a command is never computed for a state older than the newest one. Waiting would let a
starved estimator's backlog through: on a loaded 2-core machine its estimates come 40-300 ms
after their states, and answering those old states gives the plant commands 200-300 ms old,
which drop the pendulum. In lockstep the plant waits for each command, so no
state is ever superseded and every sample is exact.

The reference x_ref of a sample is the one in force at its stamp: the newest reference stamped
at or before it (zero-order hold, the rule the scorer applies to the bag). The bench stamps
each reference a few periods ahead of the state it answers (``reference_lead_s``), so it is
usually in before the state of its stamp. With ``reference_sync: same_stamp`` (the lockstep
graph's setting) a sample also waits until a reference stamped at or after it is in, as long
as references keep coming (one within :data:`REFERENCE_SOURCE_S` of wall time): the law then
uses the lockstep runner's reference whatever the bench's lag, and with no bench, or after its
plan, nothing waits for more than that. With ``latest`` a late reference leaves the previous
one in force (:class:`~furuta_ros_support.references_by_stamp.ReferencesByStamp`). The count of
references received goes out on the controller's status: the bench opens no window before it is
above zero, since a reference published before the controller's subscription matched is lost
(then the controller would track zero through the window's start).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np

from furuta_plant_sim.config import plant_of_params_file
from furuta_plant_sim.model import FurutaParams
from furuta_ros_support.references_by_stamp import ReferencesByStamp

from .filters import DriveCompensation, FirstOrderLowPass
from .lq import LQDesign, design_lq
from .safety import FaultLatch, all_finite, safe_torque
from .swingup import SwingUpController, SwingUpParams


@dataclasses.dataclass(frozen=True)
class ControllerSettings:
    """Parameter snapshot: the designed law and the limits."""

    lq: LQDesign
    plant: FurutaParams
    observed: tuple[bool, bool, bool, bool]
    use_friction: bool
    wait_for_friction: bool
    filter_hz: float
    swing_up: bool
    stale_periods: int
    sample_time: float
    drive_gain: float = 1.0
    drive_lag_s: float = 0.0
    arm_limit: float = 0.0
    wait_for_reference: bool = False
    drive_dead_band_nm: float = 0.0

    @property
    def awaits_friction(self) -> bool:
        """True when a sample waits for the friction estimate of its stamp (same_stamp, in use)."""
        return self.use_friction and self.wait_for_friction


def build_settings(v: dict) -> ControllerSettings:
    """Design the LQ law for the parameter values ``v`` (python-control); refusals name the parameter."""
    if len(v['Q_diag']) != 4 or len(v['observed']) != 4:
        raise ValueError(f"Q_diag = {list(v['Q_diag'])!r} / observed = {list(v['observed'])!r}: "
                         'need 4 entries each')
    drive_limits = {'k_u': float(v['k_u']), 'u_max': float(v['u_max'])}  # the file's where it has them
    plant = plant_of_params_file(v.get('params_file', ''), drive_limits)
    lq = design_lq(plant, kind=v['kind'], Q=np.diag(list(v['Q_diag'])), R=float(v['R']),
                   sample_time=float(v['sample_time']))
    drive = float(v.get('drive_gain', 1.0)), float(v.get('drive_lag_s', 0.0))
    dead_band = float(v.get('drive_dead_band_nm', 0.0))
    DriveCompensation(*drive, float(v['sample_time']), dead_band)  # refuses a bad value by name
    return ControllerSettings(lq, plant, tuple(bool(b) for b in v['observed']),
                              v['use_friction'], v['friction_sync'] == 'same_stamp',
                              float(v['filter_hz']), v['swing_up'],
                              int(v['stale_periods']), float(v['sample_time']), *drive,
                              float(v.get('arm_limit', 0.0)),
                              v.get('reference_sync', 'latest') == 'same_stamp', dead_band)


#: with reference_sync: same_stamp, references count as coming while one arrived this recently [s]
#: (wall time: a bench stalled longer lets the loop run on the held reference; the cost of a long
#: one is a single wait of this length when the bench's plan ends)
REFERENCE_SOURCE_S = 1.0


class StampedControlLoop:
    """The law of the current settings, fed by the messages of each sample as they come.

    ``settings`` is read once per computed sample: a new snapshot (a parameter change) rebuilds
    the law and the filter at the next sample, never inside one.
    """

    def __init__(self, clock_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self._clock_ns = clock_ns  # wall time, for whether references are still coming
        self._last_reference_wall_ns: int | None = None
        self.latch = FaultLatch()
        self._states: dict[str, dict[int, tuple]] = {'measured': {}, 'estimated': {}}
        self._friction: dict[int, float] = {}
        self._latest_friction = 0.0
        self._latest_estimated: tuple | None = None
        self.late_samples = 0
        self.references = ReferencesByStamp()
        self.references_received = 0
        self._active: ControllerSettings | None = None
        self._law = None
        self._filter: FirstOrderLowPass | None = None
        self._drive: DriveCompensation | None = None

    @property
    def phase(self) -> str:
        """The law's phase: 'excite', 'pump' or 'balance' in swing-up mode, else 'balance'."""
        return self._law.phase if isinstance(self._law, SwingUpController) else 'balance'

    def on_state(self, s: ControllerSettings, ns: int, x: tuple, key: str) -> float | None:
        """A measured or estimated state (``key``) stamped ``ns``; the torque if the sample is complete.

        A measured state that finds an older one still waiting supersedes it: it is answered
        now with the newest friction estimate and observer state (module docstring).
        """
        self._states[key][ns] = x
        if key == 'estimated':
            self._latest_estimated = x
            return self._try_compute(s, ns)
        waiting = [k for k in self._states['measured'] if k < ns]
        for k in waiting:
            del self._states['measured'][k]
        if waiting:
            self.late_samples += 1
        return self._try_compute(s, ns, now=bool(waiting))

    def on_reference(self, s: ControllerSettings, ns: int, x_ref: tuple) -> tuple[int, float] | None:
        """A reference stamped ``ns``, in force from the first sample stamped at or after ``ns``.

        Returns (stamp, torque) of a sample that waited for it (``reference_sync: same_stamp``).
        """
        self.references.add(ns, x_ref)
        self.references_received += 1
        self._last_reference_wall_ns = self._clock_ns()
        return self.poll(s)

    def poll(self, s: ControllerSettings) -> tuple[int, float] | None:
        """(stamp, torque) of the waiting sample if it can now be computed, else None.

        It can once its reference came or references stopped coming; the node calls this on its
        watchdog tick too.
        """
        waiting = max(self._states['measured'], default=None)
        if waiting is None:
            return None
        torque = self._try_compute(s, waiting)
        return None if torque is None else (waiting, torque)

    def _reference_missing(self, s: ControllerSettings, ns: int) -> bool:
        if not s.wait_for_reference or self._last_reference_wall_ns is None:
            return False
        if self._clock_ns() - self._last_reference_wall_ns > REFERENCE_SOURCE_S * 1e9:
            return False  # no bench, or its plan is done
        newest = self.references.newest_ns
        return newest is None or newest < ns

    def on_friction(self, s: ControllerSettings, ns: int, torque_nm: float) -> float | None:
        """The friction estimate of the state stamped ``ns``; the torque if the sample is complete."""
        self._latest_friction = torque_nm
        if not s.wait_for_friction:
            return None
        self._friction[ns] = torque_nm
        return self._try_compute(s, ns)

    def _try_compute(self, s: ControllerSettings, ns: int, now: bool = False) -> float | None:
        if s is not self._active:
            self._active = s
            self._law = (SwingUpController(s.plant, s.lq, SwingUpParams(arm_limit=s.arm_limit))
                         if s.swing_up else s.lq)
            self._filter = FirstOrderLowPass(s.filter_hz, s.sample_time) if s.filter_hz else None
            self._drive = DriveCompensation(s.drive_gain, s.drive_lag_s, s.sample_time,
                                            s.drive_dead_band_nm)
        if ns not in self._states['measured']:
            return None
        if not now and any(s.observed) and ns not in self._states['estimated']:
            return None
        if not now and s.awaits_friction and ns not in self._friction:
            return None
        if not now and self._reference_missing(s, ns):
            return None
        measured = self._states['measured'].pop(ns)
        estimated = self._states['estimated'].pop(ns, self._latest_estimated or measured)
        if not s.use_friction:
            friction = 0.0
        elif s.wait_for_friction:
            friction = self._friction.pop(ns, self._latest_friction)
        else:
            friction = self._latest_friction
        for buffer in (*self._states.values(), self._friction):  # drop what can no longer match
            for old in [k for k in buffer if k < ns]:
                del buffer[old]
        x = tuple(e if o else m for o, e, m in zip(s.observed, estimated, measured, strict=True))
        x_ref = self.references.at(ns)
        if not all_finite([*x, friction, *x_ref]):
            self.latch.trip('non-finite input (state, friction estimate or reference)')
        torque = self._law.torque(x, x_ref) + friction
        if self._filter:
            torque = self._filter.step(torque)
        if math.isfinite(torque):  # a NaN would stay in the lead's state
            torque = self._drive.step(torque)
        torque, finite = safe_torque(torque, s.plant.torque_limit)
        if not finite:
            self.latch.trip('non-finite torque')
        return 0.0 if self.latch.active else torque


def load_kernels() -> None:
    """Compute one swing-up sample and one drive correction on throwaway objects.

    numba loads even a cached kernel on its first call in a process: 0.45 s for the drive
    correction in a fresh interpreter (10 µs after). The controller used to pay it on its first
    state, at real-time priority, where it held a core from the other loop processes and, on
    the device path, let the command stream lapse; a node calls this before it spins.
    """
    plant = FurutaParams()
    law = SwingUpController(plant, design_lq(plant), SwingUpParams())
    law.torque(np.array([0.0, 0.0, math.pi, 0.0]), np.zeros(4))
    DriveCompensation(1.0, 0.0, 1e-3).step(0.0)
