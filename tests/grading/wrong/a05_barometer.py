"""Plausible wrong answers for 05_barometer."""

WRONG = {
    # The exponent of the ISA formula inverted: (p/p0)^(g0/(R L)) instead of (p/p0)^(R L/g0).
    "exponent_inverted": {
        "05-t1-answer": '''
def altitude_from_pressure(p, p0=P0):
    p = np.asarray(p, dtype=float)
    if (p <= 0).any():
        raise ValueError("pressure must be positive (Pa)")
    return T0 / LAPSE * (1.0 - (p / p0) ** (G0 / (R_AIR * LAPSE)))
''',
    },
    # Sign of the weather effect flipped: "falling pressure, falling height".
    "weather_sign": {
        "05-t2-answer": '''
def height_change(delta_p, h=0.0):
    p = P0 * (1.0 - LAPSE * h / T0) ** (G0 / (R_AIR * LAPSE))
    return h - altitude_from_pressure(p + np.asarray(delta_p, dtype=float))


per_hpa_sea = abs(float(height_change(-100.0, 0.0)))
per_hpa_3000 = abs(float(height_change(-100.0, 3000.0)))
drift_per_hour = float(height_change(-600.0, 120.0)) / 3.0
''',
    },
    # Not causal: one offset from the whole flight (a batch mean), used at every sample.
    "batch_mean_not_causal": {
        "05-t3-answer": '''
def estimate_bias(t, d_baro, h_ref):
    diff = np.asarray(d_baro, dtype=float) - np.asarray(h_ref, dtype=float)
    return np.full(len(diff), np.nanmean(diff))
''',
    },
    # Causal but unfiltered: the latest difference d_baro - h_ref, held through the gaps.
    "latest_difference": {
        "05-t3-answer": '''
def estimate_bias(t, d_baro, h_ref):
    diff = np.asarray(d_baro, dtype=float) - np.asarray(h_ref, dtype=float)
    out = np.empty(len(diff))
    last = 0.0
    for k, x in enumerate(diff):
        if np.isfinite(x):
            last = x
        out[k] = last
    return out
''',
    },
    # The noise as the plain standard deviation of the reading: the drift is left in it.
    "noise_not_detrended": {
        "05-t4-answer": '''
def noise_and_drift(t, h):
    t = np.asarray(t, dtype=float)
    h = np.asarray(h, dtype=float)
    slope = np.polyfit(t, h, 1)[0]
    return float(np.std(h)), float(slope * 3600.0)


ms_sigma, ms_drift = noise_and_drift(ms.t, ms.h)
''',
    },
}
