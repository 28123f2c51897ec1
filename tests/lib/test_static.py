"""mcsensors.static: sliding variance and static-interval detection."""

import numpy as np
import pytest

from mcsensors import accelerometer, datasets, static

FS = 100.0
G_XSENS = 9.81744        # imu_tk's Xsens demo gravity, the default of static_intervals before issue 20
TRUTH = np.array([1.03, 0.97, 1.01, 0.15, -0.25, 0.1])  # s_x s_y s_z b'_x b'_y b'_z


def _slerp(a, b, n):
    """``n`` readings turning from ``a`` to ``b`` at a constant rate (same norm)."""
    ua, ub = a / np.linalg.norm(a), b / np.linalg.norm(b)
    om = np.arccos(np.clip(ua @ ub, -1, 1))
    f = (np.arange(1, n + 1) / (n + 1))[:, None]
    if om < 1e-9:
        return np.repeat(a[None], n, axis=0)
    u = (np.sin((1 - f) * om) * ua + np.sin(f * om) * ub) / np.sin(om)
    return u * np.linalg.norm(a)


def make_series(rng, n_poses=15, t_init=20.0, noise=0.02, burst_every=4):
    """A still start, then poses joined by rotations; every ``burst_every``-th gap is a tap.

    Returns t, raw readings and the true still segments [start, stop) in samples
    (the first one is the initial still period).
    """
    g = accelerometer.G
    T, K, b = np.eye(3), np.diag(TRUTH[:3]), TRUTH[3:]
    u = accelerometer.random_directions(n_poses, rng=rng)
    u[0] = [0, 0, -1]                                        # starts level
    raw_of = lambda a: a @ np.linalg.inv(T @ K).T - b        # noqa: E731
    pieces, segments, n = [], [], 0
    prev = None
    for j in range(n_poses):
        a = raw_of(g * u[j])
        if prev is not None:
            if j % burst_every == 0:                         # a tap: noise burst, same pose
                a = prev
                m = int(rng.integers(30, 60))
                gap = prev + rng.normal(0, 0.8, (m, 3))
            else:                                            # a rotation to a new pose, 90-180 deg/s
                ua, ub = u[j - 1], u[j]
                angle = np.degrees(np.arccos(np.clip(ua @ ub, -1, 1)))
                m = max(int(angle / rng.uniform(90, 180) * FS), 10)
                gap = _slerp(prev, a, m)
            pieces.append(gap)
            n += m
        L = int(t_init * FS) if j == 0 else int(rng.integers(300, 700))
        pieces.append(np.repeat(a[None], L, axis=0))
        segments.append((n, n + L))
        n += L
        prev = a
    # a last rotation so that the final pose ends in motion
    tail = _slerp(prev, raw_of(g * np.array([1.0, 0, 0])), 100)
    pieces.append(tail)
    x = np.concatenate(pieces)
    x = x + noise * rng.standard_normal(x.shape)
    t = 12.5 + np.arange(len(x)) / FS
    return t, x, np.array(segments)


@pytest.fixture(scope="module")
def series():
    return make_series(np.random.default_rng(7))


@pytest.fixture(scope="module")
def xsens():
    return datasets.load_imu_tk_xsens()


# --- sliding_variance_norm -------------------------------------------------------

def _naive(x, w, ddof=1):
    h = w // 2
    out = np.full(len(x), np.nan)
    for i in range(h, len(x) - h):
        out[i] = np.linalg.norm(np.var(x[i - h:i + h + 1], axis=0, ddof=ddof))
    return out


@pytest.mark.parametrize("offset", [0.0, 32768.0])
@pytest.mark.parametrize("w", [3, 7, 21])
def test_sliding_variance_equals_naive_reference(offset, w):
    rng = np.random.default_rng(3)
    x = offset + rng.normal(0, 2.0, (60, 3)).cumsum(axis=0)
    got = static.sliding_variance_norm(x, window_samples=w)
    want = _naive(x, w)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_allclose(got[~np.isnan(got)], want[~np.isnan(want)], rtol=1e-9)
    assert np.isnan(got[: w // 2]).all() and np.isnan(got[len(x) - w // 2:]).all()


def test_sliding_variance_ddof0_and_whole_record_window():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(9, 3))
    got = static.sliding_variance_norm(x, window_samples=9, ddof=0)
    assert np.isnan(got[[0, 1, 2, 3, 5, 6, 7, 8]]).all()
    assert got[4] == pytest.approx(np.linalg.norm(np.var(x, axis=0)))


@pytest.mark.parametrize("window, match", [(4, "odd"), (1, "odd"), (2.0, "integer"),
                                           (99, "longer than the record")])
def test_sliding_variance_bad_window(window, match):
    with pytest.raises(ValueError, match=match):
        static.sliding_variance_norm(np.zeros((20, 3)), window_samples=window)


def test_sliding_variance_bad_samples():
    with pytest.raises(ValueError, match="shape"):
        static.sliding_variance_norm(np.zeros((3, 20)), window_samples=3)
    x = np.zeros((20, 3))
    x[5, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        static.sliding_variance_norm(x, window_samples=3)


# --- static_intervals on synthetic data with known segments ------------------------

def test_finds_exactly_the_still_segments(series):
    t, x, segments = series
    found = static.static_intervals(t, x, t_init=20.0, g=accelerometer.G)
    h = found.window_samples // 2
    assert found.window_samples == 101
    assert len(found) == len(segments)
    # every sample of an interval is the centre of a quiet window: [start + h, stop - h)
    expected = segments + [h, -h]
    np.testing.assert_allclose(found.bounds, expected, atol=5)
    cal = found.calibration
    assert (np.abs(cal.params - TRUTH) < 5 * cal.std).all(), (cal.params - TRUTH, cal.std)
    assert found.costs[found.k] == min(c for c in found.costs.values() if c is not None)


def test_initial_count_is_imu_tks_nearest_sample_inclusive():
    t = np.arange(100) * 0.1
    assert static.initial_count(t, 0.26) == 4          # nearest is t = 0.3: samples 0 … 3
    assert static.initial_count(t, 0.24) == 3          # nearest is t = 0.2
    assert static.initial_count(t, 0.3) == 4
    assert static.initial_count(t, 50.0) == 100         # beyond the end: everything


def test_result_fields(series):
    t, x, segments = series
    found = static.static_intervals(t, x, t_init=20.0, g=accelerometer.G)
    assert found.bounds.dtype.kind == "i" and found.bounds.shape == (len(segments), 2)
    assert found.threshold == pytest.approx(found.k * found.base_threshold)
    # ζ_init: norm of the per-axis variances over the initial 20 s (up to the sample nearest t0 + 20 s)
    init = slice(0, static.initial_count(t, 20.0))
    assert found.base_threshold == pytest.approx(np.linalg.norm(np.var(x[init], axis=0, ddof=1)))
    means = np.array([x[s:e].mean(axis=0) for s, e in found.bounds])
    np.testing.assert_allclose(found.means, means)
    feats = found.samples(x)
    assert feats.shape == (len(segments) * 100, 3)
    np.testing.assert_array_equal(feats[:100], x[found.bounds[0, 0]:found.bounds[0, 0] + 100])
    cal = found.calibration
    assert len(cal.residuals) == len(feats)
    assert found.costs[found.k] == pytest.approx(cal.cost_after / len(cal.residuals))
    np.testing.assert_allclose(np.linalg.norm(cal.apply(found.means), axis=1), accelerometer.G, atol=0.01)
    assert set(found.costs) == set(range(2, 11)) == set(found.counts)
    assert found.variance_norm.shape == (len(x),)


def test_variance_is_computed_once(series, monkeypatch):
    t, x, _ = series
    calls = []
    real = static.sliding_variance_norm

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(static, "sliding_variance_norm", counting)
    static.static_intervals(t, x, t_init=20.0, g=accelerometer.G)
    assert len(calls) == 1


def test_too_strict_k_is_rejected_with_none(series):
    t, x, segments = series
    # k = 0.3: the threshold is below the noise of a still window, hardly anything is static
    found = static.static_intervals(t, x, t_init=20.0, g=accelerometer.G, k=[0.3, 3])
    assert found.costs[0.3] is None and found.counts[0.3] < 12 and "fewer than" in found.rejected[0.3]
    assert found.k == 3 and found.costs[3] is not None


def test_min_intervals_is_the_gate(series):
    t, x, segments = series
    found = static.static_intervals(t, x, t_init=20.0, g=accelerometer.G, k=[2, 5],
                                    min_intervals=len(segments))
    assert all(c is not None for c in found.costs.values())
    with pytest.raises(ValueError, match=rf"the best, k = \d+, found {len(segments)}"):
        static.static_intervals(t, x, t_init=20.0, g=accelerometer.G, min_intervals=len(segments) + 1)


def test_custom_calibrate_receives_the_feature_samples(series):
    t, x, segments = series
    seen = {}

    def spy(samples, g, model, x0):
        seen.update(n=len(samples), g=g, model=model, x0=x0)
        return accelerometer.calibrate(samples, g=g, model=model, x0=x0)

    found = static.static_intervals(t, x, t_init=20.0, g=9.8, k=[3], calibrate=spy,
                                    samples_per_interval=50)
    assert seen["n"] == 50 * len(segments) and seen["g"] == 9.8 and seen["model"] == "diagonal"
    cal = found.calibration
    assert (np.abs(cal.params - TRUTH) < 5 * cal.std).all(), (cal.params - TRUTH, cal.std)


def test_min_duration_drops_short_intervals(series):
    t, x, segments = series
    found = static.static_intervals(t, x, t_init=20.0, g=9.8, min_duration=4.0, min_intervals=1)
    lengths = found.bounds[:, 1] - found.bounds[:, 0]
    assert (lengths >= 400).all()
    assert len(found) == np.sum(segments[:, 1] - segments[:, 0] - 100 >= 400 - 4)


# --- error paths -----------------------------------------------------------------

@pytest.fixture()
def small():
    rng = np.random.default_rng(0)
    t = np.arange(3000) / FS
    x = rng.normal(0, 0.02, (3000, 3)) + [0, 0, -9.8]
    return t, x


def test_error_not_increasing(small):
    t, x = small
    t = t.copy()
    t[10] = t[9]
    with pytest.raises(ValueError, match="strictly increasing"):
        static.static_intervals(t, x, t_init=5.0)


def test_error_irregular_sampling(small):
    t, x = small
    t = t.copy()
    t[1500:] += 0.5                                            # a 0.5 s gap
    with pytest.raises(ValueError, match=r"irregular.*0\.51 s.*median of 0\.01 s"):
        static.static_intervals(t, x, t_init=5.0)


def test_error_t_init_longer_than_record(small):
    t, x = small
    with pytest.raises(ValueError, match="not shorter than the record"):
        static.static_intervals(t, x, t_init=40.0)


def test_error_t_init_too_few_samples(small):
    t, x = small
    with pytest.raises(ValueError, match="fewer than the window"):
        static.static_intervals(t, x, t_init=0.5)


def test_error_nan(small):
    t, x = small
    x = x.copy()
    x[7, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        static.static_intervals(t, x, t_init=5.0)
    t = t.copy()
    t[3] = np.nan
    with pytest.raises(ValueError, match="t contains NaN"):
        static.static_intervals(t, small[1], t_init=5.0)


def test_error_shapes(small):
    t, x = small
    with pytest.raises(ValueError, match="transpose"):
        static.static_intervals(t, x.T, t_init=5.0)
    with pytest.raises(ValueError, match="must match"):
        static.static_intervals(t[:-1], x, t_init=5.0)
    with pytest.raises(ValueError, match="1-D"):
        static.static_intervals(t[:, None], x, t_init=5.0)
    with pytest.raises(ValueError, match="x0 must have 6"):
        static.static_intervals(t, x, t_init=5.0, x0=[1, 1, 1])


def test_error_bad_options(small):
    t, x = small
    for kwargs, match in [({"window": 0.01}, "at least"), ({"window": 100.0}, "longer than the record"),
                          ({"k": []}, "positive multipliers"), ({"k": [0]}, "positive multipliers"),
                          ({"samples_per_interval": 0}, "samples_per_interval"),
                          ({"min_intervals": 0}, "min_intervals"), ({"model": "full"}, "unknown model"),
                          ({"g": -1.0}, "g must be"), ({"calibrate": 3}, "calibrate must be")]:
        with pytest.raises(ValueError, match=match):
            static.static_intervals(t, x, t_init=5.0, **kwargs)


def test_error_constant_initial_period(small):
    t, _ = small
    with pytest.raises(ValueError, match="exactly constant"):
        static.static_intervals(t, np.tile([0.0, 0.0, -9.8], (len(t), 1)), t_init=5.0)


def test_error_too_few_intervals_says_how_many(small):
    t, x = small                                             # one long still period: one interval
    with pytest.raises(ValueError, match=r"found 1 .*Record longer.*shorter window"):
        static.static_intervals(t, x, t_init=5.0)


# --- the real recording ------------------------------------------------------------

def test_xsens_recording(xsens):
    found = static.static_intervals(xsens.t, xsens.acc, g=G_XSENS)      # raw counts, default start
    assert found.window_samples == 101
    assert 30 <= len(found) <= 45
    assert found.bounds[0, 0] == found.window_samples // 2            # the initial still period is the first
    assert found.bounds[0, 1] > 49 * FS
    rms = float(np.sqrt(np.mean(found.calibration.residuals ** 2)))
    assert rms < 0.1                                          # measured: 0.033 m/s²
    s, b = found.calibration.params[:3], found.calibration.params[3:]
    assert np.all((s > 2.3e-3) & (s < 2.5e-3))                # about 4100 counts per g
    assert np.all((b > -34000) & (b < -31500))                # mid-scale offsets, sign b' = -bias
    # every k from 2 to 10 gives 37 poses plus the initial period, or a few more
    assert all(37 <= n <= 45 for n in found.counts.values())
    np.testing.assert_allclose(np.linalg.norm(found.calibration.apply(found.means), axis=1),
                               9.81744, atol=0.1)


def test_xsens_with_imu_tk_start(xsens):
    # imu_tk's demo starts from a bias of 32768 counts (b' = -32768 here)
    init = xsens.t < xsens.t[0] + 50.0
    sigma = np.linalg.norm(xsens.acc[init].mean(axis=0) - 32768.0)  # counts per g, roughly
    x0 = np.r_[np.full(3, 9.81744 / sigma), np.full(3, -32768.0)]
    a = static.static_intervals(xsens.t, xsens.acc, g=G_XSENS, x0=x0)
    b = static.static_intervals(xsens.t, xsens.acc, g=G_XSENS)
    assert a.k == b.k
    np.testing.assert_allclose(a.calibration.params, b.calibration.params, rtol=1e-6)


# --- issue 20: names, defaults, old spellings ------------------------------------------------------

def test_window_samples_and_the_old_spellings():
    rng = np.random.default_rng(40)
    t, x, segments = make_series(rng)
    found = static.static_intervals(t, x, t_init=20.0)
    assert found.calibration.target_norm == accelerometer.G == 9.8      # the default g is the lecture's now
    with pytest.warns(DeprecationWarning, match="StaticIntervals.window_samples"):
        assert found.window == found.window_samples == 101
    assert len(repr(found)) <= 300 and "window_samples=101" in repr(found)
    with pytest.warns(DeprecationWarning, match="window_samples=101"):
        old = static.sliding_variance_norm(x, 101)
    np.testing.assert_array_equal(old, found.variance_norm)
    assert static.check_times([0.0, 0.1, 0.2], 3, "acc").tolist() == [0.0, 0.1, 0.2]   # what positional, as before
