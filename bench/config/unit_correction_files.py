"""Reading the unit's calibration (calibration.json, or several --calibration files) into the one correction
``bench record`` and the attitude check apply live (:class:`bench.analysis.unit_correction.UnitCorrection`).

Strict: every key the correction uses is checked for its shape and for finite numbers, every matrix for being
invertible (a singular one cannot be a calibration: it would flatten an axis), and each of the sections
"accel", "gyro", "magnetometer", "temperature" may come from one file only; a fault is one sentence naming the
file and the key. Keys beside these (provenance's other entries, standard errors, fit figures) are welcome and
ignored, as issue 15's formats allow. Files from before this reader are read as they were meant:

- magnetometer {"hard_iron_uT", "soft_iron"}: B = soft_iron⁻¹ · (m − hard_iron_uT), i.e. matrix = soft_iron⁻¹
  (soft_iron I where absent; its keys checked as strictly as they always were);
- accel of a six-position run: {"matrix", "offset"} with "accel_range_g" beside them, the range its counts were
  taken at (2 for every run so far); a matrix for counts at ±R g is rescaled to the ±2 g counts of the format.

The files are read through :func:`bench.config.calibration_json.read_document`, and hashed (sha256) so that a
run's log says exactly which files it applied.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.analysis.magnetometer import MagnetometerCalibration
from bench.analysis.unit_correction import LinearSection, MagnetometerSection, TemperatureSection, UnitCorrection
from bench.config.calibration_json import read_document
from bench.config.tomlconfig import read_config_file
from bench.config.unit_calibration import article
from bench.errors import ConfigError

SECTIONS = ("accel", "gyro", "magnetometer", "temperature")
MIN_DETERMINANT_RATIO = 1e-9  # |det M| against the product of its rows' norms: below it, M is singular
ACCEL_RANGES_G = (2, 4, 8, 16)
LEGACY_MAGNETOMETER_KEYS = {"hard_iron_uT", "soft_iron", "model", "source", "provenance"}  # what attitude checks wrote


@dataclass(frozen=True)
class UnitCalibration:
    """The correction and where each section came from."""

    correction: UnitCorrection = field(default_factory=UnitCorrection)
    files: tuple[dict[str, str], ...] = ()  # {"path", "sha256"} of every file given, in order
    sources: dict[str, str] = field(default_factory=dict)  # section name → the file it came from

    def as_dict(self) -> dict[str, Any]:
        """What a run logs of it: the files (path, sha256), which section came from which, the correction."""
        return {"files": [dict(f) for f in self.files], "sources": dict(self.sources),
                "correction": self.correction.as_dict()}


def _bad(where: str, key: str, what: str, value: Any) -> ConfigError:
    shown = repr(value)
    if len(shown) > 80:
        shown = shown[:77] + "..."
    return ConfigError(f"the calibration file {where}: {key} must be {what}, not {shown}")


def _array(where: str, key: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    rows = " (3 rows of 3)" if len(shape) == 2 else ""
    what = "×".join(map(str, shape)) + f" numbers{rows}, all finite"
    if not isinstance(value, list) or _has_non_number(value):
        raise _bad(where, key, what, value)
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):  # ragged rows
        raise _bad(where, key, what, value) from None
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise _bad(where, key, what, value)
    return a


def _has_non_number(value: Any) -> bool:
    if isinstance(value, list):
        return any(_has_non_number(v) for v in value)
    return isinstance(value, bool) or not isinstance(value, (int, float))


def _matrix(where: str, key: str, value: Any) -> np.ndarray:
    m = _array(where, key, value, (3, 3))
    scale = float(np.prod(np.linalg.norm(m, axis=1)))
    if not scale > 0 or abs(float(np.linalg.det(m))) < MIN_DETERMINANT_RATIO * scale:
        raise ConfigError(f"the calibration file {where}: {key} is singular (an axis would be lost); it must be an "
                          "invertible 3×3 matrix")
    return m


def _number(where: str, key: str, value: Any, low: float = -1e6, high: float = 1e6) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not low <= value <= high:
        raise _bad(where, key, f"a finite number from {low:g} to {high:g}", value)
    return float(value)


def _section(where: str, name: str, value: Any, needs: tuple[str, ...]) -> dict:
    if not isinstance(value, dict):
        raise _bad(where, f"\"{name}\"", "a JSON object", value)
    missing = [k for k in needs if k not in value]
    if missing:
        raise ConfigError(f"the calibration file {where}: \"{name}\" needs \"{missing[0]}\" (it needs "
                          + ", ".join(f'"{k}"' for k in needs) + ")")
    return value


def _taken_at(where: str, name: str, section: dict) -> float | None:
    """The die temperature the section was taken at (provenance.temperature_c), None when it does not say."""
    provenance = section.get("provenance")
    if provenance is None:
        return None
    if not isinstance(provenance, dict):
        raise _bad(where, f"{name}.provenance", "a JSON object", provenance)
    value = provenance.get("temperature_c")
    return None if value is None else _number(where, f"{name}.provenance.temperature_c", value, -100.0, 200.0)


def _accel(where: str, value: Any) -> LinearSection:
    s = _section(where, "accel", value, ("matrix", "offset"))
    matrix = _matrix(where, "accel.matrix", s["matrix"])
    range_g = s.get("accel_range_g", 2)
    if isinstance(range_g, bool) or range_g not in ACCEL_RANGES_G:
        raise _bad(where, "accel.accel_range_g", "one of 2, 4, 8, 16", range_g)
    # counts at ±R g are the ±2 g counts times 2/R, so the matrix for ±2 g counts is the file's times 2/R
    return LinearSection(matrix * (2.0 / range_g), _array(where, "accel.offset", s["offset"], (3,)),
                         _taken_at(where, "accel", s))


def _gyro(where: str, value: Any) -> LinearSection:
    s = _section(where, "gyro", value, ("matrix", "offset"))
    return LinearSection(_matrix(where, "gyro.matrix", s["matrix"]), _array(where, "gyro.offset", s["offset"], (3,)),
                         _taken_at(where, "gyro", s))


def magnetometer_section(where: str, value: Any) -> MagnetometerSection:
    """A "magnetometer" section of the file ``where``, either format, every key checked (one sentence)."""
    s = _section(where, "magnetometer", value, ("hard_iron_uT",))
    hard = _array(where, "magnetometer.hard_iron_uT", s["hard_iron_uT"], (3,))
    if "matrix" in s:
        if "soft_iron" in s:
            raise ConfigError(f"the calibration file {where}: \"magnetometer\" holds both \"matrix\" and the older "
                              "\"soft_iron\"; give one (matrix = soft_iron⁻¹)")
        return MagnetometerSection(_matrix(where, "magnetometer.matrix", s["matrix"]), hard,
                                   _taken_at(where, "magnetometer", s))
    unknown = sorted(set(s) - LEGACY_MAGNETOMETER_KEYS)
    if unknown:  # the older format was read strictly, and still is: a misspelt "matrix" is not taken for it
        raise ConfigError(f"the calibration file {where}: unknown key magnetometer.{unknown[0]} (known: matrix, "
                          "hard_iron_uT, provenance; or the older hard_iron_uT, soft_iron)")
    soft = _matrix(where, "magnetometer.soft_iron", s.get("soft_iron", np.eye(3).tolist()))
    return MagnetometerSection(np.linalg.inv(soft), hard, _taken_at(where, "magnetometer", s), soft)


def _temperature(where: str, value: Any) -> TemperatureSection:
    s = _section(where, "temperature", value,
                 ("reference_c", "gyro_bias_dps", "accel_offset_mg_per_c", "mag_offset_uT_per_c"))
    return TemperatureSection(_number(where, "temperature.reference_c", s["reference_c"], -100.0, 200.0),
                              _array(where, "temperature.gyro_bias_dps", s["gyro_bias_dps"], (3, 4)),
                              _array(where, "temperature.accel_offset_mg_per_c", s["accel_offset_mg_per_c"], (3,)),
                              _array(where, "temperature.mag_offset_uT_per_c", s["mag_offset_uT_per_c"], (3,)))


_READERS = {"accel": _accel, "gyro": _gyro, "magnetometer": magnetometer_section, "temperature": _temperature}


def hard_and_soft_iron(section: MagnetometerSection, source: str) -> MagnetometerCalibration:
    """The section as hard and soft iron (B = soft_iron⁻¹ · (m − h), soft_iron = matrix⁻¹ for issue 15's format):
    the form results and readers from before the unit's correction show it."""
    soft = section.soft_iron if section.soft_iron is not None else np.linalg.inv(section.matrix)
    return MagnetometerCalibration(section.hard_iron_uT, soft, source)


def correction_of(sections: dict[str, Any], where: str) -> UnitCorrection:
    """The correction of one document's sections (those of :data:`SECTIONS` it holds), every key checked."""
    return UnitCorrection(**{name: _READERS[name](where, sections[name]) for name in SECTIONS if name in sections})


def read_unit_calibration(paths, *, needed_by: str | None = None) -> UnitCalibration:
    """The correction the files ``paths`` give between them; each section from one file only. ``needed_by``
    (a command, "bench record") makes a set of files that holds none of the sections an error."""
    found: dict[str, Any] = {}
    sources: dict[str, str] = {}
    files = []
    for path in (Path(p) for p in paths):
        data = read_config_file(path, "calibration")  # what is hashed is what the bench was given
        doc = read_document(path)
        files.append({"path": str(path), "sha256": hashlib.sha256(data).hexdigest()})
        for name in SECTIONS:
            if name in doc:
                if name in found:
                    raise ConfigError(f"both {sources[name]} and {path} hold {article(name)} \"{name}\" "
                                      "calibration: give only one")
                _READERS[name](str(path), doc[name])  # checked here, so that the fault names its file
                found[name], sources[name] = doc[name], str(path)
    if needed_by and not found:
        raise ConfigError(f"the calibration files given ({', '.join(f['path'] for f in files)}) hold none of the "
                          f"sections {needed_by} applies (accel, gyro, magnetometer, temperature)")
    correction = UnitCorrection(**{name: _READERS[name](sources[name], found[name]) for name in found})
    return UnitCalibration(correction, tuple(files), sources)
