"""mcsensors.barometer: the standard atmosphere, error sources, the measurement model and bias estimation."""

import numpy as np
import pytest

from mcsensors import barometer as baro


# ---- standard atmosphere ----------------------------------------------------------------------

@pytest.mark.parametrize(("h", "p"), [(0.0, 101325.0), (1000.0, 89874.6), (5000.0, 54019.9),
                                      (11000.0, 22632.1)])
def test_isa_table_values(h, p):
    # ICAO standard atmosphere (Doc 7488) values
    assert baro.pressure_from_altitude(h) == pytest.approx(p, rel=2e-5)
    assert baro.altitude_from_pressure(p) == pytest.approx(h, abs=0.5)


def test_altitude_and_pressure_are_inverse():
    rng = np.random.default_rng(0)
    h = rng.uniform(-400, 10000, 200)
    p0 = rng.uniform(95000, 105000, 200)
    t0 = rng.uniform(250, 310, 200)
    p = baro.pressure_from_altitude(h, p0=p0, temp0_k=t0)
    np.testing.assert_allclose(baro.altitude_from_pressure(p, p0=p0, temp0_k=t0), h, atol=1e-6)


def test_sensitivity_is_the_derivative():
    for p in (101325.0, 90000.0, 60000.0):
        eps = 0.5
        num = (baro.altitude_from_pressure(p + eps) - baro.altitude_from_pressure(p - eps)) / (2 * eps)
        assert baro.pressure_sensitivity(p) == pytest.approx(num, rel=1e-6)
    assert baro.pressure_sensitivity(101325.0) * 100 == pytest.approx(-8.32, abs=0.01)  # m per hPa


def test_reference_pressure_sets_the_zero():
    # with p0 = the take-off pressure the altitude is the height above take-off
    p_takeoff = 97800.0
    assert baro.altitude_from_pressure(p_takeoff, p0=p_takeoff) == 0.0
    assert baro.altitude_from_pressure(p_takeoff - 100, p0=p_takeoff) == pytest.approx(8.6, abs=0.1)


def test_density_and_temperature():
    assert baro.air_density(baro.P0, baro.T0) == pytest.approx(1.225, abs=1e-3)
    assert baro.isa_temperature(11000.0) == pytest.approx(216.65)


@pytest.mark.parametrize("bad", [0.0, -5.0, np.nan])
def test_bad_pressure_raises(bad):
    with pytest.raises(ValueError):
        baro.altitude_from_pressure([101325.0, bad])


def test_pressure_in_the_wrong_unit_is_caught():
    with pytest.raises(ValueError, match="hPa"):
        baro.altitude_from_pressure(1013.25)        # hPa passed as Pa: 'above the troposphere'
    with pytest.raises(ValueError, match="tropopause"):
        baro.pressure_from_altitude(12000.0)
    with pytest.raises(ValueError, match="kelvin"):
        baro.altitude_from_pressure(100000.0, temp0_k=15.0 - 300)


# ---- error sources ------------------------------------------------------------------------------

def test_weather_error_sign_and_size():
    # a falling pressure (approaching low) makes the barometer read higher
    assert baro.weather_height_error(-100.0) == pytest.approx(8.3, abs=0.1)
    assert baro.weather_height_error(100.0) < 0
    # at altitude the same change moves the height more (lower pressure, colder air, still more per Pa)
    assert baro.weather_height_error(-100.0, h=3000.0) > baro.weather_height_error(-100.0)
    np.testing.assert_allclose(baro.weather_height_error(np.array([0.0])), [0.0], atol=1e-9)


def test_temperature_error_is_zero_at_standard_and_proportional_to_height():
    assert baro.temperature_height_error(100.0, 15.0) == pytest.approx(0.0, abs=1e-9)
    e1 = baro.temperature_height_error(50.0, 35.0)
    e2 = baro.temperature_height_error(100.0, 35.0)
    assert e1 < 0 and e2 == pytest.approx(2 * e1, rel=1e-3)
    assert baro.temperature_height_error(100.0, -5.0) > 0


def test_temperature_error_against_the_hypsometric_equation():
    # true column at +20 K: integrate dp/dz = -p g / (R T(z)) and read it with ISA
    from scipy.integrate import solve_ivp

    dT = 20.0
    sol = solve_ivp(lambda z, p: -p * baro.G0 / (baro.R_AIR * (baro.T0 + dT - baro.LAPSE * z)),
                    [0, 200.0], [baro.P0], rtol=1e-12, atol=1e-9)
    h_isa = baro.altitude_from_pressure(sol.y[0, -1])
    assert h_isa - 200.0 == pytest.approx(baro.temperature_height_error(200.0, 15.0 + dT), abs=1e-6)
    # and the rule of thumb height * (T_ISA / T - 1) is close to it
    assert h_isa - 200.0 == pytest.approx(200.0 * (288.15 / 308.15 - 1), rel=0.01)


def test_wind_error():
    assert baro.wind_height_error(0.0, cp=-0.5) == 0.0
    assert baro.wind_height_error(10.0, cp=-0.5) == pytest.approx(2.55, abs=0.01)
    assert baro.wind_height_error(10.0, cp=0.5) < 0
    assert baro.wind_height_error(20.0, cp=-0.5) == pytest.approx(4 * baro.wind_height_error(10.0, cp=-0.5))


# ---- measurement model, offset and drift ----------------------------------------------------------

def test_measure_statistics():
    rng = np.random.default_rng(1)
    n, dt = 200_000, 0.02
    m = baro.measure(np.zeros(n), dt, noise_std=0.1, bias_density=0.0, bias0=2.0, rng=rng)
    assert m.d_baro.mean() == pytest.approx(2.0, abs=0.002)
    assert m.d_baro.std() == pytest.approx(0.1, rel=0.01)
    # random-walk bias grows like density * sqrt(t)
    ends = [baro.measure(np.zeros(500), dt, noise_std=0.0, bias_density=0.05, rng=rng).bias[-1]
            for _ in range(400)]
    assert np.std(ends) == pytest.approx(0.05 * np.sqrt(499 * dt), rel=0.15)


def test_measure_rejects_bad_input():
    with pytest.raises(ValueError, match="1-D"):
        baro.measure(np.zeros((3, 2)), 0.1, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="rng"):
        baro.measure(np.zeros(3), 0.1, rng=None)


@pytest.mark.parametrize("seed", range(4))
def test_fit_offset_drift_recovers_truth(seed):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 60, 300))
    h = 5 + 3 * np.sin(t / 7)
    b0, drift = rng.normal(0, 100), rng.normal(0, 0.05)
    d = h + b0 + drift * t + 0.3 * rng.standard_normal(300)
    fit = baro.fit_offset_drift(t, d, h)
    assert abs(fit.offset - b0) < 4 * fit.std[0]
    assert abs(fit.drift - drift) < 4 * fit.std[1]
    assert fit.rms == pytest.approx(0.3, rel=0.15)
    np.testing.assert_allclose(fit.bias(t) + fit.residuals + h, d)
    # the FitResult shape: params (offset, drift) with their 1σ and covariance, t_ref the time origin
    assert fit.names == ("offset", "drift") and fit.params.tolist() == [fit.offset, fit.drift]
    np.testing.assert_allclose(np.sqrt(np.diag(fit.covariance)), fit.std)
    assert fit.t_ref == t[0] and fit.converged and fit.passed


def test_offset_drift_repr_and_round_trip():
    import json

    t = np.linspace(0, 100, 201)
    fit = baro.fit_offset_drift(t, 2.0 + 0.01 * t + 50.0 + 0.1 * np.sin(t), np.full_like(t, 50.0), t_ref=50.0)
    assert len(repr(fit)) <= 300 and repr(fit).startswith("OffsetDrift(2 params, rms=")
    back = baro.OffsetDrift.from_dict(json.loads(json.dumps(fit.to_dict())))
    assert back.params.tolist() == fit.params.tolist() and back.t_ref == 50.0
    assert back.std.tolist() == fit.std.tolist() and back.to_dict()["rms"] is None
    np.testing.assert_array_equal(back.bias(t), fit.bias(t))
    assert fit.to_dict()["rms"] == fit.rms


def test_old_spellings_warn_and_say_what_t0_meant():
    t = np.linspace(0, 100, 201)
    d, h = 2.0 + 0.01 * t + 50.0, np.full_like(t, 50.0)
    with pytest.warns(DeprecationWarning, match=r"^mcsensors: fit_offset_drift\(t0=\) \(the time origin in s\)"
                                                r".*use fit_offset_drift\(t_ref=\)$"):
        old = baro.fit_offset_drift(t, d, h, t0=50.0)
    assert old.params.tolist() == baro.fit_offset_drift(t, d, h, t_ref=50.0).params.tolist()
    with pytest.warns(DeprecationWarning, match=r"OffsetDrift.t0 is deprecated.*OffsetDrift.t_ref"):
        assert old.t0 == 50.0
    with pytest.warns(DeprecationWarning, match=r"\(t0=\) \(the sea-level temperature in K\).*\(temp0_k=\)"):
        assert baro.pressure_from_altitude(1000.0, t0=300.0) == baro.pressure_from_altitude(1000.0, temp0_k=300.0)
    with pytest.raises(TypeError, match="both t0= .* and temp0_k="):
        baro.altitude_from_pressure(9e4, t0=300.0, temp0_k=300.0)
    new = dict(p0=1e5, temp0_k=280.0)
    for f, x in ((baro.pressure_from_altitude, 500.0), (baro.altitude_from_pressure, 9e4),
                 (baro.pressure_sensitivity, 9e4)):
        with pytest.warns(DeprecationWarning, match=rf"use {f.__name__}\((h|p), p0=100000.0, temp0_k=280.0\)$"):
            assert f(x, 1e5, 280.0) == f(x, **new)
    with pytest.warns(DeprecationWarning, match=r"isa_temperature\(h, temp0_k=280.0\)"):
        assert baro.isa_temperature(100.0, 280.0) == baro.isa_temperature(100.0, temp0_k=280.0)
    with pytest.warns(DeprecationWarning, match=r"weather_height_error\(delta_p, h=100.0, p0=100000.0\)"):
        assert baro.weather_height_error(-100.0, 100.0, 1e5) == baro.weather_height_error(-100.0, h=100.0, p0=1e5)
    with pytest.warns(DeprecationWarning, match="temperature_height_error"):
        old = baro.temperature_height_error(100.0, 35.0, t0=290.0)
    assert old == baro.temperature_height_error(100.0, 35.0, temp0_k=290.0)
    with pytest.warns(DeprecationWarning, match=r"use wind_height_error\(airspeed, cp, rho=1.0\)"):
        assert baro.wind_height_error(10.0, -0.3, 1.0) == baro.wind_height_error(10.0, -0.3, rho=1.0)


def test_g0_is_the_shared_constant():
    from mcsensors import constants

    assert baro.G0 == constants.G0 == 9.80665


def test_fit_offset_drift_skips_missing_reference_and_checks_input():
    t = np.arange(10.0)
    h = np.where(t < 5, np.nan, 3.0)
    fit = baro.fit_offset_drift(t, 10.0 + 0.5 * t, h)
    assert fit.drift == pytest.approx(0.5) and np.isnan(fit.residuals[:5]).all()
    with pytest.raises(ValueError, match="interpolate"):
        baro.fit_offset_drift(t, np.ones(10), np.ones(9))
    with pytest.raises(ValueError, match="at least 3"):
        baro.fit_offset_drift(t, np.ones(10), np.r_[np.ones(2), np.full(8, np.nan)])
    with pytest.raises(ValueError, match="strictly increasing"):
        baro.fit_offset_drift(t[::-1], np.ones(10), np.ones(10))


@pytest.mark.parametrize("seed", range(3))
def test_online_bias_tracks_a_random_walk(seed):
    rng = np.random.default_rng(seed)
    dt, n = 0.05, 6000
    t = np.arange(n) * dt
    pz = -(10 + 5 * np.sin(t / 20))
    m = baro.measure(pz, dt, noise_std=0.3, bias_density=0.05, bias0=rng.normal(0, 50), rng=rng)
    h_ref = -pz + 0.5 * rng.standard_normal(n)
    est = baro.estimate_bias(t, m.d_baro, h_ref, noise_std=0.3, bias_density=0.05, ref_std=0.5)
    err = est.bias[500:] - m.bias[500:]
    assert np.sqrt(np.mean(err ** 2)) < 0.25
    # the filter's own 1-sigma is honest to within a factor of two
    z = err / est.std[500:]
    assert 0.5 < z.std() < 2.0
    np.testing.assert_allclose(est.height, m.d_baro - est.bias)


def test_online_bias_is_causal_and_holds_without_reference():
    rng = np.random.default_rng(5)
    t = np.arange(400) * 0.1
    d = 7.0 + 0.1 * rng.standard_normal(400)
    h = np.zeros(400)
    h[200:] = np.nan
    est = baro.estimate_bias(t, d, h, noise_std=0.1, bias_density=0.01)
    d2 = d.copy()
    d2[300:] += 50.0                               # the future changes ...
    est2 = baro.estimate_bias(t, d2, h, noise_std=0.1, bias_density=0.01)
    np.testing.assert_array_equal(est.bias[:300], est2.bias[:300])   # ... the past does not
    assert (est.bias[200:] == est.bias[199]).all()                   # no reference: hold
    assert (np.diff(est.std[200:]) > 0).all()                        # ... and grow less sure


def test_online_bias_error_paths():
    t = np.arange(5.0)
    with pytest.raises(ValueError, match="positive"):
        baro.estimate_bias(t, np.ones(5), np.ones(5), noise_std=0.0, bias_density=0.1)
    with pytest.raises(ValueError, match="NaN"):
        baro.estimate_bias(t, np.r_[np.ones(4), np.nan], np.ones(5), noise_std=0.1, bias_density=0.1)
    with pytest.raises(ValueError, match="shape"):
        baro.estimate_bias(t, np.ones(5), np.ones(4), noise_std=0.1, bias_density=0.1)


# ---- the real data -----------------------------------------------------------------------------

def test_px4_flight_loader():
    from mcsensors import datasets

    f = datasets.load_px4_flight_lidarlite()
    assert f.range_limits == (pytest.approx(0.05), pytest.approx(25.0))
    assert f.params["SENS_EN_LL40LS"] == 2
    for t in (f.t_baro, f.t_range, f.t_gps, f.t_att):
        assert (np.diff(t) > 0).all() and 0 <= t[0] < 10 and 40 < t[-1] < 45
    # the logged ISA altitude is what the ISA formula gives for the logged pressure
    np.testing.assert_allclose(baro.altitude_from_pressure(f.baro_pressure), f.baro_alt, atol=0.1)
    assert 420 < f.gps_alt.min() < f.gps_alt.max() < 440
    assert np.abs(np.r_[f.theta, f.phi]).max() < np.deg2rad(35)
    assert f.range[f.t_range > f.t_landed + 0.5].max() < 0.5      # on the ground after landing


def test_static_loaders():
    from mcsensors import datasets

    b = datasets.load_ms5611_static()
    assert b.h.shape == b.temp_c.shape == b.t.shape and 20 < b.temp_c.mean() < 21
    assert 0.1 < b.h.std() < 0.2
    r = datasets.load_vl53l0x_static()
    assert 0.07 < r.d.mean() < 0.08 and r.d.std() < 0.003
    assert r.t[-1] == pytest.approx(3600, abs=1)
