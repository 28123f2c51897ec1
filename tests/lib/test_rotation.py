"""mcsensors.rotation: the lecture's ZYX Euler angles."""

import numpy as np
import pytest

from mcsensors.rotation import euler_to_matrix, matrix_to_euler


def test_yaw_turns_north_into_east():
    np.testing.assert_allclose(euler_to_matrix(np.pi / 2, 0, 0) @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_roll_right_wing_down():
    # Positive roll puts the right wing (body +y) down (+z in NED).
    np.testing.assert_allclose(euler_to_matrix(0, 0, np.pi / 2) @ [0, 1, 0], [0, 0, 1], atol=1e-12)


def test_round_trip_many():
    rng = np.random.default_rng(0)
    e = np.c_[rng.uniform(-3, 3, 100), rng.uniform(-1.5, 1.5, 100), rng.uniform(-3, 3, 100)]
    np.testing.assert_allclose(matrix_to_euler(euler_to_matrix(*e.T)), e, atol=1e-10)


def test_bad_shape():
    with pytest.raises(ValueError, match="shape"):
        matrix_to_euler(np.eye(2))


def test_r_is_body_to_earth_as_the_naming_table_says():
    # v_e = R v_b (FRD → NED): the body z axis seen from the earth has down component cos θ cos φ,
    # the tilt that ultrasonic and laser divide by; and gravity in the body frame is Rᵀ (0, 0, g).
    rng = np.random.default_rng(1)
    for psi, theta, phi in rng.uniform(-0.6, 0.6, (20, 3)):
        R = euler_to_matrix(psi, theta, phi)
        assert (R @ [0, 0, 1])[2] == pytest.approx(np.cos(theta) * np.cos(phi))
        np.testing.assert_allclose(R.T @ [0, 0, 9.8], 9.8 * np.array(
            [-np.sin(theta), np.cos(theta) * np.sin(phi), np.cos(theta) * np.cos(phi)]), atol=1e-12)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
