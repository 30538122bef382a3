"""One way to write a run's times: the log's start_time and result.json's started/ended come from iso_time."""

from bench.reports.result import build_result
from bench.run.clock import iso_time
from bench.run.records import Outcome, RunRecord


def test_iso_time_is_utc_to_the_millisecond_and_keeps_none():
    assert iso_time(0.0) == "1970-01-01T00:00:00.000Z"
    assert iso_time(1_767_323_045.6789) == "2026-01-02T03:04:05.678Z"  # truncated, not rounded
    assert iso_time(None) is None


def test_result_json_writes_its_times_with_it():
    record = RunRecord(procedure="demo", title="Demo", serial="SN1", station="emulated", software_version="0",
                       started=1_767_323_045.25)
    record.ended = 1_767_323_046.5
    result = build_result(record, Outcome.PASS)
    assert (result["started"], result["ended"]) == ("2026-01-02T03:04:05.250Z", "2026-01-02T03:04:06.500Z")
