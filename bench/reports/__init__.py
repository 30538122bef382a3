"""Reports of a run, all made from its result document (so they can be remade from the log)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from bench.reports.calibration_files import write_calibration_files
from bench.reports.html import html_report
from bench.reports.junit import junit_xml
from bench.reports.markdown import markdown_report
from bench.reports.sections import section_for


def write_reports(run_dir: Path, result: dict[str, Any]) -> list[Path]:
    """result.json first (the record of truth), then the calibration, then the readable reports."""
    written = []
    result_path = run_dir / "result.json"
    result_path.write_text(json.dumps(result, indent=2) + "\n")
    written.append(result_path)
    if result.get("calibration") is not None:
        written += write_calibration_files(run_dir, result["calibration"], result)
    section = section_for(result)
    for name, text in (("report.md", markdown_report(result, section)), ("report.html", html_report(result, section)),
                       ("junit.xml", junit_xml(result))):
        path = run_dir / name
        path.write_text(text)
        written.append(path)
    return written
