"""``bench calibration show FILE`` and ``bench calibration merge A B [C ...] -o OUT``: the unit's calibration file.

``show`` prints the sections of a calibration.json (what each is, its values in units, where it came from);
``merge`` combines the files of one unit, one section of each kind, into one calibration.json and its
calibration.h. ``-o OUT`` names the JSON file to write and the header goes beside it with the same name and
``.h`` (``-o unit/sn42.json`` writes ``unit/sn42.json`` and ``unit/sn42.h``); an existing folder gets
``calibration.json`` and ``calibration.h`` inside it. Neither may be one of the inputs, a folder or a symbolic
link; both are made before either is written. Files of before issue 15 (sections without provenance, the
magnetometer's {"hard_iron_uT", "soft_iron"}) are read as they are, their provenance from their run keys.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from rich.console import Console

from bench import __version__
from bench.cli.tables import print_table
from bench.errors import ConfigError
from bench.text_safety import print_safe, terminal_safe

MERGED_JSON, MERGED_HEADER = "calibration.json", "calibration.h"  # in a folder given as -o


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """The ``calibration`` command and its two subcommands, on the top parser's subcommands."""
    cal = sub.add_parser("calibration", help="show or merge a unit's calibration files (calibration.json)",
                         description="show a unit's calibration.json, or merge the files of one unit into one")
    which = cal.add_subparsers(dest="calibration_command", metavar="COMMAND")
    show = which.add_parser("show", help="print a calibration.json's sections, values and provenance",
                            description="print the sections of a calibration.json: what each holds, in units, "
                                        "and the run it came from")
    show.add_argument("file", type=Path, metavar="FILE", help="a calibration.json")
    merge = which.add_parser("merge", help="combine one unit's calibration files into one",
                             description="combine calibration.json files of one unit (one section of each kind) "
                                         "into OUT and its header beside it (OUT with .h; a folder gets "
                                         "calibration.json and calibration.h)")
    merge.add_argument("files", type=Path, nargs="+", metavar="FILE", help="two or more calibration.json files")
    merge.add_argument("-o", "--out", "--output", dest="output", type=Path, required=True, metavar="OUT",
                       help="the calibration.json to write (its calibration header beside it), or a folder")
    return cal


def cmd_calibration(args, console: Console, parser: argparse.ArgumentParser) -> int:
    if args.calibration_command == "show":
        return cmd_show(args, console)
    if args.calibration_command == "merge":
        return cmd_merge(args, console)
    parser.print_help()
    return 2


WHAT = {"accel": "accelerometer scale, misalignment and offset (sensor axes)",
        "gyro": "gyro scale, misalignment and bias (sensor axes)",
        "magnetometer": "magnetometer soft and hard iron, onto the accelerometer's frame",
        "faces": "sun-sensor faces' responsivities and dark offsets",
        "noise": "gyro and accelerometer noise (Allan deviation fit)",
        "temperature": "temperature compensation of gyro bias, accel and mag offsets"}


def _fmt(value: Any) -> str:
    """Numbers to 6 significant figures, lists as brackets: a value as a reader compares it."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, (int, float)):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def _values(kind: str, section: dict[str, Any]) -> str:
    """The section's numbers with their units, as the Formats state them."""
    get = section.get
    if kind == "accel":
        return f"matrix (g/count) {_fmt(get('matrix'))}; offset (g) {_fmt(get('offset'))}"
    if kind == "gyro":
        return f"matrix (°/s per count) {_fmt(get('matrix'))}; offset (°/s) {_fmt(get('offset'))}"
    if kind == "magnetometer":
        shape = (f"matrix {_fmt(get('matrix'))}" if "matrix" in section
                 else f"soft_iron (older file: B = soft_iron⁻¹·(m − h)) {_fmt(get('soft_iron', 'identity'))}")
        return f"{shape}; hard_iron (µT) {_fmt(get('hard_iron_uT'))}"
    if kind == "faces":
        return "; ".join(f"{name}: responsivity {_fmt((e or {}).get('responsivity'))}, dark "
                         f"{_fmt((e or {}).get('dark_offset_counts'))} counts"
                         for name, e in section.items() if name != "provenance" and isinstance(e, dict))
    if kind == "noise":
        gyro, accel = get("gyro") or {}, get("accel") or {}
        bound = gyro.get("rate_random_walk_is_upper_bound") is True  # K too slow to see: the figures are bounds

        def at_most(sensor: dict) -> str:  # B with no floor seen in the capture: an upper bound
            return "at most " if sensor.get("bias_instability_is_upper_bound") is True else ""

        return (f"gyro N (°/s/√Hz) {_fmt(gyro.get('angle_random_walk_dps_per_rthz'))}, B (°/s) {at_most(gyro)}"
                f"{_fmt(gyro.get('bias_instability_dps'))}, K (°/s/√s) "
                f"{'at most ' if bound else ''}{_fmt(gyro.get('rate_random_walk_dps_per_s_rthz'))}"
                f"{' (upper bounds: the capture was too short to see it)' if bound else ''}"
                f"; accel VRW (µg/√Hz) "
                f"{_fmt(accel.get('velocity_random_walk_ug_per_rthz'))}, B (µg) {at_most(accel)}"
                f"{_fmt(accel.get('bias_instability_ug'))}")
    return (f"reference (°C) {_fmt(get('reference_c'))}; gyro bias c0..c3 (°/s, per °C^k) "
            f"{_fmt(get('gyro_bias_dps'))}; accel offset (mg/°C) {_fmt(get('accel_offset_mg_per_c'))}; mag offset "
            f"(µT/°C) {_fmt(get('mag_offset_uT_per_c'))}")


def _provenance(section: dict[str, Any], legacy: bool) -> str:
    p = section.get("provenance") or {}
    at = p.get("temperature_c")
    sha = p.get("log_sha256")
    text = (f"{p.get('procedure') or '?'}, run {p.get('run') or '?'}, log sha256 {sha[:12] + '…' if sha else '?'}, "
            f"{p.get('time') or '?'}, software {p.get('software_version') or '?'}, "
            f"{'at ' + _fmt(at) + ' °C' if isinstance(at, (int, float)) else 'temperature unknown'}")
    return text + (" (older file: from its run keys)" if legacy else "")


def check_sections(path: Path, doc: dict[str, Any]) -> None:
    """Every section of ``doc`` checked by the reader that applies it, so that show and merge refuse (naming
    the file and the key) what ``bench record`` and the procedures would refuse, rather than print or pass it on."""
    # deferred: each command loads only what it runs (the calibration readers import numpy)
    from bench.config.calibration_files import read_face_responsivities, read_noise_figures
    from bench.config.unit_correction_files import SECTIONS as APPLIED
    from bench.config.unit_correction_files import correction_of

    correction_of({k: doc[k] for k in APPLIED if k in doc}, terminal_safe(path))
    if "noise" in doc:
        read_noise_figures(path)
    if "faces" in doc:
        read_face_responsivities(path)


def cmd_show(args, console: Console) -> int:
    # deferred: each command loads only what it runs (the calibration readers import numpy)
    from bench.config.calibration_json import read_document
    from bench.config.unit_calibration import SECTIONS, file_sections, file_serial

    doc = read_document(args.file)
    sections = file_sections(args.file, doc)
    if not sections:
        raise ConfigError(f"the calibration file {terminal_safe(args.file)} holds none of the sections "
                          f"{', '.join(SECTIONS)}: give a calibration.json written by the bench")
    check_sections(args.file, doc)
    written = (f"written by the {doc['procedure']} run" if isinstance(doc.get("procedure"), str)
               else f"merged from {len(doc.get('merged_from') or {})} files" if "merged_from" in doc else "")
    plural = "s" if len(sections) != 1 else ""
    print_safe(console, f"{args.file}: unit {file_serial(doc) or 'not named'}"
                        f"{', ' + written if written else ''}, {len(sections)} section{plural}", "bold")
    rows = [(kind, WHAT[kind], _values(kind, section),
             _provenance(section, not isinstance((doc[kind] or {}).get("provenance"), dict)))
            for kind, section in sections.items()]
    print_table(console, "Sections", ["section", "what", "values", "provenance"], rows)
    return 0


def merge_targets(out: Path) -> tuple[Path, Path]:
    """(the JSON, the header) that ``-o out`` names (see the module's docstring)."""
    if out.is_dir() and not out.is_symlink():
        return out / MERGED_JSON, out / MERGED_HEADER
    if out.suffix == ".h":
        raise ConfigError(f"-o {terminal_safe(out)} names a C header: give the calibration.json to write (the "
                          "header is written beside it) or a folder")
    return out, out.with_suffix(".h")


def cmd_merge(args, console: Console) -> int:
    # deferred: each command loads only what it runs (the calibration readers import numpy)
    from bench.config.calibration_header import calibration_header
    from bench.config.calibration_json import read_document, readable_json
    from bench.config.unit_calibration import merge_documents
    from bench.safe_files import check_output, write_text_atomic

    paths = list(args.files)
    if len(paths) < 2:
        raise ConfigError("bench calibration merge needs at least two calibration files (one is already merged)")
    for path in paths:
        check_sections(path, read_document(path))
    merged, origin = merge_documents(paths)
    doc = {**merged, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "software": {"name": "adcs-bench", "version": __version__},
           "merged_from": {kind: str(path) for kind, path in origin.items()}}
    json_path, header_path = merge_targets(args.output)
    try:
        files = {json_path: readable_json(doc), header_path: calibration_header(doc)}
    except (ValueError, TypeError, KeyError) as exc:
        raise ConfigError(f"the merged calibration cannot become a C header ({terminal_safe(exc)}): give files "
                          "written by the bench") from None
    for target in files:
        check_output(target, inputs=paths, label=f"-o {terminal_safe(target)}")
    for target, text in files.items():
        write_text_atomic(target, text, inputs=paths)
    for kind, path in origin.items():
        print_safe(console, f"{kind}: from {path}")
    print_safe(console, f"wrote {json_path} and {header_path}")
    return 0
