"""The emulated MPU-9250's samples made ahead in blocks are the samples made drain by drain, byte for byte.

Each sample is the unit's error model at its own time and index (RM-MPU-9250A-00 §4.17: the data registers and
the FIFO take one sample per sample-clock period, whatever the host reads): so how far ahead the emulator works
them out must not show. A recording's drains are run against two benches of the same seed, one making its
samples ahead (drivers/emulated/mpu9250_ahead.py) and one making only those each drain asks for, across block
boundaries, a register write that changes the full scale, a turn, a knock on the jig and a new air temperature;
every FIFO byte must agree.
"""

import numpy as np
import pytest

from drivers.emulated import mpu9250_ahead
from fixtures import DEFAULT_PROFILE, PROFILES_DIR
from fixtures.emulated_bench import build_emulated_bench
from fixtures.profile import load_profile

# MPU-9250 registers (RM-MPU-9250A-00 §4), by number as a client writes them
CONFIG, GYRO_CONFIG, ACCEL_CONFIG, FIFO_EN, USER_CTRL, PWR_MGMT_1, FIFO_COUNTH, FIFO_R_W = (
    0x1A, 0x1B, 0x1C, 0x23, 0x6A, 0x6B, 0x72, 0x74)
DLPF_41_HZ, FIFO_ON, QUEUE_ALL_SENSORS = 0x03, 0x40, 0xF8  # DLPF_CFG 3: a 1 kHz sample clock (§4.5, §4.6)
DRAIN_S = 0.01


class Drains:
    """A host draining the FIFO of one bench's MPU-9250 every 10 ms, the bench's world moved on cue."""

    def __init__(self, profile_path, ahead: bool):
        self.bench = build_emulated_bench(load_profile(profile_path), seed=11, start_time=1000.0)
        self.mpu = self.bench.imu
        if not ahead:  # no truth known ahead: only the samples each drain asks for are made
            self.mpu.truth_key = lambda first, stop: None
        self.made = 0
        make = self.mpu.make_frames

        def counting(first, stop):
            self.made += 1
            return make(first, stop)

        self.mpu.make_frames = counting
        self.fifo = b""
        for register, value in ((PWR_MGMT_1, 0x00), (CONFIG, DLPF_41_HZ), (FIFO_EN, QUEUE_ALL_SENSORS),
                                (USER_CTRL, FIFO_ON)):
            self.write(register, value)

    def write(self, register: int, value: int) -> None:
        self.mpu.transaction(bytes([register, value]), 0, self.bench.clock.now())

    def drain(self) -> None:
        self.bench.clock.advance(DRAIN_S)
        now = self.bench.clock.now()
        count = int.from_bytes(self.mpu.transaction(bytes([FIFO_COUNTH]), 2, now), "big")
        self.fifo += self.mpu.transaction(bytes([FIFO_R_W]), count, now)

    def run(self, seconds: float, cues: dict) -> None:
        for k in range(round(seconds / DRAIN_S)):
            if k in cues:
                cues[k](self)
            self.drain()


CUES = {
    60: lambda d: d.write(GYRO_CONFIG, 0x08),  # ±500 °/s from here
    75: lambda d: d.write(ACCEL_CONFIG, 0x08),  # ±4 g
    130: lambda d: d.bench.world.turn(np.radians([0.0, 40.0, 0.0]), d.bench.clock.now(), 0.35),
    205: lambda d: d.bench.world.bump(d.bench.clock.now() + 0.03, duration_s=0.2),
    260: lambda d: d.bench.world.set_air_c(31.0, d.bench.clock.now()),
    290: lambda d: d.bench.chamber.set_point_c(40.0),  # the chamber's air again, ramping from here
}


# the second: slow noise, tempcos, a die lagging behind the chamber's air, made ahead too (the die makes again the
# points past a change of the air: fixtures.thermal), through the console's air (cue 260) and a chamber's ramp
# (cue 290) under the lag
@pytest.mark.parametrize(("profile", "blocks_fraction"), [(DEFAULT_PROFILE, 0.2),
                                                          (PROFILES_DIR / "characterised.toml", 0.2)],
                         ids=["default", "characterised"])
def test_samples_made_ahead_are_the_samples_made_drain_by_drain(profile, blocks_fraction):
    ahead, plain = Drains(profile, ahead=True), Drains(profile, ahead=False)
    for drains in (ahead, plain):
        drains.run(3.6, CUES)  # 3600 samples: seven blocks of 512 and the cues between them
    assert len(ahead.fifo) == len(plain.fifo) == 3599 * 14  # the first sample came before the FIFO was on
    assert ahead.fifo == plain.fifo
    assert ahead.mpu.samples_made == plain.mpu.samples_made
    assert ahead.mpu.registers == plain.mpu.registers
    assert plain.made >= 360  # at least one per drain
    assert ahead.made < plain.made * blocks_fraction  # drains served from a block: the test covers the block path


def test_a_block_is_dropped_when_a_register_write_changes_the_samples():
    # ACCEL_CONFIG's full scale changes the counts of every later sample (RM-MPU-9250A-00 §4.7): the samples
    # after the write are at ±4 g, not the ±2 g of the block made before it
    drains = Drains(DEFAULT_PROFILE, ahead=True)
    drains.run(0.05, {})
    before = np.frombuffer(drains.fifo, ">i2").reshape(-1, 7)
    drains.fifo = b""
    drains.write(ACCEL_CONFIG, 0x08)
    drains.drain()
    drains.drain()  # the first drain may hold samples made before the write
    after = np.frombuffer(drains.fifo, ">i2").reshape(-1, 7)[-10:]
    up = np.argmax(np.abs(before[:, 0:3].mean(axis=0)))  # the axis that reads gravity
    assert after[:, up].mean() == pytest.approx(before[:, up].mean() / 2, rel=0.05)
    assert mpu9250_ahead.AHEAD_SAMPLES > 20  # so the write fell within a block made ahead
