"""The sun-vector estimator and face calibration against exact geometry."""

import numpy as np
import pytest

from bench.analysis.sun_vector import angle_deg, estimate_sun_vector, fit_face_responsivities

CUBE = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)


def signals_for(direction, normals=CUBE, k=1000.0, responsivity=None):
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    r = np.ones(len(normals)) if responsivity is None else np.asarray(responsivity)
    return r * k * np.clip(normals @ d, 0.0, None)


def random_directions(n, seed):
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_noise_free_estimates_are_exact_for_one_two_and_three_lit_faces():
    for d in ([0, 0, 1], [0.6, 0, 0.8], [0.7071, -0.7071, 0], [0.577, 0.577, 0.577], *random_directions(200, 1)):
        est = estimate_sun_vector(CUBE, signals_for(d), np.full(6, 0.1))
        assert est.determined
        assert angle_deg(est.direction_body, d) < 0.01


def test_a_tilted_pyramid_of_faces_works_as_well():
    normals = np.array([[np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), np.cos(a)]
                        for a, b in ((0.5, 0), (0.5, 2.1), (0.5, 4.2), (0, 0))])
    d = np.array([0.2, 0.1, 0.97])
    est = estimate_sun_vector(normals, signals_for(d, normals), np.full(4, 0.1))
    assert angle_deg(est.direction_body, d) < 0.01


def test_noise_gives_errors_of_the_expected_size():
    rng = np.random.default_rng(4)
    errors = []
    for d in random_directions(400, 2):
        s = signals_for(d) + rng.normal(0, 5.0, 6)
        est = estimate_sun_vector(CUBE, s, np.full(6, 5.0))
        errors.append(angle_deg(est.direction_body, d))
    rms = np.sqrt(np.mean(np.square(errors)))
    assert 0.05 < rms < 1.0  # σ/k = 0.005 rad per axis: a few tenths of a degree


def test_no_lit_face_is_undetermined_not_guessed():
    est = estimate_sun_vector(CUBE, np.zeros(6), np.ones(6))
    assert not est.determined and "no face is lit" in est.reason


def test_a_dead_face_that_leaves_an_axis_free_is_undetermined():
    # +X is lit but -X cannot be read: nothing fixes the X component of a lamp seen by +X and +Z
    usable = np.array([True, False, True, True, True, True])
    d = [0.6, 0.0, 0.8]
    s = signals_for(d)
    s[0] = 0.0  # the +X sensor is dead (reads dark)
    est = estimate_sun_vector(CUBE, s, np.full(6, 0.1), usable=usable)
    assert not est.determined and "do not fix all three axes" in est.reason


def test_faces_with_no_opposite_cannot_close_an_axis():
    normals = CUBE[[0, 2, 4]]  # only +X, +Y, +Z
    est = estimate_sun_vector(normals, signals_for([0, 0, 1], normals), np.full(3, 0.1))
    assert not est.determined


def test_face_calibration_recovers_known_responsivities():
    rng = np.random.default_rng(8)
    lamps = random_directions(13, 9)
    truth = np.array([1.15, 0.86, 1.08, 0.90, 1.12, 0.85])
    strengths = rng.uniform(1500, 3000, 13)
    s = truth[:, None] * strengths[None, :] * np.clip(CUBE @ lamps.T, 0, None) + rng.normal(0, 0.5, (6, 13))
    fit = fit_face_responsivities(CUBE, lamps, s)
    assert fit.responsivity == pytest.approx(truth / truth.mean(), rel=2e-3)
    assert fit.lamp_scale == pytest.approx(strengths * truth.mean(), rel=2e-3)
    assert np.all(np.abs(fit.offset) < 2.0) and fit.rms_residual < 1.0


def test_a_face_lit_by_too_few_lamps_is_left_uncalibrated():
    lamps = np.array([[0, 0, 1.0], [0.6, 0, 0.8], [0.8, 0, 0.6], [0, 0.6, 0.8], [0, 0.8, 0.6], [-0.6, 0, 0.8],
                      [-0.8, 0, 0.6], [0, -0.6, 0.8], [0, -0.8, 0.6]])  # each side face lit twice, -Z never
    s = 1000 * np.clip(CUBE @ lamps.T, 0, None)
    fit = fit_face_responsivities(CUBE, lamps, s)
    assert not fit.calibrated[5] and np.isnan(fit.responsivity[5])  # -Z sees none of these lamps
    assert fit.calibrated[:5].all()


def test_a_stray_reading_on_the_face_opposite_a_lit_face_cannot_flip_the_estimate():
    s = signals_for([0, 0, 1])
    s[5] = 0.05  # -Z reads a hair above its (understated) noise
    est = estimate_sun_vector(CUBE, s, np.array([2.0, 0.01, 0.01, 0.01, 2.0, 0.004]))
    assert angle_deg(est.direction_body, [0, 0, 1]) < 0.01 and 5 not in est.lit_faces



def test_a_lit_face_the_solution_puts_on_the_dark_side_is_dropped_and_the_rest_solved_again():
    # a pyramid of four faces tilted 40° from +Z, plus +Z: no face has an opposite
    tilt = np.radians(40)
    normals = np.array([[np.sin(tilt) * np.cos(b), np.sin(tilt) * np.sin(b), np.cos(tilt)]
                        for b in np.radians([0, 90, 180, 270])] + [[0, 0, 1]])
    d = np.array([0.8, 0.0, 0.6])
    s = signals_for(d, normals)
    assert normals[2] @ d < 0  # the face at azimuth 180° is truly on the dark side
    s[2] = 40.0  # but stray light makes it read above its (larger) noise threshold
    sigmas = np.array([0.5, 0.5, 7.0, 0.5, 0.5])
    est = estimate_sun_vector(normals, s, sigmas)
    assert 2 not in est.lit_faces and angle_deg(est.direction_body, d) < 1e-6
