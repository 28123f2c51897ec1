"""Hidden checks of assignment 06 (instructors' edition only; see mcsensors_instructor.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.
"""

import numpy as np

from mcsensors import datasets, laser
from mcsensors_instructor.verdicts import check

ANGLES = laser.scan_angles(np.deg2rad(40.0), 81)
# the data sets the notebook draws with grading.seed(name, default)
SEEDS = ("scene",)
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library
FORBIDDEN = {"laser": ("height_from_scan", "laser_distance", "scan_model_bias", "ray_heights", "robust_height",
                      "polar_to_cartesian", "fit_line", "split_and_merge", "ransac_line")}


def make_scene(rng):
    """A scene like the notebook's ``make_scene`` (same calls), drawn from ``rng``."""
    h = rng.uniform(1.0, 6.0)
    theta, phi = rng.uniform(-0.25, 0.25, 2)
    s = laser.simulate_scan(h, theta, phi, ANGLES, obstacles=laser.random_boxes(h, n=2, rng=rng),
                            noise_std=0.01, rng=rng)
    rho = s.rho.copy()
    rho[rng.random(len(rho)) < 0.05] = np.nan        # a few lost returns
    return rho, theta, phi, h



def _float(c, got):
    """``float(got)``, as the old test took it (a one-element array is a number too)."""
    return float(np.asarray(got, dtype=float)) if c.judging else got


@check("06-t1-tests")
def t1(c):
    r = c.rng()
    for _ in range(5):
        th, ph = r.uniform(-0.4, 0.4, 2)
        ang = laser.scan_angles(r.uniform(0.1, 0.8), int(r.integers(5, 100)))
        s = laser.simulate_scan(r.uniform(0.5, 10), th, ph, ang, noise_std=0.02, rng=r)
        got = c.call("height_from_scan", s.rho, ang, th, ph)
        want = laser.height_from_scan(s.rho, ang, th, ph, max_tilt=np.pi / 2 - 1e-6)
        c.close("height_from_scan(rho, angles, theta, phi)", got, want, rtol=1e-9)
    for args in (([], []), (np.ones(4), np.zeros(3))):
        ok = c.raises("height_from_scan", *args, 0.0, 0.0)
        c.require(ok, f"height_from_scan should raise ValueError for rho of length {len(args[0])} "
                      f"and angles of length {len(args[1])}")


@check("06-t2-tests")
def t2(c):
    r = c.rng()
    for _ in range(5):
        h, th, pm, n = r.uniform(0.5, 8), r.uniform(-0.4, 0.4), r.uniform(0.1, 0.8), int(r.integers(3, 150))
        got = _float(c, c.call("model_bias", h, th, pm, n))
        want = laser.scan_model_bias(h, th, 0.0, laser.scan_angles(pm, n))
        c.close("model_bias(h, theta, phi_max, n)", got, want, atol=1e-9, rtol=1e-7)
    # the standard deviation against a Monte Carlo estimate
    ang = laser.scan_angles(0.6, 12)
    rho0 = laser.simulate_scan(3.0, 0.1, -0.2, ang).rho
    noisy = rho0 + 0.05 * r.standard_normal((20000, len(ang)))
    est = np.cos(0.1) * np.cos(-0.2) * np.mean(noisy * np.cos(ang), axis=1)
    got_s = _float(c, c.call("height_std", 12, 0.05, 0.6, 0.1, -0.2))
    c.close("height_std(12, 0.05, 0.6, 0.1, -0.2)", got_s, np.std(est), rtol=0.03)
    a45 = laser.scan_angles(np.deg2rad(45), 91)
    c.close("bias_10deg", c.value("bias_10deg"), laser.scan_model_bias(2.0, np.deg2rad(10), 0.0, a45), rtol=1e-6)

    def cn(n):
        return np.sqrt(np.sum(np.cos(laser.scan_angles(np.deg2rad(30), n)) ** 2)) / n

    c.close("std_ratio", c.value("std_ratio"), cn(10) / cn(160), rtol=1e-6)


@check("06-t3-tests")
def t3(c):
    got, truth = [], []
    for k in range(20):
        rho, th, ph, h = make_scene(c.rng(f"scene{k}"))
        got.append(c.call("robust_height", rho, ANGLES, th, ph))
        truth.append(h)
    if c.judging:
        errs = np.array([_float(c, g) for g in got]) - np.array(truth)
        c.require(np.isfinite(errs).all(), "robust_height returned NaN or inf on a test scene")
        worst = int(np.argmax(np.abs(errs)))
        c.require(np.abs(errs).max() < 0.02, f"{np.sum(np.abs(errs) >= 0.02)} of 20 test scenes are off by 2 cm or "
                                             f"more (worst {100 * errs[worst]:+.1f} cm)")


def _wrap(a):
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi


def real_walls(c):
    """The real 360° scan and its five longest walls (split and merge, as in the lecture): for each, its
    Hesse line ``(r, alpha)`` and the centre and half-width of the angles of its returns."""
    def make():
        s = datasets.load_scan_360()
        lines = laser.split_and_merge(laser.polar_to_cartesian(s.ranges, s.angles), threshold=0.02, gap=0.1,
                                      min_points=5, closed=True)
        walls = []
        for ln in lines[:5]:
            a = s.angles[ln.indices]
            mid = float(np.angle(np.mean(np.exp(1j * a))))
            walls.append((ln.r, ln.alpha, mid, float(np.max(np.abs(_wrap(a - mid))))))
        return s.angles, s.ranges, walls
    return c.cached("scan_360", make)


def _judge_wall(c, what, got, r_want, alpha_want):
    if not c.judging:
        return
    g = np.asarray(got, dtype=float).ravel()
    c.require(g.shape == (2,) and np.isfinite(g).all(), f"{what} should return two numbers (r, alpha), got {got!r}")
    dr, da = g[0] - r_want, float(_wrap(g[1] - alpha_want))
    c.require(abs(dr) <= 0.01 and abs(np.degrees(da)) <= 2.0,
              f"{what} gave r = {g[0]:.3f} m, alpha = {np.degrees(g[1]):.1f}°; the wall there is at "
              f"r = {r_want:.3f} m, alpha = {np.degrees(alpha_want):.1f}° (within 1 cm and 2°)")


@check("06-t4-tests")
def t4(c):
    ang, rho, walls = real_walls(c)
    r = c.rng()
    # the front sector holds a box in front of the wall: its wall is the longest one
    _judge_wall(c, "front_wall", c.value("front_wall"), walls[0][0], walls[0][1])
    for k in r.permutation(len(walls))[:4]:
        w_r, w_alpha, mid, half = walls[k]
        # the scan turned by a random angle, and a sector a little wider than the wall: a few returns of the
        # neighbouring walls or objects come in
        turn = r.uniform(-np.pi, np.pi)
        a = np.mod(ang + turn, 2 * np.pi)
        sector = (float(_wrap(mid + turn)), half + np.deg2rad(r.uniform(6.0, 10.0)))
        got = c.call("fit_wall", a, rho, sector)
        _judge_wall(c, f"fit_wall(angles turned by {np.degrees(turn):.0f}°, ranges, "
                       f"({np.degrees(sector[0]):.0f}° ± {np.degrees(sector[1]):.0f}°))",
                    got, w_r, float(_wrap(w_alpha + turn)))
    empty = (float(np.mean(ang[:2])), 1e-4)       # between the first two returns: no return in it
    ok = c.raises("fit_wall", ang, rho, empty)
    c.require(ok, "fit_wall should raise ValueError when the sector holds fewer than 3 returns")
