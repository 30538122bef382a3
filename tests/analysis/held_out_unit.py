"""Held-out emulated units and an independent judge of their calibration.json (issue 15, "How it will be checked").

A held-out unit is fixtures/profiles/default.toml with the IMU and magnetometer tables replaced by random errors
of datasheet-like sizes (PS-MPU-9250A-01 Table 1 and 2: sensitivity tolerance ±3 %, cross-axis ±2 %, zero-rate
offset ±5 °/s, zero-g offset ±60 mg; noise at the table's 0.01 °/s/√Hz and 300 µg/√Hz), an AK8963 with a hard
iron of up to ±50 µT, a general soft iron (a rotation of a few degrees times a symmetric matrix within ±5 %)
and 0.6 µT rms noise, and a six-position jig whose faces are tilted at random by a stated rms.

The judge is written from the issue's "Formats" and the emulator's documented model (fixtures/profiles/README.md),
not from bench.analysis.unit_correction:

- the chip's outputs: accel counts = 16384 · (diag(1 + scale_error) · misalignment · f + offset_mg / 1000),
  gyro counts = 131 · (diag(1 + scale_error) · misalignment · ω + bias_dps) at ±2 g and ±250 °/s, f the specific
  force (g) and ω the rate (°/s) in the body frame; the AK8963 reports HX = m_y, HY = m_x, HZ = −m_z in
  0.15 µT counts divided by its ASA adjustment, m = soft_iron · B_body + hard_iron_uT on the accelerometer's axes;
- the calibrations: calibrated_g = matrix · raw + offset, calibrated_dps = matrix · raw + offset, and
  calibrated_uT = matrix · (m − hard_iron_uT) with m the ASA-corrected reading on the axes (HY, HX, −HZ).

A calibration free of a jig cannot see a rotation of the accelerometer's frame (|a| = 1 g whatever the frame):
each figure is stated in the body frame and, beside it, after the one rotation Q that best carries the
calibrated accelerometer onto the true specific force (Kabsch, over the same fresh samples), applied to all
three sensors alike: that is the unit's frame as the calibration defines it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

ACCEL_LSB_PER_G = 16384.0  # ±2 g (PS-MPU-9250A-01 Table 2)
GYRO_LSB_PER_DPS = 131.0  # ±250 °/s (Table 1)
MAG_UT_PER_COUNT = 0.15  # AK8963, 16-bit output
ACCEL_NOISE_UG = 300.0  # µg/√Hz (Table 2)
GYRO_NOISE_DPS = 0.01  # °/s/√Hz (Table 1)
MAG_NOISE_UT = 0.6  # rms per sample and axis, at 16 bit
LAB_FIELD_UT = np.array([16.0, 3.0, -48.0])  # default.toml's lab field, lab frame (+Z up)
ASA = np.array([177, 178, 167])  # default.toml's fuse-ROM values
LIGHT_PANEL_MARK = "# --- the light-panel"  # default.toml's faces and lamps follow this line unchanged


@dataclass(frozen=True)
class HeldOutUnit:
    serial: str
    accel_gain: np.ndarray  # diag(1 + scale_error) · misalignment
    accel_offset_g: np.ndarray
    gyro_gain: np.ndarray
    gyro_bias_dps: np.ndarray
    soft_iron: np.ndarray
    hard_iron_uT: np.ndarray
    face_tilt_deg: np.ndarray  # (6, 2)


def _gain(rng: np.random.Generator, scale: float, cross: float) -> tuple[np.ndarray, np.ndarray]:
    """(scale_error (3,), misalignment (3, 3)): unit diagonal, independent off-diagonal terms."""
    misalignment = np.eye(3) + rng.uniform(-cross, cross, (3, 3)) * (1.0 - np.eye(3))
    return rng.uniform(-scale, scale, 3), misalignment


def draw_unit(seed: int, jig_tilt_deg: float = 0.25) -> tuple[HeldOutUnit, dict]:
    """A random unit and the profile keys that make it."""
    rng = np.random.default_rng(10_000 + seed)
    a_scale, a_mis = _gain(rng, 0.03, 0.02)
    g_scale, g_mis = _gain(rng, 0.03, 0.02)
    sym = rng.uniform(-0.05, 0.05, (3, 3))
    soft = Rotation.from_rotvec(rng.normal(0.0, np.radians(2.0), 3)).as_matrix() @ (np.eye(3) + (sym + sym.T) / 2)
    keys = {"serial": f"HELD-{seed:04d}", "accel_scale": a_scale, "accel_mis": a_mis,
            "accel_offset_mg": rng.uniform(-60.0, 60.0, 3), "gyro_scale": g_scale, "gyro_mis": g_mis,
            "gyro_bias": rng.uniform(-5.0, 5.0, 3), "soft_iron": soft, "hard_iron": rng.uniform(-50.0, 50.0, 3),
            "tilt": rng.normal(0.0, jig_tilt_deg, (6, 2))}
    unit = HeldOutUnit(keys["serial"], np.diag(1 + a_scale) @ a_mis, keys["accel_offset_mg"] / 1000.0,
                       np.diag(1 + g_scale) @ g_mis, keys["gyro_bias"], soft, keys["hard_iron"], keys["tilt"])
    return unit, keys


def _toml(value) -> str:
    return "[" + ", ".join(_toml(v) for v in value) + "]" if np.ndim(value) else repr(float(value))


def profile_text(keys: dict, default_toml: str) -> str:
    """default.toml with its unit, IMU and magnetometer tables replaced (fixtures/profiles/README.md's keys)."""
    if LIGHT_PANEL_MARK not in default_toml:
        raise SystemExit(f"fixtures/profiles/default.toml has no line '{LIGHT_PANEL_MARK}': the held-out unit "
                         "cannot keep its faces and lamps")
    head = f"""[unit]
serial = "{keys['serial']}"

[mpu9250]
temperature_c = 24.0

[mpu9250.accel]
scale_error = {_toml(keys['accel_scale'])}
misalignment = {_toml(keys['accel_mis'])}
offset_mg = {_toml(keys['accel_offset_mg'])}
noise_density_ug_per_rthz = {ACCEL_NOISE_UG!r}

[mpu9250.gyro]
bias_dps = {_toml(keys['gyro_bias'])}
scale_error = {_toml(keys['gyro_scale'])}
misalignment = {_toml(keys['gyro_mis'])}
noise_density_dps_per_rthz = {GYRO_NOISE_DPS!r}

[ak8963]
lab_field_uT = {_toml(LAB_FIELD_UT)}
hard_iron_uT = {_toml(keys['hard_iron'])}
soft_iron = {_toml(keys['soft_iron'])}
noise_uT = {MAG_NOISE_UT!r}
asa = [{", ".join(str(int(a)) for a in ASA)}]

[jig]
face_tilt_deg = {_toml(keys['tilt'])}

"""
    return head + default_toml[default_toml.index(LIGHT_PANEL_MARK):]


def write_profile(seed: int, folder: Path, jig_tilt_deg: float = 0.25) -> tuple[HeldOutUnit, Path]:
    unit, keys = draw_unit(seed, jig_tilt_deg)
    default = (Path(__file__).resolve().parents[2] / "fixtures" / "profiles" / "default.toml").read_text()
    path = Path(folder) / f"held_out_{seed}.toml"
    path.write_text(profile_text(keys, default))
    return unit, path


# --- the judge: the formulas, applied to fresh noise-free outputs of the emulated chips ------------------

def asa_adjustment() -> np.ndarray:
    return (ASA - 128.0) * 0.5 / 128.0 + 1.0  # AK8963 datasheet §8.3.11: Hadj = H · ((ASA − 128)·0.5/128 + 1)


def chip_magnetometer_counts(unit: HeldOutUnit, field_body_uT: np.ndarray) -> np.ndarray:
    """HX, HY, HZ counts (n, 3), unrounded, as the emulated AK8963 reports a noise-free field."""
    m = field_body_uT @ unit.soft_iron.T + unit.hard_iron_uT  # on the accelerometer's axes
    chip = np.column_stack([m[:, 1], m[:, 0], -m[:, 2]])
    return chip / MAG_UT_PER_COUNT / asa_adjustment()


def mag_reading_uT(chip_counts: np.ndarray) -> np.ndarray:
    """The issue's m: ASA-corrected µT on the accelerometer's axes (HY, HX, −HZ)."""
    h = chip_counts * MAG_UT_PER_COUNT * asa_adjustment()
    return np.column_stack([h[:, 1], h[:, 0], -h[:, 2]])


def apply_section(section: dict, kind: str, values: np.ndarray) -> np.ndarray:
    m = np.asarray(section["matrix"], dtype=float)
    if kind == "magnetometer":
        return (values - np.asarray(section["hard_iron_uT"], dtype=float)) @ m.T
    return values @ m.T + np.asarray(section["offset"], dtype=float)


def kabsch(calibrated: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """The rotation Q minimising Σ|Q·calibrated − truth|²."""
    u, _, vt = np.linalg.svd(truth.T @ calibrated)
    return u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt


def _angles_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    c = np.sum(a * b, 1) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def gyro_figures(section: dict, unit: HeldOutUnit, rates_dps: np.ndarray, frame: np.ndarray) -> tuple[float, float]:
    """(largest scale error %, largest misalignment deg) of E in frame · calibrated = E · ω (least squares)."""
    raw = GYRO_LSB_PER_DPS * (rates_dps @ unit.gyro_gain.T + unit.gyro_bias_dps)
    calibrated = apply_section(section, "gyro", raw) @ frame.T
    e = np.linalg.lstsq(np.column_stack([rates_dps, np.ones(len(rates_dps))]), calibrated, rcond=None)[0][:3].T
    off = e - np.diag(np.diag(e))
    return float(np.max(np.abs(np.diag(e) - 1.0)) * 100.0), float(np.degrees(np.max(np.abs(off))))


@dataclass(frozen=True)
class Fresh:
    """2,000 random attitudes: the true specific force (g), rate (°/s) and field (µT), body frame."""

    up_g: np.ndarray
    rates_dps: np.ndarray
    field_uT: np.ndarray

    @classmethod
    def draw(cls, seed: int, n: int = 2000) -> Fresh:
        attitudes = Rotation.random(n, random_state=seed).as_matrix()  # rows: body axes in the lab frame
        rng = np.random.default_rng(seed)
        rates = rng.normal(0.0, 1.0, (n, 3))
        rates *= rng.uniform(20.0, 200.0, (n, 1)) / np.linalg.norm(rates, axis=1, keepdims=True)
        return cls(attitudes[:, :, 2], rates, attitudes @ LAB_FIELD_UT)


def accel_frame(section: dict, unit: HeldOutUnit, fresh: Fresh) -> tuple[np.ndarray, np.ndarray]:
    """(calibrated g (n, 3), Q): the accelerometer section applied to fresh readings, and its frame's rotation."""
    raw = ACCEL_LSB_PER_G * (fresh.up_g @ unit.accel_gain.T + unit.accel_offset_g)
    calibrated = apply_section(section, "accel", raw)
    return calibrated, kabsch(calibrated, fresh.up_g)


def judge(document: dict, unit: HeldOutUnit, fresh: Fresh, noise_seed: int) -> dict[str, tuple[float, float]]:
    """Each target's figure as (body frame, the calibration's own frame) for the sections the file has."""
    out: dict[str, tuple[float, float]] = {}
    frame = np.eye(3)
    if "accel" in document:
        calibrated, frame = accel_frame(document["accel"], unit, fresh)
        out["accel error (mg)"] = tuple(float(np.max(np.linalg.norm(c - fresh.up_g, axis=1)) * 1000.0)
                                        for c in (calibrated, calibrated @ frame.T))
        out["accel frame rotation (deg)"] = (float(np.degrees(Rotation.from_matrix(frame).magnitude())),) * 2
    if "gyro" in document:
        body, own = (gyro_figures(document["gyro"], unit, fresh.rates_dps, f) for f in (np.eye(3), frame))
        out["gyro scale (%)"] = (body[0], own[0])
        out["gyro misalignment (deg)"] = (body[1], own[1])
    if "magnetometer" in document:
        section = document["magnetometer"]
        calibrated = apply_section(section, "magnetometer", mag_reading_uT(chip_magnetometer_counts(unit,
                                                                                                   fresh.field_uT)))
        out["mag direction (deg)"] = tuple(float(np.max(_angles_deg(c, fresh.field_uT)))
                                           for c in (calibrated, calibrated @ frame.T))
        noisy = calibrated + np.random.default_rng(noise_seed).normal(0.0, MAG_NOISE_UT, calibrated.shape) @ \
            np.asarray(section["matrix"], dtype=float).T
        scatter = float(np.std(np.linalg.norm(noisy, axis=1)) / MAG_NOISE_UT)
        out["mag scatter / noise"] = (scatter, scatter)  # a magnitude: the same in every frame
    return out
