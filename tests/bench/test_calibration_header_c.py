"""calibration.h applied by C: a program that includes the header and corrects raw samples by the formulas in
its comments gets what the bench applies live (bench.analysis.unit_correction, read through the strict reader
bench record uses), for every section and at die temperatures away from each section's own (compiled with the
system's cc; skipped without one).

The sections' formulas are issue 15's "Formats" (calibrated_g = matrix·raw_counts + offset; calibrated_dps =
matrix·raw_counts + offset; calibrated_uT = matrix·(m − hard_iron_uT)); the temperature terms issue 14 item 3's
(gyro bias Σ c_k·ΔT^k, accelerometer drift slope·ΔT in mg/°C, magnetometer drift slope·ΔT in µT/°C), taken out
of the raw reading before the sections and counted from the temperature each section was taken at, as the
header's comment states. The program is written from that comment alone.
"""

import shutil
import subprocess

import numpy as np
import pytest

from bench.config.calibration_header import calibration_header
from bench.config.unit_correction_files import correction_of

RNG = np.random.default_rng(15)
ACCEL_M = (np.eye(3) / 16384 + RNG.normal(0, 2e-7, (3, 3)))
GYRO_M = (np.eye(3) / 131 + RNG.normal(0, 5e-5, (3, 3)))
TEMPERATURE = {"reference_c": 25.0, "gyro_bias_dps": [[0.8, 0.02, 1e-4, -2e-6], [-1.2, -0.015, 2e-4, 0.0],
                                                      [0.3, 0.01, 0.0, 0.0]],
               "accel_offset_mg_per_c": [0.5, -0.8, 1.2], "mag_offset_uT_per_c": [0.04, -0.03, 0.06],
               "provenance": {"procedure": "thermal", "temperature_c": None}}
SECTIONS = {
    "accel": {"matrix": ACCEL_M.tolist(), "offset": RNG.normal(0, 0.02, 3).tolist(), "accel_range_g": 2,
              "provenance": {"procedure": "six-position", "temperature_c": 31.25}},
    "gyro": {"matrix": GYRO_M.tolist(), "offset": RNG.normal(0, 1.0, 3).tolist(),
             "provenance": {"procedure": "imu-calibration", "temperature_c": 18.5}},
    "magnetometer": {"matrix": (np.eye(3) + RNG.normal(0, 0.03, (3, 3))).tolist(),
                     "hard_iron_uT": RNG.normal(0, 20, 3).tolist()},  # no provenance: counts from reference_c
}
RUN_KEYS = {"dut": {"serial": "EMU-0001"}, "procedure": "merge-test", "run_outcome": "PASS",
            "created": "2026-01-01T00:00:00.000Z", "software": {"version": "0.2.0"}}
DOC = {**SECTIONS, "faces": {"+X": {"responsivity": 1.02, "dark_offset_counts": 3.0}, "-X": {"responsivity": 0.98}},
       "noise": {"gyro": {"angle_random_walk_dps_per_rthz": [0.01, 0.01, 0.01]}}, "temperature": TEMPERATURE,
       **RUN_KEYS}
N = 6
RAW_ACCEL = RNG.integers(-16000, 16000, (N, 3))
RAW_GYRO = RNG.integers(-3000, 3000, (N, 3))
MAG_UT = RNG.uniform(-50, 50, (N, 3)).astype(np.float32).astype(float)  # as exact in C's floats
DIE_C = np.array([-20.0, -3.5, 18.5, 25.0, 44.75, 61.0])  # around and away from every section's temperature

PROGRAM = r"""
#include <stdio.h>
#include "calibration.h"
static const float RAW_A[%(n)d][3] = %(ra)s, RAW_G[%(n)d][3] = %(rg)s, MAG[%(n)d][3] = %(m)s, DIE[%(n)d] = %(t)s;
int main(void) {
    for (int n = 0; n < %(n)d; n++) {
        const float dT = DIE[n] - TEMP_CAL_REFERENCE_C;
        float a[3], w[3], m[3];
        for (int i = 0; i < 3; i++) {  /* the temperature terms, out of the raw readings first */
            const float *G = TEMP_CAL_GYRO_BIAS_DPS[i];
            w[i] = RAW_G[n][i] - TEMP_CAL_GYRO_COUNTS_PER_DPS * (G[0] + G[1]*dT + G[2]*dT*dT + G[3]*dT*dT*dT
                                                                 - TEMP_CAL_GYRO_BIAS_AT_CAL_DPS[i]);
            a[i] = RAW_A[n][i] - TEMP_CAL_ACCEL_COUNTS_PER_G * TEMP_CAL_ACCEL_OFFSET_MG_PER_C[i] / 1000.0f
                                 * (DIE[n] - TEMP_CAL_ACCEL_FROM_C);
            m[i] = MAG[n][i] - TEMP_CAL_MAG_OFFSET_UT_PER_C[i] * (DIE[n] - TEMP_CAL_MAG_FROM_C);
        }
        for (int i = 0; i < 3; i++) {  /* then the sections */
#if SECTIONS
            float g = ACCEL_CAL_OFFSET[i], r = GYRO_CAL_OFFSET[i], b = 0.0f;
            for (int j = 0; j < 3; j++) {
                g += ACCEL_CAL_MATRIX[i][j] * a[j];
                r += GYRO_CAL_MATRIX[i][j] * w[j];
                b += MAG_CAL_MATRIX[i][j] * (m[j] - MAG_CAL_HARD_IRON_UT[j]);
            }
#else
            float g = a[i] / TEMP_CAL_ACCEL_COUNTS_PER_G, r = w[i] / TEMP_CAL_GYRO_COUNTS_PER_DPS, b = m[i];
#endif
            printf("%%.9g %%.9g %%.9g ", g, r, b);
        }
        printf("\n");
    }
    return 0;
}
"""


def _c_rows(values) -> str:
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        return "{" + ", ".join(f"{float(v)!r}f" for v in values) + "}"
    return "{" + ", ".join(_c_rows(row) for row in values) + "}"


def _applied_in_c(tmp_path, doc, with_sections: bool) -> np.ndarray:
    """(N, 3, 3): per sample, per axis, the g, °/s and µT the header gives in C."""
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) on PATH to compile calibration.h with")
    (tmp_path / "calibration.h").write_text(calibration_header(doc))
    listed = {"n": N, "ra": _c_rows(RAW_ACCEL), "rg": _c_rows(RAW_GYRO), "m": _c_rows(MAG_UT), "t": _c_rows(DIE_C)}
    (tmp_path / "apply.c").write_text(PROGRAM % listed)
    built = subprocess.run([cc, "-std=c99", "-Wall", "-Werror", f"-DSECTIONS={int(with_sections)}", "-I",
                            str(tmp_path), str(tmp_path / "apply.c"), "-o", str(tmp_path / "apply")],
                           capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    out = subprocess.run([str(tmp_path / "apply")], capture_output=True, text=True, check=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()]).reshape(N, 3, 3)


def _applied_in_python(doc, accel_range_g: float = 2.0) -> np.ndarray:
    """(N, 3, 3) as _applied_in_c, from the correction bench record applies."""
    correction = correction_of(doc, "calibration.json")
    return np.stack([correction.accel_g(RAW_ACCEL, accel_range_g, DIE_C), correction.gyro_dps(RAW_GYRO, 250.0, DIE_C),
                     correction.field_uT(MAG_UT, DIE_C)], axis=2)


# float32 in C: about 1e-7 relative of the raw counts (up to 16000) and of the bias terms
TOLERANCE = {"rel": 1e-5, "abs": 2e-5}


def test_the_header_applied_in_c_gives_what_the_bench_applies_with_every_section(tmp_path):
    got = _applied_in_c(tmp_path, DOC, with_sections=True)
    expected = _applied_in_python(DOC)
    assert got == pytest.approx(expected, **TOLERANCE)
    # the temperature terms are not lost in the tolerance: without them the values differ far beyond it
    plain = _applied_in_python({k: v for k, v in DOC.items() if k != "temperature"})
    assert np.abs(plain - expected).max() > 100 * TOLERANCE["abs"]


def test_an_accel_section_at_another_range_drifts_in_its_own_counts(tmp_path):
    """A six-position run at ±4 g writes its matrix for ±4 g counts (accel_range_g 4): the header's drift is then
    in those counts (TEMP_CAL_ACCEL_COUNTS_PER_G 8192), as the bench's correction of ±4 g counts has it."""
    doc = {**DOC, "accel": {**SECTIONS["accel"], "matrix": (ACCEL_M * 2).tolist(), "accel_range_g": 4}}
    assert "#define TEMP_CAL_ACCEL_COUNTS_PER_G 8.192000000e+03f" in calibration_header(doc)
    got = _applied_in_c(tmp_path, doc, with_sections=True)
    assert got == pytest.approx(_applied_in_python(doc, accel_range_g=4.0), **TOLERANCE)


def test_the_header_applied_in_c_gives_what_the_bench_applies_with_the_temperature_terms_alone(tmp_path):
    doc = {"temperature": TEMPERATURE, **RUN_KEYS}
    got = _applied_in_c(tmp_path, doc, with_sections=False)
    assert got == pytest.approx(_applied_in_python(doc), **TOLERANCE)


def test_the_drift_counts_from_each_sections_temperature():
    """A section taken at T_cal holds its offset at T_cal: at T_die = T_cal the temperature terms change nothing
    of it (the gyro's whole bias(T_cal), c0 included, is already in its offset)."""
    correction = correction_of(DOC, "calibration.json")
    plain = correction_of(SECTIONS, "calibration.json")
    assert correction.accel_g(RAW_ACCEL, 2.0, np.full(N, 31.25)) == pytest.approx(plain.accel_g(RAW_ACCEL, 2.0),
                                                                                   abs=1e-12)
    assert correction.gyro_dps(RAW_GYRO, 250.0, np.full(N, 18.5)) == pytest.approx(plain.gyro_dps(RAW_GYRO, 250.0),
                                                                                   abs=1e-12)
    assert correction.field_uT(MAG_UT, np.full(N, 25.0)) == pytest.approx(plain.field_uT(MAG_UT), abs=1e-12)


def test_the_header_states_every_sections_formula():
    header = calibration_header(DOC)
    for formula in ("calibrated_g[i] = sum_j ACCEL_CAL_MATRIX[i][j] * raw_counts[j] + ACCEL_CAL_OFFSET[i]",
                    "calibrated_dps[i] = sum_j GYRO_CAL_MATRIX[i][j] * raw_counts[j] + GYRO_CAL_OFFSET[i]",
                    "calibrated_uT[i] = sum_j MAG_CAL_MATRIX[i][j] * (m[j] - MAG_CAL_HARD_IRON_UT[j])",
                    "(HY, HX, -HZ)", "raw_counts[i] -= TEMP_CAL_GYRO_COUNTS_PER_DPS * (G[i][0] + G[i][1]*dT",
                    "take it out of the raw", "FACE_CAL_RESPONSIVITY[k]", "NOISE_GYRO_ARW_DPS_PER_RTHZ[3]"):
        assert formula in header
    assert "#define TEMP_CAL_ACCEL_FROM_C 3.125000000e+01f" in header
    assert "#define TEMP_CAL_MAG_FROM_C 2.500000000e+01f" in header


def test_an_older_magnetometer_section_becomes_the_inverse_of_its_soft_iron():
    soft = np.array([[1.1, 0.02, 0.0], [0.02, 0.95, 0.01], [0.0, 0.01, 1.03]])
    doc = {"magnetometer": {"hard_iron_uT": [1.0, 2.0, 3.0], "soft_iron": soft.tolist()}, "dut": {"serial": "S"}}
    header = calibration_header(doc)
    first = np.linalg.inv(soft)[0, 0]
    assert f"MAG_CAL_MATRIX[3][3] = {{{{{first:.9e}f" in header


@pytest.mark.parametrize("bound", [True, False])
def test_the_header_says_whether_the_rate_random_walk_and_bias_instability_are_upper_bounds(bound):
    noise = {"gyro": {"angle_random_walk_dps_per_rthz": [0.01] * 3, "bias_instability_dps": [0.004] * 3,
                      "rate_random_walk_dps_per_s_rthz": [5e-4] * 3, "rate_random_walk_is_upper_bound": bound}}
    header = calibration_header({**DOC, "noise": noise})
    assert f"#define NOISE_GYRO_RRW_IS_UPPER_BOUND {int(bound)}" in header
    assert "NOISE_GYRO_RRW_IS_UPPER_BOUND" not in calibration_header(DOC)  # no K, no word about it
    b_bound = calibration_header({**DOC, "noise": {**noise, "accel": {"bias_instability_ug": [40.0] * 3,
                                                                     "bias_instability_is_upper_bound": bound}}})
    assert ("#define NOISE_ACCEL_BIAS_INSTABILITY_IS_UPPER_BOUND 1" in b_bound) == bound
