"""Hidden checks of assignment 04 (instructors' edition only; see mcsensors_instructor.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.
"""

import numpy as np
from scipy.optimize import least_squares

from mcsensors import datasets, ultrasonic
from mcsensors_instructor.verdicts import check

MIN_RANGE, MAX_RANGE = 0.2, 6.0
# the data sets the notebook draws with grading.seed(name, default)
SEEDS = ("flight",)
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library
# (ultrasonic._rolling_nanmedian, used only by valid_readings and recover_height, goes with them;
# _mad_sigma, used only by fit_range, goes with it). The set-up cells need none of them: task 4's data
# cell only loads the bench (datasets.load_hcsr04_bench).
FORBIDDEN = {"ultrasonic": ("speed_of_sound", "distance_from_echo", "tilt_error", "temperature_error",
                            "height_from_range", "valid_readings", "recover_height", "fit_range",
                            "blind_zone", "temperature_of_speed", "_mad_sigma")}


def make_flight(rng):
    """A flight like the notebook's ``make_flight`` (same calls), drawn from ``rng``."""
    tr = ultrasonic.simulate_trajectory(30.0, 20.0, height=(0.5, 2.5), max_tilt_deg=30.0, rng=rng)
    log = ultrasonic.simulate_sonar(tr.t, tr.height, tr.theta, tr.phi, surface="grass", beam_half_angle=0.0,
                                    min_range=MIN_RANGE, max_range=MAX_RANGE, noise_std=0.01,
                                    spike_prob=0.05, rng=rng)
    return tr.t, log.d, tr.theta, tr.phi, tr.height



@check("04-t1-tests")
def t1(c):
    r = c.rng()
    T = r.uniform(-20, 45, 30)
    dt = r.uniform(1e-4, 4e-2, 30)
    got_v = c.call("speed_of_sound", T)
    got_d = c.call("distance_from_echo", dt, T)
    got_20 = c.call("distance_from_echo", dt)
    c.close("speed_of_sound(temp_c)", got_v, ultrasonic.speed_of_sound(T), rtol=1e-9)
    c.close("distance_from_echo(echo_time, temp_c)", got_d, ultrasonic.distance_from_echo(dt, T), rtol=1e-9)
    c.close("distance_from_echo(echo_time) at 20 °C", got_20, ultrasonic.distance_from_echo(dt), rtol=1e-9)
    for bad in (0.0, -1e-3, np.nan):
        ok = c.raises("distance_from_echo", np.array([1e-3, bad]))
        c.require(ok, f"distance_from_echo should raise ValueError for an echo time of {bad}")


@check("04-t2-tests")
def t2(c):
    r = c.rng()
    h = r.uniform(0.3, 5, 20)
    th, ph = r.uniform(-0.6, 0.6, (2, 20))
    got_t = c.call("tilt_error", h, th, ph)
    got_T = c.call("temperature_error", h, np.full(20, 31.0), 18.0)
    c.close("tilt_error(h, theta, phi)", got_t, ultrasonic.tilt_error(h, th, ph), rtol=1e-9, atol=1e-12)
    c.close("temperature_error(d, 31, 18)", got_T, ultrasonic.temperature_error(h, 31.0, assumed_temp_c=18.0),
            rtol=1e-9, atol=1e-12)
    th0, ph0 = np.deg2rad(12.0), np.deg2rad(8.0)
    c.close("err_tilt", c.value("err_tilt"), ultrasonic.tilt_error(1.5, th0, ph0), rtol=1e-6)
    c.close("err_temp", c.value("err_temp"),
            ultrasonic.temperature_error(ultrasonic.range_from_height(-1.5, th0, ph0), 35.0,
                                         assumed_temp_c=20.0), rtol=1e-4)
    c.close("tilt_for_1cm (deg)", c.value("tilt_for_1cm"), np.degrees(np.arccos(1.5 / 1.51)), rtol=1e-4)


@check("04-t3-tests")
def t3(c):
    for k in range(3):
        t, d, th, ph, h = make_flight(c.rng(f"flight{k}"))
        got = c.call("recover_height", t, d, th, ph)
        got = c.shape("recover_height(t, d, theta, phi)", got, t.shape)
        if c.judging:
            rms = float(np.sqrt(np.mean((got - h) ** 2)))
            c.require(rms < 0.06, f"RMS height error {rms:.3f} m on a test flight (limit 0.06 m)")


def bench_data(c):
    """The real HC-SR04 bench as the notebook loads it."""
    return c.cached("bench", datasets.load_hcsr04_bench)


def bench_variants(c, n=3):
    """Other benches from the real one: a few used rows dropped, the readings scaled and shifted
    (``s·reading + o``, another timer constant and trigger delay), the blind rows kept. Drawn again
    where a row's residual lies within 20 % of the outlier threshold, so that any faithful
    implementation of the rule classifies every row the same way."""
    b = bench_data(c)
    r = c.rng("bench")
    out = []
    while len(out) < n:
        keep = np.ones(len(b.truth), bool)
        used = np.flatnonzero(b.truth >= 0.05)
        keep[r.choice(used, int(r.integers(0, 5)), replace=False)] = False
        reading = r.uniform(0.97, 1.03) * b.reading[keep] + r.uniform(-0.01, 0.01)
        truth = b.truth[keep]
        cal = ultrasonic.fit_range(reading, truth, min_range=0.05)
        # the classification margin at the robust start line (fit_range's inliers come from it)
        u = truth >= 0.05
        A = np.c_[truth[u], np.ones(u.sum())]
        p = least_squares(lambda q: A @ q - reading[u], np.linalg.lstsq(A, reading[u], rcond=None)[0],
                          loss="soft_l1", f_scale=0.01).x
        res = np.abs(reading[u] - A @ p)
        if np.all(np.abs(res - cal.threshold) > 0.2 * cal.threshold):
            out.append((reading, truth))
    return out


@check("04-t4-tests")
def t4(c):
    b = bench_data(c)
    cases = [(b.reading, b.truth)] + bench_variants(c)
    for k, (reading, truth) in enumerate(cases):
        got = c.call("fit_bench", reading, truth)
        zone = c.call("blind_zone_of", reading, truth)
        if not c.judging:
            continue
        what = "the real bench" if k == 0 else f"bench variant {k}"
        want = ultrasonic.fit_range(reading, truth, min_range=0.05)
        c.require(isinstance(got, list) and len(got) == 3, "fit_bench should return (scale, offset, inliers)")
        ins = np.asarray(got[2])
        c.require(ins.shape == truth.shape, f"inliers should have shape {truth.shape}, got {ins.shape}")
        c.require(np.array_equal(ins.astype(bool), want.inliers),
                  f"{what}: outliers at rows {np.flatnonzero(~ins.astype(bool) & want.used).tolist()}, expected "
                  f"{np.flatnonzero(want.outliers).tolist()}")
        c.close(f"fit_bench scale ({what})", got[0], want.scale, rtol=1e-7)
        c.close(f"fit_bench offset ({what})", got[1], want.offset, atol=1e-7, rtol=0)
        c.close(f"blind_zone_of ({what})", zone, ultrasonic.blind_zone(reading, truth), atol=1e-12, rtol=0)
    got_v, got_t, got_b = c.value("speed_hc"), c.value("temp_hc"), c.value("blind_hc")
    cal = ultrasonic.fit_range(b.reading, b.truth, min_range=0.05)
    v = b.assumed_speed / cal.scale
    c.close("speed_hc (m/s)", got_v, v, rtol=1e-6)
    c.close("temp_hc (°C)", got_t, ultrasonic.temperature_of_speed(v), atol=1e-3, rtol=0)
    c.close("blind_hc", got_b, ultrasonic.blind_zone(b.reading, b.truth), atol=1e-12, rtol=0)
