"""docs/adding_a_procedure.md, proved: a procedure defined and registered here, and nowhere else.

A throw-away "imu-probe" procedure (read the MPU-9250's WHO_AM_I a few times)
is registered from this module only, then run on the emulated bench through
the command line, replayed, re-analysed, reported and campaigned like the
built-in ones. No framework file knows it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pytest

import procedures
from bench.cli.app import main
from bench.errors import ConfigError
from bench.reports.section import ReportSection
from bench.run.descriptor import ProcedureDescriptor, option
from bench.run.procedure import Step
from bench.run.records import MeasurementSpec

NAME = "imu-probe"
WHO_AM_I = 0x75  # MPU-9250 register
MPU9250_ID = 0x71
LIMITS = """
["probe.who_am_i"]
unit = "count"
low = 113
high = 113

["probe.reads_agreeing"]
unit = "count"
low = 1
"""


# -- 1. the options, as a dataclass of option() fields ---------------------------------------------------
@dataclass(frozen=True)
class ProbeOptions:
    reads: int = option(2, "--reads", "how many times to read WHO_AM_I", parse=int)


def check(options: ProbeOptions) -> None:
    if not 1 <= options.reads <= 10:
        raise ConfigError(f"--reads must be from 1 to 10, not {options.reads}")


# -- 2. the one analysis: pure, called by the live run and by re-analysis --------------------------------
def probe_values(ids: list[int]) -> dict[str, float]:
    return {"probe.who_am_i": float(ids[-1]), "probe.reads_agreeing": float(sum(i == ids[-1] for i in ids))}


def reanalyse(messages, path) -> dict[str, float]:
    event = next(e for e in messages["/procedure/event"] if e["event"] == "who_am_i_read")
    return probe_values(event["fields"]["ids"])


# -- 3. the procedure: steps that declare their measurements and use ctx.bus ------------------------------
class ImuProbe:
    name = NAME
    title = "IMU probe: WHO_AM_I"

    def __init__(self, reads: int, imu_address: int):
        self.reads, self.imu_address = reads, imu_address

    def steps(self) -> list[Step]:
        return [Step("read", "Read WHO_AM_I", self.read,
                     (MeasurementSpec("probe.who_am_i", "count", "the last WHO_AM_I read"),
                      MeasurementSpec("probe.reads_agreeing", "count", "reads that agree with the last")))]

    def read(self, ctx) -> None:
        ids = [ctx.bus.transfer(self.imu_address, bytes([WHO_AM_I]), 1)[0] for _ in range(self.reads)]
        ctx.event("who_am_i_read", f"WHO_AM_I read {ids}", show=False, ids=ids)
        for name, value in probe_values(ids).items():
            ctx.measure(name, value)
        ctx.record.data["ids"] = ids


class NoFixture:
    """The probe needs no fixture; the framework only asks for a name and an attitude."""

    name = "none"

    def attitude_quaternion(self):
        return None


# -- 4. build, rebuild (replay), report section ---------------------------------------------------------
def build(options: ProbeOptions, wiring, bench):
    return ImuProbe(options.reads, wiring.imu_address), NoFixture()


def rebuild(recording, options: ProbeOptions, wiring: dict, clock):
    return ImuProbe(options.reads, wiring["imu_address"]), NoFixture()


def section(result) -> ReportSection | None:
    ids = (result.get("data") or {}).get("ids")
    return ReportSection("WHO_AM_I", [f"The MPU-9250 answered {', '.join(f'0x{i:02x}' for i in ids)}."]) \
        if ids else None


@pytest.fixture
def probe(tmp_path_factory):
    """The descriptor, registered for the test and taken away after it."""
    limits = tmp_path_factory.mktemp("probe") / "limits.toml"
    limits.write_text(LIMITS)
    descriptor = procedures.register(ProcedureDescriptor(
        name=NAME, summary="Read the MPU-9250's WHO_AM_I (a worked example)", options=ProbeOptions, build=build,
        check=check, rebuild=rebuild, reanalyse=reanalyse, report_section=section,
        key_results=("probe.who_am_i",), default_limits=limits))
    yield descriptor
    procedures.unregister(NAME)


def _run_folder(out: Path) -> Path:
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    return folder


def test_a_procedure_registered_from_a_test_runs_replays_reanalyses_reports_and_campaigns(probe, tmp_path, capsys):
    assert main(["procedures"]) == 0
    assert f"{NAME:<16} Read the MPU-9250's WHO_AM_I" in capsys.readouterr().out

    out = tmp_path / "runs"
    assert main(["run", NAME, "--emulate", "--auto", "--quiet", "--seed", "1", "--reads", "3", "--out", str(out)]) == 0
    folder = _run_folder(out)
    result = json.loads((folder / "result.json").read_text())
    assert result["procedure"] == NAME and result["outcome"] == "PASS"
    values = {m["name"]: m["value"] for m in result["measurements"]}
    assert values == {"probe.who_am_i": MPU9250_ID, "probe.reads_agreeing": 3}
    assert "The MPU-9250 answered 0x71, 0x71, 0x71." in (folder / "report.md").read_text()
    log = folder / "run.mcap"
    capsys.readouterr()

    assert main(["run", NAME, "--replay", str(log), "--quiet", "--out", str(tmp_path / "replays")]) == 0
    assert "The replay reproduced all 2 recorded measurements." in capsys.readouterr().out

    assert main(["log", "reanalyze", str(log)]) == 0
    assert "2 of 2 measurements identical; outcome logged PASS, recomputed PASS" in capsys.readouterr().out

    assert main(["log", "verify", str(log)]) == 0
    capsys.readouterr()
    assert main(["log", "report", str(log), "-o", str(tmp_path / "again")]) == 0
    assert "The MPU-9250 answered 0x71, 0x71, 0x71." in (tmp_path / "again" / "report.md").read_text()
    capsys.readouterr()

    assert main(["log", "campaign", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    (row,) = doc["runs"]
    assert row["procedure"] == NAME and row["outcome"] == "PASS" and row["results"] == {"probe.who_am_i": 113}
    assert doc["spread"][NAME]["probe.who_am_i"]["mean"] == MPU9250_ID


def test_its_options_are_its_own(probe, tmp_path, capsys):
    assert main(["run", "six-position", "--emulate", "--auto", "--reads", "2"]) == 2
    assert f"--reads belongs to the {NAME} procedure" in capsys.readouterr().err
    assert main(["run", NAME, "--emulate", "--auto", "--reads", "0", "--out", str(tmp_path / "runs")]) == 2
    assert "--reads must be from 1 to 10, not 0" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_once_taken_away_it_is_unknown(tmp_path, capsys):
    assert main(["run", NAME, "--emulate"]) == 2
    assert f"unknown procedure '{NAME}'" in capsys.readouterr().err
