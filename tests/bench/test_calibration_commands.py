"""`bench calibration show FILE` and `bench calibration merge A B -o OUT`: the unit's file as a person reads it,
and one unit's files combined, each refusal one sentence with exit 2 and no file written."""

import json
import os

import numpy as np
import pytest

from bench.cli.app import main


def provenance(procedure: str, run: str) -> dict:
    return {"procedure": procedure, "run": run, "log_sha256": "0123456789ab" + "0" * 52,
            "time": "2026-03-01T10:00:00.000Z", "software_version": "0.2.0", "temperature_c": 24.5}


ACCEL = {"matrix": (np.eye(3) / 16384).tolist(), "offset": [0.01, -0.02, 0.03],
         "provenance": provenance("six-position", "RUN-ACCEL")}
GYRO = {"matrix": (np.eye(3) / 131).tolist(), "offset": [0.5, -0.25, 0.125],
        "provenance": provenance("imu-calibration", "RUN-GYRO")}
OLD_MAG = {"magnetometer": {"hard_iron_uT": [11.0, -7.5, 3.25], "soft_iron": np.eye(3).tolist()},
           "dut": {"serial": "SN-1"}, "procedure": "attitude-check", "created": "2025-05-05T05:05:05.000Z",
           "software": {"version": "0.1.0"}, "log": {"file": "run.mcap", "sha256": "fe" * 32}}


def write(path, doc):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


@pytest.fixture()
def files(tmp_path):
    return (write(tmp_path / "a" / "calibration.json", {"accel": ACCEL, "dut": {"serial": "SN-1"}}),
            write(tmp_path / "b" / "calibration.json", {"gyro": GYRO, "dut": {"serial": "SN-1"}}),
            write(tmp_path / "20250505T050505Z_attitude-check_SN-1" / "calibration.json", OLD_MAG))


def test_show_prints_each_section_with_its_values_in_units_and_its_provenance(files, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "400")
    assert main(["calibration", "show", str(files[0])]) == 0
    out = capsys.readouterr().out
    assert "unit SN-1" in out and "accel" in out and "offset (g) [0.01, -0.02, 0.03]" in out
    assert "six-position, run RUN-ACCEL, log sha256 0123456789ab…" in out and "at 24.5 °C" in out
    assert main(["calibration", "show", str(files[2])]) == 0  # a file of before issue 15
    out = capsys.readouterr().out
    assert "hard_iron (µT) [11, -7.5, 3.25]" in out and "soft_iron (older file" in out
    assert f"attitude-check, run {files[2].parent.name}, log sha256 fefefefefefe…" in out
    assert "(older file: from its run keys)" in out


def test_show_escapes_what_would_drive_the_terminal(tmp_path, capsys):
    hostile = write(tmp_path / "h.json", {"accel": {**ACCEL, "provenance": {
        **ACCEL["provenance"], "run": "R\x1b[2J\x1b]0;owned\x07"}}, "dut": {"serial": "S\x1b[31m"}})
    assert main(["calibration", "show", str(hostile)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out


def test_merge_combines_one_units_files_and_says_where_each_section_came_from(files, tmp_path, capsys):
    out_path = tmp_path / "unit" / "sn1.json"
    out_path.parent.mkdir()
    assert main(["calibration", "merge", *map(str, files), "-o", str(out_path)]) == 0
    said = capsys.readouterr().out
    assert f"accel: from {files[0]}" in said and f"gyro: from {files[1]}" in said
    assert f"magnetometer: from {files[2]}" in said
    doc = json.loads(out_path.read_text())
    assert doc["dut"] == {"serial": "SN-1"} and doc["accel"] == ACCEL and doc["gyro"] == GYRO
    assert doc["magnetometer"]["provenance"]["procedure"] == "attitude-check"  # from the old file's run keys
    assert doc["merged_from"] == {"accel": str(files[0]), "gyro": str(files[1]), "magnetometer": str(files[2])}
    header = (tmp_path / "unit" / "sn1.h").read_text()
    assert "ACCEL_CAL_MATRIX" in header and "GYRO_CAL_MATRIX" in header and "MAG_CAL_MATRIX" in header
    assert " * gyro: imu-calibration, run RUN-GYRO," in header
    assert main(["calibration", "show", str(out_path)]) == 0 and "merged from 3 files" in capsys.readouterr().out


def test_merge_into_a_folder_writes_calibration_json_and_h(files, tmp_path, capsys):
    folder = tmp_path / "merged"
    folder.mkdir()
    assert main(["calibration", "merge", str(files[0]), str(files[1]), "-o", str(folder)]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["calibration.h", "calibration.json"]


def refused(args, capsys, exit_code: int = 2) -> str:
    code = main(args)
    err = capsys.readouterr().err
    assert code == exit_code and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_merge_refuses_a_mix_of_units_two_sections_of_a_kind_and_an_input_as_output(files, tmp_path, capsys):
    other = write(tmp_path / "c.json", {"gyro": GYRO, "dut": {"serial": "SN-2"}})
    out = tmp_path / "out.json"
    err = refused(["calibration", "merge", str(files[0]), str(other), "-o", str(out)], capsys)
    assert f"{files[0]} is of the unit SN-1 and {other} of SN-2: merge only one unit's files" in err
    twice = write(tmp_path / "d.json", {"gyro": {**GYRO, "provenance": provenance("imu-calibration", "RUN-2")},
                                        "dut": {"serial": "SN-1"}})
    err = refused(["calibration", "merge", str(files[1]), str(twice), "-o", str(out)], capsys)
    assert f"both {files[1]} and {twice} hold a \"gyro\" section" in err
    accel_twice = write(tmp_path / "e.json", {"accel": {**ACCEL, "offset": [0, 0, 0]}, "dut": {"serial": "SN-1"}})
    err = refused(["calibration", "merge", str(files[0]), str(accel_twice), "-o", str(out)], capsys)
    assert f"both {files[0]} and {accel_twice} hold an \"accel\" section" in err
    before = files[0].read_bytes()
    err = refused(["calibration", "merge", str(files[0]), str(files[1]), "-o", str(files[0])], capsys)
    assert "is the same file as the input" in err and files[0].read_bytes() == before
    os.symlink(tmp_path / "elsewhere.json", tmp_path / "link.json")
    err = refused(["calibration", "merge", str(files[0]), str(files[1]), "-o", str(tmp_path / "link.json")], capsys,
                  exit_code=3)  # an output the bench may not write, as every command's (bench.safe_files)
    assert "it is a symbolic link" in err
    assert not out.exists() and not (tmp_path / "elsewhere.json").exists()
    refused(["calibration", "merge", str(files[0]), "-o", str(out)], capsys)


def test_show_refuses_a_file_without_sections_and_a_missing_file(tmp_path, capsys):
    empty = write(tmp_path / "empty.json", {"dut": {"serial": "SN-1"}, "procedure": "record"})
    err = refused(["calibration", "show", str(empty)], capsys)
    assert f"the calibration file {empty} holds none of the sections accel, gyro" in err
    err = refused(["calibration", "show", str(tmp_path / "nothing.json")], capsys)
    assert "does not exist" in err


def test_merge_takes_a_section_two_files_carry_word_for_word_as_one(files, tmp_path, capsys):
    """Two runs given the same six-position file each carry its accel section unchanged, provenance and all:
    merging their files is merging one unit's sections, with that accel once."""
    noise = write(tmp_path / "n" / "calibration.json", {"accel": ACCEL, "gyro": GYRO, "dut": {"serial": "SN-1"}})
    out = tmp_path / "out.json"
    assert main(["calibration", "merge", str(files[0]), str(noise), "-o", str(out)]) == 0
    merged = json.loads(out.read_text())
    assert merged["accel"] == ACCEL and merged["gyro"] == GYRO
    assert merged["merged_from"] == {"accel": str(files[0]), "gyro": str(noise)}


@pytest.mark.parametrize("command", ["show", "merge"])
@pytest.mark.parametrize("section, sentence", [
    ({"accel": {"matrix": [[1, 0, 0], [0, 1, 0]], "offset": [0, 0, 0]}}, "accel.matrix"),
    ({"accel": {"matrix": np.eye(3).tolist()}}, "\"accel\" needs \"offset\""),
    ({"gyro": {"matrix": np.eye(3).tolist(), "offset": ["abc", 0, 0]}}, "gyro.offset"),
    ({"temperature": {"reference_c": 25.0, "gyro_bias_dps": [[0, 1], [0, 1], [0, 1]],
                      "accel_offset_mg_per_c": [0, 0, 0], "mag_offset_uT_per_c": [0, 0, 0]}}, "gyro_bias_dps"),
])
def test_show_and_merge_refuse_a_section_the_bench_could_not_apply_naming_the_file(section, sentence, command,
                                                                                 files, tmp_path, capsys):
    bad = write(tmp_path / "bad.json", {**section, "dut": {"serial": "SN-1"}})
    argv = ["calibration", "show", str(bad)] if command == "show" else \
        ["calibration", "merge", str(files[1]), str(bad), "-o", str(tmp_path / "out.json")]
    err = refused(argv, capsys)
    assert str(bad) in err and sentence in err
    assert not (tmp_path / "out.json").exists()


def test_a_key_given_twice_in_one_object_is_refused_not_the_last_taken(tmp_path, capsys):
    path = tmp_path / "twice.json"
    second = json.dumps({**ACCEL, "matrix": np.eye(3).tolist()})
    path.write_text(f'{{"dut": {{"serial": "SN-1"}}, "accel": {json.dumps(ACCEL)}, "accel": {second}}}',
                    encoding="utf-8")
    for argv in (["calibration", "show", str(path)], ["record", "--emulate", "--duration", "1", "--calibration",
                                                      str(path), "--out", str(tmp_path / "runs")]):
        err = refused(argv, capsys)
        assert 'holds the key "accel" twice in one object' in err
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_show_says_when_the_rate_random_walk_or_a_bias_instability_is_only_a_bound(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "400")
    gyro = {"angle_random_walk_dps_per_rthz": [0.01] * 3, "bias_instability_dps": [0.004] * 3,
            "rate_random_walk_dps_per_s_rthz": [5e-4] * 3}
    accel = {"velocity_random_walk_ug_per_rthz": [300.0] * 3, "bias_instability_ug": [40.0] * 3}
    for bound, said in ((True, "K (°/s/√s) at most [0.0005, 0.0005, 0.0005] (upper bounds"),
                        (False, "K (°/s/√s) [0.0005, 0.0005, 0.0005]; accel")):
        noise = {"gyro": {**gyro, "rate_random_walk_is_upper_bound": bound},
                 "accel": {**accel, "bias_instability_is_upper_bound": bound},
                 "provenance": provenance("noise", "RUN-N")}
        path = write(tmp_path / f"{bound}.json", {"noise": noise, "dut": {"serial": "SN-1"}})
        assert main(["calibration", "show", str(path)]) == 0
        out = capsys.readouterr().out
        assert said in out
        assert ("B (µg) at most [40, 40, 40]" in out) == bound and "B (°/s) [0.004, 0.004, 0.004]" in out
