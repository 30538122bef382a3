"""The unit's wiring goes into the run metadata with its parts and comes back out of it for a replay."""

import json

import numpy as np
import pytest

import procedures
from bench.config.wiring import DEFAULT_IMU_PART, DEFAULT_LIGHT_PART, DEFAULT_MAGNETOMETER_PART, FaceWiring, UnitWiring
from bench.devices import parts
from bench.log.replay import faces_from_wiring, unit_from_wiring
from bench.log.values import LogValueError, run_wiring
from bench.run.session import replay_metadata
from tests.devices import lis3mdl_chip as chip

UNIT = UnitWiring(0x69, 0x71, (FaceWiring("+X", np.array([1.0, 0.0, 0.0]), 2),
                               FaceWiring("-Z", np.array([0.0, 0.0, -1.0]), 5)), magnetometer_part="lis3mdl")


@pytest.fixture
def lis3mdl():
    parts.register(chip.PART)
    yield chip.PART
    del parts.PARTS[chip.PART.name]


def _round_trip(unit: UnitWiring) -> UnitWiring:
    meta = replay_metadata(procedures.get("record"), None, unit)
    return unit_from_wiring(run_wiring(meta, "run.mcap: the run metadata"))


def _same(a: UnitWiring, b: UnitWiring) -> bool:
    return (a.imu_address, a.mux_address, a.imu_part, a.magnetometer_part) == \
        (b.imu_address, b.mux_address, b.imu_part, b.magnetometer_part) and \
        [(f.name, f.normal_body.tolist(), f.mux_channel, f.part) for f in a.faces] == \
        [(f.name, f.normal_body.tolist(), f.mux_channel, f.part) for f in b.faces]


def test_the_wiring_and_its_parts_survive_the_run_metadata(lis3mdl):
    assert _same(_round_trip(UNIT), UNIT)
    assert _round_trip(UNIT).magnetometer_part == "lis3mdl"


def test_a_log_written_before_the_parts_replays_on_the_default_parts():
    old = {"imu_address": 104, "mux_address": 112,
           "faces": [{"face": "+X", "normal_body": [1.0, 0.0, 0.0], "mux_channel": 0}]}
    unit = unit_from_wiring(run_wiring({"wiring": json.dumps(old)}, "w"))
    assert (unit.imu_part, unit.magnetometer_part) == (DEFAULT_IMU_PART, DEFAULT_MAGNETOMETER_PART)
    assert [f.part for f in faces_from_wiring(old)] == [DEFAULT_LIGHT_PART]


@pytest.mark.parametrize("change, words", [
    (("magnetometer_part", "lis3mdl"), 'wiring has magnetometer_part "lis3mdl" (expected a registered magnetometer '
                                       "part (ak8963))"),
    (("imu_part", "ak8963"), 'wiring has imu_part "ak8963" (expected a registered IMU part (mpu9250))'),
    (("imu_part", 7), "wiring has imu_part 7 (expected text of at most 200 characters)"),
])
def test_a_part_the_bench_does_not_have_is_one_sentence(change, words):
    meta = replay_metadata(procedures.get("record"), None, UnitWiring())
    wiring = {**json.loads(meta["wiring"]), change[0]: change[1]}
    with pytest.raises(LogValueError) as raised:
        run_wiring({"wiring": json.dumps(wiring)}, "run.mcap: the run metadata")
    assert words in str(raised.value) and str(raised.value).endswith("not written by adcs-bench")


def test_a_face_s_part_is_checked_too(lis3mdl):
    meta = replay_metadata(procedures.get("record"), None, UNIT)
    wiring = json.loads(meta["wiring"])
    wiring["faces"][1]["part"] = "bh1750"
    with pytest.raises(LogValueError, match=r'wiring has faces\[1\].part "bh1750" \(expected a registered light '
                                            r"sensor part \(tcs34725\)\)"):
        run_wiring({"wiring": json.dumps(wiring)}, "w")
