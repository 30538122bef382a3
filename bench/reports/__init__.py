"""Reports of a run, all made from its result document (so they can be remade from the log)."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bench.config.calibration_files import calibration_files
from bench.reports.html import html_report
from bench.reports.junit import junit_xml
from bench.reports.markdown import markdown_report
from bench.reports.section import ReportSection
from bench.safe_files import check_output, write_bytes_atomic, write_text_atomic
from bench.text_safety import terminal_safe

Sectioner = Callable[[dict[str, Any]], ReportSection | None]  # the procedure's own part of the report, if any

REPORT_NAMES = ("result.json", "calibration.json", "calibration.h", "report.md", "report.html", "junit.xml")


def figure_file_name(number: int, title: str) -> str:
    """The PNG of a report's ``number``-th figure, beside report.md: plot_1_sky_plot.png."""
    slug = re.sub(r"[^a-z0-9]+", "_", title.lower()).strip("_")[:40].rstrip("_")
    return f"plot_{number}_{slug or 'figure'}.png"


def readable_reports(result: dict[str, Any], section: Sectioner | None = None) -> dict[str, str | bytes]:
    """Everything but result.json, by file name: the calibration files (when there is a calibration), the
    Markdown, HTML and JUnit reports with the procedure's ``section`` (its descriptor's) in them, and the
    section's figures as PNG files beside report.md, which links them (report.html has them inline)."""
    files: dict[str, str | bytes] = {}
    if result.get("calibration") is not None:
        files.update(calibration_files(result["calibration"], result))
    section = section(result) if section is not None else None
    figures = [] if section is None else [(figure_file_name(i, f.title), f) for i, f in
                                          enumerate(section.figures, start=1)]
    files.update({"report.md": markdown_report(result, section, [name for name, _ in figures]),
                  "report.html": html_report(result, section), "junit.xml": junit_xml(result)})
    files.update({name: figure.png for name, figure in figures})
    return files


def write_reports(run_dir: Path, result: dict[str, Any], *, log: Path | None = None,
                  section: Sectioner | None = None) -> list[Path]:
    """result.json first (the record of truth), then the calibration, then the readable reports.

    Every file is written atomically (whole or absent), never through a symbolic link and never over the
    log they are made from (``log``, by default the run folder's run.mcap): every target is checked before
    the first is written, so a refusal leaves the folder as it was.
    """
    run_dir = Path(run_dir)
    log = Path(log) if log is not None else run_dir / "run.mcap"
    options = {"inputs": [log], "then": f"remake the reports with 'bench log report {terminal_safe(log)}'"}
    files = readable_reports(result, section)
    for name in dict.fromkeys([*REPORT_NAMES, *files]):
        check_output(run_dir / name, inputs=[log], label=f"the report file {terminal_safe(run_dir / name)}")
    written = [write_text_atomic(run_dir / "result.json", json.dumps(result, indent=2) + "\n", **options)]
    for name, content in files.items():
        write = write_bytes_atomic if isinstance(content, bytes) else write_text_atomic
        written.append(write(run_dir / name, content, **options))
    return written
