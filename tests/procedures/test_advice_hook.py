"""docs/adding_a_procedure.md's advice() hook and StepSkipped, proved on a procedure defined here alone.

"imu-skip" reads WHO_AM_I, has a step the technician went on without (it raises StepSkipped), and counts
the steps skipped in a measurement its limits bound (≤ 0), so the run is a FAIL that its advice explains
with a next command repeating the run's own options. An advice() that breaks costs only the hint.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import pytest

import procedures
from bench.cli.app import main
from bench.run.advice import Advice, shell_word
from bench.run.descriptor import ProcedureDescriptor, option
from bench.run.procedure import Step, StepSkipped
from bench.run.records import MeasurementSpec

NAME = "imu-skip"
LIMITS = """
["probe.who_am_i"]
unit = "count"
low = 113
high = 113

["probe.optional"]
unit = "count"

["probe.steps_skipped"]
unit = "count"
high = 0
"""
SKIP_SENTENCE = "the optional read was skipped at the technician's choice"


@dataclass(frozen=True)
class SkipOptions:
    broken_advice: bool = option(False, "--broken-advice", "make advice() raise (what the runner does then)")


class NoFixture:
    name = "none"

    def attitude_quaternion(self):
        return None


class ImuSkip:
    name = NAME
    title = "WHO_AM_I with a step skipped"

    def __init__(self, broken_advice: bool, imu_address: int):
        self.broken_advice, self.imu_address, self.skipped = broken_advice, imu_address, 0

    def steps(self) -> list[Step]:
        return [Step("read", "Read WHO_AM_I", self.read, (MeasurementSpec("probe.who_am_i", "count", "WHO_AM_I"),)),
                Step("optional", "An optional read", self.optional,
                     (MeasurementSpec("probe.optional", "count", "never taken: the step is skipped"),)),
                Step("judge", "Judge", self.judge, (MeasurementSpec("probe.steps_skipped", "count", "skipped"),))]

    def read(self, ctx) -> None:
        ctx.measure("probe.who_am_i", ctx.bus.transfer(self.imu_address, bytes([0x75]), 1)[0])

    def optional(self, ctx) -> None:
        self.skipped += 1
        raise StepSkipped(SKIP_SENTENCE)

    def judge(self, ctx) -> None:
        ctx.measure("probe.steps_skipped", self.skipped)

    def advice(self, result, place) -> Advice | None:
        if self.broken_advice:
            raise KeyError("a bug in advice()")
        if result["outcome"] != "FAIL":
            return None
        return Advice(cause="a step was skipped", next_command=place.command(NAME, "--note", shell_word("x y")))


def build(options: SkipOptions, wiring, bench):
    return ImuSkip(options.broken_advice, wiring.imu_address), NoFixture()


@pytest.fixture
def descriptor(tmp_path_factory):
    limits = tmp_path_factory.mktemp("skip") / "limits.toml"
    limits.write_text(LIMITS)
    yield procedures.register(ProcedureDescriptor(name=NAME, summary="A skipped step (a worked example)",
                                                  options=SkipOptions, build=build, default_limits=limits))
    procedures.unregister(NAME)


def _folder(out: Path) -> Path:
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    return folder


def test_a_skipped_step_ends_skipped_the_run_goes_on_and_its_limits_judge_it(descriptor, tmp_path, capsys):
    code = main(["run", NAME, "--emulate", "--auto", "--quiet", "--serial", "SN 1", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 1, out
    result = json.loads((_folder(tmp_path) / "result.json").read_text())
    assert [(s["name"], s["outcome"]) for s in result["steps"]] == [("read", "PASS"), ("optional", "SKIPPED"),
                                                                   ("judge", "FAIL")]
    assert result["steps"][1]["message"] == SKIP_SENTENCE and result["error"] is None
    assert [m["name"] for m in result["measurements"]] == ["probe.who_am_i", "probe.steps_skipped"]
    suite = ET.fromstring((_folder(tmp_path) / "junit.xml").read_text())
    (case,) = [c for c in suite.iter("testcase") if c.find("skipped") is not None]
    assert case.find("skipped").get("message") == SKIP_SENTENCE
    assert "Cause: a step was skipped.\n" in out
    assert f"Next: bench run {NAME} --emulate --serial 'SN 1' --out {shell_word(str(tmp_path))} --note 'x y'\n" in out


def test_an_advice_that_breaks_costs_the_hint_not_the_verdict(descriptor, tmp_path, capsys):
    code = main(["run", NAME, "--emulate", "--auto", "--quiet", "--broken-advice", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 1 and "Cause:" not in out and "Next:" not in out
    assert json.loads((_folder(tmp_path) / "result.json").read_text())["outcome"] == "FAIL"
