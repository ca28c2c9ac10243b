"""Serial frame format between the bridge and the pendulum's interface board.

All integers little endian. Both directions start with the sync bytes ``A5 5A`` and end with a
CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection) over everything after the sync bytes.

Sensor frame, device -> host, 24 bytes::

    offset size  field
     0     2     sync            A5 5A
     2     1     type            0x01
     3     1     flags           bit0 output zeroed by the device watchdog, bit1 emergency stop
     4     2     seq             uint16, +1 per frame (wraps)
     6     4     encoder         int32, arm encoder counts (φ)
    10     2     pot_360         int16, 360° potentiometer ADC, ±32767 = ±10 V (θ)
    12     2     pot_top         int16, upright potentiometer ADC, ±32767 = ±10 V (θ near 0)
    14     2     vel_arm         int16, analog velocity reconstruction of φ̇, ±32767 = ±10 V
    16     2     vel_pendulum    int16, analog velocity reconstruction of θ̇, ±32767 = ±10 V
    18     4     device_time_us  uint32, device clock [µs] (wraps)
    22     2     crc             over bytes 2..21

Command frame, host -> device, 12 bytes::

     0     2     sync            A5 5A
     2     1     type            0x02
     3     1     flags           bit0 enable output
     4     2     seq             uint16
     6     2     voltage         int16, motor voltage, ±32767 = ±10 V
     8     2     reserved        0
    10     2     crc             over bytes 2..9

The frames above are the thesis-style board's (potentiometers for θ, analog velocities, a ±10 V
amplifier input). An encoder board (the reference firmware, src/furuta_hw_bridge/firmware: two
quadrature encoders and a DC motor on an H-bridge) adds four types:

Encoder sensor frame, device -> host, 20 bytes::

     0     2     sync            A5 5A
     2     1     type            0x03
     3     1     flags           as the sensor frame's
     4     2     seq             uint16
     6     4     arm_counts      int32, arm encoder counts (φ = 2π counts / arm_counts_per_rev)
    10     4     pendulum_counts int32, pendulum encoder counts, counts_per_rev / 2 at power-up:
                                 the board starts with the pendulum hanging, θ = π
    14     4     device_time_us  uint32, device clock at the sample [µs] (wraps)
    18     2     crc             over bytes 2..17

Info request, host -> device, 6 bytes: sync, type 0x04, reserved 0, crc over bytes 2..3.

Info frame, device -> host (the answer to an info request), 24 bytes::

     0     2     sync            A5 5A
     2     1     type            0x05
     3     1     protocol        1
     4     4     arm_counts_per_rev       uint32
     8     4     pendulum_counts_per_rev  uint32
    12     2     supply_mv       uint16, H-bridge supply voltage [mV]
    14     1     fw_major        firmware version
    15     1     fw_minor
    16     1     fw_patch
    17     1     reserved        0
    18     2     watchdog_ms     uint16, the device's command watchdog [ms]
    20     2     rate_hz         uint16, the device's sample rate [Hz]
    22     2     crc             over bytes 2..21

Voltage command, host -> device, 12 bytes: as the command frame, type 0x06, with ``voltage`` in
mV (int16, ±32.767 V); the board turns it into PWM duty = voltage / supply voltage, clamped.

The device zeroes its output when no valid command arrives for its watchdog period; the bridge
zeroes its command when no valid sensor frame arrives for its own (both sides, issue: Node graph).
"""

from __future__ import annotations

import binascii
import dataclasses
import math
import struct

SYNC = b'\xa5\x5a'
TYPE_SENSOR = 0x01
TYPE_COMMAND = 0x02
TYPE_ENCODER_SENSOR = 0x03
TYPE_INFO_REQUEST = 0x04
TYPE_INFO = 0x05
TYPE_VOLTAGE_COMMAND = 0x06
SENSOR_LENGTH = 24
COMMAND_LENGTH = 12
ENCODER_SENSOR_LENGTH = 20
INFO_REQUEST_LENGTH = 6
INFO_LENGTH = 24
PROTOCOL_VERSION = 1
FULL_SCALE_COUNTS = 32767
FULL_SCALE_VOLTS = 10.0

FLAG_WATCHDOG = 0x01
FLAG_ESTOP = 0x02
FLAG_ENABLE = 0x01

_SENSOR_BODY = struct.Struct('<BBHihhhhI')   # type .. device_time_us (bytes 2..21)
_COMMAND_BODY = struct.Struct('<BBHhH')       # type .. reserved (bytes 2..9), both command types
_ENCODER_BODY = struct.Struct('<BBHiiI')      # type .. device_time_us (bytes 2..17)
_INFO_REQUEST_BODY = struct.Struct('<BB')     # type, reserved
_INFO_BODY = struct.Struct('<BBIIHBBBBHH')    # type .. rate_hz (bytes 2..21)
_LENGTHS = {TYPE_SENSOR: SENSOR_LENGTH, TYPE_COMMAND: COMMAND_LENGTH,
            TYPE_ENCODER_SENSOR: ENCODER_SENSOR_LENGTH, TYPE_INFO_REQUEST: INFO_REQUEST_LENGTH,
            TYPE_INFO: INFO_LENGTH, TYPE_VOLTAGE_COMMAND: COMMAND_LENGTH}


def crc16_ccitt(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (check value of b'123456789' is 0x29B1)."""
    return binascii.crc_hqx(data, 0xFFFF)


@dataclasses.dataclass(frozen=True)
class SensorFrame:
    """Raw readings of one device sample (see the module docstring for units)."""

    seq: int
    encoder: int
    pot_360: int
    pot_top: int
    vel_arm: int
    vel_pendulum: int
    device_time_us: int
    flags: int = 0

    def encode(self) -> bytes:
        """Bytes of the frame, CRC included."""
        body = _SENSOR_BODY.pack(TYPE_SENSOR, self.flags, self.seq & 0xFFFF, self.encoder,
                                 self.pot_360, self.pot_top, self.vel_arm, self.vel_pendulum,
                                 self.device_time_us & 0xFFFFFFFF)
        return SYNC + body + struct.pack('<H', crc16_ccitt(body))


@dataclasses.dataclass(frozen=True)
class CommandFrame:
    """Motor voltage command (counts, ±32767 = ±10 V)."""

    seq: int
    voltage: int
    flags: int = FLAG_ENABLE

    def encode(self) -> bytes:
        """Bytes of the frame, CRC included."""
        body = _COMMAND_BODY.pack(TYPE_COMMAND, self.flags, self.seq & 0xFFFF, self.voltage, 0)
        return SYNC + body + struct.pack('<H', crc16_ccitt(body))


def _framed(body: bytes) -> bytes:
    return SYNC + body + struct.pack('<H', crc16_ccitt(body))


@dataclasses.dataclass(frozen=True)
class EncoderSensorFrame:
    """Raw counts of one encoder-board sample (see the module docstring)."""

    seq: int
    arm_counts: int
    pendulum_counts: int
    device_time_us: int
    flags: int = 0

    def encode(self) -> bytes:
        """Bytes of the frame, CRC included."""
        return _framed(_ENCODER_BODY.pack(TYPE_ENCODER_SENSOR, self.flags, self.seq & 0xFFFF,
                                          self.arm_counts, self.pendulum_counts,
                                          self.device_time_us & 0xFFFFFFFF))


@dataclasses.dataclass(frozen=True)
class InfoRequestFrame:
    """The host asks the board what it is (answered by an :class:`InfoFrame`)."""

    def encode(self) -> bytes:
        """Bytes of the frame, CRC included."""
        return _framed(_INFO_REQUEST_BODY.pack(TYPE_INFO_REQUEST, 0))


@dataclasses.dataclass(frozen=True)
class InfoFrame:
    """What an encoder board says of itself."""

    arm_counts_per_rev: int
    pendulum_counts_per_rev: int
    supply_mv: int
    firmware_version: tuple[int, int, int]
    watchdog_ms: int
    rate_hz: int
    protocol: int = PROTOCOL_VERSION

    @property
    def rad_per_count(self) -> tuple[float, float]:
        """One encoder count of the arm and of the pendulum [rad]: 2π / counts per revolution."""
        return 2 * math.pi / self.arm_counts_per_rev, 2 * math.pi / self.pendulum_counts_per_rev

    def encode(self) -> bytes:
        """Bytes of the frame, CRC included."""
        return _framed(_INFO_BODY.pack(TYPE_INFO, self.protocol, self.arm_counts_per_rev,
                                       self.pendulum_counts_per_rev, self.supply_mv,
                                       *self.firmware_version, 0, self.watchdog_ms, self.rate_hz))


@dataclasses.dataclass(frozen=True)
class VoltageCommandFrame:
    """Motor voltage command of an encoder board, in mV (±32767 mV)."""

    seq: int
    voltage_mv: int
    flags: int = FLAG_ENABLE

    def encode(self) -> bytes:
        """Bytes of the frame, CRC included."""
        return _framed(_COMMAND_BODY.pack(TYPE_VOLTAGE_COMMAND, self.flags, self.seq & 0xFFFF,
                                          self.voltage_mv, 0))


Frame = SensorFrame | CommandFrame | EncoderSensorFrame | InfoRequestFrame | InfoFrame | VoltageCommandFrame


def volts_to_millivolts(volts: float, limit_v: float) -> int:
    """Voltage command in mV, clamped to ±``limit_v`` and to the int16 range (non-finite: 0)."""
    if not math.isfinite(volts):
        return 0
    limit_mv = min(32767.0, abs(limit_v) * 1e3)
    return int(round(max(-limit_mv, min(limit_mv, volts * 1e3))))


def volts_to_counts(volts: float) -> int:
    """ADC/DAC counts of a voltage, clamped to ±10 V (non-finite values give 0)."""
    if not math.isfinite(volts):
        return 0
    clamped = max(-FULL_SCALE_VOLTS, min(FULL_SCALE_VOLTS, volts))
    return int(round(clamped / FULL_SCALE_VOLTS * FULL_SCALE_COUNTS))


def counts_to_volts(counts: int) -> float:
    """Voltage of ADC/DAC counts."""
    return counts / FULL_SCALE_COUNTS * FULL_SCALE_VOLTS


def decode(frame: bytes) -> Frame:
    """Decode one complete frame; raises ValueError naming what is wrong."""
    if len(frame) < 3 or frame[:2] != SYNC:
        raise ValueError(f'frame: does not start with sync A5 5A: {frame[:2].hex()}')
    ftype = frame[2]
    length = _LENGTHS.get(ftype)
    if length is None:
        known = ', '.join(f'0x{t:02x}' for t in _LENGTHS)
        raise ValueError(f'frame type: 0x{ftype:02x} is none of {known}')
    if len(frame) != length:
        raise ValueError(f'frame length: {len(frame)} bytes, type 0x{ftype:02x} has {length}')
    body, (crc,) = frame[2:-2], struct.unpack('<H', frame[-2:])
    if crc16_ccitt(body) != crc:
        raise ValueError(f'frame crc: 0x{crc:04x} != computed 0x{crc16_ccitt(body):04x}')
    if ftype == TYPE_SENSOR:
        _, flags, seq, enc, p360, ptop, va, vp, t_us = _SENSOR_BODY.unpack(body)
        return SensorFrame(seq, enc, p360, ptop, va, vp, t_us, flags)
    if ftype == TYPE_ENCODER_SENSOR:
        _, flags, seq, arm, pendulum, t_us = _ENCODER_BODY.unpack(body)
        return EncoderSensorFrame(seq, arm, pendulum, t_us, flags)
    if ftype == TYPE_INFO_REQUEST:
        return InfoRequestFrame()
    if ftype == TYPE_INFO:
        _, protocol, arm_cpr, pend_cpr, supply, major, minor, patch, _, wd_ms, rate = _INFO_BODY.unpack(body)
        return InfoFrame(arm_cpr, pend_cpr, supply, (major, minor, patch), wd_ms, rate, protocol)
    _, flags, seq, volts, _ = _COMMAND_BODY.unpack(body)
    return (VoltageCommandFrame if ftype == TYPE_VOLTAGE_COMMAND else CommandFrame)(seq, volts, flags)


class FrameParser:
    """Incremental parser of a byte stream: feed bytes, get the valid frames back.

    Resynchronises on the sync bytes after garbage; a frame with a bad CRC (or an unknown type) is
    dropped and counted, and the search resumes one byte after its sync so that a real frame
    starting inside the bad one is not lost. Buffer size stays bounded.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.frames_ok = 0
        self.bad_crc = 0
        self.bad_type = 0
        self.bytes_skipped = 0

    def feed(self, data: bytes) -> list[Frame]:
        """Append ``data`` and return every complete valid frame in it, in order."""
        buf = self._buffer
        buf.extend(data)
        out: list[Frame] = []
        while True:
            start = buf.find(SYNC)
            if start < 0:
                keep = 1 if buf[-1:] == SYNC[:1] else 0  # a sync may be split across reads
                self.bytes_skipped += len(buf) - keep
                del buf[:len(buf) - keep]
                return out
            if start:
                self.bytes_skipped += start
                del buf[:start]
            if len(buf) < 3:
                return out
            length = _LENGTHS.get(buf[2])
            if length is None:
                self.bad_type += 1
                self.bytes_skipped += 1
                del buf[:1]
                continue
            if len(buf) < length:
                return out
            frame = bytes(buf[:length])
            body, crc = frame[2:-2], frame[-2] | (frame[-1] << 8)
            if crc16_ccitt(body) != crc:
                self.bad_crc += 1
                self.bytes_skipped += 1
                del buf[:1]
                continue
            del buf[:length]
            self.frames_ok += 1
            out.append(decode(frame))
