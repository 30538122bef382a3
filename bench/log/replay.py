"""Replay: run a procedure again, drivers included, on the bus transactions a log recorded.

The replay bus answers the drivers' transactions from the recording, in
order, and refuses anything else: when the drivers ask for something the
recording does not hold (a changed register sequence), the run stops as
ERROR naming the transaction, what was asked and what was recorded. The
run's clock follows the log: each replayed transaction sets it to the times
the recording gives, and waiting in between adds what is waited. The
technician's answers and the fixtures' states come from the log too.
"""

from __future__ import annotations

import base64
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.config.wiring import FaceWiring
from bench.errors import HardwareError
from bench.log.logfile import LogError, check_file, fast_messages, read_metadata
from bench.log.schema import RUN_METADATA
from bench.log.values import (
    LogValueError,
    check_readable,
    fail,
    parse_json,
    run_options,
    run_wiring,
    start_time,
    validate_message,
    validate_run_metadata,
)
from bench.run.operator import Prompt
from bench.run.runner import RunSetup
from drivers.i2c import DEFAULT_MAX_READ_BYTES, BusDisconnected, I2CError, I2CNack, I2CTimeout

TOPICS = ("/bus/transaction", "/operator/prompt", "/fixture/state", "/procedure/event", "/result", "/measurement")


class ReplayDivergence(HardwareError):
    """The drivers asked for a transaction the recording does not hold."""


class ReplayClock:
    """The run's clock in a replay.

    A wait ends no earlier than the recording's next transaction began (within
    a second): on a real-time recording the procedure decided what to do next
    at about that moment, late by the host's scheduling, and deciding at the
    same clock value is what makes it decide the same way.
    """

    is_virtual = True
    CATCH_UP_S = 1.0

    def __init__(self, start: float):
        self._now = start
        self.next_recorded = lambda: None  # the replay bus tells when its next transaction began

    def now(self) -> float:
        return self._now

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            target = self._now + seconds
            upcoming = self.next_recorded()
            if upcoming is not None and target < upcoming < target + self.CATCH_UP_S:
                target = upcoming
            self._now = target

    def advance(self, seconds: float) -> None:
        self.sleep(seconds)

    def follow(self, t: float) -> None:
        """The recording says it is ``t`` now (never backwards)."""
        self._now = max(self._now, t)


def _describe(address: int, write: bytes, read_length: int) -> str:
    return f"address 0x{address:02x}, write [{write.hex(' ') or 'nothing'}], read {read_length} bytes"


class ReplayBus:
    def __init__(self, transactions: list[dict[str, Any]], clock: ReplayClock,
                 max_read_bytes: int = DEFAULT_MAX_READ_BYTES):
        self.transactions = transactions
        self.clock = clock
        self.max_read_bytes = max_read_bytes
        self.position = 0
        clock.next_recorded = self.next_start

    def next_start(self) -> float | None:
        return self.transactions[self.position]["time"] if self.position < len(self.transactions) else None

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        k = self.position
        asked = _describe(address, bytes(write), read_length)
        if k >= len(self.transactions):
            raise ReplayDivergence(f"replay transaction {k}: the drivers asked for {asked}, but the recording ends "
                                   f"after {len(self.transactions)} transactions")
        rec = self.transactions[k]
        rec_write = base64.b64decode(rec["write"])
        if (rec["address"], rec_write, rec["read_length"]) != (address, bytes(write), read_length):
            raise ReplayDivergence(
                f"replay transaction {k}: the drivers asked for {asked}, but the recording holds "
                f"{_describe(rec['address'], rec_write, rec['read_length'])}: the drivers' register sequence has "
                "changed since the recording")
        self.position += 1
        self.clock.follow(rec["time"])
        self.clock.follow(rec.get("end", rec["time"]))
        status = rec["status"]
        if status == "ok":
            return base64.b64decode(rec["read"])
        error = {"nack": I2CNack, "timeout": I2CTimeout, "disconnected": BusDisconnected}.get(status, I2CError)
        raise error(rec.get("error") or f"recorded {status}", address)

    def close(self) -> None:
        pass


class ReplayOperator:
    """Gives the recorded answers, prompt by prompt; prints what a console operator would when given one."""

    def __init__(self, prompts: list[dict[str, Any]], console=None):
        self.answers = [p.get("answer") for p in prompts]
        self.console = console

    def say(self, text: str, level: str = "info") -> None:
        if self.console is not None:
            self.console.print(text, markup=False)

    def ask(self, prompt: Prompt) -> str:
        answer = self.answers.pop(0) if self.answers else prompt.default
        if answer is None:  # the recording's technician stopped here
            from bench.errors import OperatorAbort

            raise OperatorAbort("the recorded run was stopped at this prompt")
        return answer

    def status(self, text: str) -> None:
        pass


class ReplayJig:
    name = "six-position-jig (replay)"
    emulated = False

    def __init__(self, states: list[dict[str, Any]]):
        self.placed = [s.get("placed") for s in states]

    def place(self, position, prompt, operator) -> str | None:
        operator.ask(prompt)
        return self.placed.pop(0) if self.placed else None

    def capture_started(self, position) -> None:
        pass

    def attitude_quaternion(self) -> None:
        return None


class ReplayPanelController:
    def __init__(self, idn: str, lamps: int, states: list[dict[str, Any]]):
        self.idn, self.lamps = idn, lamps
        self.states = [s.get("placed") for s in states]

    def identify(self) -> str:
        return self.idn

    def lamp_count(self) -> int:
        return self.lamps

    def lamp_on(self, index: int) -> None:
        pass

    def all_off(self) -> None:
        pass

    def lit(self) -> int | None:
        state = self.states.pop(0) if self.states else "all off"
        return None if state in (None, "all off") else int(state.split()[1])

    def close(self) -> None:
        pass


def _replay_attitude_fixture(panel, placements: list[dict[str, Any]]):
    """The attitude fixture in a replay: the technician's recorded answers place the unit."""
    from fixtures.attitude_fixture import AttitudeFixture

    class ReplayAttitudeFixture(AttitudeFixture):
        name = "attitude-fixture (replay)"

        def __init__(self):
            super().__init__(panel)
            self.placed = [s.get("placed") for s in placements]

        def place(self, pose, prompt, operator) -> str | None:
            super().place(pose, prompt, operator)
            return self.placed.pop(0) if self.placed else None

    return ReplayAttitudeFixture()


def _is_lamp_state(state: dict[str, Any]) -> bool:
    return state.get("requested") == "all off" or str(state.get("requested", "")).startswith("lamp ")


def _logged_fields(path, events, name: str, what: str) -> dict[str, Any]:
    event = next((e for e in events if e["event"] == name), None)
    if event is None:
        raise LogError(f"{path}: the recorded run never got as far as {what}, so there is nothing to replay")
    return event["fields"]


def _attitude_check(path, events, states, options, wiring, clock):
    from bench.config.calibration_files import MagnetometerCalibration
    from fixtures.attitude_fixture import Pose
    from fixtures.light_panel import LightPanel, PanelLamp
    from procedures.attitude_check.procedure import AttitudeCheck

    panel_fields = _logged_fields(path, events, "panel_identified", "identifying the light panel")
    setup = _logged_fields(path, events, "attitude_setup", "finding the MPU-9250 and the AK8963")
    lamps = [PanelLamp(i, np.asarray(d)) for i, d in enumerate(panel_fields["lamp_directions_fixture"])]
    _check_lamp_states(path, [s for s in states if _is_lamp_state(s)], panel_fields["lamps"])
    if setup["lamp"] >= len(lamps):
        fail(f"{path}: the attitude_setup event", ("fields", "lamp"), setup["lamp"],
             f"one of the panel's lamps 0..{len(lamps) - 1}")
    controller = ReplayPanelController(panel_fields["idn"], panel_fields["lamps"],
                                       [s for s in states if _is_lamp_state(s)])
    panel = LightPanel(controller, lamps, np.asarray(panel_fields["body_from_fixture"]), clock)
    fixture = _replay_attitude_fixture(panel, [s for s in states if not _is_lamp_state(s)])
    poses = tuple(Pose(p["name"], p["description"], np.asarray(p["body_from_fixture"])) for p in setup["poses"])
    cal = setup.get("magnetometer_calibration")
    magnetometer = None if cal is None else MagnetometerCalibration.from_dict(cal)
    responsivity = next((e for e in events if e["event"] == "responsivity"), None)
    used = None
    if responsivity is not None and responsivity["fields"].get("source") == "calibration file":
        used = responsivity["fields"]["responsivities"]
        _responsivities(path, used, wiring["faces"])
    faces = _faces(wiring)
    procedure = AttitudeCheck(faces, lamps, setup["lamp"], poses, np.asarray(setup["lab_field_fixture_uT"]),
                              setup["lab_field_source"], wiring["mux_address"], wiring["imu_address"], used,
                              magnetometer, calibrate_magnetometer=bool(options.get("calibrate_magnetometer")))
    return procedure, fixture


def _faces(wiring: dict[str, Any]) -> list[FaceWiring]:
    """The unit's faces as the run's metadata recorded them."""
    return [FaceWiring(x["face"], np.asarray(x["normal_body"], float), x["mux_channel"]) for x in wiring["faces"]]


@dataclass
class Recording:
    path: Path
    run: dict[str, str]
    messages: dict[str, list[dict[str, Any]]]


def read_recording(path: str | Path) -> Recording:
    """The run metadata and the messages a replay uses, every value checked before the replay sees it."""
    path = Path(path)
    check_file(path)
    check_readable(path)
    messages: dict[str, list] = defaultdict(list)
    run = read_metadata(path).get(RUN_METADATA)  # checked: summary CRC, index, the record's own CRC
    if run is None:
        raise LogError(f"{path} has no run metadata: it was not written by a bench run")
    validate_run_metadata(run, f"{path}: the run metadata")
    max_read_bytes = int(run.get("max_read_bytes", DEFAULT_MAX_READ_BYTES))
    for topic, _, data in fast_messages(path, set(TOPICS)):  # checked: data-section and chunk CRCs, bounds
        where = f"{path}: {topic} message {len(messages[topic]) + 1}"
        messages[topic].append(validate_message(topic, parse_json(data, where), where, max_read_bytes))
    messages["/bus/transaction"].sort(key=lambda t: t["seq"])
    return Recording(path, run, messages)


def _option(options: dict[str, Any], key: str, path) -> Any:
    if key not in options:
        raise LogValueError(f"{path}: the run metadata options lack {key}, which this procedure needs: the log is "
                            "damaged or was not written by adcs-bench")
    return options[key]


def _check_lamp_states(path, states: list[dict[str, Any]], lamps: int) -> None:
    """Each lamp state a replayed panel reports: "all off", "lamp k" with k a lamp the panel has, or nothing."""
    for i, state in enumerate(states, start=1):
        placed = state.get("placed")
        words = placed.split() if isinstance(placed, str) else []
        if placed in (None, "all off") or (len(words) == 2 and words[0] == "lamp" and words[1].isdigit()
                                           and int(words[1]) < lamps):
            continue
        fail(f"{path}: /fixture/state message {i}", ("placed",), placed, f"\"all off\" or \"lamp k\" with k "
             f"0..{lamps - 1}")


def _responsivities(path, used: dict[str, float] | None, faces: list[dict[str, Any]]) -> None:
    missing = sorted({f["face"] for f in faces} - set(used or {}))
    if used is not None and missing:
        raise LogValueError(f"{path}: the responsivity event gives no responsivity for face {missing[0]}: the log "
                            "is damaged or was not written by adcs-bench")


def _six_position(path, events, states, options, wiring, clock):
    from procedures.six_position.procedure import SixPositionCalibration

    procedure = SixPositionCalibration(_option(options, "capture_seconds", path), imu_address=wiring["imu_address"])
    return procedure, ReplayJig(states)


def _sun_vector(path, events, states, options, wiring, clock):
    from fixtures.light_panel import LightPanel, PanelLamp
    from procedures.sun_vector.procedure import SunVectorTest

    f = _logged_fields(path, events, "panel_identified", "identifying the light panel")
    _check_lamp_states(path, states, f["lamps"])
    lamps = [PanelLamp(i, np.asarray(d)) for i, d in enumerate(f["lamp_directions_fixture"])]
    controller = ReplayPanelController(f["idn"], f["lamps"], states)
    fixture = LightPanel(controller, lamps, np.asarray(f["body_from_fixture"]), clock)
    used = next((e["fields"]["responsivities"] for e in events if e["event"] == "responsivity"), None)
    from_file = bool(options.get("calibration"))
    if from_file:
        _responsivities(path, used, wiring["faces"])
    faces = _faces(wiring)
    procedure = SunVectorTest(faces, lamps, wiring["mux_address"], used if from_file else None,
                              _option(options, "calibrate_faces", path))
    return procedure, fixture


def _record(path, events, states, options, wiring, clock):
    from procedures.record.procedure import RecordCapture

    faces = _faces(wiring)
    procedure = RecordCapture(_option(options, "duration_s", path), _option(options, "rate_hz", path),
                              wiring["imu_address"], wiring["mux_address"], faces)
    return procedure, ReplayJig(states)


BUILDERS = {"six-position": _six_position, "sun-vector": _sun_vector, "attitude-check": _attitude_check,
            "record": _record}


def replay_setup(path: str | Path, procedure_name: str, out_root: Path, console=None) -> tuple[RunSetup, Recording]:
    rec = read_recording(path)
    run = rec.run
    if run.get("procedure") != procedure_name:
        from bench.errors import ConfigError

        raise ConfigError(f"{path} records a {run.get('procedure')!r} run, not {procedure_name!r}: replay it as "
                          f"'bench run {run.get('procedure')} --replay {path}'")
    if "wiring" not in run or "options" not in run:
        raise LogError(f"{path} was written before replays were possible (no wiring in its metadata)")
    where = f"{path}: the run metadata"
    wiring, options = run_wiring(run, where), run_options(run, where)
    clock = ReplayClock(start_time(run, where))
    bus = ReplayBus(rec.messages["/bus/transaction"], clock, int(run.get("max_read_bytes", DEFAULT_MAX_READ_BYTES)))
    operator = ReplayOperator(rec.messages["/operator/prompt"], console)
    build = BUILDERS.get(procedure_name)
    if build is None:
        raise LogError(f"{path}: procedure {procedure_name!r} cannot be replayed")
    procedure, fixture = build(path, rec.messages["/procedure/event"], rec.messages["/fixture/state"], options,
                               wiring, clock)
    setup = RunSetup(procedure=procedure, out_root=Path(out_root), serial=run.get("serial", "UNKNOWN"),
                     station=f"replay of {run.get('station', '?')}", clock=clock, operator=operator, bus=bus,
                     bus_name=f"replay:{path}", fixture=fixture, emulated=run.get("emulated") == "true",
                     metadata={"replay_of": str(path), "wiring": run["wiring"], "options": run["options"]})
    return setup, rec


def compare_with_recording(result: dict[str, Any], rec: Recording) -> list[str]:
    """Differences between the replayed run's measurements and the recorded ones (empty: identical)."""
    recorded = {m["name"]: m for m in rec.messages["/measurement"]}
    now = {m["name"]: m for m in result["measurements"]}
    out = []
    for name in sorted(set(recorded) | set(now)):
        a, b = recorded.get(name), now.get(name)
        if a is None or b is None:
            out.append(f"{name}: {'only in the replay' if a is None else 'missing from the replay'}")
        elif a["outcome"] != b["outcome"] or not _same(a["value"], b["value"]):
            out.append(f"{name}: recorded {a['value']} ({a['outcome']}), replayed {b['value']} ({b['outcome']})")
    return out


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= 1e-9 * max(1.0, abs(a))
