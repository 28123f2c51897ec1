"""Hidden checks of assignment 03 (instructors' edition only; see mcsensors_instructor.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.
"""

import warnings

import numpy as np

from mcsensors import accelerometer, datasets, magnetometer
from mcsensors.magnetometer import field_directions, simulate_raw
from mcsensors.rotation import euler_to_matrix
from mcsensors_instructor.verdicts import check

# the data sets the notebook draws with grading.seed(name, default)
SEEDS = ("raw", "soft", "flight")
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library (with the
# private helpers only they use). Nothing of the notebook's set-up needs them: task 6 prints the ellipsoid at
# the simulation's truth, and task 7 corrects with the vehicle's stored (ArduPilot) parameters.
FORBIDDEN = {"magnetometer.fit": ("calibrate", "check_quality"), "magnetometer.model": ("h_c",),
             "magnetometer.heading": ("heading", "tilt_compensate")}


def raw_data(c):
    """The notebook's ``truth, raw_full, raw_hemi, raw_plane`` as the grading kernel draws them."""
    def make():
        rng = np.random.default_rng(c.seed("raw"))
        S = np.diag(np.array([480.0, 520.0, 450.0]) + rng.normal(0, 15, 3))
        o = np.array([150.0, -60.0, 220.0]) + rng.normal(0, 20, 3)
        truth = np.r_[1 / np.diag(S), -o]
        dip = np.deg2rad(59.0)
        full = simulate_raw(field_directions(1500, rng=rng), hard_iron=o, soft_iron=S, noise_std=3.0, rng=rng)
        hemi = simulate_raw(field_directions(1500, rng=rng, kind="hemisphere"), hard_iron=o, soft_iron=S,
                            noise_std=3.0, rng=rng)
        plane = simulate_raw(field_directions(1500, rng=rng, kind="plane", height=np.sin(dip)), hard_iron=o,
                             soft_iron=S, noise_std=3.0, rng=rng)
        return truth, {"full": full, "hemi": hemi, "plane": plane}
    return c.cached("raw", make)


def soft_data(c):
    """The notebook's ``raw_hard, raw_soft``."""
    def make():
        rng = np.random.default_rng(c.seed("soft"))
        J = rng.normal(0, 0.02, (3, 3))
        S6 = (np.array([[1.15, 0.12, 0.05], [0.12, 0.88, -0.06], [0.05, -0.06, 1.0]]) + (J + J.T) / 2) * 500.0
        o6 = np.array([80.0, -40.0, 120.0]) + rng.normal(0, 20, 3)
        u6 = field_directions(2000, rng=rng)
        hard = simulate_raw(u6, field=500.0, hard_iron=o6, noise_std=3.0, rng=rng)
        soft = simulate_raw(u6, hard_iron=o6, soft_iron=S6, noise_std=3.0, rng=rng)
        return hard, soft
    return c.cached("soft", make)


def flight_psi(c):
    """The true yaw angles of the notebook's 60 flight attitudes (same draws as its data cell)."""
    def make():
        rng = np.random.default_rng(c.seed("flight"))
        return rng.uniform(-np.pi, np.pi, 60)
    return c.cached("flight", make)


@check("03-t1-tests")
def t1(c):
    r = c.rng()
    for _ in range(4):
        x = r.normal(r.normal(0, 3000, 3), r.uniform(200, 1500, 3), (200, 3))
        want = np.r_[2 / np.ptp(x, axis=0), -(x.max(axis=0) + x.min(axis=0)) / 2]
        c.close("minmax_start(raw)", c.call("minmax_start", x), want, rtol=1e-9, atol=1e-9)


@check("03-t2-tests")
def t2(c):
    r = c.rng()
    for _ in range(3):
        theta = np.r_[r.uniform(1e-3, 3e-3, 3), r.normal(0, 300, 3)]
        x = r.normal(0, 500, (40, 3))
        want = np.linalg.norm(magnetometer.h_c(theta, x, model="diagonal"), axis=1) - 1
        c.close("residuals(theta, raw)", c.call("residuals", theta, x), want, rtol=1e-9, atol=1e-9)


@check("03-t3-tests")
def t3(c):
    r = c.rng()
    for _ in range(2):
        S3 = np.diag(r.uniform(300, 700, 3))
        o3 = r.normal(0, 400, 3)
        x = simulate_raw(field_directions(800, rng=r), hard_iron=o3, soft_iron=S3, noise_std=2.0, rng=r)
        want = magnetometer.calibrate(x, model="diagonal").params
        got = c.shape("calibrate_diagonal(raw)", c.call("calibrate_diagonal", x), (6,))
        if c.judging:
            c.close("scales s_x s_y s_z", got[:3], want[:3], rtol=1e-5)
            c.close("offsets b'_x b'_y b'_z (counts)", got[3:], want[3:], atol=0.01)
    truth, raw = raw_data(c)
    c.close("calibrate_diagonal(raw_full) against the truth", c.call("calibrate_diagonal", raw["full"]), truth,
            rtol=0.01, atol=1.0)


@check("03-t4-tests")
def t4(c):
    qmc = c.cached("qmc-raw", lambda: np.asarray(datasets.load_qmc5883l_full_sphere().mag, dtype=float))
    ref = c.cached("qmc", lambda: magnetometer.calibrate(qmc, model="diagonal"))
    # the answer's own function on the recording, with the library's calibrate removed from the kernel
    again = c.shape("calibrate_diagonal(raw_qmc)", c.call("calibrate_diagonal", qmc), (6,))
    if c.judging:
        c.close("calibrate_diagonal(raw_qmc) scales", again[:3], ref.params[:3], rtol=1e-4)
    theta = c.shape("theta_qmc", c.value("theta_qmc"), (6,))
    if c.judging:
        c.close("theta_qmc scales", theta[:3], ref.params[:3], rtol=1e-4)
        c.close("theta_qmc offsets (counts)", theta[3:], ref.params[3:], atol=0.5)
    c.close("rms_qmc", c.value("rms_qmc"), ref.rms, rtol=1e-3)


def _coverage_reference(u, n_z, n_lon):
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    b = np.clip(np.floor((u[:, 2] + 1) / 2 * n_z).astype(int), 0, n_z - 1)
    s = np.clip(np.floor(np.mod(np.arctan2(u[:, 1], u[:, 0]), 2 * np.pi) / (2 * np.pi) * n_lon).astype(int),
                0, n_lon - 1)
    return len(np.unique(b * n_lon + s)) / (n_z * n_lon)


def _cal5(th, x):
    th = np.asarray(th, dtype=float)
    return (x + th[3:]) * th[:3]


@check("03-t5-tests")
def t5(c):
    r = c.rng()
    for kind, kw in (("sphere", {}), ("hemisphere", {}), ("cap", {"max_angle": 0.6}), ("plane", {"height": 0.3})):
        u = field_directions(300, rng=r, kind=kind, **kw) * r.uniform(0.5, 800.0)
        for nz, nl in ((6, 12), (4, 8)):
            got = c.call("coverage_grid", u, n_z=nz, n_lon=nl)
            c.close(f"coverage_grid({kind}, n_z={nz}, n_lon={nl})", got, _coverage_reference(u, nz, nl), atol=1e-12)
    truth, raw = raw_data(c)
    cov = {}
    for name in ("full", "hemi", "plane"):
        x = raw[name]
        th = c.call("calibrate_diagonal", x)
        theta, cov[name] = c.value(f"theta_{name}"), c.value(f"cov_{name}")
        if c.judging:
            th = c.shape(f"calibrate_diagonal(raw_{name})", th, (6,))
            c.close(f"theta_{name} (your calibrate_diagonal on raw_{name})", theta, th, rtol=1e-6, atol=1e-6)
            c.close(f"cov_{name}", cov[name], _coverage_reference(_cal5(th, x), 6, 12), atol=1e-12)
            if name == "full":
                theta_full = theta
    if c.judging:
        c.close("theta_full against the truth", theta_full, truth, rtol=0.01, atol=1.0)
        c.require(float(cov["full"]) > 0.95 and float(cov["hemi"]) < 0.6,
                  "the whole sphere should cover nearly every cell, one hemisphere half")


@check("03-t6-tests")
def t6(c):
    r = c.rng()
    for _ in range(2):
        F = r.uniform(200, 800)
        x = simulate_raw(field_directions(600, rng=r), field=F, hard_iron=r.normal(0, 300, 3), noise_std=2.0, rng=r)
        want = magnetometer.calibrate(x, model="sphere").params
        got = c.shape("calibrate_sphere(raw)", c.call("calibrate_sphere", x), (4,))
        if c.judging:
            c.close("sphere scale s", abs(got[0]), want[0], rtol=1e-5)
            c.close("sphere offsets b' (counts)", got[1:], want[1:], atol=0.01)
    hard, soft = soft_data(c)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c.close("rms_hard_sphere", c.value("rms_hard_sphere"), magnetometer.calibrate(hard, model="sphere").rms,
                rtol=1e-3)
        c.close("rms_soft_sphere", c.value("rms_soft_sphere"), magnetometer.calibrate(soft, model="sphere").rms,
                rtol=1e-3)
        c.close("rms_soft_diagonal", c.value("rms_soft_diagonal"),
                magnetometer.calibrate(soft, model="diagonal").rms, rtol=1e-3)


def _ang_err(got, want):
    return (np.asarray(got, dtype=float) - want + 180.0) % 360.0 - 180.0


@check("03-t7-tests")
def t7(c):
    r = c.rng()
    for _ in range(3):
        n = 200
        D = r.uniform(-20, 20)
        R = euler_to_matrix(r.uniform(-np.pi, np.pi, n), r.uniform(-1.3, 1.3, n), r.uniform(-2.5, 2.5, n))
        me = magnetometer.earth_field(r.uniform(0.2, 0.7), np.deg2rad(r.uniform(-70, 70)), np.deg2rad(D))
        mb = np.einsum("nji,j->ni", R, me) * r.uniform(0.5, 500)
        fb = accelerometer.specific_force(R) / r.choice([1.0, 9.8])
        want = np.mod(np.rad2deg(magnetometer.heading(mb, fb, declination=np.deg2rad(D))), 360.0)
        got = c.shape("compass_heading(m, f, D)", c.call("compass_heading", mb, fb, D), (n,))
        if c.judging:
            c.require(np.all((got >= 0) & (got < 360)), "compass_heading should return [0, 360)")
            c.close("compass_heading error (deg)", _ang_err(got, want), np.zeros(n), atol=1e-6)
    hf = c.value("heading_flight")
    if c.judging:
        e7 = _ang_err(c.shape("heading_flight", hf, (60,)), np.mod(np.rad2deg(flight_psi(c)), 360.0))
        c.require(np.sqrt(np.mean(e7 ** 2)) < 1.0,
                  f"heading_flight is {np.sqrt(np.mean(e7 ** 2)):.1f} deg RMS from the truth: is the magnetometer "
                  "calibrated (hard and tilted soft iron) and the declination added?")
