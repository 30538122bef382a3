"""The automated jig around the thermal run: the emulated positioner's motion, the station's [jig] automated,
which route a run takes and when it is refused, and a unit mounted otherwise than the jig assumes."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import procedures
from bench.analysis.six_position import POSITIONS, POSITIONS_BY_KEY
from bench.config.station import JIG_TABLE, JigSetup, load_station, station_file
from bench.devices.fixture_capabilities import AutomatedJig, Jig
from bench.errors import ConfigError
from bench.run.clock import VirtualClock
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.automated_jig import EmulatedAutomatedJig
from fixtures.emulated_bench import build_emulated_bench
from fixtures.jig import ManualJig
from fixtures.profile import load_profile
from fixtures.world import UP_LAB, EmulatedWorld
from procedures.thermal.build import build
from procedures.thermal.descriptor import ThermalOptions

DESCRIPTOR = procedures.get("thermal")
TILTS = np.array([[0.8, -0.5], [-0.9, 0.6], [0.7, 0.9], [-0.6, -0.8], [0.9, -0.7], [-0.5, 0.8]])


def _jig(tilts=None):
    clock = VirtualClock(1000.0)
    world = EmulatedWorld(Rotation.identity(), temperature_c=25.0, lab_field_uT=[20.0, 0.0, -40.0])
    return EmulatedAutomatedJig(world, clock, face_tilt_deg=tilts), world, clock


def test_the_emulated_positioner_is_an_automated_jig_and_the_hand_placed_ones_are_not():
    jig, _, _ = _jig()
    assert isinstance(jig, AutomatedJig) and isinstance(jig, Jig) and jig.automated
    assert not isinstance(ManualJig(), AutomatedJig)
    assert not isinstance(build_emulated_bench(load_profile(DEFAULT_PROFILE)).jig, AutomatedJig)


def test_a_move_ends_at_rest_in_the_tilted_pose_after_a_raised_cosine_turn():
    """fixtures/motion.py: rate(t) = (θ/T)(1 − cos 2πs), so the rate is 0 at both ends and twice the mean at the
    middle; the pose is Table 1's turned by the face's tilt (Rx(x) then Ry(y) in the lab frame)."""
    jig, world, clock = _jig(TILTS)
    position = POSITIONS_BY_KEY["-Y up"]
    movement = jig.move_to(position)
    assert movement.moving_from_s == pytest.approx(1000.0) and movement.still_from_s == pytest.approx(1002.5)
    assert clock.now() == pytest.approx(movement.still_from_s)  # it returns once the unit is in place
    times = np.array([1000.0, 1001.25, 1002.5 - 1e-9])
    _, rate_dps, _ = world.imu_truth(times)
    angle_deg = np.degrees(np.linalg.norm(Rotation.from_euler("x", -90, degrees=True).as_rotvec()))
    assert np.linalg.norm(rate_dps[0]) == pytest.approx(0.0, abs=1e-6)
    assert np.linalg.norm(rate_dps[1]) == pytest.approx(2.0 * angle_deg / 2.5, rel=0.05)
    assert np.linalg.norm(rate_dps[2]) == pytest.approx(0.0, abs=1e-3)
    tilt_x, tilt_y = TILTS[POSITIONS.index(position)]
    up_body = world.attitude_at(1003.0).inv().apply(UP_LAB)
    want = (Rotation.from_euler("xy", [tilt_x, tilt_y], degrees=True)
            * Rotation.from_euler("x", -90, degrees=True)).inv().apply(UP_LAB)
    np.testing.assert_allclose(up_body, want, atol=1e-9)
    assert np.degrees(np.arccos(-up_body[1])) == pytest.approx(np.hypot(tilt_x, tilt_y), abs=0.01)


def test_moves_follow_one_another_without_overlapping():
    jig, world, clock = _jig()
    first = jig.move_to(POSITIONS_BY_KEY["-Z up"])
    second = jig.move_to(POSITIONS_BY_KEY["+X up"])
    assert second.moving_from_s >= first.still_from_s and jig.moves == 2
    np.testing.assert_allclose(world.attitude_at(clock.now()).inv().apply(UP_LAB), [1.0, 0.0, 0.0], atol=1e-9)


STATION = '[station]\nname = "s"\n[bus]\n{bus}\n[jig]\nautomated = true\n'


def test_a_station_says_its_jig_is_automated_and_a_real_one_cannot_yet(tmp_path):
    path = tmp_path / "emulated.toml"
    path.write_text(STATION.format(bus='transport = "emulated"\nprofile = "default.toml"'))
    station = load_station(path, procedures.names(), procedures.station_sections())
    assert station.settings[JIG_TABLE] == JigSetup(None, True)
    path = tmp_path / "real.toml"
    path.write_text(STATION.format(bus='transport = "buspirate"\nport = "/dev/ttyUSB0"'))
    with pytest.raises(ConfigError) as info:
        load_station(path, procedures.names(), procedures.station_sections())
    assert "key 'jig.automated' can be true only with bus.transport = \"emulated\"" in str(info.value)
    assert str(path) in str(info.value)


def _bench(automated_jig=None, jig_setup=None):
    settings = {JIG_TABLE: jig_setup} if jig_setup is not None else {}
    return SimpleNamespace(chamber=SimpleNamespace(name="emulated"), station_settings=settings, jig=ManualJig(),
                           automated_jig=automated_jig)


def test_the_route_follows_the_option_or_the_station_and_needs_an_automated_jig():
    wiring = load_profile(DEFAULT_PROFILE).wiring()
    positioner, _, _ = _jig()
    procedure, fixture = build(ThermalOptions(), wiring, _bench(positioner))
    assert not procedure.six_position and isinstance(fixture, ManualJig)  # no option, no station key: one pose
    procedure, fixture = build(ThermalOptions(six_position=True), wiring, _bench(positioner))
    assert procedure.six_position and fixture is positioner
    procedure, fixture = build(ThermalOptions(), wiring, _bench(positioner, JigSetup(automated=True)))
    assert procedure.six_position and fixture is positioner
    assert [s.name for s in procedure.steps()][:2] == ["connect", "place"]
    with pytest.raises(ConfigError, match=r"^--six-position needs an automated jig, and this bench has none: "):
        build(ThermalOptions(six_position=True), wiring, _bench())


def test_the_packaged_station_with_an_automated_jig_runs_thermal_on_six_positions():
    station = load_station(station_file("emulated_automated_jig"), procedures.names(),
                           procedures.station_sections())
    assert station.emulated and station.settings[JIG_TABLE].automated
    setup, bench = emulated_setup(DESCRIPTOR, station.emulation_profile(), "/nonexistent-not-written",
                                  station_settings=station.settings)
    assert setup.procedure.six_position and setup.fixture is bench.automated_jig


def test_a_unit_mounted_otherwise_than_the_jig_assumes_ends_the_run_in_one_sentence(tmp_path):
    setup, bench = emulated_setup(DESCRIPTOR, load_profile(DEFAULT_PROFILE), tmp_path, seed=1,
                                  options=ThermalOptions(setpoints="0,20,40", six_position=True))
    bench.automated_jig.face_tilt_deg[0] = [180.0, 0.0]  # told "+Z up", the positioner sets it upside down
    result = execute(setup)
    assert result.outcome is Outcome.ERROR
    assert result.result["error"].startswith("the automated jig was told to set the unit +Z up, but the "
                                             "accelerometer reads -Z up")
    assert "mount the unit on the jig as its drawing shows" in result.result["error"]
