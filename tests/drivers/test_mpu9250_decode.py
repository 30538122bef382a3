"""The driver's FIFO decode (a strided view of the frames, cast once) against the register map's plain decode."""

import numpy as np
import pytest

from bench.analysis.imu_plausibility import frames_of
from drivers import mpu9250_registers as regs
from drivers.mpu9250 import MPU9250, ImuConfig, ImuCounts, _decode_frames

SAMPLE = regs.MAP.SAMPLE


def plain_decode(data: bytes, slave_bytes: int) -> tuple[np.ndarray, ...]:
    """What the driver decoded before: the sample part copied out of each frame, then the map's decode."""
    frames = np.frombuffer(data, dtype=np.uint8).reshape(-1, SAMPLE.length + slave_bytes)
    accel, temperature, gyro = SAMPLE.decode(frames[:, :SAMPLE.length].tobytes())
    return accel, temperature[:, 0], gyro, frames[:, SAMPLE.length:].copy()


@pytest.mark.parametrize("slave_bytes", [0, 1, 8, 10])
@pytest.mark.parametrize("n", [0, 1, 2, 20])
def test_the_decoded_counts_are_the_map_s_for_any_bytes(slave_bytes, n):
    data = np.random.default_rng(n * 31 + slave_bytes).integers(0, 256, n * (SAMPLE.length + slave_bytes),
                                                                 dtype=np.uint8).tobytes()
    counts = _decode_frames(data, slave_bytes)
    accel, temperature, gyro, slaves = plain_decode(data, slave_bytes)
    for got, want in ((counts.accel, accel), (counts.temperature, temperature), (counts.gyro, gyro)):
        assert got.dtype == want.dtype == np.int64 and got.shape == want.shape
        assert np.array_equal(got, want)
    if slave_bytes:
        assert counts.slave_bytes.dtype == np.uint8 and np.array_equal(counts.slave_bytes, slaves)
        assert counts.slave_bytes.shape == (n, slave_bytes)
    else:
        assert counts.slave_bytes is None
    assert len(counts) == n


def test_the_frames_are_the_counts_joined_in_the_fifo_s_order():
    data = np.random.default_rng(5).integers(0, 256, 10 * 22, dtype=np.uint8).tobytes()
    counts = _decode_frames(data, 8)
    assert counts.frames.dtype == np.int64
    assert np.array_equal(counts.frames, frames_of(counts.accel, counts.temperature, counts.gyro))


def test_the_counts_do_not_change_with_the_bytes_they_came_from():
    data = bytearray(range(22))
    counts = _decode_frames(bytes(data), 8)
    before = counts.frames.copy(), counts.slave_bytes.copy()
    data[:] = bytes(22)
    assert np.array_equal(counts.frames, before[0]) and np.array_equal(counts.slave_bytes, before[1])


def test_bytes_that_are_not_whole_frames_are_refused():
    with pytest.raises(ValueError, match="not whole frames"):
        _decode_frames(bytes(15))


@pytest.mark.parametrize("accel_range_g", [2, 16])
@pytest.mark.parametrize("gyro_range_dps", [250, 2000])
def test_the_physical_units_at_once_are_the_three_conversions_bit_for_bit(accel_range_g, gyro_range_dps):
    """RM §4.17-4.19, §4.21: accel counts / LSB per g, gyro counts / LSB per °/s, TEMP_OUT / 333.87 + 21 °C."""
    imu = MPU9250(bus=None, clock=None)
    imu.config = ImuConfig(accel_range_g=accel_range_g, gyro_range_dps=gyro_range_dps)
    data = np.random.default_rng(accel_range_g + gyro_range_dps).integers(0, 256, 20 * SAMPLE.length,
                                                                          dtype=np.uint8).tobytes()
    counts = _decode_frames(data)
    without_frames = ImuCounts(counts.accel.copy(), counts.gyro.copy(), counts.temperature.copy())
    want = (imu.accel_g(counts), imu.gyro_dps(counts), imu.temperature_c(counts))
    assert want[0][0, 0] == counts.accel[0, 0] / regs.ACCEL_SENSITIVITY_LSB_PER_G[accel_range_g]
    for got in (imu.physical(counts), imu.physical(without_frames)):
        for g, w in zip(got, want, strict=True):
            assert g.shape == w.shape and g.dtype == w.dtype and g.tobytes() == w.tobytes()


def test_the_physical_units_follow_a_new_range():
    imu = MPU9250(bus=None, clock=None)
    counts = _decode_frames(bytes(range(SAMPLE.length)))
    before = imu.physical(counts)[0].copy()
    imu.config = ImuConfig(accel_range_g=8)
    assert np.array_equal(imu.physical(counts)[0], before * 4)  # 4,096 LSB per g, not 16,384
