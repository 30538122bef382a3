"""The unit's wiring names the part at each place: station files and profiles say it, strictly."""

import numpy as np
import pytest

from bench.config.station import load_station
from bench.devices import parts
from bench.devices.capabilities import Imu, LightSensor, Magnetometer
from bench.errors import ConfigError
from fixtures import DATA_DIR, DEFAULT_PROFILE
from fixtures.emulated_bench import build_emulated_bench
from fixtures.profile import load_profile, parse_profile
from tests.devices import lis3mdl_chip as chip

STATION = '[station]\nname = "s"\n[bus]\ntransport = "buspirate"\nport = "/dev/ttyUSB0"\n'
FACE = '[[unit.face]]\nface = "+X"\nnormal_body = [1, 0, 0]\nmux_channel = 0\n'


def station(tmp_path, text):
    path = tmp_path / "station.toml"
    path.write_text(STATION + text)
    return load_station(path)


def test_a_station_naming_no_part_means_the_unit_the_bench_was_built_for(tmp_path):
    unit = station(tmp_path, "[unit]\n" + FACE).unit
    assert (unit.imu_part, unit.magnetometer_part, unit.faces[0].part) == ("mpu9250", "ak8963", "tcs34725")
    for path in sorted((DATA_DIR / "stations").glob("*.toml")):
        unit = load_station(path).unit
        assert (unit.imu_part, unit.magnetometer_part) == ("mpu9250", "ak8963")


def test_a_station_says_the_part_at_each_place(tmp_path):
    parts.register(chip.PART)
    try:
        unit = station(tmp_path, '[unit]\nmagnetometer_part = "lis3mdl"\n' + FACE + 'part = "tcs34725"\n').unit
    finally:
        del parts.PARTS[chip.PART.name]
    assert unit.magnetometer_part == "lis3mdl" and unit.faces[0].part == "tcs34725"


@pytest.mark.parametrize("text, words", [
    ('[unit]\nimu_part = "bmi088"\n', "key 'unit.imu_part' = 'bmi088' is not a known IMU part: use one of 'mpu9250'"),
    ('[unit]\nmagnetometer_part = "mpu9250"\n',
     "key 'unit.magnetometer_part' = 'mpu9250' is not a known magnetometer part: use one of 'ak8963'"),
    ("[unit]\n" + FACE + 'part = "ak8963"\n',
     "key 'unit.face[0].part' = 'ak8963' is not a known light sensor part: use one of 'tcs34725'"),
    ('[unit]\nimu_part = 3\n', "key 'unit.imu_part' must be a string"),
])
def test_an_unknown_part_is_one_sentence_naming_the_key_and_the_known_parts(tmp_path, text, words):
    with pytest.raises(ConfigError, match="^[^\n]+$") as caught:
        station(tmp_path, text)
    assert words in str(caught.value) and str(tmp_path / "station.toml") in str(caught.value)


def test_a_profile_says_which_part_is_emulated_and_the_wiring_follows_it():
    profile = parse_profile({"unit": {"imu_part": "mpu9250", "magnetometer_part": "lis3mdl"},
                             "tcs34725": [{"face": "+X", "normal_body": [1, 0, 0], "mux_channel": 2,
                                           "part": "tcs34725"}]}, "p.toml")
    wiring = profile.wiring()
    assert (wiring.imu_part, wiring.magnetometer_part, wiring.faces[0].part) == ("mpu9250", "lis3mdl", "tcs34725")
    default = load_profile(DEFAULT_PROFILE).wiring()
    assert (default.imu_part, default.magnetometer_part) == ("mpu9250", "ak8963")
    assert {f.part for f in default.faces} == {"tcs34725"}


def test_the_emulated_bench_builds_the_twin_of_the_part_the_profile_names():
    parts.register(chip.PART)
    try:
        bench = build_emulated_bench(parse_profile({"unit": {"magnetometer_part": "lis3mdl"},
                                                    "ak8963": {"lab_field_uT": [10.0, 0.0, -30.0]}}, "p.toml"))
    finally:
        del parts.PARTS[chip.PART.name]
    assert isinstance(bench.magnetometer, chip.EmulatedLIS3MDL)
    assert bench.bus.find(chip.ADDRESS) is bench.magnetometer
    assert bench.bus.find(0x0C) is None  # no AK8963 behind the bypass: the part was replaced, not added


def test_the_emulated_bench_refuses_a_part_it_does_not_know():
    with pytest.raises(ConfigError, match=r"p.toml: key 'tcs34725\[0\].part' = 'tcs9999' is not a known light"):
        build_emulated_bench(parse_profile({"tcs34725": [{"face": "+X", "normal_body": [1, 0, 0], "mux_channel": 0,
                                                          "part": "tcs9999"}]}, "p.toml"))


def test_the_registry_has_one_part_per_chip_each_of_its_capability():
    assert parts.known(Imu) == ["mpu9250"] and parts.known(Magnetometer) == ["ak8963"]
    assert parts.known(LightSensor) == ["tcs34725"]
    with pytest.raises(ValueError, match="registered already"):
        parts.register(parts.PARTS["ak8963"])
    assert np.isclose(parts.AK8963_RATE_HZ, 100.0)
