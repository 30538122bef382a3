"""junit.xml: one test case per measurement, so CI dashboards show a run like a test suite."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

from bench.reports.text import format_limits, format_value


def junit_xml(result: dict[str, Any]) -> str:
    measurements = result["measurements"]
    failures = sum(1 for m in measurements if m["outcome"] != "PASS")
    run_broken = result["outcome"] in ("ERROR", "ABORTED")
    suite = ET.Element("testsuite", {
        "name": f"{result['procedure']}.{result['dut']['serial']}",
        "tests": str(len(measurements) + (1 if run_broken else 0)),
        "failures": str(failures),
        "errors": str(1 if run_broken else 0),
        "skipped": "0",
        "time": f"{result.get('duration_s') or 0:.3f}",
        "timestamp": str(result.get("started") or ""),
    })
    props = ET.SubElement(suite, "properties")
    for name, value in (("serial", result["dut"]["serial"]), ("station", result["station"]["name"]),
                        ("software_version", result["software"]["version"]), ("outcome", result["outcome"])):
        ET.SubElement(props, "property", {"name": name, "value": str(value)})
    for m in measurements:
        case = ET.SubElement(suite, "testcase", {"classname": f"{result['procedure']}.{m['step']}",
                                                 "name": m["name"], "time": "0"})
        text = f"{format_value(m['value'])} {m['unit']} (limits {format_limits(m)})"
        if m["outcome"] != "PASS":
            ET.SubElement(case, "failure", {"message": f"{m['name']} = {text}", "type": "LimitFailure"}).text = (
                m.get("description") or "")
        else:
            ET.SubElement(case, "system-out").text = text
    if run_broken:
        case = ET.SubElement(suite, "testcase", {"classname": result["procedure"], "name": "run"})
        message = result.get("error") or result.get("aborted") or result["outcome"]
        ET.SubElement(case, "error", {"message": str(message), "type": result["outcome"]})
    ET.indent(suite)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(suite, encoding="unicode") + "\n"
