"""The run reports (report.md, report.html, junit.xml) of runs that ended early, and values to resolution."""

import math
import re
import xml.etree.ElementTree as ET

import pytest

import procedures
from bench.log.logfile import last_message
from bench.reports import readable_reports, write_reports
from bench.reports.content import ENDED_HERE
from bench.reports.result import build_result
from bench.reports.text import format_measurement, format_resolved
from bench.run.operator import ScriptedOperator
from bench.run.records import MeasurementSpec, Outcome, RunRecord, StepRecord, decide_outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import PROFILES_DIR
from fixtures.profile import load_profile
from procedures.sun_vector import report as sun_report
from tests.conftest import DATA


def _aborted_attitude_run(out):
    """An attitude check stopped at its third pose: it had identified the faces, taken the dark frame (seven
    measurements) and judged two poses."""
    operator = ScriptedOperator(["", "", "", "abort"])  # setup, reference, turn-z-45, then 'abort'
    setup, _ = emulated_setup(procedures.get("attitude-check"), load_profile(PROFILES_DIR / "default.toml"), out,
                              seed=3, operator=operator)
    return execute(setup)


@pytest.fixture(scope="module")
def aborted(tmp_path_factory):
    return _aborted_attitude_run(tmp_path_factory.mktemp("runs"))


def test_an_aborted_run_shows_the_measurements_it_took_and_the_steps_done(aborted):
    assert aborted.outcome is Outcome.ABORTED
    page = (aborted.run_dir / "report.md").read_text()
    taken = aborted.result["measurements"]
    assert len(taken) >= 7  # the faces identified, six dark counts, and the poses judged before the abort
    for m in taken:
        assert re.search(rf"\| {re.escape(m['name'].replace('_', chr(92) + '_'))} \| {format_measurement(m)} \|",
                         page), m["name"]
    done = sum(s["outcome"] in ("PASS", "FAIL") for s in aborted.result["steps"])
    assert f"{done} of {len(aborted.result['steps'])} steps were done before the run ended" in page
    html = (aborted.run_dir / "report.html").read_text()
    assert all(f"<td>{m['name']}</td>" in html for m in taken)


def test_the_abort_reason_is_said_once(aborted):
    reason = aborted.result["aborted"]
    assert reason == "the technician typed 'abort'"
    assert any(reason in w for w in aborted.result["warnings"])  # result.json keeps everything it had
    for name in ("report.md", "report.html"):
        text = (aborted.run_dir / name).read_text().replace("&#x27;", "'").replace("&#39;", "'")
        assert text.count(reason) == 1, name
        assert ENDED_HERE in text


def _record_with_an_error() -> RunRecord:
    """Two steps done (one measurement each), the third broke, the fourth never ran."""
    record = RunRecord("demo", "SN-1", "bench-1", "0.0", 1000.0, "Demo", ended=1010.0)
    offset = MeasurementSpec("demo.offset", "mg", "an offset", -5.0, 5.0)
    ratio = MeasurementSpec("demo.ratio", "", "a ratio", 0.0, 1.0, resolution=0.01)
    record.steps = [StepRecord("one", "Step one", Outcome.PASS, 1000.0, 1002.0),
                    StepRecord("two", "Step two", Outcome.FAIL, 1002.0, 1005.0, "outside limits: demo.ratio"),
                    StepRecord("three", "Step three", Outcome.ERROR, 1005.0, 1009.5, "the sensor stopped answering"),
                    StepRecord("four", "Step four")]
    record.measurements = [offset.judge(1.272e-14, "one"), ratio.judge(1.2345, "two")]
    record.error = "the sensor stopped answering"
    return record


def test_values_are_shown_to_their_resolution():
    assert format_resolved(1.272e-14, 0.001) == "0"
    assert format_resolved(-1e-9, 0.001) == "0"  # never "-0.000"
    assert format_resolved(12.43149, 0.001) == "12.431"
    assert format_resolved(1.2345, 0.01) == "1.23"
    assert format_resolved(7.0, 1.0) == "7"
    assert format_resolved(None, 0.1) == "n/a"
    result = build_result(_record_with_an_error(), Outcome.ERROR)
    offset, ratio = result["measurements"]
    assert offset["resolution"] == 0.001  # mg: the unit's default, written into result.json
    assert ratio["resolution"] == 0.01  # declared with the measurement
    assert format_measurement(offset) == "0" and format_measurement(ratio) == "1.23"
    old = {k: v for k, v in offset.items() if k != "resolution"}  # a log from before resolutions
    assert format_measurement({**old, "value": 25.00812}) == "25.008"


def test_an_error_run_has_its_measurements_and_skipped_steps_in_every_report():
    record = _record_with_an_error()
    result = build_result(record, decide_outcome(record))
    files = readable_reports(result)
    md = files["report.md"]
    assert "| demo.offset | 0 | mg |" in md and "| demo.ratio | 1.23 |" in md
    assert "2 of 4 steps were done before the run ended in 'Step three'" in md
    assert md.count("the sensor stopped answering") == 1
    suite = ET.fromstring(files["junit.xml"])
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert cases["Step three"].find("error").get("message") == "the sensor stopped answering"
    assert cases["Step three"].get("time") == "4.500"
    assert cases["Step four"].find("skipped") is not None
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors"), suite.get("skipped")) == ("4", "1", "1",
                                                                                                        "1")


def test_report_md_links_the_plots_written_beside_it(tmp_path):
    logged = _logged_result("six_position_emulated.mcap")
    written = write_reports(tmp_path, logged, log=tmp_path / "elsewhere.mcap",
                            section=procedures.get("six-position").section)
    pngs = sorted(p.name for p in written if p.suffix == ".png")
    assert pngs == ["plot_1_raw_and_calibrated_readings_per_position.png"]
    assert (tmp_path / pngs[0]).read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    page = (tmp_path / "report.md").read_text()
    assert re.findall(r"!\[[^]]*\]\(([^)]+)\)", page) == pngs
    assert "see report.html" not in page
    html = (tmp_path / "report.html").read_text()
    assert html.count("<img ") == len(pngs)


def _logged_result(name: str) -> dict:
    return last_message(DATA / "logs" / name, "/result")


def test_the_sun_vector_error_plot_draws_the_rms_limit_as_an_rms_not_a_lamp_limit():
    import matplotlib.pyplot as plt  # deferred: only the figure tests need pyplot (error_plot chose Agg)

    result = _logged_result("sun_vector_emulated.mcap")
    section = procedures.get("sun-vector").section(result)
    assert [f.title for f in section.figures] == ["Sky plot", "Sun-vector error per lamp"]
    lamps = result["data"]["lamps"]
    fig = sun_report.error_plot(lamps, result)
    (ax,) = fig.axes
    lines = {line.get_label(): line for line in ax.get_lines()}
    rms_limit = next(m["high"] for m in result["measurements"] if m["name"] == "light.rms_error_deg")
    lamp_limit = next(m["high"] for m in result["measurements"] if m["name"].startswith("light.lamp_error_deg."))
    heights = {label: line.get_ydata()[0] for label, line in lines.items()}
    assert rms_limit not in heights.values()  # no line at 2° across the lamps
    (rms_label,) = [label for label in lines if label.startswith("RMS of these values")]
    errors = [lamp["error_deg"] for lamp in lamps if lamp["error_deg"] is not None]
    assert heights[rms_label] == pytest.approx(math.sqrt(sum(e * e for e in errors) / len(errors)))
    assert heights[rms_label] == pytest.approx(result["data"]["rms_error_deg"])
    assert f"RMS limit ≤ {rms_limit:g}" in rms_label and lines[rms_label].get_linestyle() == ":"
    assert heights[f"high limit {lamp_limit:g} deg (each value)"] == lamp_limit
    plt.close(fig)


def test_section_tables_round_to_their_resolution():
    for log in ("attitude_check_emulated.mcap", "sun_vector_emulated.mcap", "six_position_emulated.mcap"):
        result = _logged_result(log)
        section = procedures.get(result["procedure"]).section(result)
        cells = [cell for table in section.tables for row in table.rows for cell in row]
        # no floating-point dust such as 1.272e-14 for 0 (an offset's standard error, 5.8e-05 g, is a value)
        assert not [c for c in cells if re.search(r"\de-(1\d|[2-9]\d)", c)], log


def test_an_angle_computed_as_floating_point_dust_shows_as_zero():
    result = _logged_result("attitude_check_emulated.mcap")
    result["data"]["poses"][0]["sun_error_deg"] = 1.272e-14  # what the issue saw where the geometry gives 0
    (table,) = procedures.get("attitude-check").section(result).tables
    assert table.rows[0][table.headers.index("sun vector off (°)")] == "0"


def test_a_warning_given_again_and_again_is_one_line_with_its_count():
    from bench.reports.content import report_warnings

    result = {"outcome": "ERROR", "error": "x", "warnings": ["the unit is -X up, not -Z up"] * 5 + ["other"]}
    assert report_warnings(result) == ["the unit is -X up, not -Z up (5 times)", "other"]


def test_a_fail_outside_many_limits_is_counted_in_the_reports_as_at_the_terminal():
    from bench.reports.text import outcome_sentence

    def result(failed: int) -> dict:
        return {"outcome": "FAIL", "measurements": [{"name": f"m{i}", "outcome": "FAIL" if i < failed else "PASS"}
                                                    for i in range(17)]}

    assert outcome_sentence(result(9)) == "FAIL: 9 of 17 measurements outside their limits."
    assert outcome_sentence(result(2)) == "FAIL: outside limits: m0, m1."
