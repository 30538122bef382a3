"""The unit's calibration (issue 15): one calibration.json whose sections each say where they came from.

A section is one of :data:`SECTIONS`; each carries a ``"provenance"`` (:data:`PROVENANCE_KEYS`): the
procedure and run folder that took it, the sha256 of that run's finished log, when, the bench version and
the die temperature at which it was taken (None where the procedure does not know it). Three things build
the unit's file from the sections:

- a run's own sections are stamped (:func:`stamped`) when the run ends, before its result is logged, so that
  ``bench log report`` remakes the same file; the log's sha256 is known only once the log is closed, so it is
  filled in where the files are written (:func:`with_log_sha256`);
- the sections of the ``--calibration`` files a run was given are carried into its file unchanged
  (:func:`carried_sections`), refusing a file of another serial number and a kind given twice;
- ``bench calibration merge`` combines files the same way (:func:`merge_documents`).

A file written before provenance existed has none in its sections: its run keys ("procedure", "created",
"software", "log") stand for it (:func:`file_sections`), the run folder being the folder the file is in.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.config.calibration_json import read_document
from bench.errors import ConfigError
from bench.text_safety import terminal_safe

SECTIONS = ("accel", "gyro", "magnetometer", "faces", "noise", "temperature")  # issue 15's "Formats"
PROVENANCE_KEYS = ("procedure", "run", "log_sha256", "time", "software_version", "temperature_c")


@dataclass(frozen=True)
class RunStamp:
    """What a run's own sections are stamped with (everything of the provenance but the log's sha256)."""

    procedure: str
    run: str  # the run folder's name
    time: str  # when the run ended, ISO 8601 UTC
    software_version: str

    def provenance(self, temperature_c: Any) -> dict[str, Any]:
        return {"procedure": self.procedure, "run": self.run, "log_sha256": None, "time": self.time,
                "software_version": self.software_version, "temperature_c": _temperature(temperature_c)}


def _temperature(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return round(float(value), 3)


def stamped(calibration: dict[str, Any], stamp: RunStamp, carried: dict[str, Any] | None = None) -> dict[str, Any]:
    """A run's calibration with the ``carried`` sections beside its own, each own section (one without a
    provenance) given the run's; a section's "temperature_c" (the die temperature its procedure measured it
    at) moves into its provenance. The run's own sections win over carried ones of the same kind."""
    out = {k: v for k, v in (carried or {}).items() if k not in calibration}
    for key, value in calibration.items():
        if key in SECTIONS and isinstance(value, dict) and "provenance" not in value:
            value = dict(value)
            value["provenance"] = stamp.provenance(value.pop("temperature_c", None))
        out[key] = value
    return out


def with_log_sha256(calibration: dict[str, Any], result: dict[str, Any]) -> dict[str, Any]:
    """``calibration`` with the finished log's sha256 in the provenance of the run's own sections (those stamped
    with its procedure and end time and no sha256 yet), and a provenance from the result for a section of a log
    written before provenance existed. ``calibration`` itself is left as it is (it is the logged record)."""
    sha = (result.get("log") or {}).get("sha256")
    out = {}
    for key, value in calibration.items():
        if key in SECTIONS and isinstance(value, dict):
            value = copy.deepcopy(value)
            provenance = value.get("provenance")
            if not isinstance(provenance, dict):
                value["provenance"] = {**_result_provenance(result), "log_sha256": sha}
            elif provenance.get("log_sha256") is None and _own(provenance, result):
                provenance["log_sha256"] = sha
        out[key] = value
    return out


def _own(provenance: dict[str, Any], result: dict[str, Any]) -> bool:
    return provenance.get("procedure") == result.get("procedure") and provenance.get("time") == result.get("ended")


def _result_provenance(result: dict[str, Any]) -> dict[str, Any]:
    return {"procedure": result.get("procedure"), "run": None, "log_sha256": None, "time": result.get("ended"),
            "software_version": (result.get("software") or {}).get("version"), "temperature_c": None}


def file_serial(doc: dict[str, Any]) -> str | None:
    """The serial number a calibration file names (None: a hand-written file that names none)."""
    dut = doc.get("dut")
    serial = dut.get("serial") if isinstance(dut, dict) else None
    return serial if isinstance(serial, str) else None


def legacy_provenance(doc: dict[str, Any], path: Path) -> dict[str, Any]:
    """The provenance of a section of a file written before sections carried one: the file's run keys."""
    log = doc.get("log") if isinstance(doc.get("log"), dict) else {}
    software = doc.get("software") if isinstance(doc.get("software"), dict) else {}
    return {"procedure": doc.get("procedure"), "run": Path(path).resolve().parent.name,
            "log_sha256": log.get("sha256"), "time": doc.get("created"),
            "software_version": software.get("version"), "temperature_c": None}


def file_sections(path: str | Path, doc: dict[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """The known sections of a calibration file, each with its provenance (one made from the file's run keys for
    a file written before provenance existed)."""
    doc = read_document(path) if doc is None else doc
    out = {}
    for key in SECTIONS:
        if key not in doc:
            continue
        section = doc[key]
        if not isinstance(section, dict):
            raise ConfigError(f"the calibration file {terminal_safe(path)}: \"{key}\" must be a JSON object, not "
                              f"{terminal_safe(repr(section)[:40])}")
        section = copy.deepcopy(section)
        if not isinstance(section.get("provenance"), dict):
            section["provenance"] = legacy_provenance(doc, Path(path))
        out[key] = section
    return out


def _refuse_serial(path: Path, serial: str | None, wanted: str | None, what: str) -> None:
    if serial is not None and wanted is not None and serial != wanted:
        raise ConfigError(f"the calibration file {terminal_safe(path)} is of the unit {terminal_safe(serial)}, "
                          f"not {what} {terminal_safe(wanted)}: give the calibration of this unit")


def carried_sections(paths: Iterable[str | Path], serial: str | None) -> dict[str, dict[str, Any]]:
    """The sections of a run's --calibration files, to carry into its calibration.json; a file of another
    serial number than the run's unit, or a kind of section in two files, is refused in one sentence."""
    carried: dict[str, dict[str, Any]] = {}
    origin: dict[str, Path] = {}
    for path in map(Path, paths):
        doc = read_document(path)
        _refuse_serial(path, file_serial(doc), serial, "the unit under test,")
        for key, section in file_sections(path, doc).items():
            if key in carried and carried[key] == section:
                continue  # the same section, carried into both files from one run: one section, not two
            if key in carried:
                raise ConfigError(f"two --calibration files hold {article(key)} \"{key}\" section "
                                  f"({terminal_safe(origin[key])} "
                                  f"and {terminal_safe(path)}): give only one")
            carried[key], origin[key] = section, path
    return carried


def article(word: str) -> str:
    """ "a" or "an" before ``word`` (a section's name: "an accel section", "a gyro section")."""
    return "an" if word[:1].lower() in "aeiou" else "a"


def merge_documents(paths: list[Path]) -> tuple[dict[str, Any], dict[str, Path]]:
    """(the merged sections with the unit's serial, which file each section came from). A mix of serial
    numbers, or a kind of section in two different forms, is refused in one sentence; so is a file with no
    section. A section that two files hold word for word, provenance and all (both runs were given the same
    file), is one section: it comes from the first file that holds it."""
    sections: dict[str, Any] = {}
    origin: dict[str, Path] = {}
    serial, serial_from = None, None
    for path in paths:
        doc = read_document(path)
        this = file_serial(doc)
        if this is not None and serial is not None and this != serial:
            raise ConfigError(f"{terminal_safe(serial_from)} is of the unit {terminal_safe(serial)} and "
                              f"{terminal_safe(path)} of {terminal_safe(this)}: merge only one unit's files")
        if this is not None and serial is None:
            serial, serial_from = this, path
        found = file_sections(path, doc)
        if not found:
            raise ConfigError(f"the calibration file {terminal_safe(path)} holds none of the sections "
                              f"{', '.join(SECTIONS)}: give a calibration.json written by the bench")
        for key, section in found.items():
            if key in sections and sections[key] == section:
                continue  # the same section (its provenance too) carried into both files: one section, not two
            if key in sections:
                raise ConfigError(f"both {terminal_safe(origin[key])} and {terminal_safe(path)} hold "
                                  f"{article(key)} \"{key}\" "
                                  "section: merge only one of each kind (leave one file out)")
            sections[key], origin[key] = section, path
    return {"dut": {"serial": serial}, **sections}, origin


def face_entries(faces: dict[str, Any]) -> dict[str, Any]:
    """The faces of a "faces" section by name: its "provenance" is no face."""
    return {name: entry for name, entry in faces.items() if name != "provenance"}


def section_names(doc: dict[str, Any]) -> list[str]:
    """The known sections a document holds, in the order of :data:`SECTIONS`."""
    return [k for k in SECTIONS if isinstance(doc.get(k), dict)]

