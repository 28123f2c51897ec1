"""Hidden checks of assignment 04 (instructors' edition only; see mcsensors.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.
"""

import numpy as np

from mcsensors import ultrasonic
from mcsensors.verdicts import check

MIN_RANGE, MAX_RANGE = 0.2, 6.0
# the data sets the notebook draws with grading.seed(name, default)
SEEDS = ("flight",)
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library
# (ultrasonic._rolling_nanmedian, used only by valid_readings and recover_height, goes with them)
FORBIDDEN = {"ultrasonic": ("speed_of_sound", "distance_from_echo", "tilt_error", "temperature_error",
                            "height_from_range", "valid_readings", "recover_height")}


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
    c.close("temperature_error(d, 31, 18)", got_T, ultrasonic.temperature_error(h, 31.0, 18.0), rtol=1e-9,
            atol=1e-12)
    th0, ph0 = np.deg2rad(12.0), np.deg2rad(8.0)
    c.close("err_tilt", c.value("err_tilt"), ultrasonic.tilt_error(1.5, th0, ph0), rtol=1e-6)
    c.close("err_temp", c.value("err_temp"),
            ultrasonic.temperature_error(ultrasonic.range_from_height(-1.5, th0, ph0), 35.0, 20.0), rtol=1e-4)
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
