"""The emulated MPU-9250 at register level, as the datasheet describes the part."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.run.clock import VirtualClock
from drivers import mpu9250_registers as regs
from drivers.emulated.bus import EmulatedI2CBus
from drivers.emulated.mpu9250 import EmulatedMPU9250
from drivers.i2c import I2CNack, read_register, read_registers, write_register
from fixtures.profile import parse_profile
from fixtures.world import EmulatedWorld

A = 0x68


def make(profile_data=None, attitude=None, seed=0):
    clock = VirtualClock(1000.0)
    profile = parse_profile(profile_data or {}, "test")
    world = EmulatedWorld(attitude, temperature_c=profile.imu.temperature_c)
    bus = EmulatedI2CBus(clock)
    chip = EmulatedMPU9250(world, profile.imu, np.random.default_rng(seed))
    bus.attach(A, chip)
    return clock, bus, chip


def accel_counts(bus):
    return np.frombuffer(read_registers(bus, A, 0x3B, 6), ">i2")


def test_reset_values_are_zero_except_pwr_mgmt_1_and_who_am_i():
    _, bus, _ = make()
    for reg in regs.MAP:
        if reg.address in range(0x3A, 0x49) or reg.name.startswith("FIFO_"):
            continue  # status, data and FIFO registers move as soon as the chip samples
        expected = {"PWR_MGMT_1": 0x01, "WHO_AM_I": 0x71}.get(reg.name, 0x00)
        assert read_register(bus, A, reg.address) == expected, reg.name


def test_unknown_address_nacks():
    _, bus, _ = make()
    with pytest.raises(I2CNack) as info:
        bus.transfer(0x51, b"\x75", 1)
    assert info.value.address == 0x51


def test_an_address_with_no_register_is_acknowledged_reads_zero_and_ignores_writes():
    # PS-MPU-9250A-01 §7.4: the MPU-9250 acknowledges each byte of a transfer to its address; RM-MPU-9250A-00
    # §3 maps no register at 0x7F (after ZA_OFFSET_L, 0x7E) nor at 0x04..0x0C: such an address answers 0
    # and a write to it changes nothing.
    _, bus, _ = make()
    for address in (0x7F, 0x04, 0x0B):
        write_register(bus, A, address, 0x5A)  # acknowledged (no I2CNack)
        assert read_register(bus, A, address) == 0x00, hex(address)
    assert read_register(bus, A, 0x75) == 0x71  # WHO_AM_I, as before


def test_h_reset_restores_reset_values_and_clears_itself():
    _, bus, _ = make()
    write_register(bus, A, 0x1C, 0x18)
    write_register(bus, A, 0x6B, 0x80)
    assert read_register(bus, A, 0x1C) == 0x00
    assert read_register(bus, A, 0x6B) == 0x01


def test_read_only_registers_ignore_writes():
    _, bus, _ = make()
    write_register(bus, A, 0x75, 0x12)
    assert read_register(bus, A, 0x75) == 0x71


def test_data_registers_are_big_endian_signed_and_follow_full_scale():
    clock, bus, _ = make(attitude=Rotation.from_euler("x", 180, degrees=True))  # -Z up
    clock.sleep(0.01)
    assert accel_counts(bus).tolist() == [0, 0, -16384]
    write_register(bus, A, 0x1C, 0x08)  # ±4 g
    clock.sleep(0.01)
    assert accel_counts(bus).tolist() == [0, 0, -8192]


def test_temperature_register_encodes_the_world_temperature():
    clock, bus, _ = make({"mpu9250": {"temperature_c": 24.001168}})
    clock.sleep(0.01)
    raw = int(np.frombuffer(read_registers(bus, A, 0x41, 2), ">i2")[0])
    assert raw == 1002


def test_error_model_is_applied_as_the_profile_documents():
    profile = {"mpu9250": {"accel": {"scale_error": [0.0, 0.0, 0.02], "offset_mg": [10.0, 0.0, -20.0],
                                     "misalignment": [[1, 0, 0.01], [0, 1, 0], [0, 0, 1]]}}}
    clock, bus, _ = make(profile)
    clock.sleep(0.01)
    # f = (0, 0, 1) g: x = 0.01 misalignment + 10 mg offset; z = 1.02 - 0.020
    assert accel_counts(bus).tolist() == [round(16384 * 0.02), 0, round(16384 * 1.0)]


def test_noise_follows_density_and_filter_bandwidth():
    clock, bus, _ = make({"mpu9250": {"accel": {"noise_density_ug_per_rthz": 300.0}}})
    write_register(bus, A, 0x1D, 0x03)  # A_DLPF_CFG 3: 44.8 Hz
    samples = []
    for _ in range(3000):
        clock.sleep(0.001)
        samples.append(accel_counts(bus))
    sigma_counts = np.std(np.array(samples), axis=0)
    expected = 16384 * 300e-6 * np.sqrt(44.8)
    assert np.allclose(sigma_counts, expected, rtol=0.06)


def fifo_count(bus):
    h, low = read_registers(bus, A, 0x72, 2)
    return (h << 8) | low


def test_fifo_queues_frames_at_the_sample_rate():
    clock, bus, _ = make()
    write_register(bus, A, 0x19, 9)  # 100 Hz
    write_register(bus, A, 0x1A, 0x03)
    write_register(bus, A, 0x6A, 0x40)
    write_register(bus, A, 0x23, 0xF8)
    clock.sleep(0.1)
    count = fifo_count(bus)
    assert count % 14 == 0 and 9 * 14 <= count <= 11 * 14
    frame = np.frombuffer(read_registers(bus, A, 0x74, 14), ">i2")
    assert frame[2] == 16384  # accel Z first in register order, +Z up
    assert fifo_count(bus) == count - 14


def test_fifo_overflow_sets_the_flag_and_keeps_512_bytes():
    clock, bus, _ = make()
    write_register(bus, A, 0x1A, 0x03)
    write_register(bus, A, 0x6A, 0x40)
    write_register(bus, A, 0x23, 0xF8)
    clock.sleep(1.0)
    assert fifo_count(bus) == 512
    status = read_register(bus, A, 0x3A)
    assert status & 0x10
    assert not read_register(bus, A, 0x3A) & 0x10  # cleared by reading


def test_fifo_reset_empties_it():
    clock, bus, _ = make()
    write_register(bus, A, 0x1A, 0x03)
    write_register(bus, A, 0x6A, 0x40)
    write_register(bus, A, 0x23, 0x08)  # accel only: 6-byte frames
    clock.sleep(0.01)
    assert fifo_count(bus) % 6 == 0 and fifo_count(bus) > 0
    write_register(bus, A, 0x6A, 0x44)
    assert read_register(bus, A, 0x6A) == 0x40  # FIFO_RST clears itself
    assert fifo_count(bus) <= 6


def test_sleep_freezes_the_data_registers():
    clock, bus, chip = make(attitude=Rotation.identity())
    clock.sleep(0.01)
    write_register(bus, A, 0x6B, 0x40)  # SLEEP
    chip.world.rotate_to(Rotation.from_euler("x", 180, degrees=True), clock.now(), 0.0)
    clock.sleep(0.01)
    assert accel_counts(bus).tolist() == [0, 0, 16384]
    write_register(bus, A, 0x6B, 0x01)
    clock.sleep(0.01)
    assert accel_counts(bus).tolist() == [0, 0, -16384]


def test_each_transaction_costs_its_bit_time():
    clock, bus, _ = make()
    t0 = clock.now()
    read_registers(bus, A, 0x3B, 14)
    # address + register, then address + 14 bytes: 17 bytes of 9 bits and start/stop, at 400 kHz
    assert clock.now() - t0 == pytest.approx((17 * 9 + 2) / 400e3)


def test_an_empty_fifo_reads_the_last_byte_read_from_it_until_new_data_arrives():
    # MPU-9250 register map, register 116 (FIFO_R_W): "If the FIFO buffer is empty, reading this register
    # will return the last byte that was read from the FIFO until new data is available."
    clock, bus, _ = make()
    write_register(bus, A, 0x19, 9)  # 100 Hz
    write_register(bus, A, 0x1A, 0x03)
    write_register(bus, A, 0x6A, 0x40)  # FIFO_EN
    write_register(bus, A, 0x23, 0x08)  # accelerometer only: 6-byte frames
    clock.sleep(0.015)  # one frame
    assert fifo_count(bus) == 6
    frame = read_registers(bus, A, 0x74, 6)
    assert frame[4:6] == (16384).to_bytes(2, "big")  # accel Z, +Z up: the last byte popped is 0x00
    tail = read_registers(bus, A, 0x74, 4)  # the FIFO is empty now
    assert tail == bytes([frame[-1]]) * 4
    write_register(bus, A, 0x74, 0x5A)  # a byte written into the FIFO is new data
    assert read_registers(bus, A, 0x74, 3) == bytes([0x5A] * 3)
