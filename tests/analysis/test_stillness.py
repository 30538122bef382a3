import numpy as np

from bench.analysis.six_position import POSITIONS
from bench.analysis.stillness import StillnessThresholds, check_stillness, detect_orientation

T = StillnessThresholds()


def test_quiet_samples_with_a_gyro_bias_are_still():
    rng = np.random.default_rng(0)
    accel = np.array([0, 0, 1.0]) + rng.normal(0, 0.002, (500, 3))
    gyro = np.array([4.0, -3.0, 2.0]) + rng.normal(0, 0.07, (500, 3))  # biases within the datasheet's ±5 °/s
    check = check_stillness(accel, gyro, T)
    assert check.still and check.accel_std_mg < 3 and check.gyro_std_dps < 0.1 and check.accel_drift_mg < 2


def test_a_ten_times_noisier_sensor_still_counts_as_still():
    rng = np.random.default_rng(5)
    stills = [check_stillness(np.array([0, 0, 1.0]) + rng.normal(0, 0.02, (500, 3)),
                              rng.normal(0, 0.6, (500, 3)), T).still for _ in range(200)]
    assert sum(stills) >= 198


def test_a_slow_tilt_is_not_still_even_when_quiet():
    t = np.linspace(0, 0.5, 500)[:, None]
    accel = np.hstack([0.02 * t, 0 * t, 1 + 0 * t])  # 10 mg of drift over the window
    assert not check_stillness(accel, np.zeros((500, 3)), T).still


def test_shaking_is_not_still():
    t = np.arange(500) / 1000
    accel = np.array([0, 0, 1.0]) + 0.05 * np.sin(2 * np.pi * 8 * t)[:, None] * np.array([1, 0, 0])
    assert not check_stillness(accel, np.zeros((500, 3)), T).still


def test_turning_is_not_still():
    t = np.arange(500) / 1000
    gyro = np.zeros((500, 3))
    gyro[:, 0] = 45.0 * np.sin(np.pi * t)  # accelerating turn
    assert not check_stillness(np.tile([0, 0, 1.0], (500, 1)), gyro, T).still


def test_too_few_samples_are_never_still():
    assert not check_stillness(np.zeros((5, 3)), np.zeros((5, 3)), T).still


def test_each_position_is_recognised_with_offsets_and_a_small_tilt():
    offset = np.array([0.05, -0.06, 0.08])
    for p in POSITIONS:
        v = np.array(p.expected_g) * 1.02 + offset
        found = detect_orientation(v)
        assert found.position is p and found.tilt_deg < 10


def test_a_unit_standing_on_an_edge_is_no_position():
    found = detect_orientation(np.array([0.0, 0.7071, 0.7071]))
    assert found.position is None and abs(found.tilt_deg - 45) < 0.1


def test_free_fall_is_no_position():
    assert detect_orientation(np.array([0.0, 0.01, 0.02])).position is None


def test_a_check_is_plain_data_that_logs_as_json_still_or_not():
    import json

    rng = np.random.default_rng(5)
    still = np.tile([0.0, 0.0, 1.0], (500, 1)) + rng.normal(0, 1e-3, (500, 3))
    moving = still + np.linspace(0, 0.2, 500)[:, None]  # a slow turn: the drift gives it away
    for accel, expected in ((still, True), (moving, False)):
        check = check_stillness(accel, np.zeros((500, 3)), StillnessThresholds())
        assert check.still is expected  # a Python bool, not numpy's
        json.dumps(check.__dict__)  # the fields go into the run log as they are
