"""The AK8963 behind the MPU-9250's bypass: the emulated chip and the driver."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.run.clock import VirtualClock
from drivers import ak8963_registers as regs
from drivers.ak8963 import AK8963
from drivers.chip import DeviceIdentityError
from drivers.emulated.ak8963 import BypassGate, EmulatedAK8963
from drivers.emulated.bus import EmulatedI2CBus
from drivers.emulated.mpu9250 import EmulatedMPU9250
from drivers.i2c import I2CNack, read_register, read_registers, write_register
from drivers.mpu9250 import MPU9250
from fixtures.profile import parse_profile
from fixtures.world import EmulatedWorld
from tests.conftest import load_vector


def make(mag=None, attitude=None):
    clock = VirtualClock(0.0)
    profile = parse_profile({"ak8963": mag or {}}, "test")
    world = EmulatedWorld(attitude, lab_field_uT=profile.magnetometer.lab_field_uT)
    bus = EmulatedI2CBus(clock)
    mpu = EmulatedMPU9250(world, profile.imu, np.random.default_rng(0))
    bus.attach(0x68, mpu)
    bus.attach_gate(BypassGate(mpu, EmulatedAK8963(world, profile.magnetometer, np.random.default_rng(1))))
    imu = MPU9250(bus, clock)
    return clock, bus, imu


def test_the_vector_decodes_to_the_accelerometer_frame():
    vec = load_vector("register_encodings.json")["ak8963"]
    mag = AK8963(None, None)
    mag.asa = tuple(vec["asa"])
    reading = mag.decode(bytes.fromhex(vec["bytes_hxl_to_st2"]))
    assert list(reading.raw_counts) == vec["raw_hx_hy_hz"]
    assert reading.field_uT == pytest.approx(vec["field_accel_frame_uT"])
    assert not reading.overflow


def test_the_magnetometer_answers_only_through_the_bypass():
    clock, bus, imu = make()
    with pytest.raises(I2CNack):
        read_register(bus, 0x0C, 0x00)
    imu.enable_bypass()
    assert read_register(bus, 0x68, 0x37) == 0x22
    assert AK8963(bus, clock).probe().part == "AK8963"
    write_register(bus, 0x68, 0x6A, 0x20)  # the MPU's I2C master takes the auxiliary bus back
    with pytest.raises(I2CNack):
        read_register(bus, 0x0C, 0x00)


def test_a_wrong_wia_is_named():
    clock, bus, imu = make({"wia": 0x12})
    imu.enable_bypass()
    with pytest.raises(DeviceIdentityError, match="WIA = 0x12"):
        AK8963(bus, clock).probe()


def test_asa_is_readable_only_in_fuse_rom_mode():
    clock, bus, imu = make({"asa": [176, 128, 64]})
    imu.enable_bypass()
    assert read_registers(bus, 0x0C, 0x10, 3) == b"\x00\x00\x00"
    assert AK8963(bus, clock).read_sensitivity_adjustment() == (176, 128, 64)


@pytest.mark.parametrize("asa", [[128, 128, 128], [176, 128, 64]])
def test_continuous_100hz_field_with_hard_and_soft_iron_in_the_accel_frame(asa):
    soft = [[1.02, 0.01, 0.0], [0.01, 0.98, 0.0], [0.0, 0.0, 1.0]]
    attitude = Rotation.from_euler("zyx", [30, 10, -20], degrees=True)  # lab_from_body
    clock, bus, imu = make({"lab_field_uT": [16.0, 3.0, -48.0], "hard_iron_uT": [12.0, -8.0, 5.0],
                            "soft_iron": soft, "asa": asa}, attitude)
    imu.enable_bypass()
    mag = AK8963(bus, clock)
    mag.read_sensitivity_adjustment()
    mag.start_continuous(100)
    assert mag.read() is None  # nothing measured yet
    clock.sleep(0.0105)
    reading = mag.read()
    truth = np.array(soft) @ attitude.inv().apply([16.0, 3.0, -48.0]) + np.array([12.0, -8.0, 5.0])
    assert reading.field_uT == pytest.approx(truth, abs=0.15 * 1.25)  # one LSB, adjusted
    assert mag.read() is None  # DRDY cleared by reading ST2; the next comes 10 ms later
    clock.sleep(0.01)
    assert mag.read() is not None


def test_the_axes_follow_the_package_drawing():
    # field straight along body +X: the magnetometer's own Y axis sees it
    clock, bus, imu = make({"lab_field_uT": [40.0, 0.0, 0.0]})
    imu.enable_bypass()
    mag = AK8963(bus, clock)
    mag.start_continuous(100)
    clock.sleep(0.011)
    reading = mag.read()
    assert reading.raw_counts[1] > 250 and abs(reading.raw_counts[0]) <= 1 and abs(reading.raw_counts[2]) <= 1
    assert reading.field_uT == pytest.approx([40.0, 0.0, 0.0], abs=0.2)


def test_data_stay_latched_until_st2_is_read_and_overruns_are_flagged():
    clock, bus, imu = make({"lab_field_uT": [10.0, 20.0, 30.0]})
    imu.enable_bypass()
    mag = AK8963(bus, clock)
    mag.start_continuous(100)
    clock.sleep(0.035)  # three measurements, none read: the data overran
    st1 = read_register(bus, 0x0C, 0x02)
    assert st1 & 0x01 and st1 & 0x02
    first = read_registers(bus, 0x0C, 0x03, 6)  # data read, ST2 not yet
    clock.sleep(0.02)
    assert read_registers(bus, 0x0C, 0x03, 6) == first  # still latched
    read_register(bus, 0x0C, 0x09)  # ST2 releases it
    assert read_register(bus, 0x0C, 0x02) & 0x01  # the held measurement is now ready


def test_an_overflowing_field_sets_hofl():
    clock, bus, imu = make({"lab_field_uT": [0.0, 0.0, 6000.0]})
    imu.enable_bypass()
    mag = AK8963(bus, clock)
    mag.start_continuous(100)
    clock.sleep(0.011)
    assert mag.read().overflow


def test_single_measurement_mode_falls_back_to_power_down():
    clock, bus, imu = make({"lab_field_uT": [0.0, 30.0, 0.0]})
    imu.enable_bypass()
    write_register(bus, 0x0C, 0x0A, 0x11)
    clock.sleep(0.008)
    assert read_register(bus, 0x0C, 0x02) & 0x01
    assert read_register(bus, 0x0C, 0x0A) & 0x0F == regs.MODE_POWER_DOWN


def _continuous(mag=None):
    clock, bus, imu = make(mag)
    imu.enable_bypass()
    write_register(bus, 0x0C, 0x0A, 0x16)  # continuous mode 2 (100 Hz), 16-bit
    clock.sleep(0.011)
    return clock, bus


def test_reading_any_data_register_clears_drdy_and_the_data_stays_held_until_st2():
    # AK8963 datasheet §8.3.2/§8.3.4: DRDY and DOR turn to 0 when ST2 or any measurement data register
    # (HXL..HZH) is read; the data are protected from being overwritten until ST2 is read.
    clock, bus = _continuous()
    assert read_register(bus, 0x0C, 0x02) & 0x01  # ST1.DRDY: a measurement is ready
    first = read_registers(bus, 0x0C, 0x03, 6)  # HXL..HZH, without ST2
    assert read_register(bus, 0x0C, 0x02) & 0x03 == 0  # DRDY and DOR cleared by the data read
    clock.sleep(0.02)  # two more measurements: held back, the host has not read ST2
    assert read_registers(bus, 0x0C, 0x03, 6) == first
    read_register(bus, 0x0C, 0x09)  # ST2 ends the read: the held measurement is latched
    assert read_register(bus, 0x0C, 0x02) & 0x01


def test_reading_one_data_register_clears_dor_as_well_as_drdy():
    # AK8963 datasheet §8.3.2: "DOR bit turns to 0 when any of ST2 register or measurement data register
    # (HXL~HZH) is read"; DRDY likewise. Two measurements unread overrun (ST1 = 03H), then HXL alone is read.
    clock, bus = _continuous()
    clock.sleep(0.02)  # two more measurements, none read
    assert read_register(bus, 0x0C, 0x02) == 0x03  # DRDY and DOR
    read_register(bus, 0x0C, 0x03)  # HXL only: not ST2
    assert read_register(bus, 0x0C, 0x02) == 0x00


def test_an_address_with_no_register_is_acknowledged_reads_zero_and_ignores_writes():
    # §7.2: the AK8963 acknowledges its address and each byte; the map (§8.1) has no register past ASAZ
    # (12H): such an address answers 0, and a write to it changes nothing.
    clock, bus = _continuous()
    write_register(bus, 0x0C, 0x14, 0x5A)  # acknowledged (no I2CNack)
    assert read_register(bus, 0x0C, 0x14) == 0x00
    assert read_registers(bus, 0x0C, 0x13, 3) == bytes(3)
    assert read_register(bus, 0x0C, 0x00) == 0x48  # the chip answers as before


def test_a_multi_byte_read_wraps_within_the_data_area_and_within_the_fuse_rom():
    # AK8963 datasheet §7.2: the register address is incremented by one after each byte; in the data
    # area it goes 0CH -> 00H, in the fuse ROM 12H -> 10H.
    clock, bus = _continuous()
    assert read_registers(bus, 0x0C, 0x0C, 2)[1] == 0x48  # ASTC, then WIA again (not TS1 at 0DH)
    write_register(bus, 0x0C, 0x0A, 0x0F)  # fuse ROM access mode
    asa = read_registers(bus, 0x0C, 0x10, 3)
    assert read_registers(bus, 0x0C, 0x10, 6) == asa + asa  # ASAX..ASAZ, then ASAX again
