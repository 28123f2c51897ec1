"""mcsensors.noise: white noise, random walk, Allan deviation and its reading."""

import numpy as np
import pytest

from mcsensors import noise


def test_white_noise_density():
    w = noise.white_noise(200_000, 0.02, 0.005, rng=np.random.default_rng(0))
    np.testing.assert_allclose(w.std(axis=0), 0.02 / np.sqrt(0.005), rtol=0.01)


def test_random_walk_variance_grows_linearly():
    rng = np.random.default_rng(1)
    walks = np.stack([noise.random_walk(1001, 0.1, 0.01, rng=rng, axes=1)[:, 0] for _ in range(2000)])
    # Var(b(t)) = K² t: at t = 10 s, K = 0.1 -> 0.1
    assert walks[:, -1].var() == pytest.approx(0.1 ** 2 * 10.0, rel=0.1)


@pytest.mark.parametrize("seed", [2, 3])
def test_identify_recovers_simulated_parameters(seed):
    rng = np.random.default_rng(seed)
    dt, n = 0.01, 400_000
    N, K = 0.003, 0.0004
    x = (noise.white_noise(n, N, dt, rng=rng, axes=1) + noise.random_walk(n, K, dt, rng=rng, axes=1))[:, 0]
    ad = noise.allan_deviation(x, dt)
    fit = noise.identify_noise(ad.taus, ad.adev)
    assert fit.white == pytest.approx(N, rel=0.1)
    assert fit.random_walk == pytest.approx(K, rel=0.3)  # the long-τ end has few clusters
    assert (ad.lower <= ad.adev).all() and (ad.adev <= ad.upper).all()


def test_allan_slope_of_white_noise_is_minus_half():
    x = noise.white_noise(100_000, 1.0, 1.0, rng=np.random.default_rng(4), axes=1)[:, 0]
    ad = noise.allan_deviation(x, 1.0)
    slope = np.polyfit(np.log(ad.taus[:20]), np.log(ad.adev[:20]), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.05)


def test_allan_multi_axis_and_requested_taus():
    x = noise.white_noise(10_000, 1.0, 1.0, rng=np.random.default_rng(5))
    ad = noise.allan_deviation(x, 1.0, taus=[1, 10, 100])
    assert ad.adev.shape == (3, 3)
    np.testing.assert_allclose(ad.taus, [1, 10, 100])


@pytest.mark.parametrize(("x", "dt", "match"), [
    (np.zeros((5,)), 1.0, "at least 10"),
    (np.r_[np.zeros(20), np.nan], 1.0, "NaN"),
    (np.zeros(20), 0.0, "positive"),
    (np.zeros((20, 2, 2)), 1.0, "shape"),
])
def test_allan_bad_input(x, dt, match):
    with pytest.raises(ValueError, match=match):
        noise.allan_deviation(x, dt)


def test_generators_are_required():
    with pytest.raises(ValueError, match="Generator"):
        noise.white_noise(10, 1.0, 1.0, rng=None)


# ---- bias instability, Gauss–Markov, the three-term simulation ---------------------------

def test_flicker_noise_has_the_ieee_floor():
    B = 2e-3
    x = noise.flicker_noise(2 ** 19, B, 0.01, rng=np.random.default_rng(20), axes=2)
    ad = noise.allan_deviation(x, 0.01, taus=[0.1, 1.0, 10.0])
    np.testing.assert_allclose(ad.adev / B, np.sqrt(2 * np.log(2) / np.pi), rtol=0.06)


def test_gauss_markov_std_and_correlation():
    x = noise.gauss_markov(400_000, 0.3, 0.5, 0.01, rng=np.random.default_rng(21), axes=1)[:, 0]
    assert x.std() == pytest.approx(0.3, rel=0.03)
    lag = 50  # one correlation time
    r = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert r == pytest.approx(np.exp(-1.0), abs=0.03)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_identify_recovers_all_three_terms_within_ten_percent(seed):
    # Each term dominates a decade or more of tau in 10⁶ samples (1e4 s at 100 Hz).
    N, B, K, dt = 3e-4, 4.5e-4, 3e-4, 0.01
    x = noise.simulate(1_000_000, dt, white=N, bias_instability=B, random_walk=K,
                       rng=np.random.default_rng(300 + seed), axes=2)
    ad = noise.allan_deviation(x, dt)
    for axis in range(2):
        fit = ad.identify(axis)
        assert fit.white == pytest.approx(N, rel=0.1)
        assert fit.bias_instability == pytest.approx(B, rel=0.1)
        assert fit.random_walk == pytest.approx(K, rel=0.1)


def test_slope_reading_on_the_ideal_curve():
    t = np.logspace(-2, 7, 100)
    N, B, K = 1e-3, 1e-4, 1e-6
    curve = noise.NoiseFit(N, B, K).model(t)
    s = noise.identify_noise(t, curve, method="slopes")
    assert s.white == pytest.approx(N, rel=0.02)
    assert s.random_walk == pytest.approx(K, rel=0.1)
    # The minimum of the sum lies above the floor: reading B from it overestimates (IEEE 952's caveat).
    assert B < s.bias_instability < 1.6 * B
    f = noise.identify_noise(t, curve)
    assert f.bias_instability == pytest.approx(B, rel=1e-6)
    assert s.tau_floor == pytest.approx(t[np.argmin(curve)])


def test_slope_reading_reports_unseen_terms_as_nan():
    t = np.logspace(-2, 2, 40)
    s = noise.identify_noise(t, 0.01 / np.sqrt(t), method="slopes")
    assert s.white == pytest.approx(0.01) and np.isnan(s.random_walk) and np.isnan(s.bias_instability)


# ---- confidence bounds ------------------------------------------------------------------

def test_confidence_band_covers_the_truth_about_68_percent_of_the_time():
    rng = np.random.default_rng(22)
    taus = [0.01, 0.1, 1.0]
    hits = []
    for _ in range(300):
        x = noise.white_noise(2000, 0.01, 0.01, rng=rng, axes=1)[:, 0]
        ad = noise.allan_deviation(x, 0.01, taus=taus, noise_type="white")
        truth = 0.01 / np.sqrt(ad.taus)
        hits.append((ad.lower <= truth) & (truth <= ad.upper))
    coverage = np.mean(hits, axis=0)
    assert ((coverage > 0.6) & (coverage < 0.76)).all(), coverage


def test_noise_types_and_edf():
    x = noise.simulate(200_000, 0.01, white=1e-3, random_walk=1e-3, rng=np.random.default_rng(23), axes=1)[:, 0]
    ad = noise.allan_deviation(x, 0.01)
    assert ad.noise_type[0] == "white" and ad.noise_type[-1] == "random_walk"
    assert (np.diff(ad.edf[ad.noise_type == "white"]) < 0).all()      # fewer clusters, fewer dof
    wide = noise.allan_deviation(x, 0.01, confidence=0.95)
    assert (wide.upper >= ad.upper).all() and (wide.lower <= ad.lower).all()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"confidence": 1.5}, "confidence"),
    ({"noise_type": "pink"}, "noise_type"),
    ({"taus": [1e6]}, "no requested tau"),
])
def test_allan_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        noise.allan_deviation(np.zeros(100), 1.0, **kwargs)


@pytest.mark.parametrize(("taus", "adev", "kw", "match"), [
    ([1.0, 2.0], [1.0, 1.0], {}, "at least 3"),
    ([1.0, 2.0, 3.0], [1.0, 0.0, 1.0], {}, "positive"),
    ([1.0, 2.0, 3.0], [1.0, 1.0, 1.0], {"method": "eyeball"}, "unknown method"),
    ([1.0, 2.0, 3.0], [1.0, 1.0, 1.0], {"edf": [1.0, 2.0]}, "edf"),
    ([[1.0, 2.0, 3.0]], [[1.0, 1.0, 1.0]], {}, "1-D"),
])
def test_identify_bad_input(taus, adev, kw, match):
    with pytest.raises(ValueError, match=match):
        noise.identify_noise(taus, adev, **kw)


def test_identify_on_multi_axis_needs_an_axis():
    ad = noise.allan_deviation(noise.white_noise(1000, 1.0, 1.0, rng=np.random.default_rng(24)), 1.0)
    with pytest.raises(ValueError, match="axis"):
        ad.identify()
    assert ad.identify(1).white == pytest.approx(1.0, rel=0.1)


# ---- one shape for every result (issue 20) ------------------------------------------------

def test_results_have_a_short_repr_and_noise_fit_is_a_fit_result():
    from mcsensors.results import MAX_REPR
    x = noise.simulate(100_000, 0.01, white=1e-3, random_walk=1e-4, rng=np.random.default_rng(30), axes=3)
    ad = noise.allan_deviation(x, 0.01)
    assert len(repr(ad)) <= MAX_REPR and repr(ad).startswith("AllanDeviation(taus=<array")
    fit = ad.identify(0)
    assert fit.names == ("white", "bias_instability", "random_walk")
    np.testing.assert_array_equal(fit.params, [fit.white, fit.bias_instability, fit.random_walk])
    assert np.isnan(fit.std).all() and fit.converged
    assert fit.residuals.shape == ad.taus.shape and 0 < fit.rms < 0.2          # relative errors of the curve
    assert len(repr(fit)) <= MAX_REPR and "white=" in repr(fit)


def test_noise_fit_saves_and_loads():
    import json
    t = np.logspace(-2, 3, 50)
    fit = noise.identify_noise(t, np.sqrt(0.01 ** 2 / t + 0.001 ** 2 * t / 3))
    back = noise.NoiseFit.from_dict(json.loads(json.dumps(fit.to_dict())))
    assert (back.white, back.bias_instability, back.random_walk) == (fit.white, fit.bias_instability, fit.random_walk)
    assert back.method == "fit" and back.tau_floor == fit.tau_floor
    np.testing.assert_array_equal(back.model(t), fit.model(t))


def test_old_positional_taus_warn():
    x = noise.white_noise(10_000, 1.0, 1.0, rng=np.random.default_rng(5), axes=1)[:, 0]
    with pytest.warns(DeprecationWarning, match=r"use allan_deviation\(x, dt, taus=\[1, 10\]\)"):
        old = noise.allan_deviation(x, 1.0, [1, 10])
    np.testing.assert_array_equal(old.adev, noise.allan_deviation(x, 1.0, taus=[1, 10]).adev)


def test_sample_interval_message():
    with pytest.raises(ValueError, match="the sample interval dt must be a positive number, got -1.0"):
        noise.white_noise(10, 1.0, -1.0, rng=np.random.default_rng(0))
