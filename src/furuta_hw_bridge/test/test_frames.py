"""Frame codec of the serial protocol: CRC, round trips, resynchronisation."""

import random

import pytest

from furuta_hw_bridge.frames import (
    CommandFrame,
    FrameParser,
    SensorFrame,
    counts_to_volts,
    crc16_ccitt,
    decode,
    volts_to_counts,
)


def test_crc_check_value() -> None:
    """CRC-16/CCITT-FALSE standard check value."""
    assert crc16_ccitt(b'123456789') == 0x29B1


def test_round_trip_of_both_frame_types() -> None:
    """Encode then decode gives the same frame; lengths are the documented ones."""
    sensor = SensorFrame(seq=65535, encoder=-123456, pot_360=-32767, pot_top=32767, vel_arm=5,
                         vel_pendulum=-5, device_time_us=4_000_000_000, flags=3)
    command = CommandFrame(seq=7, voltage=-16384, flags=1)
    assert len(sensor.encode()) == 24 and len(command.encode()) == 12
    assert decode(sensor.encode()) == sensor
    assert decode(command.encode()) == command


def test_voltage_scaling_clamps_to_ten_volts() -> None:
    """±10 V full scale, clamped, NaN to 0."""
    assert volts_to_counts(10.0) == 32767 and volts_to_counts(-25.0) == -32767
    assert volts_to_counts(float('nan')) == 0
    assert counts_to_volts(volts_to_counts(2.5)) == pytest.approx(2.5, abs=1e-3)


def test_parser_resyncs_over_garbage_split_reads_and_bad_crc() -> None:
    """Valid frames survive garbage, arbitrary read boundaries and a corrupted neighbour."""
    rng = random.Random(1)
    frames = [SensorFrame(i, i * 10, 1, 2, 3, 4, i * 100) for i in range(50)]
    stream = bytearray()
    expected = []
    for i, f in enumerate(frames):
        raw = bytearray(f.encode())
        if i % 7 == 3:
            raw[10] ^= 0xFF  # corrupt: must be dropped and counted
        else:
            expected.append(f)
        stream += bytes(rng.randrange(256) for _ in range(rng.randrange(5))) + raw
    parser = FrameParser()
    got = []
    pos = 0
    while pos < len(stream):
        n = rng.randrange(1, 40)
        got += parser.feed(bytes(stream[pos:pos + n]))
        pos += n
    assert got == expected
    assert parser.bad_crc >= 7


def test_decode_names_what_is_wrong() -> None:
    """One-frame decode errors say which field is off."""
    raw = bytearray(CommandFrame(1, 2).encode())
    raw[-1] ^= 1
    with pytest.raises(ValueError, match='frame crc'):
        decode(bytes(raw))
    with pytest.raises(ValueError, match='frame length'):
        decode(bytes(raw[:-1]))
