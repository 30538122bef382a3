"""junit.xml: one test case per measurement, so CI dashboards show a run like a test suite.

Written to the strict JUnit schema most tools check against (the Ant format as Windy Road's JUnit.xsd
defines it) and to Jenkins' (the xunit plugin's junit-10.xsd), which accepts a superset:

- ``testsuite`` carries name, timestamp (ISO 8601 without fraction or zone: UTC here), hostname, tests,
  failures, errors and time; ``skipped`` only when a step was skipped;
- ``properties`` first, then the test cases, each with classname, name and time; then the suite's
  ``system-out`` (every measurement as a line) and ``system-err`` (why the run stopped, if it did), which
  the strict schema requires there and nowhere else;
- the step that ended an ERROR or ABORTED run is an ``error`` case with its step's time; the steps that
  never ran after it are ``skipped`` cases (the one element outside the strict schema's definition: a
  PASS or FAIL run has none, so its file is valid against the strict schema as it is).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import Any

from bench.reports.text import format_limits, format_measurement
from bench.text_safety import xml_safe

_ISO_SECONDS = re.compile(r"\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}")
EPOCH = "1970-01-01T00:00:00"  # a result with no readable start time (a damaged log): still a valid timestamp
SKIPPED_MESSAGE = "not run: an earlier step ended the run"


def _element(parent: ET.Element | None, tag: str, attrs: dict[str, Any], text: str | None = None) -> ET.Element:
    """An element whose attribute values and text are XML-safe whatever the log or the technician gave."""
    safe = {name: xml_safe(value) for name, value in attrs.items()}
    element = ET.Element(tag, safe) if parent is None else ET.SubElement(parent, tag, safe)
    if text is not None:
        element.text = xml_safe(text)
    return element


def junit_timestamp(started: Any) -> str:
    """result.json's start time ("2026-01-02T03:04:05.678Z", UTC) to the second and without a zone, as the
    strict schema's timestamp pattern requires."""
    match = _ISO_SECONDS.match(str(started or ""))
    return match.group(0) if match else EPOCH


def _seconds(value: Any) -> str:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and 0 <= value < 1e12
    return f"{value:.3f}" if ok else "0.000"


def _step_seconds(step: dict[str, Any]) -> float:
    start, end = step.get("started"), step.get("ended")
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (start, end)):
        return 0.0
    return max(0.0, end - start)


def _measurement_line(m: dict[str, Any]) -> str:
    return f"{m['name']} = {format_measurement(m)} {m['unit']} (limits {format_limits(m)}): {m['outcome']}"


def _measurement_cases(suite: ET.Element, result: dict[str, Any]) -> None:
    """A case per measurement; its time is its step's, shared among the step's measurements."""
    steps = {s["name"]: s for s in result["steps"]}
    per_step: dict[str, int] = {}
    for m in result["measurements"]:
        per_step[m["step"]] = per_step.get(m["step"], 0) + 1
    for m in result["measurements"]:
        step = steps.get(m["step"])
        seconds = _step_seconds(step) / per_step[m["step"]] if step is not None else 0.0
        case = _element(suite, "testcase", {"classname": f"{result['procedure']}.{m['step'] or 'run'}",
                                            "name": m["name"] or "unnamed", "time": _seconds(seconds)})
        if m["outcome"] != "PASS":
            _element(case, "failure", {"message": _measurement_line(m), "type": "LimitFailure"},
                     m.get("description") or "")


def _step_cases(suite: ET.Element, result: dict[str, Any]) -> tuple[int, int]:
    """For a run that ended early: the error case and the skipped cases; (errors, skipped)."""
    if result["outcome"] not in ("ERROR", "ABORTED"):
        return 0, 0
    reason = result.get("error") or result.get("aborted") or result["outcome"]
    ended = next((s for s in result["steps"] if s["outcome"] in ("ERROR", "ABORTED")), None)
    if ended is None:  # the run broke between or after its steps (the log, the disk, no measurement)
        name, classname, seconds = "run", result["procedure"], result.get("duration_s")
    else:
        name, classname, seconds = ended["title"] or ended["name"], f"{result['procedure']}.{ended['name']}", \
            _step_seconds(ended)
    case = _element(suite, "testcase", {"classname": classname, "name": name, "time": _seconds(seconds)})
    _element(case, "error", {"message": reason, "type": result["outcome"]}, reason)
    skipped = [s for s in result["steps"] if s["outcome"] == "SKIPPED"]
    for s in skipped:
        case = _element(suite, "testcase", {"classname": f"{result['procedure']}.{s['name']}",
                                            "name": s["title"] or s["name"], "time": _seconds(0)})
        _element(case, "skipped", {"message": s.get("message") or SKIPPED_MESSAGE})
    return 1, len(skipped)


def junit_xml(result: dict[str, Any]) -> str:
    measurements = result["measurements"]
    suite = _element(None, "testsuite", {"name": f"{result['procedure']}.{result['dut']['serial'] or 'unknown'}",
                                         "timestamp": junit_timestamp(result.get("started")),
                                         "hostname": result.get("host") or "localhost"})
    props = _element(suite, "properties", {})
    for name, value in (("serial", result["dut"]["serial"]), ("station", result["station"]["name"]),
                        ("software_version", result["software"]["version"]), ("outcome", result["outcome"]),
                        ("started", result.get("started") or "")):
        _element(props, "property", {"name": name, "value": value})
    _measurement_cases(suite, result)
    errors, skipped = _step_cases(suite, result)
    _element(suite, "system-out", {}, "\n".join(_measurement_line(m) for m in measurements))
    _element(suite, "system-err", {}, result.get("error") or result.get("aborted") or "")
    counts = {"tests": str(len(measurements) + errors + skipped),
              "failures": str(sum(1 for m in measurements if m["outcome"] != "PASS")),
              "errors": str(errors), "time": _seconds(result.get("duration_s"))}
    if skipped:
        counts["skipped"] = str(skipped)
    suite.attrib.update(counts)
    ET.indent(suite)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(suite, encoding="unicode") + "\n"
