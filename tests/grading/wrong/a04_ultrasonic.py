"""Plausible wrong answers for 04_ultrasonic."""

# Task 4's blind zone, right in both of its wrong answers (each gets the fit wrong in its own way).
_BLIND_ZONE = '''def blind_zone_of(reading, truth, rel_tol=0.5):
    r = np.asarray(reading, dtype=float)
    d = np.asarray(truth, dtype=float)
    blind = np.abs(r - d) > rel_tol * d
    if not blind.any():
        return 0.0, 0.0
    r_b = float(r[blind].max())
    return float(d[r <= r_b].max()), r_b
'''

WRONG = {
    # Forgot that the sound goes there and back: d = v Δt.
    "round_trip_forgotten": {
        "04-t1-answer": '''
def speed_of_sound(temp_c):
    return 331.3 * np.sqrt(1.0 + np.asarray(temp_c, dtype=float) / 273.15)


def distance_from_echo(echo_time, temp_c=20.0):
    dt = np.asarray(echo_time, dtype=float)
    if not np.isfinite(dt).all() or (dt <= 0).any():
        raise ValueError("echo_time must be positive and finite")
    return speed_of_sound(temp_c) * dt
''',
    },
    # Temperature error with the ratio of speeds upside down.
    "speed_ratio_inverted": {
        "04-t2-answer": '''
def tilt_error(h, theta, phi):
    return np.asarray(h, dtype=float) * (1.0 / (np.cos(theta) * np.cos(phi)) - 1.0)


def temperature_error(d, temp_c, assumed_temp_c):
    return np.asarray(d, dtype=float) * (speed_of_sound(temp_c) / speed_of_sound(assumed_temp_c) - 1.0)


_th, _ph = np.deg2rad(12.0), np.deg2rad(8.0)
err_tilt = float(tilt_error(1.5, _th, _ph))
err_temp = float(temperature_error(1.5 / (np.cos(_th) * np.cos(_ph)), 35.0, 20.0))
tilt_for_1cm = float(np.degrees(np.arccos(1.5 / 1.51)))
''',
    },
    # Tilt "correction" the wrong way round: d / (cos θ cos φ).
    "tilt_divided": {
        "04-t3-answer": '''
def recover_height(t, d, theta, phi):
    t = np.asarray(t, dtype=float)
    d = np.asarray(d, dtype=float)
    c = np.cos(theta) * np.cos(phi)
    ok = (d > MIN_RANGE) & (d < MAX_RANGE)
    x = np.where(ok, d, np.nan)
    padded = np.pad(x, 4, constant_values=np.nan)
    win = np.lib.stride_tricks.sliding_window_view(padded, 9)
    med = np.nanmedian(np.where(np.isfinite(win).sum(axis=1, keepdims=True) >= 3, win, np.nan), axis=1)
    ok &= np.abs(d - med) <= 0.3
    return np.interp(t, t[ok], d[ok] / c[ok])
''',
    },
    # Range gate and tilt correction, but the stray echoes are kept.
    "no_spike_filter": {
        "04-t3-answer": '''
def recover_height(t, d, theta, phi):
    t = np.asarray(t, dtype=float)
    d = np.asarray(d, dtype=float)
    ok = (d > MIN_RANGE) & (d < MAX_RANGE)
    h = d * np.cos(theta) * np.cos(phi)
    return np.interp(t, t[ok], h[ok])
''',
    },
    # Task 4 by ordinary least squares on every row beyond the blind zone: the off-axis rows pull the line
    # (scale about 0.2 % lower, offset a centimetre) and none is flagged.
    "bench_least_squares": {
        "04-t4-answer": '''
def fit_bench(reading, truth, min_range=0.05):
    r = np.asarray(reading, dtype=float)
    d = np.asarray(truth, dtype=float)
    used = d >= min_range
    s, b = np.linalg.lstsq(np.c_[d[used], np.ones(used.sum())], r[used], rcond=None)[0]
    return float(s), float(b), used


''' + _BLIND_ZONE + '''

scale_hc, offset_hc, inliers_hc = fit_bench(bench.reading, bench.truth)
speed_hc = V_SKETCH / scale_hc
temp_hc = 273.15 * ((speed_hc / 331.3) ** 2 - 1.0)
blind_hc = blind_zone_of(bench.reading, bench.truth)
''',
    },
    # The fit is right but the implied speed is taken the wrong way round, v = V_SKETCH · scale: a reading
    # that is too long means the true sound is slower than the sketch assumes, not faster.
    "bench_speed_inverted": {
        "04-t4-answer": '''
from scipy.optimize import least_squares


def fit_bench(reading, truth, min_range=0.05):
    r = np.asarray(reading, dtype=float)
    d = np.asarray(truth, dtype=float)
    used = d >= min_range
    A = np.c_[d[used], np.ones(used.sum())]
    p = np.linalg.lstsq(A, r[used], rcond=None)[0]
    p = least_squares(lambda q: A @ q - r[used], p, loss="soft_l1", f_scale=0.01).x
    res = r - (p[0] * d + p[1])
    ru = res[used]
    sigma = 1.4826 * np.median(np.abs(ru - np.median(ru)))
    inliers = used & (np.abs(res) <= max(3.0 * sigma, 0.005))
    s, b = np.linalg.lstsq(np.c_[d[inliers], np.ones(inliers.sum())], r[inliers], rcond=None)[0]
    return float(s), float(b), inliers


''' + _BLIND_ZONE + '''

scale_hc, offset_hc, inliers_hc = fit_bench(bench.reading, bench.truth)
speed_hc = V_SKETCH * scale_hc
temp_hc = 273.15 * ((speed_hc / 331.3) ** 2 - 1.0)
blind_hc = blind_zone_of(bench.reading, bench.truth)
''',
    },
}
