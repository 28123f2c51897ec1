"""mcsensors.ultrasonic: time of flight, the height model, the beam-cone simulator and the filter."""

import numpy as np
import pytest

from mcsensors import ultrasonic as us


# ---- time of flight ---------------------------------------------------------------------------

def test_speed_of_sound_known_values():
    assert us.speed_of_sound(0.0) == pytest.approx(331.3)
    assert us.speed_of_sound(20.0) == pytest.approx(343.2, abs=0.05)
    # about 0.6 m/s per kelvin near room temperature
    assert us.speed_of_sound(21.0) - us.speed_of_sound(20.0) == pytest.approx(0.59, abs=0.02)


def test_distance_and_echo_time_are_inverse():
    rng = np.random.default_rng(0)
    d = rng.uniform(0.02, 6.0, 50)
    T = rng.uniform(-20, 45, 50)
    np.testing.assert_allclose(us.distance_from_echo(us.echo_time(d, T), T), d, rtol=1e-12)


def test_distance_from_echo_known_answer():
    assert us.distance_from_echo(0.01, speed=340.0) == pytest.approx(1.7)
    np.testing.assert_allclose(us.distance_from_echo([2e-3, 4e-3], temp_c=[0.0, 0.0]),
                               [0.3313, 0.6626])


@pytest.mark.parametrize("bad", [0.0, -1e-3, np.nan, np.inf])
def test_bad_echo_time_raises(bad):
    with pytest.raises(ValueError, match="echo_time"):
        us.distance_from_echo([1e-3, bad])


def test_bad_speed_and_temperature_raise():
    with pytest.raises(ValueError, match="speed"):
        us.distance_from_echo(1e-3, speed=0.0)
    with pytest.raises(ValueError, match="absolute zero"):
        us.speed_of_sound(-300.0)
    with pytest.raises(ValueError, match="lengths do not match"):
        us.distance_from_echo([1e-3, 2e-3, 3e-3], temp_c=[10.0, 20.0])


def test_temperature_error_sign_and_size():
    # sensor assumes 20 °C; colder air is slower, so the echo is late and the range too long
    assert us.temperature_error(2.0, temp_c=0.0) > 0
    assert us.temperature_error(2.0, temp_c=40.0) < 0
    assert us.temperature_error(2.0, temp_c=20.0) == 0.0
    # about 0.17 % per kelvin
    assert us.temperature_error(1.0, temp_c=10.0) == pytest.approx(0.0175, abs=0.0005)


# ---- height model -------------------------------------------------------------------------

def test_range_and_height_round_trip():
    rng = np.random.default_rng(1)
    h = rng.uniform(0.3, 8, 100)
    th, ph = rng.uniform(-0.5, 0.5, (2, 100))
    ok = us.tilt_angle(th, ph) <= us.MAX_TILT
    d = us.range_from_height(-h[ok], th[ok], ph[ok])
    np.testing.assert_allclose(us.height_from_range(d, th[ok], ph[ok]), h[ok], rtol=1e-12)
    assert (d >= h[ok]).all()


def test_tilt_angle_is_the_angle_of_body_z_from_vertical():
    from mcsensors.rotation import euler_to_matrix

    rng = np.random.default_rng(2)
    for _ in range(10):
        th, ph = rng.uniform(-0.7, 0.7, 2)
        z_body_in_earth = euler_to_matrix(rng.uniform(-3, 3), th, ph) @ [0, 0, 1]
        assert us.tilt_angle(th, ph) == pytest.approx(np.arccos(z_body_in_earth[2]))


def test_tilt_limit_raises_with_the_angle():
    with pytest.raises(ValueError, match=r"45°.*50\.0°"):
        us.height_from_range([1.0, 1.0], [0.0, np.deg2rad(50)], 0.0)
    assert us.height_from_range(1.0, np.deg2rad(50), 0.0, max_tilt=np.deg2rad(60)) > 0
    with pytest.raises(ValueError, match="max_tilt"):
        us.height_from_range(1.0, 0.0, 0.0, max_tilt=2.0)


def test_height_model_error_paths():
    with pytest.raises(ValueError, match="negative"):
        us.height_from_range(-1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="lengths do not match"):
        us.height_from_range([1.0, 2.0, 3.0], [0.0, 0.1], 0.0)
    with pytest.raises(ValueError, match="p_z must be ≤ 0"):
        us.range_from_height(2.0, 0.0, 0.0)
    assert np.isnan(us.height_from_range([np.nan], [0.1], [0.0])).all()


def test_tilt_error_matches_the_model():
    assert us.tilt_error(3.0, 0.0, 0.0) == 0.0
    th, ph = 0.2, -0.15
    assert us.tilt_error(3.0, th, ph) == pytest.approx(us.range_from_height(-3.0, th, ph) - 3.0)


# ---- simulator ------------------------------------------------------------------------------

def test_narrow_beam_reproduces_the_lecture_model():
    t = np.arange(200) * 0.05
    rng = np.random.default_rng(3)
    h = rng.uniform(0.5, 3, 200)
    th, ph = rng.uniform(-0.3, 0.3, (2, 200))
    log = us.simulate_sonar(t, h, th, ph, surface="grass", beam_half_angle=0.0, noise_std=0.0,
                            max_range=8.0, rng=rng)
    ok = log.status == us.VALID
    assert ok.mean() > 0.9
    np.testing.assert_allclose(log.d[ok], us.range_from_height(-h[ok], th[ok], ph[ok]), rtol=1e-12)


def test_wide_cone_reads_the_perpendicular_height_until_the_cone_edge():
    t = np.arange(3) * 0.1
    beta = np.deg2rad(15)
    log = us.simulate_sonar(t, 2.0, 0.0, np.deg2rad([5.0, 14.0, 20.0]), beam_half_angle=beta,
                            surface="grass", noise_std=0.0, rng=np.random.default_rng(0))
    np.testing.assert_allclose(log.d[:2], 2.0)
    assert log.d[2] == pytest.approx(2.0 / np.cos(np.deg2rad(5.0)))


def test_echo_losses_soft_surfaces_and_range_limits():
    t = np.arange(4) * 0.1
    kw = dict(noise_std=0.0, rng=np.random.default_rng(0), max_range=5.0, min_range=0.2)
    # foam swallows the echo at 2 m that concrete returns
    assert us.simulate_sonar(t[:1], 2.0, 0.0, 0.0, surface="foam", **kw).status[0] == us.NO_ECHO
    assert us.simulate_sonar(t[:1], 2.0, 0.0, 0.0, surface="concrete", **kw).status[0] == us.VALID
    # steep tilt on a smooth floor: mirrored away
    assert us.simulate_sonar(t[:1], 1.0, 0.0, np.deg2rad(40), **kw).status[0] == us.NO_ECHO
    # out of range and too close
    log = us.simulate_sonar(t[:2], np.array([7.0, 0.1]), 0.0, 0.0, **kw)
    assert log.status.tolist() == [us.NO_ECHO, us.TOO_CLOSE]
    assert log.d.tolist() == [5.0, 0.2]
    log = us.simulate_sonar(t[:1], 7.0, 0.0, 0.0, no_echo_value=0.0, **kw)
    assert log.d[0] == 0.0


def test_spikes_and_temperature_in_the_simulator():
    t = np.arange(5000) * 0.02
    log = us.simulate_sonar(t, 1.5, 0.0, 0.0, spike_prob=0.05, noise_std=0.0, rng=np.random.default_rng(4))
    assert 0.04 < np.mean(log.status == us.SPIKE) < 0.06
    warm = us.simulate_sonar(t[:1], 2.0, 0.0, 0.0, temp_c=40.0, assumed_temp_c=20.0, noise_std=0.0,
                             rng=np.random.default_rng(0))
    assert warm.d[0] - 2.0 == pytest.approx(us.temperature_error(2.0, 40.0, assumed_temp_c=20.0))


def test_simulator_is_reproducible_and_checks_inputs():
    t = np.arange(50) * 0.1
    a = us.simulate_sonar(t, 1.0, 0.1, 0.0, spike_prob=0.1, rng=np.random.default_rng(9))
    b = us.simulate_sonar(t, 1.0, 0.1, 0.0, spike_prob=0.1, rng=np.random.default_rng(9))
    np.testing.assert_array_equal(a.d, b.d)
    with pytest.raises(ValueError, match="rng"):
        us.simulate_sonar(t, 1.0, 0.0, 0.0, rng=0)
    with pytest.raises(ValueError, match="one value per time stamp"):
        us.simulate_sonar(t, np.ones(3), 0.0, 0.0, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="unknown surface"):
        us.simulate_sonar(t, 1.0, 0.0, 0.0, surface="jelly", rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="height must be positive"):
        us.simulate_sonar(t, -1.0, 0.0, 0.0, rng=np.random.default_rng(0))


# ---- filter and height recovery ---------------------------------------------------------------

def test_valid_readings_rejects_limits_tilt_and_spikes():
    d = np.array([1.0, 1.01, 5.0, 1.02, 0.2, 3.1, 1.03, 1.02, np.nan])
    ok = us.valid_readings(d, min_range=0.2, max_range=5.0, max_jump=0.3)
    assert ok.tolist() == [True, True, False, True, False, False, True, True, False]
    th = np.where(np.arange(9) == 1, np.deg2rad(50), 0.0)
    ok = us.valid_readings(d, min_range=0.2, max_range=5.0, theta=th, phi=np.zeros(9))
    assert not ok[1] and ok[0]


def test_valid_readings_error_paths():
    with pytest.raises(ValueError, match="empty"):
        us.valid_readings([], min_range=0.2, max_range=5.0)
    with pytest.raises(ValueError, match="both theta and phi"):
        us.valid_readings([1.0], min_range=0.2, max_range=5.0, theta=[0.0])
    with pytest.raises(ValueError, match="one value per reading"):
        us.valid_readings([1.0, 2.0], min_range=0.2, max_range=5.0, theta=[0.0] * 3, phi=[0.0] * 3)
    with pytest.raises(ValueError, match="odd"):
        us.valid_readings([1.0, 2.0], min_range=0.2, max_range=5.0, max_jump=0.1, window_samples=4)


def test_old_spellings_warn_and_give_the_same_answers():
    d = np.array([1.0, 1.01, 5.0, 1.02, 0.2, 3.1, 1.03, 1.02])
    kw = dict(min_range=0.2, max_range=5.0, max_jump=0.3)
    with pytest.warns(DeprecationWarning, match=r"^mcsensors: valid_readings\(window=\).*valid_readings\(window_samples=\)"):
        old = us.valid_readings(d, window=5, **kw)
    np.testing.assert_array_equal(old, us.valid_readings(d, window_samples=5, **kw))
    t = np.arange(8) * 0.1
    with pytest.warns(DeprecationWarning, match="recover_height"):
        old = us.recover_height(t, d, 0.0, 0.0, window=5, **kw)
    np.testing.assert_array_equal(old.height, us.recover_height(t, d, 0.0, 0.0, window_samples=5, **kw).height)
    with pytest.warns(DeprecationWarning, match=r"use temperature_error\(distance, temp_c, assumed_temp_c=18.0\)"):
        old = us.temperature_error(2.0, 31.0, 18.0)
    assert old == us.temperature_error(2.0, 31.0, assumed_temp_c=18.0)


@pytest.mark.parametrize("seed", range(4))
def test_recover_height_from_a_gappy_tilted_flight(seed):
    rng = np.random.default_rng(seed)
    tr = us.simulate_trajectory(30.0, 20.0, max_tilt_deg=30.0, rng=rng)
    log = us.simulate_sonar(tr.t, tr.height, tr.theta, tr.phi, beam_half_angle=0.0, surface="grass",
                            noise_std=0.01, spike_prob=0.05, max_range=6.0, rng=rng)
    assert (log.status != us.VALID).mean() > 0.03
    est = us.recover_height(tr.t, log.d, tr.theta, tr.phi, min_range=0.2, max_range=6.0)
    rms = lambda x: np.sqrt(np.mean((x - tr.height) ** 2))  # noqa: E731
    assert rms(est.height) < 0.05
    assert rms(log.d * np.cos(tr.theta) * np.cos(tr.phi)) > 0.2      # no filter: spikes dominate
    assert est.valid[log.status == us.VALID].mean() > 0.9
    assert not est.valid[(log.status == us.NO_ECHO) | (log.status == us.TOO_CLOSE)].any()


def test_lone_stray_echo_inside_a_dropout_is_rejected():
    d = np.array([1.0, 1.0, 1.0, 5.0, 5.0, 5.0, 2.7, 5.0, 5.0, 5.0, 1.1, 1.1, 1.1])
    ok = us.valid_readings(d, min_range=0.2, max_range=5.0, max_jump=0.3)
    assert not ok[6] and ok[:3].all() and ok[-3:].all()


def test_several_stray_echoes_inside_a_long_dropout_are_rejected():
    d = np.r_[np.full(5, 1.5), [6.0, 4.4, 6.0, 4.5, 6.0, 6.0, 4.3, 6.0, 6.0, 6.0], np.full(5, 1.6)]
    ok = us.valid_readings(d, min_range=0.2, max_range=6.0, max_jump=0.3)
    assert not ok[5:15].any() and ok[:5].all() and ok[15:].all()
    with pytest.raises(ValueError, match="fraction"):
        us.valid_readings(d, min_range=0.2, max_range=6.0, max_jump=0.3, min_support=3)


def test_simulated_trajectory_respects_its_bounds():
    tr = us.simulate_trajectory(20.0, 10.0, height=(1.0, 3.0), max_tilt_deg=20.0, rng=np.random.default_rng(0))
    assert tr.t.shape == tr.height.shape == tr.theta.shape == tr.phi.shape == (200,)
    assert 1.0 <= tr.height.min() and tr.height.max() <= 3.0
    assert np.abs(np.r_[tr.theta, tr.phi]).max() <= np.deg2rad(20.0) + 1e-12
    with pytest.raises(ValueError, match="rng"):
        us.simulate_trajectory(rng=1)


def test_recover_height_error_paths():
    t = np.arange(4) * 0.1
    with pytest.raises(ValueError, match="same length"):
        us.recover_height(t, np.ones(3), 0.0, 0.0, min_range=0.2, max_range=5.0)
    with pytest.raises(ValueError, match="no valid reading"):
        us.recover_height(t, np.full(4, 5.0), 0.0, 0.0, min_range=0.2, max_range=5.0)
    with pytest.raises(ValueError, match="increase"):
        us.recover_height(t[::-1], np.ones(4), 0.0, 0.0, min_range=0.2, max_range=5.0)


# ---- bench calibration (real HC-SR04) ---------------------------------------------------------

def test_temperature_of_speed_inverts_speed_of_sound():
    for t in (-20.0, 0.0, 14.5, 35.0):
        assert us.temperature_of_speed(us.speed_of_sound(t)) == pytest.approx(t)
    with pytest.raises(ValueError, match="positive"):
        us.temperature_of_speed(0.0)


def test_fit_range_recovers_a_line_through_outliers():
    rng = np.random.default_rng(4)
    truth = np.sort(rng.uniform(0.02, 4.0, 60))
    reading = 1.012 * truth + 0.015 + 0.003 * rng.standard_normal(60)
    bad = rng.choice(np.flatnonzero(truth > 0.5), 8, replace=False)
    reading[bad] -= rng.uniform(0.05, 0.3, 8)                      # off-axis echoes read short
    cal = us.fit_range(reading, truth)
    assert cal.scale == pytest.approx(1.012, abs=0.003) and cal.offset == pytest.approx(0.015, abs=0.003)
    assert set(np.flatnonzero(cal.outliers)) == set(bad)
    ols = us.fit_range(reading, truth, loss="linear")
    assert abs(ols.scale - 1.012) > 3 * abs(cal.scale - 1.012)      # least squares is pulled down
    np.testing.assert_allclose(cal.correct(1.012 * truth + 0.015), truth, atol=0.005)
    np.testing.assert_allclose(cal.correct(cal.scale * truth + cal.offset), truth)
    assert not cal.used[truth < 0.05].any()
    # the FitResult shape: params (scale, offset), their 1σ, a converged robust start
    assert cal.names == ("scale", "offset") and cal.params.tolist() == [cal.scale, cal.offset]
    assert cal.converged and cal.passed and cal.message == "" and cal.iterations > 0
    assert np.all(np.abs(cal.params - [1.012, 0.015]) < 4 * cal.std) and cal.covariance.shape == (2, 2)
    assert cal.rms == pytest.approx(np.sqrt(np.mean(cal.residuals ** 2)))
    assert ols.converged and ols.iterations == 0


def test_range_calibration_saves_repr_and_round_trips():
    import json

    truth = np.linspace(0.1, 3.0, 12)
    cal = us.fit_range(1.01 * truth + 0.02 + 1e-3 * np.sin(7 * truth), truth)
    assert len(repr(cal)) <= 300 and repr(cal).startswith("RangeCalibration(2 params, rms=")
    d = json.loads(json.dumps(cal.to_dict()))
    back = us.RangeCalibration.from_dict(d)
    assert back.params.tolist() == cal.params.tolist() and back.threshold == cal.threshold
    assert np.isnan(back.sigma) and back.std.tolist() == cal.std.tolist()
    np.testing.assert_array_equal(back.correct([0.5, 1.5]), cal.correct([0.5, 1.5]))


def test_hcsr04_bench_calibration():
    from mcsensors import datasets

    b = datasets.load_hcsr04_bench()
    cal = us.fit_range(b.reading, b.truth)
    # the off-axis rows near 0.7–1.5 m are the outliers, and nothing else
    np.testing.assert_allclose(b.truth[cal.outliers], [0.762, 0.9144, 1.2192, 1.524], atol=1e-4)
    assert cal.scale == pytest.approx(1.0, abs=0.01) and abs(cal.offset) < 0.02
    assert np.abs(cal.residuals[cal.inliers]).max() < 0.035
    assert us.blind_zone(b.reading, b.truth) == pytest.approx((0.0508, 0.0576))
    assert us.temperature_of_speed(b.assumed_speed) == pytest.approx(22.8, abs=0.1)
    # repeatability (separate set-ups) is worse than the drift of the means over 5 minutes
    means = [v.mean() for v in b.drift.values()]
    assert np.std(b.repeatability, ddof=1) > np.ptp(means) > 0


def test_range_fit_error_paths():
    with pytest.raises(ValueError, match="same length"):
        us.fit_range([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="at least three"):
        us.fit_range([0.01, 0.02, 1.0], [0.01, 0.02, 1.0])
    with pytest.raises(ValueError, match="not observable"):
        us.fit_range([1.0, 1.01, 0.99], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="unknown loss"):
        us.fit_range([1, 2, 3], [1, 2, 3], loss="l7")
    with pytest.raises(ValueError, match="NaN"):
        us.fit_range([1, np.nan, 3], [1, 2, 3])
    with pytest.raises(ValueError, match="negative"):
        us.fit_range([1, 2, 3], [-1, 2, 3])
    assert us.blind_zone([1.0, 2.0], [1.0, 2.0]) == (0.0, 0.0)
