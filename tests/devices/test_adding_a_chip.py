"""docs/adding_a_chip.md, proven: a second magnetometer part, defined and registered here (no framework file
edited), wired into a profile, and `bench record` run on it; its log holds the field that chip's twin made."""

import json

import numpy as np
import pytest
from mcap.reader import make_reader

from bench.cli.app import main
from bench.devices import parts
from bench.log.schema import BUS_TRANSACTION
from fixtures.emulated_bench import INITIAL_ATTITUDE
from tests.devices import lis3mdl_chip as chip
from tests.logged import messages

LAB_FIELD_UT = np.array([20.0, 5.0, -40.0])
HARD_IRON_UT = np.array([3.0, -2.0, 1.5])
PROFILE = f"""
[unit]
serial = "LIS-0001"
magnetometer_part = "lis3mdl"

[ak8963]
lab_field_uT = {LAB_FIELD_UT.tolist()}
hard_iron_uT = {HARD_IRON_UT.tolist()}
"""


@pytest.fixture
def lis3mdl():
    parts.register(chip.PART)
    yield chip.PART
    del parts.PARTS[chip.PART.name]


def run_record(tmp_path, profile_text: str) -> tuple[int, object]:
    profile = tmp_path / "lis3mdl.toml"
    profile.write_text(profile_text)
    out = tmp_path / "runs"
    code = main(["record", "--duration", "0.5", "--emulate", "--profile", str(profile), "--seed", "3",
                 "--out", str(out), "--quiet"])
    runs = sorted(out.glob("*/run.mcap"))
    return code, runs[-1] if runs else None


def test_the_record_command_logs_the_field_the_second_magnetometer_made(tmp_path, lis3mdl):
    code, log = run_record(tmp_path, PROFILE)
    assert code == 0
    samples = messages(log, "/mag/sample")
    assert 30 <= len(samples) <= 41  # 80 Hz for 0.5 s: the LIS3MDL's rate, not the AK8963's 100 Hz
    truth = INITIAL_ATTITUDE.inv().apply(LAB_FIELD_UT) + HARD_IRON_UT  # the unit lies still, unplaced
    expected_counts = np.round(truth / chip.UT_PER_LSB).astype(int).tolist()
    for s in samples:
        assert s["raw_counts"] == expected_counts  # the twin's counts, on the LIS3MDL's scale
        assert np.allclose(s["field_uT"], np.array(expected_counts) * chip.UT_PER_LSB)
    assert np.allclose(samples[0]["field_uT"], truth, atol=chip.UT_PER_LSB)
    events = {e["event"]: e for e in messages(log, "/procedure/event")}
    assert events["magnetometer"]["message"] == "LIS3MDL at 80 Hz, ±4 gauss"
    assert events["magnetometer"]["fields"] == {"full_scale_gauss": 4}


def test_the_default_magnetometer_is_not_asked_for(tmp_path, lis3mdl):
    """No transaction reaches the AK8963's address: the wiring's part decides which driver speaks."""
    code, log = run_record(tmp_path, PROFILE)
    assert code == 0
    addresses = {t["address"] for t in messages(log, BUS_TRANSACTION.name)}
    assert chip.ADDRESS in addresses and 0x0C not in addresses


def test_a_profile_naming_an_unregistered_part_is_one_sentence(tmp_path, capsys):
    code, _ = run_record(tmp_path, PROFILE)
    assert code == 2
    err = capsys.readouterr().err
    assert "magnetometer_part' = 'lis3mdl' is not a known magnetometer part: use one of 'ak8963'" in err
    assert "Traceback" not in err


def test_a_run_on_the_second_magnetometer_replays_on_it(tmp_path, lis3mdl, capsys):
    """The log's wiring names the part, so the replay speaks to the LIS3MDL as the run did (an AK8963 would
    ask the bus for transactions the log does not hold)."""
    code, log = run_record(tmp_path, PROFILE)
    assert code == 0
    with open(log, "rb") as fh:
        meta = next(dict(m.metadata) for m in make_reader(fh).iter_metadata() if m.name == "run")
    assert json.loads(meta["wiring"])["magnetometer_part"] == "lis3mdl"
    capsys.readouterr()
    code = main(["run", "record", "--replay", str(log), "--out", str(tmp_path / "again"), "--quiet"])
    out = capsys.readouterr().out
    assert code == 0 and "The replay reproduced all" in out, out
