"""The MPU-9250 driver against the emulated chip."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.run.clock import VirtualClock
from drivers.chip import DeviceIdentityError
from drivers.emulated.bus import EmulatedI2CBus
from drivers.emulated.mpu9250 import EmulatedMPU9250
from drivers.i2c import I2CNack
from drivers.mpu9250 import MPU9250, ImuConfig, _decode_frames
from fixtures.profile import parse_profile
from fixtures.world import EmulatedWorld
from tests.conftest import load_vector


def make(profile_data=None, attitude=None, address=0x68):
    clock = VirtualClock(0.0)
    profile = parse_profile(profile_data or {}, "test")
    world = EmulatedWorld(attitude, temperature_c=profile.imu.temperature_c)
    bus = EmulatedI2CBus(clock)
    bus.attach(address, EmulatedMPU9250(world, profile.imu, np.random.default_rng(0)))
    return clock, bus, MPU9250(bus, clock)


def test_probe_accepts_an_mpu9250():
    _, _, imu = make()
    identity = imu.probe()
    assert identity.part == "MPU-9250" and identity.warning is None


def test_probe_accepts_an_mpu9255_with_a_warning():
    _, _, imu = make({"mpu9250": {"who_am_i": 0x73}})
    identity = imu.probe()
    assert identity.part == "MPU-9255"
    assert "MPU-9255" in identity.warning


def test_probe_refuses_another_chip_naming_value_and_address():
    _, _, imu = make({"mpu9250": {"who_am_i": 0x70}})
    with pytest.raises(DeviceIdentityError) as info:
        imu.probe()
    text = str(info.value)
    assert "0x70" in text and "0x68" in text and "MPU-6500" in text


def test_probe_of_an_absent_chip_is_a_nack():
    _, _, imu = make(address=0x69)
    with pytest.raises(I2CNack):
        imu.probe()


def test_register_encodings_decode_as_the_datasheet_says():
    vec = load_vector("register_encodings.json")["mpu9250"]
    data = bytes.fromhex(vec["accel_counts_be"]["bytes"]) + (vec["temperature"]["temp_out_counts"]).to_bytes(
        2, "big", signed=True) + bytes(6)
    counts = _decode_frames(data)
    assert counts.accel[0].tolist() == vec["accel_counts_be"]["counts"]
    assert MPU9250.temperature_c(counts)[0] == pytest.approx(vec["temperature"]["celsius"], abs=1e-6)


def test_configure_sets_scales_and_units_follow():
    clock, _, imu = make(attitude=Rotation.from_euler("y", -90, degrees=True))  # +X up
    imu.reset()
    imu.configure(ImuConfig(accel_range_g=8, gyro_range_dps=1000, dlpf_cfg=2, accel_dlpf_cfg=2,
                            sample_rate_divider=4))
    assert imu.read_back_config()["ACCEL_CONFIG"] == 0x10
    assert imu.read_back_config()["GYRO_CONFIG"] == 0x10
    assert imu.config.sample_rate_hz == 200.0
    clock.sleep(0.02)
    counts = imu.read_counts()
    assert counts.accel[0].tolist() == [4096, 0, 0]
    assert imu.accel_g(counts)[0] == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)


def test_gyro_bias_reads_in_dps():
    clock, _, imu = make({"mpu9250": {"gyro": {"bias_dps": [0.8, -1.2, 0.3]}}})
    imu.reset()
    imu.configure(ImuConfig())
    clock.sleep(0.01)
    assert imu.gyro_dps(imu.read_counts())[0] == pytest.approx([0.8, -1.2, 0.3], abs=1 / 131)


def test_fifo_delivers_every_sample_at_the_configured_rate():
    clock, _, imu = make()
    imu.reset()
    imu.configure(ImuConfig())
    imu.start_fifo()
    started = clock.now()
    total = 0
    for _ in range(50):
        clock.sleep(0.02)
        read = imu.read_fifo()
        assert not read.overflowed
        total += len(read.counts)
        assert np.all(read.counts.accel[:, 2] == 16384)
    # what was read plus what arrived during the last read: 1 kHz over the elapsed time, ±1 frame at each end
    total += imu.fifo_count_bytes() // 14
    assert abs(total - 1000 * (clock.now() - started)) <= 2


def test_fifo_overflow_is_reported_and_the_fifo_recovers():
    clock, _, imu = make()
    imu.reset()
    imu.configure(ImuConfig())
    imu.start_fifo()
    clock.sleep(0.5)
    read = imu.read_fifo()
    assert read.overflowed and len(read.counts) == 0
    clock.sleep(0.01)
    read = imu.read_fifo()
    assert not read.overflowed and 8 <= len(read.counts) <= 12


def test_a_fifo_read_that_times_out_is_not_retried_but_reported_as_lost_samples():
    from bench.run.retrying_bus import RetryingBus
    from drivers.i2c import I2CTimeout

    clock, bus, imu = make()
    imu.reset()
    imu.configure(ImuConfig())

    class SlowOnce:
        """Pops the FIFO, then times out: the bytes are gone, as on a bridge that answered too late."""

        def __init__(self, inner):
            self.inner, self.armed, self.max_read_bytes = inner, False, inner.max_read_bytes

        def transfer(self, address, write, read_length=0):
            data = self.inner.transfer(address, write, read_length)
            if self.armed and write == b"\x74":
                self.armed = False
                raise I2CTimeout("the bridge answered too late", address)
            return data

    slow = SlowOnce(bus)
    imu.bus = RetryingBus(slow, clock)
    imu.start_fifo()
    clock.sleep(0.02)
    slow.armed = True
    read = imu.read_fifo()
    assert read.overflowed and len(read.counts) == 0  # lost, said so; no filler frames
    clock.sleep(0.02)
    read = imu.read_fifo()
    assert not read.overflowed and np.all(read.counts.accel[:, 2] == 16384)


def test_an_overflow_during_a_slow_pop_never_yields_shifted_frames():
    """On a slow link the FIFO fills up while it is being emptied: it overflows between the count and the
    last byte popped, and drops its oldest bytes (not frames). The driver must notice and start again,
    never hand over frames cut from the shifted stream."""
    clock, bus, imu = make()
    imu.reset()
    imu.configure(ImuConfig())

    class SlowLink:
        max_read_bytes = 252  # 18 frames per transaction, 8 ms each: it keeps up only now and then

        def __init__(self, inner):
            self.inner = inner

        def transfer(self, address, write, read_length=0):
            clock.advance(0.008)
            return self.inner.transfer(address, write, read_length)

    imu.bus = SlowLink(bus)
    imu.start_fifo()
    overflows, frames = 0, 0
    for _ in range(20):
        read = imu.read_fifo()
        overflows += read.overflowed
        frames += len(read.counts)
        # the unit lies still with +Z up: every real frame reads (0, 0, 1 g) exactly (no noise in this profile)
        assert np.all(read.counts.accel == [0, 0, 16384])
        assert np.all(read.counts.gyro == 0)
    assert overflows > 0 and frames > 100  # (before the fix, 557 of 584 frames here were shifted)


def test_enable_bypass_clears_only_the_i2c_master_bit_in_one_read_and_one_write():
    _, bus, imu = make()
    chip = bus.devices[0x68]
    chip.registers[0x6A] = 0b0110_0000  # USER_CTRL: FIFO_EN and I2C_MST_EN
    seen = []
    real = bus.transfer
    bus.transfer = lambda address, write, read_length=0: seen.append((bytes(write), read_length)) or real(
        address, write, read_length)
    imu.enable_bypass()
    assert seen == [(b"\x6a", 1), (b"\x6a\x40", 0), (b"\x37\x22", 0)]
    assert chip.registers[0x6A] == 0b0100_0000 and chip.bypass_enabled
    assert imu.written["USER_CTRL"] == 0x40 and imu.written["INT_PIN_CFG"] == 0x22
