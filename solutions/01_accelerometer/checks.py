"""Hidden checks of assignment 01 (instructors' edition only; see mcsensors_instructor.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.
"""

import numpy as np

from mcsensors import accelerometer
from mcsensors.rotation import euler_to_matrix
from mcsensors_instructor.verdicts import check

G = 9.8
# the data sets the notebook draws with grading.seed(name, default)
SEEDS = ("raw", "session")
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library
FORBIDDEN = {"accelerometer": ("h_a", "calibrate", "tilt"), "triaxial": ("fit_norm",),
             "static": ("static_intervals", "sliding_variance_norm")}


def raw_data(c):
    """The notebook's ``raw`` as the grading kernel draws it (same calls, same order)."""
    def make():
        rng = np.random.default_rng(c.seed("raw"))
        truth = np.array([1.021, 0.987, 1.013, 0.12, -0.08, 0.21]) + rng.normal(0, [0.01] * 3 + [0.05] * 3)
        return accelerometer.simulate_static_poses(truth, n_poses=12, samples_per_pose=200, noise_std=0.02,
                                                   model="diagonal", rng=rng)
    return c.cached("raw", make)


def session_data(c):
    def make():
        rng = np.random.default_rng(c.seed("session"))
        truth = np.array([1.015, 0.992, 1.008, 0.15, -0.1, 0.05]) + rng.normal(0, [0.01] * 3 + [0.05] * 3)
        return truth, accelerometer.simulate_pose_session(truth, n_poses=12, noise_std=0.02, rng=rng)
    return c.cached("session", make)


def diagonal_fit(c, g):
    return c.cached(f"fit{g}", lambda: accelerometer.calibrate(raw_data(c), g=g, model="diagonal"))


@check("01-t1-tests")
def t1(c):
    r = c.rng()
    for _ in range(5):
        theta = np.r_[r.normal(0, 0.02, 3), r.uniform(0.9, 1.1, 3), r.normal(0, 0.3, 3)]
        x = r.normal(0, 9.8, (20, 3))
        got = c.call("h_a", theta, x)
        c.close("h_a(theta, raw)", got, accelerometer.h_a(theta, x, model="lecture"), atol=1e-9, rtol=1e-9)


@check("01-t2-tests")
def t2(c):
    r = c.rng()
    for g in (9.8, 1.0):
        theta = np.r_[r.uniform(0.9, 1.1, 3), r.normal(0, 0.3, 3)]
        x = r.normal(0, 9.8, (30, 3))
        got = c.call("residuals", theta, x, g=g)
        want = np.linalg.norm(accelerometer.h_a(theta, x, model="diagonal"), axis=1) - g
        c.close("residuals(theta, raw, g)", got, want, atol=1e-9, rtol=1e-9)


@check("01-t3-tests")
def t3(c):
    r = c.rng()
    for g in (9.8, 1.0):
        truth = np.r_[r.uniform(0.9, 1.1, 3), r.normal(0, 0.03 * g, 3)]
        x = accelerometer.simulate_static_poses(truth, n_poses=15, samples_per_pose=20, noise_std=0.002 * g,
                                                g=g, rng=r)
        got = c.call("calibrate_diagonal", x, g=g)
        want = accelerometer.calibrate(x, g=g, model="diagonal").params
        got = c.shape("calibrate_diagonal(raw, g)", got, (6,))
        if c.judging:
            c.close("scales s_x s_y s_z", got[:3], want[:3], atol=1e-5)
            c.close("offsets b'_x b'_y b'_z", got[3:], want[3:], atol=1e-4 * g)


@check("01-t4-tests")
def t4(c):
    ref = diagonal_fit(c, G)
    c.close("K_a", c.value("K_a"), ref.K, atol=1e-5)
    c.close("b_a", c.value("b_a"), ref.b, atol=1e-4)


@check("01-t5-tests")
def t5(c):
    ref1 = diagonal_fit(c, 1.0)
    c.close("K_a_g1", c.value("K_a_g1"), ref1.K, atol=1e-6)
    c.close("b_a_g1", c.value("b_a_g1"), ref1.b, atol=1e-4)
    r = c.rng()
    f = accelerometer.specific_force(euler_to_matrix(r.uniform(-3, 3, 30), r.uniform(-1.4, 1.4, 30),
                                                     r.uniform(-3, 3, 30)))
    want_th, want_ph = accelerometer.tilt(f)
    got = c.call("tilt", f)
    got1 = c.call("tilt", f / 9.8)
    if c.judging:
        c.require(isinstance(got, list) and len(got) == 2, "tilt(a) should return two arrays, pitch and roll")
        c.close("pitch", got[0], want_th, atol=1e-9)
        c.close("roll", got[1], want_ph, atol=1e-9)
        c.require(isinstance(got1, list) and len(got1) == 2, "tilt(a) should return two arrays, pitch and roll")
        c.close("pitch from readings in g", got1[0], want_th, atol=1e-9)


@check("01-t6-tests")
def t6(c):
    r = c.rng()
    theta = np.r_[r.normal(0, 0.02, 3), r.uniform(0.9, 1.1, 3), r.normal(0, 0.3, 3)]
    x = r.normal(0, 9.8, (40, 3))
    want = float(np.sum((np.linalg.norm(accelerometer.h_a(theta, x, model="lecture"), axis=1) - 9.8) ** 2))
    c.close("norm_cost", c.call("norm_cost", theta, x, g=9.8), want, rtol=1e-9)
    ref = diagonal_fit(c, G)
    base = np.r_[0.0, 0.0, 0.0, np.diag(ref.K), ref.b]
    d = np.r_[0.05, np.zeros(8)]
    want_p = float(np.sum((np.linalg.norm(accelerometer.h_a(base + d, raw_data(c)), axis=1) - G) ** 2))
    plus, minus = c.value("cost_plus"), c.value("cost_minus")
    c.close("cost_plus", plus, want_p, rtol=1e-3)
    c.close("cost_minus", minus, plus, rtol=1e-9)


def _detector(c, s, n_poses, label):
    b = c.call("detect_static", s.t, s.acc_raw)
    if not c.judging:
        return
    b = np.asarray(b)
    c.require(b.ndim == 2 and b.shape[1:] == (2,), f"detect_static should return an (M, 2) array ({label})")
    b = b.astype(int)
    c.require(n_poses + 1 <= len(b) <= n_poses + 3, f"found {len(b)} intervals for {n_poses + 1} still periods "
              f"({label})")
    mask = np.zeros(len(s.t), bool)
    for a, e in b:
        mask[max(a, 0):max(e, 0)] = True
    precision = (mask & s.static).sum() / max(mask.sum(), 1)
    recall = (mask & s.static).sum() / s.static.sum()
    c.require(precision > 0.97, f"{100 * (1 - precision):.1f} % of the detected samples were moving ({label})")
    c.require(recall > 0.6, f"only {100 * recall:.0f} % of the still samples were found ({label})")


@check("01-t7-tests")
def t7(c):
    truth, session = session_data(c)
    _detector(c, session, 12, "the notebook's session")
    r = c.rng()
    truth2 = np.r_[r.uniform(0.97, 1.03, 3), r.normal(0, 0.2, 3)]
    s2 = accelerometer.simulate_pose_session(truth2, n_poses=15, noise_std=0.03, rng=r)
    _detector(c, s2, 15, "another session")
    c.close("theta_session", c.value("theta_session"), truth, atol=0.01)
