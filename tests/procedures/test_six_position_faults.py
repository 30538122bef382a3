"""A unit that stops answering mid-run: ERROR, one sentence, nothing recorded lost."""

import json

from mcap.reader import make_reader

import procedures
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from drivers.i2c import I2CNack
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.six_position.descriptor import SixPositionOptions


class DyingBus:
    """Passes transactions through, then NACKs everything after ``alive`` of them (a unit losing power)."""

    def __init__(self, bus, alive):
        self.bus, self.alive, self.count = bus, alive, 0
        self.max_read_bytes = bus.max_read_bytes

    def transfer(self, address, write, read_length=0):
        self.count += 1
        if self.count > self.alive:
            raise I2CNack(f"no device acknowledged address 0x{address:02x}", address)
        return self.bus.transfer(address, write, read_length)

    def close(self):
        pass


def test_a_unit_that_stops_answering_ends_as_error_and_keeps_the_log(tmp_path):
    setup, _ = emulated_setup(procedures.get("six-position"), load_profile(DEFAULT_PROFILE), tmp_path, seed=1,
                              options=SixPositionOptions(capture_seconds=1.0))
    setup.bus = DyingBus(setup.bus, alive=1500)
    result = execute(setup)
    assert result.outcome is Outcome.ERROR
    assert "I2C communication failed at address 0x68" in result.record.error
    assert "check the unit's power and wiring" in result.record.error
    on_disk = json.loads((result.run_dir / "result.json").read_text())
    assert on_disk["outcome"] == "ERROR" and on_disk["error"] == result.record.error
    assert any(s["outcome"] == "PASS" for s in on_disk["steps"][1:])  # positions done before the fault
    assert not (result.run_dir / "traceback.txt").exists()  # a hardware fault is not a software bug
    with open(result.run_dir / "run.mcap", "rb") as fh:
        reader = make_reader(fh)
        transactions = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/bus/transaction"])]
    assert transactions[-1]["status"] == "nack" and sum(t["status"] == "ok" for t in transactions) == 1500
