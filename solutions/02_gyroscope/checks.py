"""Hidden checks of assignment 02 (instructors' edition only; see mcsensors_instructor.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from mcsensors import gyroscope, noise
from mcsensors_instructor.verdicts import check

DEG = np.pi / 180
SCALE = 1 / 6000.0
RATES = [25, 50, 100, 200, 400]
XSENS_SCALE0 = 1 / 6258.0   # the notebook's SCALE8, the datasheet sensitivity
# the data sets the notebook draws with grading.seed(name, default)
SEEDS = ("session3", "still")
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library
FORBIDDEN = {"gyroscope.quaternions": ("quaternion_rk4_step", "integrate"),
             "gyroscope.calibration": ("calibrate",),
             "gyroscope.pipeline": ("calibrate_imu",),
             "gyroscope.drift": ("gravity_drift",),
             "noise": ("allan_deviation", "identify_noise")}


def session3(c):
    """The notebook's ``t3, raw3, acc3`` as the grading kernel draws them (same calls, same order)."""
    def make():
        rng = np.random.default_rng(c.seed("session3"))
        offset = np.array([-32768.0 - 11.7, -32768.0 + 6.4, -32768.0 + 2.9]) + rng.normal(0, 5, 3)
        s = gyroscope.simulate_session(gyro_params=np.r_[np.full(3, SCALE), offset], gyro_model="diagonal",
                                       n_poses=1, t_init=2.0, t_still=2.0, t_move=3.0, gyro_noise_density=2e-4,
                                       rng=rng)
        return s.t, s.gyro_raw, s.acc_raw
    return c.cached("session3", make)


def still_truth(c):
    """The noise parameters (N, B, K) of the notebook's ``still`` (the first draw of its generator)."""
    rng = np.random.default_rng(c.seed("still"))
    return np.array([2.5e-4, 3.5e-4, 2.2e-4]) * rng.uniform(0.85, 1.2, 3)


@check("02-t1-tests")
def t1(c):
    r = c.rng()
    for _ in range(6):
        q = r.normal(size=4)
        q /= np.linalg.norm(q)
        w0, w1 = r.normal(0, 2, 3), r.normal(0, 2, 3)
        dt = r.uniform(0.002, 0.05)
        got = c.call("rk4_step", q, w0, w1, dt)
        c.close("rk4_step(q, omega0, omega1, dt)", got, gyroscope.quaternion_rk4_step(q, w0, w1, dt), atol=1e-12)


@check("02-t2-tests")
def t2(c):
    r = c.rng()
    for _ in range(3):
        n = int(r.integers(50, 400))
        t = np.cumsum(r.uniform(0.004, 0.006, n))
        w = np.cumsum(r.normal(0, 0.2, (n, 3)), axis=0)
        got = c.shape("integrate(t, omega)", c.call("integrate", t, w), (4,))
        if c.judging:
            c.close("rotation matrix of integrate(t, omega)", Rotation.from_quat(got[[1, 2, 3, 0]]).as_matrix(),
                    gyroscope.integrate(t, w)[-1].as_matrix(), atol=1e-9)


@check("02-t3-tests")
def t3(c):
    r = c.rng()
    for _ in range(3):
        n = int(r.integers(100, 300))
        t = np.arange(n) * 0.01
        sc = r.uniform(1e-4, 3e-4, 3)
        off = r.normal(-32768, 20, 3)
        raw = np.cumsum(r.normal(0, 200, (n, 3)), axis=0) - off
        f0 = r.normal(0, 9.8, 3)
        got = c.call("predict_gravity", t, raw, sc, off, f0)
        R = gyroscope.integrate(t, (raw + off) * sc)[-1].as_matrix()
        c.close("predict_gravity(t, raw, scale, offset, f0)", got, R.T @ f0 / np.linalg.norm(f0), atol=1e-8)
    t3_, raw3, acc3 = session3(c)
    s3 = t3_ < t3_[0] + 2.0
    c.close("offset3", c.value("offset3"), -raw3[s3].mean(axis=0), atol=1e-6)
    R3 = gyroscope.integrate(t3_, (raw3 - raw3[s3].mean(axis=0)) * SCALE)[-1].as_matrix()
    f3 = acc3[s3].mean(axis=0)
    c.close("g_pred", c.value("g_pred"), R3.T @ f3 / np.linalg.norm(f3), atol=1e-8)


def _ref_error(t, w, b):
    R1 = gyroscope.integrate(t, w)
    R2 = gyroscope.integrate(t, w + b)
    return (R1.inv() * R2).magnitude()


@check("02-t4-tests")
def t4(c):
    r = c.rng()
    t = np.arange(400) * 0.01
    w = np.cumsum(r.normal(0, 0.1, (400, 3)), axis=0)
    b = r.normal(0, 0.02, 3)
    c.close("attitude_error(t, omega, bias)", c.call("attitude_error", t, w, b), _ref_error(t, w, b), atol=1e-9)
    t4r = np.arange(601) * 0.1
    sp = np.tile([0.0, 0.0, 36 * DEG], (len(t4r), 1))
    c.close("err_still_z", c.value("err_still_z"), np.degrees(_ref_error(t4r, 0 * sp, [0, 0, 0.5 * DEG]).max()),
            rtol=1e-4)
    c.close("err_spin_z", c.value("err_spin_z"), np.degrees(_ref_error(t4r, sp, [0, 0, 0.5 * DEG]).max()), rtol=1e-4)
    c.close("err_spin_x", c.value("err_spin_x"), np.degrees(_ref_error(t4r, sp, [0.5 * DEG, 0, 0]).max()), rtol=1e-3)


def _omega5(times, a=2.0, b=3.0):
    times = np.asarray(times, dtype=float)
    return np.c_[np.full_like(times, b), a * np.sin(b * times), a * np.cos(b * times)]


def _ref5(f, method):
    t = np.arange(int(round(2.0 * f)) + 1) / f
    w = _omega5(t)
    if method == "rk4":
        R = gyroscope.integrate(t, w)[-1]
    else:
        q = np.array([1.0, 0.0, 0.0, 0.0])
        for k in range(len(t) - 1):
            q = q + 0.5 * (t[k + 1] - t[k]) * gyroscope.quaternions._qmul(q, np.r_[0.0, w[k]])
            q /= np.linalg.norm(q)
        R = Rotation.from_quat(q[[1, 2, 3, 0]])
    exact = Rotation.from_euler("z", 2.0 * t[-1]) * Rotation.from_euler("x", 3.0 * t[-1])
    return (exact.inv() * R).magnitude()


@check("02-t5-tests")
def t5(c):
    r = c.rng()
    f = int(r.choice([f for f in range(30, 150) if f not in RATES]))   # a rate not in `rates` (was 75)
    c.close(f"integration_error({f}, 'rk4')", c.call("integration_error", f, "rk4"), _ref5(f, "rk4"), rtol=1e-6)
    c.close(f"integration_error({f}, 'euler')", c.call("integration_error", f, "euler"), _ref5(f, "euler"),
            rtol=1e-6)
    c.close("err_rk4", c.value("err_rk4"), [_ref5(f, "rk4") for f in RATES], rtol=1e-6)
    c.close("err_euler", c.value("err_euler"), [_ref5(f, "euler") for f in RATES], rtol=1e-6)
    c.close("order_rk4", c.value("order_rk4"), 2.0, atol=0.05)
    c.close("order_euler", c.value("order_euler"), 1.0, atol=0.05)


def fresh_process(c, r):
    """A fresh gyro record (N, B, K known) and its Allan deviation by the library."""
    N, B, K = 4e-4, 2.5e-4, 1.5e-4
    y = noise.simulate(1_000_000, 0.01, white=N, bias_instability=B, random_walk=K, rng=r, axes=1)[:, 0]
    ad = noise.allan_deviation(y, 0.01)
    return np.array([N, B, K]), ad.taus, ad.adev


@check("02-t7-tests")
def t7(c):
    r = c.rng()
    x = r.normal(size=5000) + np.cumsum(r.normal(0, 0.01, 5000))
    m = np.array([1, 2, 5, 17, 100, 500])
    c.close("allan_deviation(x, dt, m)", c.call("allan_deviation", x, 0.02, m),
            noise.allan_deviation(x, 0.02, taus=m * 0.02).adev, rtol=1e-9)
    # On the data set: the truth is known.
    N, B, K = still_truth(c)
    c.close("N_hat", c.value("N_hat"), N, rtol=0.1)
    c.close("B_hat", c.value("B_hat"), B, rtol=0.15)
    c.close("K_hat", c.value("K_hat"), K, rtol=0.15)
    # A fresh process, through the library's Allan deviation, into the student's identify().
    truth, taus, adev = fresh_process(c, c.rng("fresh"))
    fit = c.call("identify", taus, adev)
    c.close("identify(taus, adev) on a fresh process", fit, truth, rtol=0.2)


def xsens(c):
    """The notebook's ``t8, gyro8, bounds8, u8, bias8`` and the calibrated specific force (same calls)."""
    def make():
        from mcsensors import datasets, static
        rec = datasets.load_imu_tk_xsens()
        found = static.static_intervals(rec.t, rec.acc, t_init=50.0, window=1.01, k=[6], min_intervals=12,
                                        samples_per_interval=100, g=9.81744, model="triangular")
        f = found.calibration.apply(rec.acc)
        bias = -rec.gyro[:static.initial_count(rec.t, 50.0)].mean(axis=0)
        return rec.t, rec.gyro, np.asarray(found.bounds), f, bias
    return c.cached("xsens", make)


def xsens_subset(r, n_intervals):
    """Eleven of twelve consecutive intervals (one interior interval left out) from a random start."""
    start = int(r.integers(0, n_intervals - 12 + 1))
    drop = int(r.integers(1, 11))
    return [start + i for i in range(12) if i != drop]


@check("02-t8-tests")
def t8(c):
    t, raw, bounds, f, bias = xsens(c)
    full = c.cached("xsens-cal", lambda: gyroscope.calibrate(t, raw, f, bounds, model="full", bias=bias,
                                                             scale0=XSENS_SCALE0))
    # LM from the datasheet start reaches the library's optimum to ~1e-7 relative (measured: 3e-8).
    theta = c.shape("theta8", c.value("theta8"), (9,))
    if c.judging:
        c.close("misalignment angles of theta8", theta[:6], full.params[:6], atol=2e-5)
        c.close("scale factors of theta8", theta[6:], full.params[6:9], rtol=1e-4)
    # Other intervals of the same recording: a hard-coded theta8 does not fit them.
    idx = xsens_subset(c.rng(), len(bounds))
    a0, e0 = int(bounds[idx[0], 0]), int(bounds[idx[-1], 1])
    sub = bounds[idx] - a0
    ts, rs, fs = t[a0:e0], raw[a0:e0], f[a0:e0]
    ref = gyroscope.calibrate(ts, rs, fs, sub, model="full", bias=bias, scale0=XSENS_SCALE0)
    u = ref.gravity
    got = c.call("gyro_residuals", ref.params[:9], ts, rs, sub.tolist(), u, bias)
    c.close("gyro_residuals at the optimum, on other intervals", got, ref.residuals.ravel(), atol=1e-8)
    got = c.shape("calibrate_gyro on other intervals", c.call("calibrate_gyro", ts, rs, sub.tolist(), u, bias,
                                                              XSENS_SCALE0), (9,))
    if c.judging:
        c.close("calibrate_gyro on other intervals: angles", got[:6], ref.params[:6], atol=2e-5)
        c.close("calibrate_gyro on other intervals: scales", got[6:], ref.params[6:9], rtol=1e-4)
