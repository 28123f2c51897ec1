"""Hidden checks of assignment 05 (instructors' edition only; see mcsensors_instructor.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.
"""

import numpy as np

from mcsensors import barometer, datasets
from mcsensors_instructor.verdicts import check

SIGMA_BARO, BIAS_DENSITY, SIGMA_REF, REACH = 0.3, 0.05, 0.05, 8.0
# the data sets the notebook draws with grading.seed(name, default)
# (the notebook's own flight stays fixed: no hidden check uses it, and its visible test must never fail a
# correct answer on an unlucky draw; the hidden checks fly flights of their own)
SEEDS = ()
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library
FORBIDDEN = {"barometer": ("altitude_from_pressure", "weather_height_error", "pressure_sensitivity",
                           "estimate_bias", "fit_offset_drift")}


def make_flight(rng):
    """A flight like the notebook's ``make_flight`` (same calls), drawn from ``rng``."""
    dt = 0.05
    t = np.arange(0.0, 600.0, dt)
    height = 6.5 - 6.0 * np.cos(2 * np.pi * t / rng.uniform(80, 140)) \
        + 2.0 * np.sin(2 * np.pi * t / rng.uniform(20, 40)) * (1 - np.exp(-t / 20))
    m = barometer.measure(-height, dt, noise_std=SIGMA_BARO, bias_density=BIAS_DENSITY,
                          bias0=rng.uniform(-150, 150), rng=rng)
    h_ref = np.where(height < REACH, height + SIGMA_REF * rng.standard_normal(len(t)), np.nan)
    return t, m.d_baro, h_ref, m.bias



@check("05-t1-tests")
def t1(c):
    r = c.rng()
    p = r.uniform(30000, 105000, 50)
    p0 = float(r.uniform(97000, 104000))
    got = c.call("altitude_from_pressure", p, p0=p0)
    got0 = c.call("altitude_from_pressure", p)
    c.close("altitude_from_pressure(p, p0)", got, barometer.altitude_from_pressure(p, p0=p0), atol=1e-6, rtol=1e-9)
    c.close("altitude_from_pressure(p)", got0, barometer.altitude_from_pressure(p), atol=1e-6, rtol=1e-9)
    for bad in (0.0, -100.0):
        ok = c.raises("altitude_from_pressure", np.array([101325.0, bad]))
        c.require(ok, f"altitude_from_pressure should raise ValueError for a pressure of {bad} Pa")


@check("05-t2-tests")
def t2(c):
    r = c.rng()
    for h in (0.0, 450.0, 2500.0):
        dp = r.uniform(-1500, 1500, 20)
        got = c.call("height_change", dp, h=h)
        c.close(f"height_change(delta_p, h={h})", got, barometer.weather_height_error(dp, h=h), atol=1e-6, rtol=1e-8)
    c.close("per_hpa_sea", c.value("per_hpa_sea"), barometer.weather_height_error(-100.0), rtol=1e-4)
    c.close("per_hpa_3000", c.value("per_hpa_3000"), barometer.weather_height_error(-100.0, h=3000.0), rtol=1e-4)
    c.close("drift_per_hour", c.value("drift_per_hour"), barometer.weather_height_error(-600.0, h=120.0) / 3,
            rtol=1e-4)


def _rms(x, y, tt):
    return float(np.sqrt(np.mean((x[tt > 10] - y[tt > 10]) ** 2)))


@check("05-t3-tests")
def t3(c):
    for k in range(4):  # four flights: a wrong filter rarely passes one by luck, never four
        t, d, h, b = make_flight(c.rng(f"flight{k}"))
        got = c.call("estimate_bias", t, d, h)
        # causal: changing the future must not change the past
        k0 = len(t) // 2
        d2 = d.copy()
        d2[k0:] += 30.0
        got2 = c.call("estimate_bias", t, d2, h)
        got = c.shape("estimate_bias(t, d_baro, h_ref)", got, t.shape)
        if c.judging:
            ref = barometer.estimate_bias(t, d, h, noise_std=SIGMA_BARO, bias_density=BIAS_DENSITY,
                                          ref_std=SIGMA_REF).bias
            limit = 1.5 * _rms(ref, b, t) + 0.05
            c.require(_rms(got, b, t) <= limit, f"RMS bias error {_rms(got, b, t):.3f} m is above {limit:.3f} m "
                      f"(a tuned filter gets {_rms(ref, b, t):.3f} m)")
            c.close("estimate before the change of later data", np.asarray(got2, dtype=float)[:k0], got[:k0],
                    atol=1e-9)


def _noise_drift(t, h):
    """Task 4's answer from the library: RMS about the least-squares line (m) and its slope (m/h)."""
    fit = barometer.fit_offset_drift(t, h, np.zeros_like(h))
    return [fit.rms, fit.drift * 3600.0]


@check("05-t4-tests")
def t4(c):
    ms = c.cached("ms5611_static", datasets.load_ms5611_static)
    r = c.rng()
    # a stretch of the real recording of the grader's choosing (30-200 s, anywhere in it), so that only a
    # function that really fits the line gets it right
    n = int(r.uniform(30.0, 200.0) / ms.dt)
    k = int(r.integers(0, len(ms.t) - n))
    t, h = ms.t[k:k + n].copy(), ms.h[k:k + n].copy()
    c.close("noise_and_drift(t, h) on a stretch of the recording", c.call("noise_and_drift", t, h),
            _noise_drift(t, h), atol=1e-9, rtol=1e-6)
    want = _noise_drift(ms.t, ms.h)
    c.close("ms_sigma", c.value("ms_sigma"), want[0], rtol=1e-6)
    c.close("ms_drift", c.value("ms_drift"), want[1], atol=1e-9, rtol=1e-6)
