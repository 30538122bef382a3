"""The simulated rigid body: conserved quantities and the gyro's mean rate."""

import numpy as np

from bench.analysis import rotations
from bench.simulation.rigid_body import RigidBody, trajectory

J = np.array([[0.21, 0.004, -0.002], [0.004, 0.18, 0.003], [-0.002, 0.003, 0.29]])


def test_torque_free_tumble_keeps_energy_and_inertial_angular_momentum():
    body = RigidBody(J)
    t, q, w, _ = trajectory(body, [1.0, 0, 0, 0], np.radians([5.0, -8.0, 12.0]), 120.0, 0.1, 4)
    energy = [body.kinetic_energy_j(x) for x in w]
    momentum = np.array([body.angular_momentum_ref(a, b) for a, b in zip(q, w, strict=True)])
    assert np.ptp(energy) / energy[0] < 1e-9
    assert np.max(np.linalg.norm(momentum - momentum[0], axis=1)) / np.linalg.norm(momentum[0]) < 1e-9
    assert np.ptp(w[:, 0]) > 0.01  # and it really tumbles


def test_spin_about_a_principal_axis_stays_put():
    body = RigidBody(np.diag([0.2, 0.3, 0.4]))
    _, _, w, _ = trajectory(body, [1.0, 0, 0, 0], [0, 0, 0.5], 30.0, 0.1, 2)
    np.testing.assert_allclose(w, np.tile([0, 0, 0.5], (len(w), 1)), atol=1e-12)


def test_propagating_with_the_mean_rate_reproduces_the_truth():
    body = RigidBody(J)
    _, q, _, mean_rate = trajectory(body, [0.5, 0.5, 0.5, 0.5], np.radians([3.0, 2.0, -4.0]), 20.0, 0.1, 4)
    p = q[0]
    for k, w in enumerate(mean_rate):
        p = rotations.multiply(rotations.rotvec_to_quaternion(-w * 0.1), p)
        assert rotations.angle_between(p, q[k + 1]) < 1e-12


def test_an_impossible_inertia_is_named():
    import pytest

    with pytest.raises(ValueError, match="positive-definite"):
        RigidBody(np.diag([1.0, -1.0, 1.0]))
