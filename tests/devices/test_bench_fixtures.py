"""Each bench supplies its fixtures through BenchFixtures: nothing has to sniff its attributes."""

import numpy as np
import pytest

from bench.config.station import load_station
from bench.devices.bench_fixtures import STATION_LAB_FIELD, BenchFixtures, LabField
from bench.run.real_bench import RealBench
from fixtures import DEFAULT_PROFILE
from fixtures.attitude_fixture import AttitudeFixture, EmulatedAttitudeFixture, default_poses
from fixtures.emulated_bench import PROFILE_LAB_FIELD, build_emulated_bench
from fixtures.profile import load_profile


def test_the_emulated_bench_gives_its_world_s_field_unless_the_station_surveyed_one():
    profile = load_profile(DEFAULT_PROFILE)
    bench = build_emulated_bench(profile, seed=1)
    assert isinstance(bench, BenchFixtures)
    field = bench.lab_field()
    assert field.source == PROFILE_LAB_FIELD and np.allclose(field.field_fixture_uT, profile.magnetometer.lab_field_uT)
    bench.lab_field_uT = np.array([1.0, 2.0, 3.0])
    assert bench.lab_field().source == STATION_LAB_FIELD
    assert bench.lab_field().field_fixture_uT.tolist() == [1.0, 2.0, 3.0]
    poses = default_poses(np.eye(3))
    fixture = bench.attitude_fixture(poses)
    assert isinstance(fixture, EmulatedAttitudeFixture) and fixture.panel is bench.panel


@pytest.fixture
def real_bench(tmp_path, monkeypatch):
    """A real station's bench on a Linux i2c-dev path that is not opened (the transport is stood in for)."""
    station = tmp_path / "station.toml"
    station.write_text('[station]\nname = "s"\n[bus]\ntransport = "linux-i2c"\nport = "/dev/i2c-1"\n'
                       "[lab]\nmagnetic_field_uT = [20.0, 0.0, -40.0]\n")
    monkeypatch.setattr("bench.run.real_bench.open_transport", lambda station: object())
    return RealBench(load_station(station))


def test_the_real_bench_knows_the_field_only_from_the_station(real_bench):
    real_bench._panel = object()  # as if opened: isinstance() reads every member, the panel's port included
    assert isinstance(real_bench, BenchFixtures)
    assert real_bench.lab_field() == LabField(real_bench.lab_field().field_fixture_uT, STATION_LAB_FIELD)
    assert real_bench.lab_field().field_fixture_uT.tolist() == [20.0, 0.0, -40.0]
    real_bench.station = type(real_bench.station)(**{**real_bench.station.__dict__,
                                                     "lab_field_uT": None})
    assert real_bench.lab_field() is None
    fixture = real_bench.attitude_fixture(())
    assert type(fixture) is AttitudeFixture and fixture.panel is real_bench._panel
