"""The units benchmarks/thermal_accuracy.py draws: the profile it writes is the unit it compares against (its
tempcos read back by the profile loader as drawn, everything else the base profile's), and the draws span
every polynomial order the issue's target counts, so the benchmark's 18-of-20 figure means what it says."""

import importlib.util
import sys
from pathlib import Path

import numpy as np

from fixtures.profile import load_profile

ROOT = Path(__file__).parents[2]
_SPEC = importlib.util.spec_from_file_location("thermal_accuracy", ROOT / "benchmarks" / "thermal_accuracy.py")
bench_module = importlib.util.module_from_spec(_SPEC)
sys.modules[_SPEC.name] = bench_module  # its dataclass looks its module up there
_SPEC.loader.exec_module(bench_module)


def test_the_written_profile_holds_the_drawn_tempcos_and_the_base_units_noise(tmp_path):
    base = load_profile(bench_module.BASE_PROFILE)
    for seed in range(5):
        unit = bench_module.draw_unit(seed)
        path = tmp_path / f"unit{seed}.toml"
        path.write_text(bench_module.profile_text(unit))
        profile = load_profile(path)
        np.testing.assert_allclose(profile.imu.gyro.offset_tempco, unit.gyro_tempco, rtol=1e-8)
        np.testing.assert_allclose(profile.imu.accel.offset_tempco[:, 0], np.array(unit.accel_mg_per_c) * 1e-3,
                                   rtol=1e-6)
        np.testing.assert_allclose(profile.magnetometer.offset_tempco_uT_per_c, unit.mag_uT_per_c, rtol=1e-6)
        assert profile.imu.gyro.noise_density == base.imu.gyro.noise_density
        assert profile.imu.gyro.bias_instability == base.imu.gyro.bias_instability
        assert profile.imu.self_heating_c == base.imu.self_heating_c


def test_the_draws_cover_every_order_and_each_term_swings_as_stated():
    units = [bench_module.draw_unit(seed) for seed in range(20)]
    orders = [order for unit in units for order in unit.orders]
    assert set(orders) == {0, 1, 2, 3}
    for unit in units:
        for row, order in zip(unit.gyro_tempco, unit.orders, strict=True):
            swings = [abs(c) * 40.0 ** (k + 1) for k, c in enumerate(row[:order])]
            assert all(0.1 <= s <= 1.0 for s in swings) and not any(row[order:])
        assert all(0.2 <= abs(v) <= 1.5 for v in unit.accel_mg_per_c)
        assert all(0.02 <= abs(v) <= 0.1 for v in unit.mag_uT_per_c)


def test_the_six_position_units_add_a_sensitivity_tempco_and_keep_the_rest(tmp_path):
    for seed in range(3):
        plain, drifting = bench_module.draw_unit(seed), bench_module.draw_unit(seed, scale=True)
        assert drifting.gyro_tempco == plain.gyro_tempco and drifting.accel_mg_per_c == plain.accel_mg_per_c
        assert plain.accel_scale_ppm_per_c is None
        assert all(50.0 <= abs(v) <= 260.0 for v in drifting.accel_scale_ppm_per_c)  # the datasheet's ±0.026 %/°C
        path = tmp_path / f"unit{seed}.toml"
        path.write_text(bench_module.profile_text(drifting))
        profile = load_profile(path)
        np.testing.assert_allclose(profile.imu.accel.scale_tempco, np.array(drifting.accel_scale_ppm_per_c) * 1e-6,
                                   rtol=1e-6)
        np.testing.assert_allclose(profile.imu.accel.offset_tempco[:, 0], np.array(plain.accel_mg_per_c) * 1e-3,
                                   rtol=1e-6)
