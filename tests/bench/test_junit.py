"""junit.xml is valid against the strict JUnit schema and Jenkins' (tests/data/junit, see each file's header).

A PASS or FAIL run is valid against the strict schema as Windy Road defines it: the only addition in
junit-strict.xsd is the <skipped/> element and the suite's skipped count, which these runs never use.
"""

import re
import xml.etree.ElementTree as ET

import pytest
from lxml import etree

import procedures
from bench.log.logfile import last_message
from bench.reports.junit import junit_timestamp, junit_xml
from bench.run.operator import ScriptedOperator
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import PROFILES_DIR
from fixtures.profile import load_profile
from tests.conftest import DATA

SCHEMAS = {name: etree.XMLSchema(etree.parse(str(DATA / "junit" / f"junit-{name}.xsd")))
           for name in ("strict", "jenkins")}
LOGS = ["six_position_emulated.mcap", "sun_vector_emulated.mcap", "attitude_check_emulated.mcap"]


def _valid(xml: str, schema: str) -> None:
    document = etree.fromstring(xml.encode("utf-8"))
    if not SCHEMAS[schema].validate(document):
        pytest.fail(f"junit.xml is not valid against junit-{schema}.xsd: {SCHEMAS[schema].error_log}")


@pytest.fixture(scope="module")
def six_position_aborted(tmp_path_factory):
    """Stopped at the third of six positions: four steps after it (three positions and the solve) never ran."""
    operator = ScriptedOperator(["", "", "abort"])
    setup, _ = emulated_setup(procedures.get("six-position"), load_profile(PROFILES_DIR / "default.toml"),
                              tmp_path_factory.mktemp("runs"), seed=3, operator=operator)
    return execute(setup)


@pytest.mark.parametrize("log", LOGS)
@pytest.mark.parametrize("schema", ["strict", "jenkins"])
def test_a_recorded_runs_junit_is_valid(log, schema):
    xml = junit_xml(last_message(DATA / "logs" / log, "/result"))
    _valid(xml, schema)
    assert "<skipped" not in xml and " skipped=" not in xml  # so strict means Windy Road's schema as it is


@pytest.mark.parametrize("schema", ["strict", "jenkins"])
def test_an_aborted_runs_junit_is_valid_with_its_skipped_steps(six_position_aborted, schema):
    _valid((six_position_aborted.run_dir / "junit.xml").read_text(), schema)


def test_the_steps_after_the_abort_are_skipped_cases_and_the_abort_an_error_with_a_time(six_position_aborted):
    result = six_position_aborted.result
    suite = ET.parse(six_position_aborted.run_dir / "junit.xml").getroot()
    cases = list(suite.iter("testcase"))
    skipped = [s for s in result["steps"] if s["outcome"] == "SKIPPED"]
    assert len(skipped) == 4
    assert [c.get("name") for c in cases if c.find("skipped") is not None] == [s["title"] for s in skipped]
    (error,) = [c for c in cases if c.find("error") is not None]
    ended = next(s for s in result["steps"] if s["outcome"] == "ABORTED")
    assert error.get("name") == ended["title"] and error.find("error").get("type") == "ABORTED"
    assert float(error.get("time")) == pytest.approx(ended["ended"] - ended["started"], abs=1e-3)
    assert suite.get("errors") == "1" and suite.get("skipped") == "4"
    assert int(suite.get("tests")) == len(cases) == len(result["measurements"]) + 1 + 4
    assert suite.find("system-err").text == result["aborted"]


def test_the_suite_has_a_hostname_and_a_timestamp_to_the_second():
    result = last_message(DATA / "logs" / "six_position_emulated.mcap", "/result")
    suite = ET.fromstring(junit_xml(result))
    assert re.fullmatch(r"\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}", suite.get("timestamp"))
    assert suite.get("timestamp") == result["started"][:19]
    assert suite.get("hostname") == "localhost"  # a log from before the host was recorded
    assert ET.fromstring(junit_xml({**result, "host": "bench-pc-3"})).get("hostname") == "bench-pc-3"
    assert junit_timestamp("not a time") == "1970-01-01T00:00:00"
    # the measurements' lines are in the suite's system-out, the one place both schemas allow
    out = suite.find("system-out").text
    assert all(f"{m['name']} = " in out for m in result["measurements"])
    assert [child.tag for child in suite][-2:] == ["system-out", "system-err"]


def test_the_strict_schema_refuses_what_the_old_junit_wrote():
    """The checks have teeth: a timestamp with milliseconds and a system-out inside a case are refused."""
    xml = junit_xml(last_message(DATA / "logs" / "six_position_emulated.mcap", "/result"))
    with_ms = re.sub(r'timestamp="([^"]+)"', r'timestamp="\1.133Z"', xml)
    assert not SCHEMAS["strict"].validate(etree.fromstring(with_ms.encode()))
    inside = etree.fromstring(xml.encode())
    etree.SubElement(inside.find("testcase"), "system-out").text = "x"
    assert not SCHEMAS["strict"].validate(inside)
    assert SCHEMAS["jenkins"].validate(inside)
