"""The bench and the emulator in two processes, over the real byte paths (Bus Pirate and panel on ptys).

These run in wall-clock time (the emulator cannot share the bench's virtual
clock), so they use short captures and a small lamp set.
"""

import json

import pytest
from mcap.reader import make_reader

from tests.links import Bench, Emulator

PROFILES = __import__("fixtures").PROFILES_DIR


def four_lamp_profile(tmp_path):
    text = (PROFILES / "default.toml").read_text()
    head, _, lamps = text.partition("[[light_panel.lamp]]")
    kept = "[[light_panel.lamp]]" + "[[light_panel.lamp]]".join(lamps.split("[[light_panel.lamp]]")[:4])
    # lamps 0..3 of the default set, plus one lighting three faces
    path = tmp_path / "four_lamps.toml"
    path.write_text(head + kept + "\n[[light_panel.lamp]]\ndirection_fixture = [0.577, 0.577, 0.577]\n"
                    "illuminance_lux = 2000.0\n")
    return path


@pytest.fixture
def emulator(tmp_path):
    emu = Emulator(tmp_path, four_lamp_profile(tmp_path))
    yield emu
    emu.stop()


@pytest.fixture(params=["buspirate", "slcan"])
def bridged(request, tmp_path):
    """The emulator behind either bridge (its station file points at that one), with the panel."""
    emu = Emulator(tmp_path, four_lamp_profile(tmp_path), serve=(request.param, "light-panel"))
    yield emu
    emu.stop()


def place_the_unit_six_times(bench, emulator):
    """Answer each placement prompt as a technician would: turn the (emulated) unit, then press Enter.

    (A loaded host overflows the FIFO now and then and a capture is taken again: give each position time.)
    """
    for number, key in enumerate(("+Z up", "-Z up", "+Y up", "-Y up", "+X up", "-X up"), start=1):
        bench.out.wait_for(f"Position {number} of 6: {key}.", 180)
        emulator.command(f"pose {key}")
        bench.answer()


def six_position(tmp_path, emulator, serial, *more):
    """A six-position run on the emulator's station, its serial number ``serial``, with ``more`` arguments."""
    return Bench(tmp_path, ["run", "six-position", "--station", str(emulator.station), "--serial", serial, *more,
                            "--out", "runs"])


def assert_named_without_traceback(bench, words):
    """The bench's output names the problem in ``words``, as a sentence and not a traceback."""
    text = "\n".join(bench.out.seen)
    assert words in text and "Traceback" not in text


def procedure_events(run_dir):
    """The run's /procedure/event messages, decoded, in the log's order."""
    with open(run_dir / "run.mcap", "rb") as fh:
        return [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=["/procedure/event"])]


def run_dirs(path):
    return sorted(p for p in path.iterdir() if p.is_dir())


def test_six_position_over_each_bridge_driven_in_two_processes(tmp_path, bridged):
    emulator = bridged
    bench = six_position(tmp_path, emulator, "PTY-1", "--capture-seconds", "1")
    place_the_unit_six_times(bench, emulator)
    assert bench.finish(300) == 0, "\n".join(bench.out.seen[-20:])
    (run_dir,) = run_dirs(tmp_path / "runs")
    result = json.loads((run_dir / "result.json").read_text())
    assert result["outcome"] == "PASS" and result["station"]["name"] == "emulated-over-pty"
    z = next(m for m in result["measurements"] if m["name"] == "accel.zero_g_offset.z")
    assert z["value"] == pytest.approx(55.0, abs=1.0)  # the profile's offset, measured through the bridge
    # the link measured at connect time and the rate chosen from it, logged
    (budget,) = [e["fields"] for e in procedure_events(run_dir) if e["event"] == "link_budget"]
    assert 0 < budget["rate_hz"] <= budget["asked_rate_hz"] and budget["link_share"] <= budget["max_link_share"]


def test_sun_vector_over_each_bridge_and_the_panel_pty(tmp_path, bridged):
    emulator = bridged
    bench = Bench(tmp_path, ["run", "sun-vector", "--station", str(emulator.station), "--serial", "PTY-2",
                             "--out", "runs"])
    bench.out.wait_for("Mount the unit on the light-panel fixture")
    bench.answer()
    assert bench.finish(180) == 0, "\n".join(bench.out.seen[-20:])
    (run_dir,) = run_dirs(tmp_path / "runs")
    lamps = json.loads((run_dir / "result.json").read_text())["data"]["lamps"]
    assert len(lamps) == 5 and all(lamp["error_deg"] < 2.0 for lamp in lamps)


def test_a_unit_that_stops_answering_over_the_pty_is_an_error_with_the_log_kept(tmp_path, emulator):
    bench = six_position(tmp_path, emulator, "PTY-3", "--capture-seconds", "1")
    bench.out.wait_for("Position 1 of 6: +Z up.")
    emulator.command("pose +Z up")
    bench.answer()
    bench.out.wait_for("Position 2 of 6")
    emulator.command("stop")
    bench.answer()
    assert bench.finish() == 3
    assert_named_without_traceback(bench, "I2C communication failed at address 0x68")
    (run_dir,) = run_dirs(tmp_path / "runs")
    result = json.loads((run_dir / "result.json").read_text())
    assert result["outcome"] == "ERROR" and result["steps"][1]["outcome"] == "PASS"


def test_an_unplugged_bus_pirate_is_an_error_naming_it(tmp_path, emulator):
    bench = six_position(tmp_path, emulator, "PTY-4", "--capture-seconds", "1")
    bench.out.wait_for("Position 1 of 6: +Z up.")
    emulator.command("disconnect buspirate")
    bench.answer()
    assert bench.finish() == 3
    assert_named_without_traceback(bench, "disconnected")


def test_a_port_in_use_is_reported_busy(tmp_path, emulator):
    import serial

    holder = serial.serial_for_url(emulator.paths["buspirate"], exclusive=True)
    try:
        bench = six_position(tmp_path, emulator, "X")
        assert bench.finish() == 3
        assert "is busy" in "\n".join(bench.out.seen)
    finally:
        holder.close()


def test_transient_nacks_are_retried_and_logged(tmp_path):
    # at the rate the link carries (a rate asked for that a loaded host's link cannot carry would be refused)
    emu = Emulator(tmp_path, four_lamp_profile(tmp_path), ["--nack-rate", "0.02"], serve=("buspirate",))
    try:
        bench = Bench(tmp_path, ["record", "--duration", "3", "--station", str(emu.station),
                                 "--serial", "NACKY", "--out", "runs", "--quiet"])
        assert bench.finish() == 0, "\n".join(bench.out.seen[-20:])
    finally:
        emu.stop()
    (run_dir,) = run_dirs(tmp_path / "runs")
    events = procedure_events(run_dir)
    assert sum(e["event"] == "i2c_retry" for e in events) > 5


def test_record_over_the_bus_pirate_accounts_for_every_sample(tmp_path, emulator):
    # 100 Hz: the emulated Bus Pirate moves 11.5 kB/s, as the real one does; the magnetometer's polls
    # (23 bytes each, two round trips) and six faces take most of what the IMU leaves, so some of the
    # magnetometer's 100 Hz samples are overwritten before a poll reaches them: the chip flags each such
    # read (DOR), and the recording counts them. Link time per second: benchmarks/transports.py
    bench = Bench(tmp_path, ["record", "--duration", "3", "--rate", "100", "--station", str(emulator.station),
                             "--serial", "REC", "--out", "runs", "--quiet"])
    assert bench.finish(60) == 0, "\n".join(bench.out.seen[-20:])
    (run_dir,) = run_dirs(tmp_path / "runs")
    data = json.loads((run_dir / "result.json").read_text())["data"]
    assert data["imu_dropped_samples"] == 0 and data["counts"]["fifo_overflows"] == 0
    assert data["counts"]["imu"] == pytest.approx(300, abs=15)
    assert data["counts"]["mag"] > 150 and data["counts"]["mag"] + data["counts"]["mag_overrun"] > 250


def test_a_wrong_chip_over_the_pty_is_an_error_naming_it(tmp_path):
    emu = Emulator(tmp_path, four_lamp_profile(tmp_path), ["--who-am-i", "0x70"], serve=("buspirate",))
    try:
        bench = six_position(tmp_path, emu, "W")
        assert bench.finish() == 3
    finally:
        emu.stop()
    assert_named_without_traceback(bench, "answered WHO_AM_I = 0x70 (an MPU-6500)")


def test_lost_serial_bytes_are_survived_by_resynchronising(tmp_path):
    emu = Emulator(tmp_path, four_lamp_profile(tmp_path), ["--drop-rate", "0.002"], serve=("buspirate",))
    try:
        bench = Bench(tmp_path, ["check", "--station", str(emu.station)])
        code = bench.finish(60)
    finally:
        emu.stop()
    assert code == 0, "\n".join(bench.out.seen)
    assert "answered as expected" in "\n".join(bench.out.seen)


def test_attitude_check_over_the_bus_pirate_and_the_panel_pty(tmp_path):
    """Three poses set by 'pose NAME' on the emulator's console, as a technician's hands would."""
    import numpy as np

    from fixtures.attitude_fixture import default_poses
    from fixtures.profile import load_profile

    profile_path = four_lamp_profile(tmp_path)
    emulator = Emulator(tmp_path, profile_path, serve=("buspirate", "light-panel"))
    try:
        poses = [p for p in default_poses(np.eye(3)) if p.name in ("reference", "turn-z-45", "tip-x-90")]
        extra = ["[attitude_check]", "lamp = 4"]
        for pose in poses:
            rows = ", ".join(str(list(map(float, r))) for r in pose.body_from_fixture)
            extra += ["[[attitude_check.pose]]", f'name = "{pose.name}"', f"body_from_fixture = [{rows}]"]
        emulator.station.write_text(emulator.station.read_text() + "\n".join(extra) + "\n")
        mag = load_profile(profile_path).magnetometer
        cal = tmp_path / "mag.json"
        cal.write_text(json.dumps({"magnetometer": {"hard_iron_uT": mag.hard_iron_uT.tolist(),
                                                    "soft_iron": mag.soft_iron.tolist()}}))
        bench = Bench(tmp_path, ["run", "attitude-check", "--station", str(emulator.station), "--serial", "PTY-9",
                                 "--out", "runs", "--calibration", str(cal)])
        bench.out.wait_for("Mount the unit on the light-panel fixture")
        bench.answer()
        for number, pose in enumerate(poses, start=1):
            bench.out.wait_for(f"Pose {number} of 3 ({pose.name})")
            emulator.command(f"pose {pose.name}")
            bench.answer()
        assert bench.finish(180) == 0, "\n".join(bench.out.seen[-20:])
    finally:
        emulator.stop()
    (run_dir,) = run_dirs(tmp_path / "runs")
    result = json.loads((run_dir / "result.json").read_text())
    assert result["data"]["lab_field_source"] == "station file [lab] magnetic_field_uT"
    assert [p["name"] for p in result["data"]["poses"]] == ["reference", "turn-z-45", "tip-x-90"]
    assert all(p["error_deg"] < 2.0 for p in result["data"]["poses"])


def test_a_light_panel_port_in_use_is_reported_busy(tmp_path, emulator):
    # before: the panel's port was opened shared, and the run went on to PASS beside the other program
    import serial

    holder = serial.serial_for_url(emulator.paths["light-panel"], exclusive=True)
    try:
        bench = Bench(tmp_path, ["run", "sun-vector", "--station", str(emulator.station), "--serial", "X",
                                 "--out", "runs"])
        assert bench.finish() == 3
    finally:
        holder.close()
    text = "\n".join(bench.out.seen)
    assert f"the light panel controller port {emulator.paths['light-panel']} is busy" in text
    assert "close that program" in text and "Traceback" not in text


def drive_six_positions_until_the_end(bench, emulator, timeout_s=240.0):
    """Place the unit at each prompt, for as long as the bench asks (a faulty link may end the run early)."""
    import time

    deadline = time.monotonic() + timeout_s
    number = 1
    keys = ("+Z up", "-Z up", "+Y up", "-Y up", "+X up", "-X up")
    while bench.proc.poll() is None and number <= 6 and time.monotonic() < deadline:
        try:
            bench.out.wait_for(f"Position {number} of 6: {keys[number - 1]}.", max(1.0, deadline - time.monotonic()))
        except AssertionError:
            break  # the run ended (or asked nothing more): its exit code and output say why
        emulator.command(f"pose {keys[number - 1]}")
        bench.answer()
        number += 1
    return bench.finish(max(10.0, deadline - time.monotonic()))


def test_corrupted_bytes_on_the_bus_pirate_are_a_link_fault_not_motion(tmp_path):
    # before: "every capture at ... was spoilt by motion" or "WHO_AM_I = 0x2b ... check which chip is fitted"
    emu = Emulator(tmp_path, four_lamp_profile(tmp_path), ["--corrupt-rate", "0.0005"], serve=("buspirate",))
    try:
        bench = Bench(tmp_path, ["run", "six-position", "--station", str(emu.station), "--serial", "CORRUPT",
                                 "--capture-seconds", "1", "--out", "runs"])
        code = drive_six_positions_until_the_end(bench, emu)
    finally:
        emu.stop()
    text = "\n".join(bench.out.seen)
    assert code in (0, 3) and "Traceback" not in text and "internal error" not in text, text[-2000:]
    if code == 3:
        assert "the Bus Pirate link on /dev/" in text and "spoilt by motion" not in text, text[-2000:]
    (run_dir,) = run_dirs(tmp_path / "runs")
    result = json.loads((run_dir / "result.json").read_text())
    assert result["outcome"] in ("PASS", "ERROR")


def test_corrupted_bytes_on_both_links_never_fail_a_good_unit(tmp_path):
    # before: FAIL (a lamp off by 4.4°, no link fault reported) or "internal error ... ValueError 'm'"
    emu = Emulator(tmp_path, four_lamp_profile(tmp_path), ["--corrupt-rate", "0.002"])
    try:
        bench = Bench(tmp_path, ["run", "sun-vector", "--station", str(emu.station), "--serial", "CORRUPT-SV",
                                 "--out", "runs"])
        bench.out.wait_for("Mount the unit on the light-panel fixture")
        bench.answer()
        code = bench.finish(240)
    finally:
        emu.stop()
    text = "\n".join(bench.out.seen)
    assert code in (0, 3) and "Traceback" not in text and "internal error" not in text, text[-2000:]
    if code == 3:
        assert "link" in text.split("ERROR", 1)[-1], text[-2000:]
    (run_dir,) = run_dirs(tmp_path / "runs")
    events = procedure_events(run_dir)
    assert code == 3 or any(e["event"] == "link_fault" for e in events)  # a pass had corruption to recover from
