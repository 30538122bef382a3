"""The emulated chips' fast paths give what their slow paths give, byte for byte and side effect for side effect.

- A burst read of the AK8963 is one slice per run of addresses; the datasheet defines it byte by byte (AKM
  AK8963 datasheet §7.2: the address is incremented after each byte, 0CH -> 00H in the data area and
  12H -> 10H in the fuse ROM; §8.3.2/§8.3.4: reading HXL..HZH clears DRDY and DOR, the data are protected
  until ST2 is read). So a burst must equal the same bytes read one at a time.
- A burst read of the MPU-9250 is one slice around the registers whose reads do more (INT_STATUS and
  I2C_MST_STATUS cleared on read, FIFO_COUNTH/L, FIFO_R_W popping the FIFO; RM-MPU-9250A-00 §4.22, §4.38,
  §4.39): the same again against single-byte reads.
- The I2C master skips the cycles that would change nothing: the FIFO and EXT_SENS_DATA must be those of a
  master that runs every cycle in full (RM-MPU-9250A-00 §4.13: the slaves are accessed at the sample rate).
- A drain's frames are worked out together: each must be the error model's counts for its sensor.
- The master's cycle times are worked out as Python floats: the sample clock's times as numpy makes them.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drivers import mpu9250_registers
from drivers.emulated.ak8963 import EmulatedAK8963
from drivers.emulated.mpu9250 import EmulatedMPU9250
from drivers.emulated.noise import SensorNoise
from drivers.emulated.register_device import RegisterDevice
from fixtures.profile import parse_profile
from fixtures.world import EmulatedWorld

# AK8963 registers and values (datasheet §8.1, §8.3)
ST1, HXL, ST2, CNTL1, ASTC, ASAZ = 0x02, 0x03, 0x09, 0x0A, 0x0C, 0x12
CONTINUOUS_100HZ_16BIT, FUSE_ROM = 0x16, 0x0F
# MPU-9250 registers (RM-MPU-9250A-00), by number as a client uses them
SMPLRT_DIV, CONFIG, GYRO_CONFIG, ACCEL_CONFIG, FIFO_EN = 0x19, 0x1A, 0x1B, 0x1C, 0x23
SLV0_ADDR, SLV4_ADDR, SLV4_CTRL, I2C_MST_STATUS, INT_STATUS = 0x25, 0x31, 0x34, 0x36, 0x3A
EXT_SENS_DATA_00, I2C_MST_DELAY_CTRL, USER_CTRL, PWR_MGMT_1, FIFO_COUNTH, FIFO_R_W = 0x49, 0x67, 0x6A, 0x6B, 0x72, 0x74
XG_OFFSET_H, I2C_MST_CTRL = 0x13, 0x24
FIFO_ON, I2C_MST_EN = 0x40, 0x20
NOISY = {"ak8963": {"noise_uT": 0.4, "hard_iron_uT": [12.0, -8.0, 5.0], "asa": [176, 128, 64]},
         "mpu9250": {"accel": {"scale_error": [0.01, -0.02, 0.005], "offset_mg": [25.0, -40.0, 55.0],
                               "noise_density_ug_per_rthz": 300.0},
                     "gyro": {"bias_dps": [0.8, -1.2, 0.3], "noise_density_dps_per_rthz": 0.01}}}


def ak8963():
    profile = parse_profile(NOISY, "test")
    world = EmulatedWorld(None, lab_field_uT=profile.magnetometer.lab_field_uT)
    return EmulatedAK8963(world, profile.magnetometer, np.random.default_rng(7))


def ak8963_in(state: str) -> tuple[EmulatedAK8963, float]:
    """An AK8963 and the time to read it at: with a measurement ready, with one overrun (DOR), part-way through
    a read with a newer measurement held back for ST2, or in fuse-ROM mode."""
    ak = ak8963()
    if state == "fuse-rom":
        ak.transaction(bytes([CNTL1, FUSE_ROM]), 0, 0.0)
        return ak, 0.001
    ak.transaction(bytes([CNTL1, CONTINUOUS_100HZ_16BIT]), 0, 0.0)
    if state == "ready":
        return ak, 0.0105
    if state == "overrun":
        return ak, 0.0305
    ak.transaction(bytes([HXL]), 2, 0.0105)  # HXL, HXH read: the next measurement waits for ST2
    return ak, 0.0305


def byte_by_byte(device: RegisterDevice, start: int, length: int, now: float) -> bytes:
    """``length`` single-byte reads, the first from ``start``, each further one continuing at the pointer."""
    data = device.transaction(bytes([start]), 1, now)
    for _ in range(length - 1):
        data += device.transaction(b"", 1, now)
    return data


def one_byte_reads(device: RegisterDevice, start: int, length: int, now: float) -> bytes:
    """The chip's own one-byte definition: ``read_byte`` at the pointer, then ``next_pointer``."""
    device.transaction(bytes([start]), 0, now)
    data = bytearray()
    for _ in range(length):
        data.append(device.read_byte(device.pointer))
        device.pointer = device.next_pointer(device.pointer)
    return bytes(data)


@pytest.mark.parametrize("state", ["ready", "overrun", "held", "fuse-rom"])
@pytest.mark.parametrize("start", range(0x00, 0x15))
def test_an_ak8963_burst_gives_the_bytes_and_side_effects_of_reading_byte_by_byte(state, start):
    for length in (1, 2, 7, 8, 11, 14, 27):  # into and across ST2, the 0CH -> 00H and 12H -> 10H wraps
        for reference_read in (byte_by_byte, one_byte_reads):
            (burst, at), (reference, _) = ak8963_in(state), ak8963_in(state)
            data = burst.transaction(bytes([start]), length, at)
            assert data == reference_read(reference, start, length, at), (length, reference_read.__name__)
            assert burst.quiet_state() == reference.quiet_state()  # registers, pointer, read under way, held data
            for later in (at, at + 0.05):  # and what a host sees afterwards: ST1..ST2 now, after more measurements
                assert burst.transaction(bytes([ST1]), 8, later) == reference.transaction(bytes([ST1]), 8, later)


def test_a_burst_across_st2_and_the_wrap_shows_the_measurement_st2_released():
    # §8.3.4: a measurement made while the host was reading is latched when ST2 is read; a burst that goes on
    # past ST2 and wraps (ASTC -> WIA) reads ST1 and HXL..HZH of that measurement.
    ak, at = ak8963_in("held")
    data = ak.transaction(bytes([HXL]), 2 * (ASTC + 1), at)  # HXL..ASTC, WIA..ASTC, WIA..HXH
    first_pass, second_pass = data[:ASTC + 1 - HXL], data[ASTC + 1 - HXL:]
    held_h, released_h = first_pass[:6], second_pass[HXL:HXL + 6]
    assert second_pass[ST1] & 0x01  # DRDY: the released measurement is new data
    assert released_h != held_h


def test_an_ak8963_read_wrapping_0xff_to_0x00_is_byte_by_byte_too():
    burst, reference = ak8963(), ak8963()
    assert burst.transaction(bytes([0xFE]), 6, 0.0) == byte_by_byte(reference, 0xFE, 6, 0.0)


def test_the_ak8963_s_measurements_are_the_error_model_with_one_noise_draw_each_in_order():
    # m = soft_iron · B_body + hard_iron + noise (fixtures/profile.py), put on the chip's axes (HX = m_y, HY = m_x,
    # HZ = −m_z) and divided by 0.15 µT/LSB and the fuse ROM's adjustment (ASA − 128)/256 + 1 (AK8963 datasheet
    # §8.3.11), each measurement's noise the generator's next normal(0, noise_uT, 3), one measurement after
    # another in continuous measurement mode 2, 100 Hz (§6.4): the noise is drawn in blocks, and must be those
    # numbers in that order
    ak = ak8963()
    ak.transaction(bytes([CNTL1, CONTINUOUS_100HZ_16BIT]), 0, 0.0)
    reference = np.random.default_rng(7)
    model = ak.model
    truth = model.soft_iron @ ak.world.field_body_uT(0.0) + model.hard_iron_uT
    adjustment = (np.asarray(model.asa) - 128) / 256 + 1
    for k in range(1, 600):  # more measurements than one block of draws
        got = ak.transaction(bytes([ST1]), 8, k * 0.01 + 0.0005)
        m = truth + reference.normal(0.0, model.noise_uT, 3)
        expected = np.round(np.array([m[1], m[0], -m[2]]) / 0.15 / adjustment)
        assert got[0] & 0x01 and got[0] & 0x02 == 0, k  # DRDY, no overrun: each measurement read once
        assert np.frombuffer(got[1:7], "<i2").tolist() == expected.tolist(), k



class FieldOnly:
    """A world that gives only the field (no ``steady_field_key``): the twin then compares the field itself."""

    def __init__(self, world: EmulatedWorld):
        self.world = world

    def field_body_uT(self, t: float) -> np.ndarray:
        return self.world.field_body_uT(t)


def test_the_ak8963_measures_the_world_s_field_whether_or_not_the_world_keys_it():
    # the same measurements (datasheet §6.4: continuous mode 2, 100 Hz) from a world that says when its field
    # stays the same and from one that does not, through a turn, a new lab field and one altered in place
    keyed, plain = ak8963(), ak8963()
    plain.world = FieldOnly(keyed.world)
    world = keyed.world
    world.lab_field_uT = np.array([0.0, 0.0, 40.0])
    for ak in (keyed, plain):
        ak.transaction(bytes([CNTL1, CONTINUOUS_100HZ_16BIT]), 0, 0.0)
    ends, got = [], []  # the last measurement before each change, and the very last
    for k in range(1, 400):
        if k in (100, 200, 300):
            ends.append(np.frombuffer(got[0][1:7], "<i2").astype(int))
        if k == 100:
            world.rotate_to(Rotation.from_euler("x", 90, degrees=True), 1.0, 0.5)  # a turn from 1.0 s to 1.5 s
        elif k == 200:
            world.lab_field_uT = np.array([10.0, 30.0, -20.0])
        elif k == 300:
            world.lab_field_uT[2] = 45.0  # in place
        got = [ak.transaction(bytes([ST1]), 8, k * 0.01 + 0.0005) for ak in (keyed, plain)]
        assert got[0] == got[1], k
    ends.append(np.frombuffer(got[0][1:7], "<i2").astype(int))
    for before, after in zip(ends, ends[1:], strict=False):  # each change moved the field by tens of µT
        assert np.abs(after - before).max() > 60, (before, after)


def mpu9250(master: bool = False, device=None):
    """An awake MPU-9250 at 1 kHz with its FIFO queueing every sensor, a gyro offset, noise; with the I2C
    master on, slave 0 reading the AK8963's ST1..ST2 every sample into the FIFO, slave 1 a missing address."""
    profile = parse_profile(NOISY, "test")
    world = EmulatedWorld(None, lab_field_uT=profile.magnetometer.lab_field_uT)
    mpu = EmulatedMPU9250(world, profile.imu, np.random.default_rng(3))
    ak = device if device is not None else EmulatedAK8963(world, profile.magnetometer, np.random.default_rng(4))
    mpu.attach_auxiliary(0x0C, ak)
    writes = [(PWR_MGMT_1, 0x00), (CONFIG, 0x01), (SMPLRT_DIV, 0x00), (GYRO_CONFIG, 0x08), (ACCEL_CONFIG, 0x10),
              (XG_OFFSET_H, 0x01), (XG_OFFSET_H + 1, 0x20), (FIFO_EN, 0xF9 if master else 0xF8),
              (USER_CTRL, FIFO_ON | (I2C_MST_EN if master else 0))]
    if master:
        writes += [(SLV4_ADDR, 0x0C), (SLV4_ADDR + 1, CNTL1), (SLV4_ADDR + 2, CONTINUOUS_100HZ_16BIT),
                   (SLV4_CTRL, 0x80), (SLV0_ADDR, 0x8C), (SLV0_ADDR + 1, ST1), (SLV0_ADDR + 2, 0x88),
                   (SLV0_ADDR + 3, 0x8D), (SLV0_ADDR + 4, 0x00), (SLV0_ADDR + 5, 0x81)]  # slave 1: nobody at 0x0D
    for t, (register, value) in enumerate(writes):
        mpu.transaction(bytes([register, value]), 0, t * 1e-4)
    return mpu


@pytest.mark.parametrize("start", range(0x30, 0x78))
def test_an_mpu9250_burst_gives_the_bytes_and_side_effects_of_reading_byte_by_byte(start):
    # INT_STATUS and I2C_MST_STATUS clear on read, FIFO_COUNTH/L report the count, FIFO_R_W pops the FIFO and
    # keeps the address (a burst from before it reads the FIFO on from there)
    for length in (1, 2, 5, 16, 40):
        burst, reference = mpu9250(master=True), mpu9250(master=True)
        data = burst.transaction(bytes([start]), length, 0.0123)
        assert data == byte_by_byte(reference, start, length, 0.0123), length
        assert burst.registers == reference.registers and burst.fifo == reference.fifo
        assert burst.pointer == reference.pointer
        assert burst.transaction(bytes([FIFO_R_W]), 3, 0.0123) == reference.transaction(bytes([FIFO_R_W]), 3, 0.0123)
        assert burst.transaction(b"", 2, 0.0123) == reference.transaction(b"", 2, 0.0123)  # on from the pointer


class FullCycles:
    """The AK8963 without ``quiet_state``: the master runs every cycle with it in full."""

    def __init__(self, ak: EmulatedAK8963):
        self.ak, self.transactions = ak, 0

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        self.transactions += 1
        return self.ak.transaction(write, read_length, now)


class Counted(EmulatedAK8963):
    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        self.transactions = getattr(self, "transactions", 0) + 1
        return super().transaction(write, read_length, now)


def test_the_i2c_master_skipping_idle_cycles_fills_the_fifo_as_every_cycle_run_in_full():
    profile = parse_profile(NOISY, "test")
    world = EmulatedWorld(None, lab_field_uT=profile.magnetometer.lab_field_uT)
    full = FullCycles(EmulatedAK8963(world, profile.magnetometer, np.random.default_rng(4)))
    counted = Counted(world, profile.magnetometer, np.random.default_rng(4))
    skipping, reference = mpu9250(True, counted), mpu9250(True, full)
    schedule = [0.0037, 0.0112, 0.0113, 0.0125, 0.014, 0.0185, 0.02, 0.0375, 0.05, 0.08, 0.3, 0.3004, 0.31, 0.6,
                0.6001, 0.6025, 0.605, 0.61]
    for i, t in enumerate(schedule):
        if i == 9:  # slave 0 delayed to every 3rd sample, then back; slave 4 writes again
            for mpu in (skipping, reference):
                mpu.transaction(bytes([I2C_MST_DELAY_CTRL, 0x01]), 0, t)
                mpu.transaction(bytes([SLV4_CTRL, 0x82]), 0, t)
        if i == 12:
            for mpu in (skipping, reference):
                mpu.transaction(bytes([I2C_MST_DELAY_CTRL, 0x00]), 0, t)
        assert skipping.transaction(bytes([I2C_MST_STATUS]), 1, t) == reference.transaction(
            bytes([I2C_MST_STATUS]), 1, t)  # slave 1's NACK set again after each clearing read
        assert skipping.transaction(bytes([FIFO_COUNTH]), 2, t) == reference.transaction(bytes([FIFO_COUNTH]), 2, t)
        assert skipping.fifo == reference.fifo and skipping.registers == reference.registers
        skipping.fifo.clear()
        reference.fifo.clear()
    assert counted.quiet_state() == full.ak.quiet_state()
    assert counted.transactions < full.transactions / 2  # most cycles skipped: the test covers the fast path


class SteadyTruth:
    """A unit at rest: the same specific force, rate and temperature at every sample."""

    force_g, rate_dps, temp_c = np.array([0.31, -0.52, 0.79]), np.array([1.5, -2.25, 0.75]), 24.0

    def imu_truth(self, t):
        n = len(t)
        return np.tile(self.force_g, (n, 1)), np.tile(self.rate_dps, (n, 1)), np.full(n, self.temp_c)


def test_the_fifo_frames_are_each_sensor_s_error_model_counts():
    # counts = round(S · (diag(1 + scale_error) · misalignment · x + offset + n) + shift), clipped to int16
    # (fixtures/profile.py); the gyro shift X_OFFS_USR · 4 / 2^FS_SEL LSB (RM-MPU-9250A-00 §4.3), the
    # temperature (T − 21 °C) · 333.87 LSB/°C (§4.23); n each sensor's noise stream by sample index
    profile = parse_profile(NOISY, "test").imu
    mpu = EmulatedMPU9250(SteadyTruth(), profile, np.random.default_rng(5))
    for t, (register, value) in enumerate([(PWR_MGMT_1, 0x00), (CONFIG, 0x01), (GYRO_CONFIG, 0x08),
                                           (ACCEL_CONFIG, 0x10), (XG_OFFSET_H, 0x01), (XG_OFFSET_H + 1, 0x20),
                                           (FIFO_EN, 0xF8), (USER_CTRL, FIFO_ON)]):
        mpu.transaction(bytes([register, value]), 0, t * 1e-4)
    mpu.fifo.clear()
    frames = b""
    for t in (0.0107, 0.0243, 0.0361):  # drains of 10, 14 and 12 samples
        count = int.from_bytes(mpu.transaction(bytes([FIFO_COUNTH]), 2, t), "big")
        frames += mpu.transaction(bytes([FIFO_R_W]), count, t)
    counts = np.frombuffer(frames, dtype=">i2").reshape(-1, 7).astype(float)
    n = len(counts)
    first = mpu.samples_made - n  # the drained samples are the newest n
    times = np.zeros(n)  # the white noise depends on the index alone; the profile has no slow noise
    accel_noise = SensorNoise(mpu.noise_seed, 0, profile.accel.noise_density).at(first, times, 1000.0, 218.1)
    gyro_noise = SensorNoise(mpu.noise_seed, 1, profile.gyro.noise_density).at(first, times, 1000.0, 184.0)
    truth = SteadyTruth()  # ±8 g, A_DLPF_CFG 0: 218.1 Hz; DLPF_CFG 1: 184 Hz, 1 kHz

    def model(sensor, x, lsb, shift, noise):
        ideal = lsb * (np.tile(x, (n, 1)) @ sensor.gain.T + sensor.offset + noise) + shift
        return np.clip(np.round(ideal), -32768, 32767)

    assert np.array_equal(counts[:, 0:3], model(profile.accel, truth.force_g, 4096, 0.0, accel_noise))
    gyro_shift = np.array([0x0120 * 4 / 2, 0, 0])  # X_OFFS_USR = 0x0120 at FS_SEL 1
    assert np.array_equal(counts[:, 4:7], model(profile.gyro, truth.rate_dps, 65.5, gyro_shift, gyro_noise))
    assert np.all(counts[:, 3] == np.round((truth.temp_c - 21.0) * 333.87))


class WrappingChip(RegisterDevice):
    """A register-pointer chip of the test's own: the pointer wraps 05H -> 02H, and reading 03H pops a queue."""

    def __init__(self):
        super().__init__(mpu9250_registers.MAP)  # any map: the registers are set below
        self.registers[0:8] = bytes(range(0x10, 0x18))
        self.queue = list(range(0x40, 0x60))

    def next_pointer(self, address: int) -> int:
        return 0x02 if address == 0x05 else super().next_pointer(address)

    def read_byte(self, address: int) -> int:
        return self.queue.pop(0) if address == 0x03 else super().read_byte(address)


@pytest.mark.parametrize("start", [0x00, 0x02, 0x04, 0x05, 0x06, 0xFD])
def test_a_register_device_burst_follows_next_pointer_and_read_byte_as_byte_by_byte(start):
    burst, reference = WrappingChip(), WrappingChip()
    data = burst.transaction(bytes([start]), 13, 0.0)
    assert data == byte_by_byte(reference, start, 13, 0.0)
    assert burst.pointer == reference.pointer and burst.queue == reference.queue


@pytest.mark.parametrize("origin", [0.0, 1000.0, 1.8e9 + 0.123456789, 1765990000.000313])
@pytest.mark.parametrize("rate_hz", [1000.0, 500.0, 1000.0 / 3, 3.90625, 8000.0])
def test_the_master_s_cycle_times_are_the_sample_clock_s_times_as_numpy_makes_them(origin, rate_hz):
    mpu = EmulatedMPU9250(EmulatedWorld(None), parse_profile({}, "test").imu, np.random.default_rng(0))
    mpu._tick_origin_s, mpu._tick_period_s = origin, 1.0 / rate_hz
    for first, stop in ((0, 1), (0, 10), (123_456, 123_476), (10**9, 10**9 + 3), (5, 5)):
        times = mpu._tick_list(first, stop)
        assert all(type(t) is float for t in times)
        assert times == mpu._tick_times(first, stop).tolist()  # the same floats, bit for bit


def test_the_master_s_fifo_offsets_kept_between_drains_are_those_worked_out_afresh():
    # FIFO_EN's slave bits and I2C_MST_CTRL's SLV_3_FIFO_EN turned on and off, slaves enabled with new lengths
    # (a new allocation), disabled (the allocation kept), all disabled (dropped) and I2C_MST_RST (made afresh)
    mpu = mpu9250(master=True)
    master, t = mpu.master, 0.01
    steps = [(FIFO_EN, 0xF8), (FIFO_EN, 0xFB), (I2C_MST_CTRL, 0x20), (SLV0_ADDR + 2, 0x83), (SLV0_ADDR + 5, 0x00),
             (SLV0_ADDR + 5, 0x84), (SLV0_ADDR + 8, 0x8C), (SLV0_ADDR + 11, 0x82), (FIFO_EN, 0xF9),
             (I2C_MST_CTRL, 0x00), (SLV0_ADDR + 2, 0x00), (SLV0_ADDR + 5, 0x00), (SLV0_ADDR + 11, 0x00),
             (SLV0_ADDR + 2, 0x88), (FIFO_EN, 0xF9), (USER_CTRL, FIFO_ON | I2C_MST_EN | 0x02)]  # 0x02: I2C_MST_RST
    seen = set()
    for register, value in steps:
        mpu.transaction(bytes([register, value]), 0, t)
        for _ in range(2):  # the second from what the first kept
            t += 0.0015
            mpu.transaction(bytes([FIFO_COUNTH]), 2, t)  # the samples made, the master's cycles run
            assert master.fifo_offsets() == master._work_out_fifo_offsets()
        seen.add(master.fifo_offsets())
        mpu.fifo.clear()
    assert len(seen) >= 4  # the steps changed the offsets
