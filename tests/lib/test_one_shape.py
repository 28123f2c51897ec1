"""Every section's fit answers in one shape (issue 20): the same attributes, the same saving, a short repr.

One small real fit per result class, so that a class that drifts from the shared base fails here by name.
"""

import json

import numpy as np
import pytest

from mcsensors import (accelerometer, barometer, camera, dorveaux, gnss, gyroscope, laser, magnetometer, noise,
                       thermal, ultrasonic)
from mcsensors.results import MAX_REPR, FitResult


def _accelerometer():
    raw = accelerometer.simulate_static_poses([1.02, 0.98, 1.01, 0.1, -0.2, 0.05], n_poses=12, samples_per_pose=20,
                                              noise_std=0.01, rng=np.random.default_rng(0))
    return accelerometer.calibrate(raw, g=9.8)


def _dorveaux():
    raw = accelerometer.simulate_static_poses([0.004, -0.009, 0.02, 1.02, 0.98, 1.01, 0.1, -0.2, 0.05], n_poses=15,
                                              samples_per_pose=20, noise_std=0.01, model="triangular",
                                              rng=np.random.default_rng(1))
    return dorveaux.calibrate(raw, target_norm=9.8)


def _magnetometer():
    rng = np.random.default_rng(3)
    raw = magnetometer.simulate_raw(magnetometer.field_directions(400, rng=rng), field=50.0, hard_iron=[5, 1, -2],
                                    noise_std=0.05, rng=rng)
    return magnetometer.calibrate(raw, model="ellipsoid")


def _gyroscope():
    s = gyroscope.simulate_session(n_poses=6, gyro_noise_density=0.0, rng=np.random.default_rng(1))
    return gyroscope.calibrate(s.t, s.gyro_raw, s.acc_true, s.static_bounds, bias=np.zeros(3))


def _thermal():
    rng = np.random.default_rng(2)
    temp_c = np.linspace(20.0, 50.0, 301)
    y = 0.01 + 1e-3 * (temp_c - 25.0)[:, None] * [1.0, -0.5, 0.2] + 1e-4 * rng.standard_normal((301, 3))
    return thermal.fit(temp_c, y, order=2, t_ref_c=25.0)


def _barometer():
    t = np.linspace(0.0, 100.0, 201)
    noise = 0.05 * np.random.default_rng(4).standard_normal(t.size)
    return barometer.fit_offset_drift(t, 2.0 + 0.01 * t + 50.0 + noise, np.full_like(t, 50.0))


def _ultrasonic():
    truth = np.linspace(0.1, 3.0, 12)
    reading = 1.01 * truth + 0.02 + 1e-3 * np.random.default_rng(5).standard_normal(12)
    return ultrasonic.fit_range(reading, truth)


def _laser():
    x = np.linspace(-1, 1, 40)
    return laser.fit_line(np.c_[x, 0.5 + 0.002 * np.random.default_rng(0).standard_normal(40)])


def _camera():
    rng = np.random.default_rng(0)
    K = camera.intrinsic_matrix(alpha_x=540, alpha_y=535, u_0=330, v_0=240)
    board = camera.board_points(pattern_size=(9, 6), square_size=0.025)
    obj, img = [], []
    for r in ([0.3, -0.2, 0.0], [-0.3, 0.1, 0.3], [0.1, 0.4, -0.2], [0.45, 0.0, 0.1]):
        uv = camera.project(board, K, R_ce=r, T_ce=[-0.1, -0.06, 0.4], dist=[-0.2, 0.05])
        obj.append(board)
        img.append(uv + rng.normal(0, 0.1, uv.shape))
    return camera.zhang(obj, img, (640, 480))


def _gnss():
    rng = np.random.default_rng(6)
    truth = gnss.geodetic_to_ecef([np.radians(35.0), np.radians(139.6), 50.0])
    sats = gnss.random_constellation(truth, 8, rng=rng)
    return gnss.solve_position(sats, gnss.pseudorange(sats, truth, clock_bias=3000.0) + rng.normal(0, 1.0, 8))


def _noise():
    taus = np.logspace(-2, 3, 50)
    return noise.identify_noise(taus, np.sqrt(0.01 ** 2 / taus + 0.001 ** 2 * taus / 3))


FITS = {"accelerometer": _accelerometer, "dorveaux": _dorveaux, "magnetometer": _magnetometer,
        "gyroscope": _gyroscope, "thermal": _thermal, "barometer": _barometer, "ultrasonic": _ultrasonic,
        "laser": _laser, "camera": _camera, "gnss": _gnss, "noise": _noise}


@pytest.fixture(scope="module", params=sorted(FITS))
def fit(request):
    return FITS[request.param]()


def test_every_fit_is_a_fit_result_with_the_shared_attributes(fit):
    assert isinstance(fit, FitResult)
    n = len(fit.params)
    assert n > 0 and len(fit.names) == n and len(set(fit.names)) == n
    assert np.shape(fit.std) == (n,) and np.shape(fit.covariance) == (n, n)
    assert isinstance(fit.converged, bool) and isinstance(fit.message, str) and isinstance(fit.checks, dict)
    assert fit.passed == (fit.converged and all(fit.checks.values()))
    assert fit.passed or fit.message, "a fit that did not pass says why"
    assert np.isfinite(fit.rms) or np.size(fit.residuals) == 0
    table = fit.as_table()
    assert all(name in table for name in fit.names)


def test_every_fit_prints_short(fit):
    text = repr(fit)
    assert len(text) <= MAX_REPR and text.startswith(type(fit).__name__), text


def test_every_fit_saves_as_strict_json_and_loads_back(fit):
    d = json.loads(json.dumps(fit.to_dict(), allow_nan=False))
    back = type(fit).from_dict(d)
    assert type(back) is type(fit)
    assert back.names == fit.names
    np.testing.assert_allclose(back.params, fit.params, rtol=1e-12, atol=0)
    assert type(FitResult.from_dict(d)) is type(fit)       # the base finds the class by the saved type
