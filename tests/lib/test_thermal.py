"""mcsensors.thermal: thermal bias and scale models, their fit, clamping, the board and heater simulation."""

import warnings

import numpy as np
import pytest

from mcsensors import thermal as th
from mcsensors.results import MAX_REPR


def _truth(order=3, seed=0, scale=False):
    rng = np.random.default_rng(seed)
    c = rng.normal(0, 1, (order + 1, 3)) * (0.05 * 10.0 ** -np.arange(order + 1))[:, None]
    s = rng.normal(0, 1e-4, (2, 3)) if scale else None
    return th.ThermalModel(c, t_ref_c=25.0, temp_min_c=-40.0, temp_max_c=85.0, scale_coeffs=s)


# ---- the model ----------------------------------------------------------------------------

def test_bias_known_answer():
    m = th.ThermalModel(np.array([[1.0, 0, 0], [0.5, 0, 0], [0.25, 0, 0]]), 20.0, 0.0, 40.0)
    # 1 + 0.5 ΔT + 0.25 ΔT² at ΔT = −2, 0, 2
    np.testing.assert_allclose(m.bias([18.0, 20.0, 22.0])[:, 0], [1.0, 1.0, 3.0])
    assert m.order == 2


def test_compensate_inverts_predict_inside_the_range():
    m = _truth(scale=True)
    rng = np.random.default_rng(1)
    T = rng.uniform(-40, 85, 200)
    x = rng.normal(0, 9.8, (200, 3))
    np.testing.assert_allclose(m.compensate(m.predict(x, T), T), x, atol=1e-12)


def test_compensation_clamps_outside_the_range_and_warns():
    m = th.ThermalModel(np.array([[0.0, 0, 0], [0.01, 0, 0]]), 25.0, 10.0, 50.0)
    y = np.zeros((3, 3))
    with pytest.warns(th.TemperatureRangeWarning, match="2 of 3 temperature"):
        out = m.compensate(y, [60.0, 30.0, 0.0])
    np.testing.assert_allclose(out[:, 0], [-0.25, -0.05, 0.15])   # bias at 50, 30 and 10 °C removed
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m.compensate(y, [60.0, 30.0, 0.0], warn=False)          # silent on request
        m.compensate(y, [49.9, 30.0, 10.1])                     # and inside the range
    np.testing.assert_array_equal(m.in_range([9.9, 10.0, 50.0, 50.1]), [False, True, True, False])
    assert m.bias([100.0], clamp=False, warn=False)[0, 0] == pytest.approx(0.75)   # extrapolated on request


def test_check_temperature():
    m = th.ThermalModel(np.zeros((2, 3)), 25.0, 10.0, 50.0)
    np.testing.assert_allclose(th.check_temperature([10.0, 50.0], m), [10.0, 50.0])
    with pytest.raises(ValueError, match=r"1 of 2 temperature.*up to 2.0 K beyond"):
        th.check_temperature([8.0, 30.0], m)
    np.testing.assert_allclose(th.check_temperature([8.0], m, margin_c=2.0), [8.0])
    with pytest.raises(ValueError, match="margin_c"):
        th.check_temperature([20.0], m, margin_c=-1.0)


def test_model_validation_and_round_trip():
    with pytest.raises(ValueError, match="shape"):
        th.ThermalModel(np.zeros((2, 2)), 25.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="must not exceed"):
        th.ThermalModel(np.zeros((2, 3)), 25.0, 50.0, 10.0)
    m = _truth(scale=True)
    m2 = th.ThermalModel.from_dict(m.to_dict())
    np.testing.assert_allclose(m2.bias_coeffs, m.bias_coeffs)
    np.testing.assert_allclose(m2.scale_coeffs, m.scale_coeffs)


# ---- fitting ------------------------------------------------------------------------------

@pytest.mark.parametrize("order", [0, 1, 2, 3, 4])
def test_fit_recovers_a_random_polynomial_exactly(order):
    truth = _truth(order, seed=order)
    T = np.linspace(5.0, 60.0, 400)
    m = th.fit(T, truth.bias(T), order=order, t_ref_c=25.0)
    np.testing.assert_allclose(m.bias_coeffs, truth.bias_coeffs, rtol=1e-7, atol=1e-14)
    assert (m.temp_min_c, m.temp_max_c, m.t_ref_c) == (5.0, 60.0, 25.0)
    np.testing.assert_allclose(m.residuals, 0.0, atol=1e-12)


def test_fit_with_noise_is_within_its_scatter_and_default_reference_is_mid_range():
    truth = _truth(2, seed=3)
    rng = np.random.default_rng(3)
    T = np.sort(rng.uniform(20.0, 50.0, 5000))
    sigma = 1e-3
    m = th.fit(T, truth.bias(T) + sigma * rng.standard_normal((5000, 3)), order=2)
    assert m.t_ref_c == pytest.approx(0.5 * (T.min() + T.max()))
    grid = np.linspace(T.min(), T.max(), 50)
    # A 3-coefficient LS fit of 5000 points: the curve is good to a few sigma / sqrt(N).
    assert np.abs(m.bias(grid) - truth.bias(grid)).max() < 5 * sigma * np.sqrt(3 / 5000) * 3
    np.testing.assert_allclose(m.rms_per_axis, sigma, rtol=0.05)
    assert m.rms == pytest.approx(np.sqrt(np.sum(m.rms_per_axis ** 2)))   # the norm over the three axes


def test_fit_with_scale_needs_and_uses_several_orientations():
    truth = _truth(2, seed=4, scale=True)
    truth.scale_coeffs[0] = 0.0
    rng = np.random.default_rng(4)
    n = 6000
    T = np.linspace(10.0, 60.0, n)
    poses = np.vstack([np.eye(3), -np.eye(3)]) * 9.8
    x = poses[np.arange(n) % 6]
    y = truth.predict(x, T)
    m = th.fit(T, y, order=2, reference=x, scale_order=1, t_ref_c=25.0)
    np.testing.assert_allclose(m.bias_coeffs, truth.bias_coeffs, atol=1e-12)
    np.testing.assert_allclose(m.scale_coeffs, truth.scale_coeffs, atol=1e-12)
    with pytest.raises(ValueError, match="scale error from a bias"):
        th.fit(T, truth.predict(np.tile(poses[0], (n, 1)), T), order=2, reference=poses[0], scale_order=1)
    with pytest.raises(ValueError, match="needs the true input"):
        th.fit(T, y, order=2, scale_order=1)
    with pytest.raises(ValueError, match="reference must have shape"):
        th.fit(T, y, order=2, reference=np.zeros((4, 3)))


def test_fit_refuses_too_few_temperature_points():
    # Three plateaus (25, 35, 45 °C, each with a little sensor noise) fix a quadratic, not a cubic.
    rng = np.random.default_rng(5)
    T = np.repeat([25.0, 35.0, 45.0], 200) + 0.02 * rng.standard_normal(600)
    y = rng.normal(0, 1e-3, (600, 3))
    th.fit(T, y, order=2)
    with pytest.raises(ValueError, match=r"order 3 needs at least 4 distinct temperatures, but the recording has 3"):
        th.fit(T, y, order=3)
    assert th.distinct_temperatures(T) == 3
    assert th.distinct_temperatures(T, min_step_c=25.0) == 1
    with pytest.raises(ValueError, match="min_step_c"):
        th.distinct_temperatures(T, min_step_c=0.0)
    # A board held at one temperature: not even a line.
    with pytest.raises(ValueError, match="at least 2 distinct"):
        th.fit(25.0 + 0.02 * rng.standard_normal(600), y, order=1)


@pytest.mark.parametrize(("temp", "match"), [
    (np.full(10, 298.15), "kelvin"),
    (np.r_[np.full(9, 25.0), np.nan], "NaN"),
    (np.full((10, 1), 25.0), "1-D"),
    (np.full(9, 25.0), "one per sample"),
])
def test_fit_refuses_bad_temperatures(temp, match):
    with pytest.raises(ValueError, match=match):
        th.fit(temp, np.zeros((10, 3)), order=1)


def test_fit_refuses_bad_orders_and_samples():
    T = np.linspace(20, 40, 10)
    with pytest.raises(ValueError, match="order must be"):
        th.fit(T, np.zeros((10, 3)), order=-1)
    with pytest.raises(ValueError, match="order must be"):
        th.fit(T, np.zeros((10, 3)), order=1.5)
    with pytest.raises(ValueError, match="scale_order"):
        th.fit(T, np.zeros((10, 3)), order=1, reference=np.zeros(3), scale_order=-2)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        th.fit(T, np.zeros((3, 10)), order=1)


# ---- PX4 parameters -----------------------------------------------------------------------

def test_px4_round_trip_and_its_limits():
    T = np.linspace(15.0, 65.0, 100)
    m = th.fit(T, _truth(3, seed=6).bias(T), order=3, t_ref_c=40.0)
    p = th.to_px4(m, sensor="gyro", instance=1)
    assert p["TC_G1_TREF"] == 40.0 and p["TC_G1_TMIN"] == 15.0 and p["TC_G1_TMAX"] == 65.0
    assert p["TC_G1_X3_2"] == pytest.approx(m.bias_coeffs[3, 2])
    back = th.from_px4(p, sensor="gyro", instance=1)
    np.testing.assert_allclose(back.bias(T), m.bias(T))
    lower = th.fit(T, _truth(1, seed=7).bias(T), order=1)
    assert th.to_px4(lower, sensor="accel")["TC_A0_X3_0"] == 0.0
    acc = th.ThermalModel(m.bias_coeffs, 40.0, 15.0, 65.0, scale_coeffs=np.array([[0.01, 0.0, -0.02]]))
    pa = th.to_px4(acc, sensor="accel")
    assert pa["TC_A0_SCL_0"] == pytest.approx(1 / 1.01)
    y = np.ones((100, 3))
    np.testing.assert_allclose(th.from_px4(pa, sensor="accel").compensate(y, T), acc.compensate(y, T))
    with pytest.raises(ValueError, match="up to order 3"):
        th.to_px4(th.fit(T, _truth(4).bias(T), order=4), sensor="gyro")
    with pytest.raises(ValueError, match="independent of temperature"):
        th.to_px4(_truth(scale=True), sensor="accel")
    with pytest.raises(ValueError, match="no scale factor"):
        th.to_px4(acc, sensor="gyro")
    with pytest.raises(ValueError, match="missing"):
        th.from_px4({}, sensor="gyro")
    with pytest.raises(ValueError, match="unknown sensor 'baro': choose one of 'accel', 'gyro'"):
        th.to_px4(m, sensor="baro")


# ---- the board, the heater and the simulator ----------------------------------------------

def test_board_without_heater_follows_the_first_order_response():
    b = th.Board(heat_capacity=15.0, conductance=0.1, self_heating=2.0)
    s = th.simulate_warmup(600.0, rate=10.0, board=b, ambient_c=20.0, temp_noise_c=0.0,
                           rng=np.random.default_rng(0))
    expected = 20.0 + 20.0 * (1 - np.exp(-s.t / b.time_constant))
    np.testing.assert_allclose(s.temp_true_c, expected, atol=1e-9)
    np.testing.assert_array_equal(s.temp_c, s.temp_true_c)
    assert np.all(s.heater_w == 0) and s.setpoint_c is None


def test_heater_holds_its_set_point_without_overshoot_and_within_its_power():
    h = th.Heater(setpoint_c=50.0, max_power=4.0)
    s = th.simulate_warmup(900.0, heater=h, ambient_c=25.0, rng=np.random.default_rng(1))
    t_ready = th.warmed_up(s.t, s.temp_c, 50.0)
    assert 30.0 < t_ready < 200.0
    after = s.t > t_ready
    assert np.abs(s.temp_true_c[after] - 50.0).max() < 0.3
    assert s.temp_true_c.max() < 50.3                                 # no wind-up overshoot
    assert s.heater_w.min() >= 0.0 and s.heater_w.max() <= 4.0
    # Steady state: heater + self heating balance the loss G (T − T_amb) = 0.1 × 25 = 2.5 W.
    assert s.heater_w[-500:].mean() + 2.0 == pytest.approx(2.5, abs=0.05)


def test_heater_cannot_cool_a_set_point_below_the_self_heated_temperature():
    s = th.simulate_warmup(1500.0, heater=th.Heater(setpoint_c=35.0), ambient_c=25.0,
                           rng=np.random.default_rng(2))
    assert s.temp_true_c[-1] > 44.0 and np.all(s.heater_w[-1000:] == 0.0)
    with pytest.raises(ValueError, match="never stays within 35"):
        th.warmed_up(s.t, s.temp_c, 35.0, hold=20.0)


def test_flight_with_and_without_heater():
    # Take-off at 400 s: cooler air and airflow that doubles the conductance.
    n = 900 * 50
    t = np.arange(n) / 50.0
    amb, cond = np.where(t < 400, 25.0, 15.0), np.where(t < 400, 0.1, 0.2)
    cold = th.simulate_warmup(900.0, ambient_c=amb, conductance=cond, rng=np.random.default_rng(3))
    hot = th.simulate_warmup(900.0, ambient_c=amb, conductance=cond, heater=th.Heater(50.0, max_power=6.0),
                             rng=np.random.default_rng(3))
    assert cold.temp_true_c[-1] == pytest.approx(25.0, abs=0.5)        # 15 + 2 W / 0.2 W/K
    assert np.abs(hot.temp_true_c[t > 500] - 50.0).max() < 0.3
    assert np.abs(hot.temp_true_c[t > 400] - 50.0).max() < 1.0      # the dip after take-off


def test_readings_carry_the_thermal_errors_of_the_models():
    s = th.simulate_warmup(300.0, rate=20.0, acc_noise_density=0.0, gyro_noise_density=0.0,
                           rng=np.random.default_rng(4))
    np.testing.assert_allclose(s.gyro, s.gyro_model.bias(s.temp_true_c))
    np.testing.assert_allclose(s.acc, s.acc_model.predict(s.f, s.temp_true_c))
    np.testing.assert_allclose(s.f, np.tile([0.0, 0.0, -9.8], (len(s.t), 1)))
    assert s.dt == pytest.approx(0.05)


def test_noise_levels():
    s = th.simulate_warmup(200.0, rate=100.0, acc_model=th.ThermalModel(np.zeros((1, 3)), 25.0, -40.0, 85.0),
                           gyro_model=th.ThermalModel(np.zeros((1, 3)), 25.0, -40.0, 85.0),
                           rng=np.random.default_rng(5))
    np.testing.assert_allclose(s.gyro.std(axis=0), 1.7e-4 * 10.0, rtol=0.05)
    np.testing.assert_allclose((s.acc - s.f).std(axis=0), 1.5e-3 * 10.0, rtol=0.05)
    np.testing.assert_allclose((s.temp_c - s.temp_true_c).std(), 0.02, rtol=0.05)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"rng": 0}, "Generator"),
    ({"duration": -1.0}, "positive"),
    ({"duration": 0.01}, "two samples"),
    ({"ambient_c": np.zeros(5)}, "one value per sample"),
    ({"ambient_c": 300.0}, "kelvin"),
    ({"conductance": -0.1}, "conductance"),
])
def test_simulator_refuses_bad_input(kwargs, match):
    kw = {"duration": 10.0, "rng": np.random.default_rng(0), **kwargs}
    with pytest.raises(ValueError, match=match):
        th.simulate_warmup(**kw)


def test_board_and_heater_validation():
    with pytest.raises(ValueError, match="positive"):
        th.Board(heat_capacity=0.0)
    with pytest.raises(ValueError, match="max_power"):
        th.Heater(max_power=0.0)
    with pytest.raises(ValueError, match="kelvin"):
        th.Heater(setpoint_c=323.15)


# ---- what the homework computes -----------------------------------------------------------

def test_warmed_up_known_answers():
    t = np.arange(0.0, 60.0, 0.5)
    T = np.minimum(30.0 + t, 50.0)                   # enters 49.5 … 50.5 at t = 19.5 s
    assert th.warmed_up(t, T, 50.0, tol_c=0.5, hold=10.0) == 29.5
    assert th.warmed_up(t, T, 50.0, tol_c=0.5, hold=0.0) == 19.5
    # An overshoot that leaves the band restarts the clock.
    T2 = T.copy()
    T2[(t >= 22.0) & (t < 25.0)] = 51.0
    assert th.warmed_up(t, T2, 50.0, tol_c=0.5, hold=10.0) == 35.0
    with pytest.raises(ValueError, match="never stays"):
        th.warmed_up(t, T, 60.0)
    with pytest.raises(ValueError, match="tol_c"):
        th.warmed_up(t, T, 50.0, tol_c=0.0)
    with pytest.raises(ValueError, match="increasing"):
        th.warmed_up(t[::-1], T, 50.0)


def test_residual_bias_is_the_change_of_the_true_bias():
    s = th.simulate_warmup(900.0, rng=np.random.default_rng(6))
    cal, use = (0.0, 10.0), (840.0, 900.0)
    r = th.residual_bias(s.t, s.gyro, cal, use)
    true = th.window_mean(s.t, s.gyro_bias, use) - th.window_mean(s.t, s.gyro_bias, cal)
    # Noise of the two means: 1.7e-4 rad/s/√Hz at 50 Hz, 500 and 3000 samples.
    sigma = 1.7e-4 * np.sqrt(50.0) * np.sqrt(1 / 500 + 1 / 3000)
    assert np.all(np.abs(r - true) < 5 * sigma)
    assert np.all(np.abs(true) > 30 * sigma)             # a calibration at 25 °C is wrong at 45 °C


def test_the_heater_removes_what_a_cold_calibration_leaves():
    cold = th.simulate_warmup(900.0, rng=np.random.default_rng(7))
    hot = th.simulate_warmup(900.0, heater=th.Heater(50.0), rng=np.random.default_rng(7))
    t_ready = th.warmed_up(hot.t, hot.temp_c, 50.0)
    r_cold = th.residual_bias(cold.t, cold.gyro, (0.0, 10.0), (840.0, 900.0))
    r_hot = th.residual_bias(hot.t, hot.gyro, (t_ready, t_ready + 10.0), (840.0, 900.0))
    r_early = th.residual_bias(hot.t, hot.gyro, (0.0, 10.0), (840.0, 900.0))
    assert np.linalg.norm(r_hot) < 0.02 * np.linalg.norm(r_cold)
    assert np.linalg.norm(r_early) > np.linalg.norm(r_cold)   # calibrated before the warm-up: worse still
    # The thermal calibration of the cold warm-up does the same job without the heater.
    m = th.fit(cold.temp_c, cold.gyro, order=3)
    comp = m.compensate(cold.gyro, cold.temp_c)
    assert np.linalg.norm(th.residual_bias(cold.t, comp, (0.0, 10.0), (840.0, 900.0))) < 0.02 * np.linalg.norm(r_cold)


def test_window_errors():
    t = np.arange(10.0)
    x = np.zeros((10, 3))
    with pytest.raises(ValueError, match="no sample"):
        th.window_mean(t, x, (20.0, 30.0))
    with pytest.raises(ValueError, match="start < stop"):
        th.window_mean(t, x, (5.0, 5.0))
    with pytest.raises(ValueError, match="t has 5 time stamps but samples has 10 rows"):
        th.window_mean(t[:5], x, (0.0, 5.0))


# ---- one shape for every calibration (issue 20) -------------------------------------------

def _noisy_fit(order=2, seed=8):
    truth = _truth(order, seed=seed)
    rng = np.random.default_rng(seed)
    T = np.sort(rng.uniform(15.0, 55.0, 3000))
    return T, truth.bias(T) + 1e-3 * rng.standard_normal((3000, 3))


def test_thermal_model_is_a_fit_result():
    T, y = _noisy_fit()
    m = th.fit(T, y, order=2, t_ref_c=25.0)
    assert m.names == ("b0_x", "b0_y", "b0_z", "b1_x", "b1_y", "b1_z", "b2_x", "b2_y", "b2_z")
    np.testing.assert_array_equal(m.params, m.bias_coeffs.ravel())
    assert m.converged and m.passed and m.message == ""
    r = repr(m)
    assert len(r) <= MAX_REPR and r.startswith("ThermalModel(9 params, rms=") and "b0_x=" in r
    with_scale = _truth(scale=True)
    assert with_scale.names[-3:] == ("s1_x", "s1_y", "s1_z") and len(with_scale.params) == 18
    assert np.isinf(with_scale.std).all()                     # built by hand: no uncertainty


def test_thermal_std_is_the_linear_least_squares_one():
    T, y = _noisy_fit()
    m = th.fit(T, y, order=2, t_ref_c=25.0)
    D = np.vander(T - 25.0, 3, increasing=True)
    for i in range(3):
        r = y[:, i] - D @ m.bias_coeffs[:, i]
        cov = np.linalg.inv(D.T @ D) * (r @ r) / (len(T) - 3)
        idx = 3 * np.arange(3) + i
        np.testing.assert_allclose(m.covariance[np.ix_(idx, idx)], cov, rtol=1e-6)
        np.testing.assert_allclose(m.std[idx], np.sqrt(np.diag(cov)), rtol=1e-6)
    assert m.covariance[0, 1] == 0.0                       # the axes are fitted independently
    truth = _truth(2, seed=8)
    assert (np.abs(m.params - truth.params) < 5 * m.std).all()


def test_thermal_model_saves_and_loads_both_layouts():
    import json
    T, y = _noisy_fit()
    m = th.fit(T, y, order=2, t_ref_c=25.0)
    d = json.loads(json.dumps(m.to_dict()))
    assert d["type"] == "ThermalModel" and d["bias_coeffs"] == m.bias_coeffs.tolist()
    back = th.ThermalModel.from_dict(d)
    np.testing.assert_array_equal(back.bias_coeffs, m.bias_coeffs)
    np.testing.assert_array_equal(back.std, m.std)
    assert back.residuals is None and np.isnan(back.rms) and np.isnan(back.rms_per_axis).all()
    assert (back.t_ref_c, back.temp_min_c, back.temp_max_c, back.n_temperatures) == \
        (m.t_ref_c, m.temp_min_c, m.temp_max_c, m.n_temperatures)
    # A dict saved before issue 20 had the coefficients only.
    old = {"bias_coeffs": m.bias_coeffs.tolist(), "t_ref_c": 25.0, "temp_min_c": 15.0, "temp_max_c": 55.0,
           "scale_coeffs": None}
    np.testing.assert_array_equal(th.ThermalModel.from_dict(old).bias(T), th.ThermalModel(m.bias_coeffs, 25.0, 15.0,
                                                                                          55.0).bias(T))


def test_old_spellings_warn_and_still_work():
    t = np.arange(10.0)
    x = np.arange(30.0).reshape(10, 3)
    with pytest.warns(DeprecationWarning, match=r"window_mean\(window=\) .* use window_mean\(span=\)"):
        np.testing.assert_array_equal(th.window_mean(t, x, window=(2.0, 4.0)), th.window_mean(t, x, span=(2.0, 4.0)))
    with pytest.warns(DeprecationWarning, match=r"residual_bias\(cal_window=\)"):
        r = th.residual_bias(t, x, cal_window=(0.0, 2.0), use_span=(8.0, 10.0))
    np.testing.assert_array_equal(r, th.residual_bias(t, x, (0.0, 2.0), (8.0, 10.0)))
    T = np.linspace(20.0, 40.0, 50)
    m = th.fit(T, np.zeros((50, 3)), order=1)
    with pytest.warns(DeprecationWarning, match=r"use fit\(temp_c, samples, order=1\)"):
        assert th.fit(T, np.zeros((50, 3)), 1).order == 1
    with pytest.warns(DeprecationWarning, match="min_step_c=5.0"):
        assert th.distinct_temperatures(T, 5.0) == th.distinct_temperatures(T, min_step_c=5.0)
    with pytest.warns(DeprecationWarning, match=r"use to_px4\(model, sensor='accel'\)"):
        assert th.to_px4(m, "accel") == th.to_px4(m, sensor="accel")
    with pytest.warns(DeprecationWarning, match="without sensor= .it meant sensor='gyro'"):
        assert th.to_px4(m) == th.to_px4(m, sensor="gyro")
    with pytest.warns(DeprecationWarning, match=r"from_px4\(params, 'gyro'\)"):
        th.from_px4(th.to_px4(m, sensor="gyro"), "gyro")


def test_session_has_a_short_repr():
    s = th.simulate_warmup(60.0, rng=np.random.default_rng(0))
    assert len(repr(s)) <= MAX_REPR and repr(s).startswith("ThermalSession(t=<array (3000,)>")
