"""The two-process emulator's console moves the served unit as the technician's hands would (issue 15, "The
emulated unit": "console commands for the two-process emulator (`turn AXIS DEG [SECONDS]`, `tumble SECONDS`)"):
typed to `bench emulate --serve buspirate`, a turn and a tumble change what the IMU and the magnetometer read
over the Bus Pirate's pty, as the world's model says (the profile's m = soft_iron · B_body + hard_iron_uT).
Wall-clock time: the served emulator cannot share a test's clock."""

import time

import numpy as np
import pytest

from bench.config.station import load_station
from bench.devices.parts import PARTS, reach_magnetometer
from bench.run.real_bench import RealBench
from drivers.mpu9250 import ImuConfig
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from tests.links import Emulator

SETTLE_S = 3.0  # a pose's turn (2 s) and some


@pytest.fixture
def served(tmp_path):
    emulator = Emulator(tmp_path, serve=("buspirate",))
    station = load_station(emulator.station)
    bench = RealBench(station)
    unit = station.unit
    imu = PARTS[unit.imu_part].driver(bench.bus, bench.clock, unit.imu_address)
    imu.reset()
    imu.configure(ImuConfig())
    mag = reach_magnetometer(PARTS[unit.magnetometer_part], imu, bench.bus, bench.clock, unit.magnetometer_path)
    mag.read_sensitivity_adjustment()  # the fuse ROM's ASA, as the bench's bring-up reads it
    mag.start_continuous(100.0)
    yield emulator, imu, mag
    bench.close()
    emulator.stop()


def accel_g(imu, samples=20):
    return np.mean([imu.accel_g(imu.read_counts())[0] for _ in range(samples)], axis=0)


def field_body_uT(mag, samples=10):
    """The magnetometer's readings with the profile's hard and soft iron taken out: the field in the body."""
    readings = []
    while len(readings) < samples:
        reading = mag.read()
        if reading is not None and not reading.overflow:
            readings.append(reading.field_uT)
        time.sleep(0.01)
    truth = load_profile(DEFAULT_PROFILE).magnetometer
    return np.linalg.solve(np.asarray(truth.soft_iron), np.mean(readings, axis=0) - truth.hard_iron_uT)


def test_a_console_turn_turns_what_the_imu_and_the_magnetometer_read_over_the_link(served):
    emulator, imu, mag = served
    assert emulator.command("pose +Z up").startswith("ok pose +Z up")
    time.sleep(SETTLE_S)
    before_g, before_uT = accel_g(imu), field_body_uT(mag)
    assert before_g == pytest.approx([0.0, 0.0, 1.0], abs=0.1)  # the profile's accelerometer errors: < 0.1 g
    lab_uT = load_profile(DEFAULT_PROFILE).magnetometer.lab_field_uT
    assert before_uT == pytest.approx(lab_uT, abs=1.0)  # +Z up: the body's axes are the lab's
    assert emulator.command("turn x 90 2").startswith("ok turn x 90 deg over 2 s")
    rates = []
    deadline = time.monotonic() + 2.5
    while time.monotonic() < deadline:
        rates.append(imu.gyro_dps(imu.read_counts())[0])
    assert np.max(np.array(rates)[:, 0]) > 30.0  # the turn about +x, seen by the gyro (its peak: 90 °/s)
    time.sleep(1.0)
    after_g, after_uT = accel_g(imu), field_body_uT(mag)
    assert after_g == pytest.approx([0.0, 1.0, 0.0], abs=0.1)  # lab up, seen from a body turned +90° about x
    assert after_uT[0] == pytest.approx(before_uT[0], abs=1.0)  # the turn's axis keeps its component
    assert after_uT[1:] == pytest.approx([before_uT[2], -before_uT[1]], abs=1.0)  # the others turn by 90°


def test_a_console_tumble_turns_the_unit_through_many_orientations_over_the_link(served):
    emulator, imu, _ = served
    assert emulator.command("tumble 4").startswith("ok tumble 4 s")
    ups = []
    deadline = time.monotonic() + 4.0
    while time.monotonic() < deadline:
        ups.append(imu.accel_g(imu.read_counts())[0])
    ups = np.array(ups) / np.linalg.norm(ups, axis=1, keepdims=True)
    assert np.min(ups @ ups[0]) < 0.5  # "up" moved more than 60° from where it began
