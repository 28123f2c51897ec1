"""Numbers the lecture notebooks state in their prose, recomputed with the library.

Each test computes a fact with ``mcsensors`` and checks that the notebook's text says the same, so that a
change of either shows up (issue 21 found several sentences that the code contradicted).
"""

from __future__ import annotations

from pathlib import Path

import nbformat
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mcsensors import accelerometer, barometer, gyroscope, optimize, triaxial, ultrasonic

LECTURES = Path(__file__).resolve().parents[2] / "lectures"


def cell(notebook: str, cell_id: str) -> str:
    nb = nbformat.read(LECTURES / f"{notebook}.ipynb", as_version=4)
    found = [c.source for c in nb.cells if c.get("id") == cell_id]
    assert found, f"{notebook}: no cell {cell_id!r}"
    return found[0]


def test_a_fixed_340_m_per_s_by_the_notebooks_own_speed_model():
    # 340 m/s is the speed at about 15 °C; the error of a reading is v_assumed / v(T) - 1.
    assert ultrasonic.temperature_of_speed(340.0) == pytest.approx(14.5, abs=0.1)
    cold = 340.0 / float(ultrasonic.speed_of_sound(5.0)) - 1.0
    hot = 340.0 / float(ultrasonic.speed_of_sound(35.0)) - 1.0
    assert round(100 * cold, 1) == 1.7 and round(100 * hot, 1) == -3.4
    text = cell("04_ultrasonic", "us-wrong")
    assert "about 15 °C" in text and "1.7 % long at 5 °C" in text and "3.4 % short at 35 °C" in text
    assert "1 % off" not in text


def test_the_temperature_error_of_a_barometric_height_and_its_sign():
    t_isa, t_hot = 288.15, 308.15
    err_hot = float(barometer.temperature_height_error(100.0, 35.0))
    err_cold = float(barometer.temperature_height_error(100.0, -5.0))
    # The first-order formula of the docstring and the lecture: error ≈ h (T_ISA/T − 1), low when warm.
    assert err_hot == pytest.approx(100.0 * (t_isa / t_hot - 1.0), abs=0.2)
    assert err_hot < 0 < err_cold
    assert f"{err_hot:.1f}".replace("-", "−") + " m at 100 m and 35 °C" in cell("05_barometer", "baro-errors")
    assert r"$-h\,\Delta T/T$" in cell("05_barometer", "baro-summary")


def test_norms_cannot_tell_w_from_minus_w_but_can_see_one_flipped_angle():
    rng = np.random.default_rng(21)
    raw = rng.normal(size=(50, 3)) * 9.8
    scales, offsets = [1.03, 0.97, 1.01], [0.2, -0.1, 0.05]
    w = np.array([0.02, -0.015, 0.03])

    def norms(angles):
        return np.linalg.norm(accelerometer.h_a(np.r_[angles, scales, offsets], raw, model="lecture"), axis=1)

    # Exactly even in w for any K_a, b'_a and poses ...
    np.testing.assert_allclose(norms(w), norms(-w), rtol=0, atol=1e-12)
    # ... but one angle flipped while the others are not zero changes the norms (second order).
    one_flipped = w * [-1.0, 1.0, 1.0]
    assert np.max(np.abs(norms(one_flipped) - norms(w))) > 1e-4
    # A single non-zero angle: its sign is invisible.
    only_psi = np.array([0.03, 0.0, 0.0])
    np.testing.assert_allclose(norms(only_psi), norms(-only_psi), rtol=0, atol=1e-12)
    assert "only when a single angle is non-zero" in cell("01_accelerometer", "acc-identifiability")


def test_calibrate_runs_the_librarys_own_lm_and_minpack_agrees(monkeypatch):
    truth = [1.02, 0.98, 1.01, 0.1, -0.2, 0.05]
    raw = accelerometer.simulate_static_poses(truth, n_poses=12, samples_per_pose=50, noise_std=0.01,
                                              model="diagonal", rng=np.random.default_rng(4))
    calls = []
    own = optimize.levenberg_marquardt
    monkeypatch.setattr(optimize, "levenberg_marquardt", lambda *a, **k: calls.append(1) or own(*a, **k))
    cal = accelerometer.calibrate(raw, g=9.8)
    assert calls, "accelerometer.calibrate should run mcsensors.optimize.levenberg_marquardt"
    ref = triaxial.fit_norm(raw, 9.8, solver="minpack")
    np.testing.assert_allclose(cal.params, ref.params, rtol=0, atol=1e-7)
    text = cell("01_accelerometer", "acc-lm")
    assert "x_scale=1.0" not in text and "mcsensors.optimize.levenberg_marquardt" in text


def test_the_slides_accelerometer_scales_and_offsets_as_the_lecture_reads_them():
    k_a = np.array([1.0203, 1.0201, 1.0201])
    b_a = 1e-5 * np.array([-2.755, 1.565, -9.942])
    # One common factor: the data's mean norm was g / 1.0202.
    assert np.ptp(k_a) <= 2e-4 and 9.8 / k_a.mean() == pytest.approx(9.61, abs=0.005)
    # The offsets are below the 1σ bound of six faces of 100 samples at 0.01 m/s² noise.
    six = np.vstack([np.eye(3), -np.eye(3)])
    bound = np.sqrt(np.diag(accelerometer.cramer_rao_bound(six, 0.01, samples_per_pose=100)))[3:]
    assert np.all(np.abs(b_a) < 1e-4) and np.all(bound > 5 * np.abs(b_a).max())
    text = cell("01_accelerometer", "acc-slides-remark")
    assert "9.61" in text and f"{bound[0]:.0e}".replace("e-04", r"\times10^{-4}") in text


def test_the_slides_euler_angle_psi_is_the_quaternion_prediction():
    # Body rates of a hand rotation, integrated by the library (quaternion, RK4) and by the slides' Euler rates.
    t = np.linspace(0.0, 2.0, 2001)
    omega = np.c_[0.6 * np.sin(2.0 * t), 0.4 + 0.3 * np.cos(3.0 * t), -0.5 * t]
    R = gyroscope.integrate(t, omega)[-1].as_matrix()
    g, theta0, phi0 = 9.8, 0.3, -0.4

    def slides_vector(theta, phi):
        return g * np.array([-np.sin(theta), np.cos(theta) * np.sin(phi), np.cos(theta) * np.cos(phi)])

    def euler_rates(tau, y):
        phi, theta = y
        w = np.array([np.interp(tau, t, omega[:, i]) for i in range(3)])
        return [w[0] + np.tan(theta) * (w[1] * np.sin(phi) + w[2] * np.cos(phi)),
                w[1] * np.cos(phi) - w[2] * np.sin(phi)]

    sol = solve_ivp(euler_rates, (0.0, 2.0), [phi0, theta0], rtol=1e-10, atol=1e-12)
    phi1, theta1 = sol.y[:, -1]
    predicted_by_slides = slides_vector(theta1, phi1)
    predicted_by_library = R.T @ slides_vector(theta0, phi0)       # Ψ = R_kᵀ u_{k-1}, here with length g
    np.testing.assert_allclose(predicted_by_slides, predicted_by_library, atol=1e-4 * g)
    # The sign convention: the slides' vector is minus the course's specific force, and Ψ is linear in it.
    level = slides_vector(0.0, 0.0)
    np.testing.assert_allclose(level, -accelerometer.specific_force(np.eye(3), g=g), atol=1e-12)
    assert r"\dot\theta = \omega_y\cos\phi - \omega_z\sin\phi" in cell("02_gyroscope", "gyr-principle-cal")


def test_a_common_range_delay_goes_into_the_clock_and_a_low_elevation_one_pushes_the_fix_up():
    from mcsensors import gnss

    rx = gnss.geodetic_to_ecef([0.7, 2.4, 50.0])
    sats = gnss.random_constellation(rx, 9, rng=np.random.default_rng(7), elevation_mask_deg=15.0)
    _, el = gnss.azimuth_elevation(rx, sats)

    def up_and_clock(delay):
        fix = gnss.solve_position(sats, gnss.pseudorange(sats, rx, clock_bias=100.0, tropo=delay))
        return gnss.ecef_to_enu(fix.position, rx)[2], fix.clock_bias - 100.0

    up, clock = up_and_clock(np.full(len(sats), 10.0))
    assert abs(up) < 1e-3 and clock == pytest.approx(10.0, abs=1e-3)     # common: all in the clock
    up, clock = up_and_clock(2.3 / np.sin(el))                           # grows at low elevation
    assert up > 1.0 and clock > 2.3                                      # the fix sits higher
    text = cell("07_gps", "gps-accuracy-notes")
    assert "estimated clock bias takes it" in text and "that is, up" not in text
