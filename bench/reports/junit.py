"""junit.xml: one test case per measurement, so CI dashboards show a run like a test suite."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

from bench.reports.text import format_limits, format_value
from bench.text_safety import xml_safe


def _element(parent: ET.Element | None, tag: str, attrs: dict[str, Any], text: str | None = None) -> ET.Element:
    """An element whose attribute values and text are XML-safe whatever the log or the technician gave."""
    safe = {name: xml_safe(value) for name, value in attrs.items()}
    element = ET.Element(tag, safe) if parent is None else ET.SubElement(parent, tag, safe)
    if text is not None:
        element.text = xml_safe(text)
    return element


def junit_xml(result: dict[str, Any]) -> str:
    measurements = result["measurements"]
    failures = sum(1 for m in measurements if m["outcome"] != "PASS")
    run_broken = result["outcome"] in ("ERROR", "ABORTED")
    suite = _element(None, "testsuite", {
        "name": f"{result['procedure']}.{result['dut']['serial']}",
        "tests": str(len(measurements) + (1 if run_broken else 0)),
        "failures": str(failures),
        "errors": str(1 if run_broken else 0),
        "skipped": "0",
        "time": f"{result.get('duration_s') or 0:.3f}",
        "timestamp": str(result.get("started") or ""),
    })
    props = _element(suite, "properties", {})
    for name, value in (("serial", result["dut"]["serial"]), ("station", result["station"]["name"]),
                        ("software_version", result["software"]["version"]), ("outcome", result["outcome"])):
        _element(props, "property", {"name": name, "value": value})
    for m in measurements:
        case = _element(suite, "testcase", {"classname": f"{result['procedure']}.{m['step']}", "name": m["name"],
                                            "time": "0"})
        text = f"{format_value(m['value'])} {m['unit']} (limits {format_limits(m)})"
        if m["outcome"] != "PASS":
            _element(case, "failure", {"message": f"{m['name']} = {text}", "type": "LimitFailure"},
                     m.get("description") or "")
        else:
            _element(case, "system-out", {}, text)
    if run_broken:
        case = _element(suite, "testcase", {"classname": result["procedure"], "name": "run"})
        message = result.get("error") or result.get("aborted") or result["outcome"]
        _element(case, "error", {"message": message, "type": result["outcome"]})
    ET.indent(suite)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(suite, encoding="unicode") + "\n"
