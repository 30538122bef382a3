import pytest

import procedures
from bench.config.limits import apply_limits
from bench.errors import ConfigError
from bench.run.procedure import declared_measurements
from procedures.six_position.procedure import SixPositionCalibration


def specs():
    return declared_measurements(SixPositionCalibration())


def test_defaults_are_the_datasheet_limits():
    limits = apply_limits(specs(), procedures.get("six-position").default_limits)
    assert (limits["accel.zero_g_offset.x"].low, limits["accel.zero_g_offset.x"].high) == (-60.0, 60.0)
    assert (limits["accel.zero_g_offset.z"].low, limits["accel.zero_g_offset.z"].high) == (-80.0, 80.0)
    assert limits["accel.sensitivity_error.y"].high == 3.0
    assert limits["accel.cross_axis.zx"].low == -2.0
    assert limits["accel.max_position_residual"].high == 5.0 and limits["accel.max_position_residual"].low is None
    assert len(limits) == 13


def test_an_override_file_changes_only_what_it_names(tmp_path):
    f = tmp_path / "station_limits.toml"
    f.write_text('["accel.zero_g_offset.z"]\nunit = "mg"\nlow = -20.0\nhigh = 20.0\n')
    limits = apply_limits(specs(), procedures.get("six-position").default_limits, [f])
    assert limits["accel.zero_g_offset.z"].high == 20.0
    assert limits["accel.zero_g_offset.x"].high == 60.0


@pytest.mark.parametrize("text, words", [
    ('["accel.zero_g_offset.q"]\nunit = "mg"\nhigh = 1.0\n', "names no measurement"),
    ('["accel.zero_g_offset.z"]\nunit = "g"\nhigh = 1.0\n', "give it in mg"),
    ('["accel.zero_g_offset.z"]\nunit = "mg"\nlow = 5.0\nhigh = 1.0\n', "above high"),
    ('["accel.zero_g_offset.z"]\nunit = "mg"\nhihg = 1.0\n', "unknown key 'accel.zero_g_offset.z.hihg'"),
    ('["accel.zero_g_offset.z"]\nunit = "mg"\nhigh = "one"\n', "must be a finite number"),
    ('["accel.zero_g_offset.z"\n', "not valid TOML"),
])
def test_bad_override_files_name_the_problem(tmp_path, text, words):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=words.replace("(", r"\(")) as info:
        apply_limits(specs(), procedures.get("six-position").default_limits, [f])
    assert str(f) in str(info.value)
