"""Issue 13, "Reviewer's tools": export keeps every field of every message, and a wrong --topic or --field
names what the log does have."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from bench.cli.app import main
from bench.cli.csv_export import flatten, union_header, write_rows
from bench.log.logfile import iter_topic

LOGS = Path(__file__).resolve().parents[1] / "data" / "logs"
SUN = LOGS / "sun_vector_emulated.mcap"


def _csv(rows) -> list[dict[str, str]]:
    out = io.StringIO()
    write_rows(out, lambda: iter(rows), "csv")
    return list(csv.DictReader(io.StringIO(out.getvalue())))


def _cell(value) -> str:
    return "" if value is None else str(value)


@pytest.mark.parametrize("log, topic", [(SUN, "/procedure/event"), (SUN, "/light/estimate"),
                                        (LOGS / "attitude_check_emulated.mcap", "/procedure/event"),
                                        (LOGS / "attitude_check_emulated.mcap", "/attitude/estimate")])
def test_every_field_of_every_message_reaches_the_csv(tmp_path, log, topic):
    out = tmp_path / "topic.csv"
    assert main(["log", "export", str(log), "--topic", topic, "-o", str(out)]) == 0
    with out.open(newline="") as fh:
        exported = list(csv.DictReader(fh))
    messages = list(iter_topic(log, topic))
    assert len(exported) == len(messages) > 1
    for row, (t, message) in zip(exported, messages, strict=True):
        assert row["log_time_ns"] == str(t)
        for key, value in flatten(message).items():
            assert row[key] == _cell(value), (key, row)


def test_events_keep_their_own_fields_not_only_the_first_events():
    rows = _csv([(1, {"event": "step_started", "fields": {}}), (2, {"event": "tilt", "fields": {"tilt_deg": 1.5}}),
                 (3, {"event": "lamp", "fields": {"lamp": 2, "error_deg": 0.3}})])
    assert rows[1]["fields.tilt_deg"] == "1.5" and rows[2]["fields.lamp"] == "2" and rows[0]["fields.lamp"] == ""
    assert list(rows[0]) == ["log_time_ns", "event", "fields.tilt_deg", "fields.lamp", "fields.error_deg"]


def test_a_list_keeps_a_column_for_every_index_any_message_has_side_by_side():
    rows = _csv([(1, {"faces_used": ["+Z"], "error_deg": 0.0}), (2, {"faces_used": ["+X", "+Z"], "error_deg": 0.2}),
                 (3, {"faces_used": [], "error_deg": None}), (4, {"faces_used": ["+X", "+Y", "+Z"], "error_deg": 1})])
    assert list(rows[0]) == ["log_time_ns", "faces_used.0", "faces_used.1", "faces_used.2", "error_deg"]
    assert [r["faces_used.1"] for r in rows] == ["", "+Z", "", "+Y"]
    assert rows[3]["faces_used.2"] == "+Z" and rows[2]["faces_used.0"] == ""


def test_a_list_that_is_always_empty_keeps_its_column():
    empties: set[str] = set()
    rows = [flatten({"faces_used": [], "lamp": 1}, empty_lists=empties)]
    assert union_header(rows, empties) == ["faces_used", "lamp"]


def test_a_list_of_objects_stays_whole_in_one_json_column():
    rows = _csv([(1, {"dark_pairs": [["+X", "-X"], ["+Y", "-Y"]]}), (2, {"dark_pairs": [["+Y", "-Y"]]})])
    assert [json.loads(r["dark_pairs"]) for r in rows] == [[["+X", "-X"], ["+Y", "-Y"]], [["+Y", "-Y"]]]


def test_jsonl_is_unchanged_one_object_a_line():
    out = io.StringIO()
    assert write_rows(out, lambda: [(5, {"a": [1, 2]})], "jsonl") == 1
    assert json.loads(out.getvalue()) == {"log_time_ns": 5, "a": [1, 2]}


def test_export_of_an_unknown_topic_lists_the_topics_in_the_log(capsys):
    assert main(["log", "export", str(SUN), "--topic", "/imu/smaple"]) == 2  # usage (13a #10)
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "has no topic '/imu/smaple'" in err
    assert "/light/estimate" in err and "/procedure/event" in err and "/sim/truth" not in err


def test_plot_of_a_missing_field_lists_the_fields_the_topic_has(tmp_path, capsys):
    log = LOGS / "six_position_emulated.mcap"
    assert main(["log", "plot", str(log), "--topic", "/imu/sample", "--field", "accel",
                 "-o", str(tmp_path / "p.png")]) == 2  # a usage mistake (review 13a #10)
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "numeric field 'accel'" in err
    assert "accel_g, " in err and "gyro_dps" in err and "accel_g.2" in err
    assert not (tmp_path / "p.png").exists()


def test_plot_of_a_field_on_an_empty_topic_says_it_is_empty(tmp_path, capsys):
    assert main(["log", "plot", str(SUN), "--topic", "/imu/sample", "--field", "accel_g",
                 "-o", str(tmp_path / "p.png")]) == 3
    assert "/imu/sample holds no messages" in capsys.readouterr().err


def test_plot_names_nested_event_fields_as_field_takes_them(tmp_path, capsys):
    assert main(["log", "plot", str(SUN), "--topic", "/procedure/event", "--field", "nope",
                 "-o", str(tmp_path / "p.png")]) == 2  # a usage mistake (review 13a #10)
    assert "fields.error_deg" in capsys.readouterr().err
    assert main(["log", "plot", str(SUN), "--topic", "/procedure/event", "--field", "fields.error_deg",
                 "-o", str(tmp_path / "p.png")]) == 0


def test_a_topic_with_no_messages_exports_a_header_and_no_rows():
    """Review 13b L11: an empty channel gave a 0-byte file; a CSV reader expects at least the header."""
    import io

    from bench.cli.csv_export import write_rows

    out = io.StringIO()
    assert write_rows(out, lambda: iter(()), "csv") == 0
    assert out.getvalue().splitlines() == ["log_time_ns,publish_time_ns"]
