"""Hidden checks of assignment 09 (instructors' edition only; see mcsensors_instructor.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.
"""

import numpy as np

from mcsensors import thermal
from mcsensors_instructor.verdicts import check

G = 9.8
# the data sets the notebook draws with grading.seed(name, default)
SEEDS = ("warmup",)
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library
FORBIDDEN = {"thermal": ("fit", "compensate", "residual_bias", "window_mean", "warmed_up")}


def sessions(c):
    """The notebook's ``warmup`` and ``heated`` as the grading kernel draws them (same calls, same order)."""
    def make():
        rng = np.random.default_rng(c.seed("warmup"))
        amb = 25.0 + rng.uniform(-1.5, 1.5)
        warmup = thermal.simulate_warmup(900.0, ambient_c=amb, rng=rng)
        t = np.arange(45_000) / 50.0
        heated = thermal.simulate_warmup(900.0, heater=thermal.Heater(setpoint_c=50.0),
                                         ambient_c=np.where(t < 400.0, amb, amb - 5.0),
                                         conductance=np.where(t < 400.0, 0.10, 0.15), rng=rng)
        return warmup, heated
    return c.cached("sessions", make)


def _raises_value_error(c, what, message, name, *args, **kwargs):
    """Ask for ``name(*args, **kwargs)``, which must raise ValueError."""
    c.require(c.raises(name, *args, **kwargs), f"{what}: {message}")


@check("09-t1-tests-fit")
def t1_fit(c):
    r = c.rng()
    for order, tref in ((1, 25.0), (3, 40.0)):
        T = np.sort(r.uniform(10.0, 60.0, 3000))
        truth = r.normal(0, 1, (order + 1, 3)) * (0.01 * 10.0 ** -np.arange(order + 1))[:, None]
        y = thermal.ThermalModel(truth, tref, 10.0, 60.0).bias(T) + r.normal(0, 1e-3, (3000, 3))
        want = thermal.fit(T, y, order=order, t_ref_c=tref).bias_coeffs
        got = c.call("fit_thermal_bias", T, y, order=order, t_ref_c=tref)
        c.close(f"fit_thermal_bias, order {order}, T_ref {tref}", got, want, atol=1e-12, rtol=1e-6)
    # Three plateaus (with 0.02 °C of sensor noise) determine a quadratic but not a cubic.
    T3 = np.repeat([25.0, 35.0, 45.0], 100) + r.normal(0, 0.02, 300)
    y3 = r.normal(0, 1e-3, (300, 3))
    c.call("fit_thermal_bias", T3, y3, order=2)   # must not raise
    _raises_value_error(c, "fit_thermal_bias on three plateaus, order 3",
                        "three distinct temperatures cannot determine a cubic: fit_thermal_bias should raise "
                        "ValueError", "fit_thermal_bias", T3, y3, order=3)
    warmup, _ = sessions(c)
    c.close("gyro_coeffs", c.value("gyro_coeffs"),
            thermal.fit(warmup.temp_c, warmup.gyro, order=3, t_ref_c=25.0).bias_coeffs, atol=1e-12, rtol=1e-6)


@check("09-t1-tests-cold")
def t1_cold(c):
    r = c.rng()
    tt = np.arange(0.0, 100.0, 0.1)
    xx = r.normal(0, 1, (1000, 3)) + np.outer(tt, [0.01, -0.02, 0.0])
    for cw, uw in (((0.0, 10.0), (90.0, 100.0)), ((20.5, 31.0), (1.0, 4.0))):
        got = c.call("residual_bias", tt, xx, cw, uw)
        c.close(f"residual_bias(cal {cw}, use {uw})", got, thermal.residual_bias(tt, xx, cw, uw), atol=1e-12)
    warmup, _ = sessions(c)
    want_g = thermal.residual_bias(warmup.t, warmup.gyro, (0.0, 10.0), (840.0, 900.0))
    want_a = thermal.residual_bias(warmup.t, warmup.acc, (0.0, 10.0), (840.0, 900.0))
    c.close("residual_gyro_cold", c.value("residual_gyro_cold"), want_g, atol=1e-9)
    c.close("residual_acc_cold", c.value("residual_acc_cold"), want_a, atol=1e-9)
    fa = np.array([0.0, 0.0, -G]) + want_a
    want_tilt = np.degrees(np.arccos(-G * fa[2] / (G * np.linalg.norm(fa))))
    c.close("tilt_error_deg", c.value("tilt_error_deg"), want_tilt, rtol=1e-4)
    m = thermal.fit(warmup.temp_c, warmup.gyro, order=3, t_ref_c=25.0)
    comp = warmup.gyro - m.bias(warmup.temp_c, clamp=False)
    c.close("residual_gyro_comp", c.value("residual_gyro_comp"),
            thermal.residual_bias(warmup.t, comp, (0.0, 10.0), (840.0, 900.0)), atol=1e-8)


@check("09-t1-tests-heater")
def t1_heater(c):
    t = np.arange(0.0, 60.0, 0.5)
    T = np.minimum(30.0 + t, 50.0)          # enters the band 49.5 … 50.5 at t = 19.5 s
    T2 = T.copy()
    T2[(t >= 22.0) & (t < 25.0)] = 51.0    # an overshoot out of the band restarts the clock
    for hold, tol, TT in ((10.0, 0.5, T2), (0.0, 0.5, T), (5.0, 2.0, T2), (3.0, 0.5, 50.0 + 0.4 * np.sin(t))):
        got = c.call("ready_time", t, TT, 50.0, tol_c=tol, hold=hold)
        c.close(f"ready_time(hold={hold}, tol_c={tol})", got, thermal.warmed_up(t, TT, 50.0, tol_c=tol, hold=hold),
                atol=1e-9)
    _raises_value_error(c, "ready_time with a set point of 60 °C", "a set point never reached should raise ValueError",
                        "ready_time", t, T, 60.0)
    _, heated = sessions(c)
    want_t = thermal.warmed_up(heated.t, heated.temp_c, 50.0)
    c.close("t_ready", c.value("t_ready"), want_t, atol=0.05)
    cw = (want_t, want_t + 10.0)
    c.close("residual_gyro_heated", c.value("residual_gyro_heated"),
            thermal.residual_bias(heated.t, heated.gyro, cw, (840.0, 900.0)), atol=2e-6)
    c.close("residual_acc_heated", c.value("residual_acc_heated"),
            thermal.residual_bias(heated.t, heated.acc, cw, (840.0, 900.0)), atol=2e-5)
    c.close("residual_gyro_early", c.value("residual_gyro_early"),
            thermal.residual_bias(heated.t, heated.gyro, (0.0, 10.0), (840.0, 900.0)), atol=1e-9)
