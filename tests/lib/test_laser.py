"""mcsensors.laser: scan simulation, the lecture's height model and its bias, robust height, lines, specs."""

import numpy as np
import pytest

from mcsensors import laser
from mcsensors.rotation import euler_to_matrix


def _random_attitude(rng, limit=0.5):
    while True:
        th, ph = rng.uniform(-limit, limit, 2)
        if np.cos(th) * np.cos(ph) > np.cos(np.pi / 4):
            return th, ph


# ---- simulation and the lecture's model -------------------------------------------------------

def test_scan_hits_the_ground_plane():
    rng = np.random.default_rng(0)
    for _ in range(10):
        h = rng.uniform(0.5, 20)
        th, ph = _random_attitude(rng)
        psi = rng.uniform(-3, 3)
        a = laser.scan_angles(np.deg2rad(30), 31)
        s = laser.simulate_scan(h, th, ph, a, psi=psi)
        R = euler_to_matrix(psi, th, ph)
        hits = np.array([0, 0, -h]) + s.rho[:, None] * (laser.ray_directions(a) @ R.T)
        np.testing.assert_allclose(hits[:, 2], 0.0, atol=1e-9)   # every return lies on the ground
        assert s.on_ground.all()


def test_lecture_model_is_exact_for_tilt_across_the_scan_plane():
    a = laser.scan_angles(np.deg2rad(40), 41)
    for plane, (th, ph) in (("xz", (0.0, 0.3)), ("yz", (0.3, 0.0))):
        s = laser.simulate_scan(4.0, th, ph, a, plane=plane)
        np.testing.assert_allclose(s.rho * np.cos(a), 4.0 / (np.cos(th) * np.cos(ph)), rtol=1e-12)
        assert laser.height_from_scan(s.rho, a, th, ph) == pytest.approx(4.0, rel=1e-12)


def test_lecture_model_is_biased_for_tilt_within_the_plane():
    a = laser.scan_angles(np.deg2rad(45), 91)
    biases = [laser.scan_model_bias(2.0, np.deg2rad(d), 0.0, a) for d in (5, 10, 20)]
    assert 0 < biases[0] < biases[1] < biases[2]
    # second order in the tilt: doubling it roughly quadruples the bias
    assert biases[1] / biases[0] == pytest.approx(4.0, rel=0.1)
    # a narrow fan is almost unbiased
    assert laser.scan_model_bias(2.0, np.deg2rad(20), 0.0, laser.scan_angles(np.deg2rad(5), 11)) < 1e-3
    # proportional to the height
    assert laser.scan_model_bias(4.0, np.deg2rad(10), 0.0, a) == pytest.approx(2 * biases[1])


def test_noise_of_the_average_falls_like_one_over_sqrt_n():
    rng = np.random.default_rng(1)
    spread = {}
    for n in (10, 160):
        a = laser.scan_angles(np.deg2rad(30), n)
        est = [laser.height_from_scan(laser.simulate_scan(3.0, 0.0, 0.1, a, noise_std=0.05, rng=rng).rho,
                                      a, 0.0, 0.1) for _ in range(400)]
        spread[n] = np.std(est)
    assert spread[10] / spread[160] == pytest.approx(4.0, rel=0.2)


def test_ray_heights_are_exact_at_any_tilt():
    rng = np.random.default_rng(2)
    a = laser.scan_angles(np.deg2rad(35), 15)
    for plane in ("xz", "yz"):
        th, ph = _random_attitude(rng)
        s = laser.simulate_scan(2.5, th, ph, a, plane=plane)
        np.testing.assert_allclose(laser.ray_heights(s.rho, a, th, ph, plane=plane), 2.5, rtol=1e-12)


def test_boxes_shorten_the_returns():
    # level scanner 3 m up, a 1 m high box from x = 0.5 to 1 m ahead
    a = laser.scan_angles(np.deg2rad(40), 161)
    s = laser.simulate_scan(3.0, 0.0, 0.0, a, obstacles=[laser.Box(0.5, 1.0, -5, 5, 1.0)])
    tan = np.tan(a)
    side = (tan > 0.5 / 3) & (tan < 0.25)          # hits the near face x = 0.5 between 2 and 3 m down
    top = (tan >= 0.25) & (tan <= 0.5)             # hits the top face, 2 m down
    np.testing.assert_array_equal(~s.on_ground, side | top)
    h_i = laser.ray_heights(s.rho, a, 0.0, 0.0)
    np.testing.assert_allclose(h_i[top], 2.0)
    np.testing.assert_allclose(s.rho[side] * np.sin(a[side]), 0.5)
    np.testing.assert_allclose(h_i[s.on_ground], 3.0)


def test_max_range_loses_returns():
    a = laser.scan_angles(np.deg2rad(60), 5)
    s = laser.simulate_scan(2.0, 0.0, 0.0, a, max_range=3.0)
    assert np.isnan(s.rho[[0, -1]]).all() and np.isfinite(s.rho[1:-1]).all()


@pytest.mark.parametrize("seed", range(4))
def test_robust_height_rejects_obstacles(seed):
    rng = np.random.default_rng(seed)
    a = laser.scan_angles(np.deg2rad(40), 81)
    th, ph = _random_attitude(rng, 0.25)
    h = rng.uniform(1, 6)
    s = laser.simulate_scan(h, th, ph, a, obstacles=laser.random_boxes(h, n=2, rng=rng), noise_std=0.01,
                            rng=rng)
    assert 0.0 < (~s.on_ground).mean() < 0.5
    assert laser.robust_height(s.rho, a, th, ph) == pytest.approx(h, abs=0.01)
    assert laser.height_from_scan(s.rho, a, th, ph) < h - 0.02          # the lecture's mean is pulled up


def test_robust_height_ignores_missing_returns():
    a = laser.scan_angles(np.deg2rad(30), 11)
    s = laser.simulate_scan(2.0, 0.1, 0.0, a)
    rho = s.rho.copy()
    rho[[0, 5]] = np.nan
    assert laser.robust_height(rho, a, 0.1, 0.0) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="no return"):
        laser.robust_height(np.full(11, np.nan), a, 0.0, 0.0)


# ---- bad input ---------------------------------------------------------------------------------

def test_scan_error_paths():
    a = laser.scan_angles(np.deg2rad(30), 5)
    with pytest.raises(ValueError, match="empty"):
        laser.laser_distance([], [])
    with pytest.raises(ValueError, match="one angle per range"):
        laser.laser_distance(np.ones(5), a[:4])
    with pytest.raises(ValueError, match="missing returns"):
        laser.laser_distance(np.r_[np.ones(4), np.nan], a)
    with pytest.raises(ValueError, match="negative"):
        laser.laser_distance(-np.ones(5), a)
    with pytest.raises(ValueError, match="tilt beyond"):
        laser.height_from_scan(np.ones(5), a, np.deg2rad(40), np.deg2rad(30))
    with pytest.raises(ValueError, match="scalars"):
        laser.height_from_scan(np.ones(5), a, np.zeros(5), np.zeros(5))
    with pytest.raises(ValueError, match="plane"):
        laser.ray_directions(a, plane="xy")
    with pytest.raises(ValueError, match="phi_max"):
        laser.scan_angles(np.pi, 5)
    # the shared wording of every rng check (mcsensors.validation.generator)
    with pytest.raises(ValueError, match=r"^rng must be a numpy\.random\.Generator, e\.g\. np\.random\.default_rng\(0\)$"):
        laser.simulate_scan(2.0, 0.0, 0.0, a, noise_std=0.1)
    laser.simulate_scan(2.0, 0.0, 0.0, a, rng=None)                 # no noise: no rng needed
    with pytest.raises(ValueError, match="reaches the scanner"):
        laser.simulate_scan(2.0, 0.0, 0.0, a, obstacles=[laser.Box(-1, 1, -1, 1, 2.5)])


# ---- lines ---------------------------------------------------------------------------------------

def test_fit_line_recovers_a_random_line():
    rng = np.random.default_rng(3)
    for _ in range(10):
        alpha, r = rng.uniform(-np.pi, np.pi), rng.uniform(0.1, 5)
        n = np.array([np.cos(alpha), np.sin(alpha)])
        s = rng.uniform(-2, 2, 50)
        pts = r * n + np.outer(s, [-n[1], n[0]]) + 0.001 * rng.standard_normal((50, 2))
        ln = laser.fit_line(pts)
        assert ln.r == pytest.approx(r, abs=0.002)
        assert abs((ln.alpha - alpha + np.pi) % (2 * np.pi) - np.pi) < 0.002
        assert ln.rms == pytest.approx(0.001, rel=0.3)
        assert ln.length == pytest.approx(np.ptp(s), abs=0.01)
        # the FitResult shape: params (alpha, r), residuals the point distances, honest 1σ
        assert ln.names == ("alpha", "r") and ln.params.tolist() == [ln.alpha, ln.r]
        np.testing.assert_allclose(ln.residuals, ln.distance(pts))
        assert ln.rms == np.sqrt(np.mean(ln.residuals ** 2)) and ln.converged
        assert abs(ln.r - r) < 5 * ln.std[1] and 0 < ln.std[0] < 1e-3


def test_line_repr_round_trip_and_old_spellings():
    import json

    pts = np.c_[np.ones(5), np.linspace(-1, 2, 5)] + [[0.001], [-0.001], [0.0], [0.002], [-0.002]]
    ln = laser.fit_line(pts, indices=np.arange(10, 15))
    assert len(repr(ln)) <= 300 and repr(ln).startswith("Line(2 params, rms=")
    back = laser.Line.from_dict(json.loads(json.dumps(ln.to_dict())))
    assert back.params.tolist() == ln.params.tolist() and back.length == ln.length
    np.testing.assert_array_equal(back.start, ln.start)
    np.testing.assert_array_equal(back.distance(pts), ln.distance(pts))
    with pytest.warns(DeprecationWarning, match=r"use fit_line\(points, indices="):
        old = laser.fit_line(pts, np.arange(10, 15))
    assert old.indices.tolist() == ln.indices.tolist() and old.params.tolist() == ln.params.tolist()
    with pytest.warns(DeprecationWarning, match=r"use ray_directions\(angles, plane='yz'\)"):
        np.testing.assert_array_equal(laser.ray_directions([0.3], "yz"), laser.ray_directions([0.3], plane="yz"))


def test_fit_line_errors():
    with pytest.raises(ValueError, match="at least 2"):
        laser.fit_line([[1.0, 2.0]])
    with pytest.raises(ValueError, match="coincide"):
        laser.fit_line([[1.0, 2.0], [1.0, 2.0]])
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        laser.fit_line(np.ones((4, 3)))


def test_split_and_merge_finds_the_walls_of_a_box_room():
    # a 4 m x 3 m room scanned from (1, 1), 360 rays
    a = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    d = np.array([np.cos(a), np.sin(a)]).T
    walls = [(np.array([1.0, 0.0]), 3.0), (np.array([-1.0, 0.0]), 1.0),
             (np.array([0.0, 1.0]), 2.0), (np.array([0.0, -1.0]), 1.0)]
    rho = np.min([np.where(d @ n > 1e-9, r / np.where(d @ n > 1e-9, d @ n, 1), np.inf) for n, r in walls], axis=0)
    pts = laser.polar_to_cartesian(rho, a)
    lines = laser.split_and_merge(pts, threshold=0.02, gap=0.5, min_points=5, closed=True)
    assert len(lines) == 4
    got = sorted((round(ln.r, 6), round(float(np.degrees(ln.alpha))) % 360) for ln in lines)
    assert got == [(1.0, 180), (1.0, 270), (2.0, 90), (3.0, 0)]


def test_split_and_merge_joins_a_wall_across_an_occlusion():
    y = np.linspace(-1, 1, 41)
    pts = np.c_[np.full(41, 2.0), y]
    pts[15:25, 0] = 1.0                           # an object in front of the wall
    lines = laser.split_and_merge(pts, threshold=0.02, gap=0.3, min_points=5)
    wall = lines[0]
    assert wall.r == pytest.approx(2.0) and len(wall.indices) == 31


def test_ransac_line_ignores_outliers():
    rng = np.random.default_rng(4)
    x = np.linspace(-1, 1, 60)
    pts = np.c_[x, 1.0 + 0.002 * rng.standard_normal(60)]
    out = rng.choice(60, 20, replace=False)
    pts[out, 1] += rng.uniform(-0.8, -0.1, 20)
    ln, inl = laser.ransac_line(pts, threshold=0.01, rng=rng)
    assert ln.r == pytest.approx(1.0, abs=0.002)
    assert not inl[out].any() and inl.sum() == 40
    with pytest.raises(ValueError, match="rng"):
        laser.ransac_line(pts, rng=None)


def test_real_scan_has_a_wall_half_a_metre_away():
    from mcsensors import datasets

    s = datasets.load_scan_360()
    pts = laser.polar_to_cartesian(s.ranges, s.angles)
    lines = laser.split_and_merge(pts, threshold=0.02, gap=0.1, min_points=5, closed=True)
    wall = lines[0]
    assert len(wall.indices) >= 25 and wall.length > 0.8
    assert wall.r == pytest.approx(0.53, abs=0.01) and abs(np.degrees(wall.alpha)) < 5
    assert wall.rms < 0.005


# ---- specifications -----------------------------------------------------------------------------

def test_vlp16_numbers():
    v = laser.VLP16
    assert v.vertical_resolution() == pytest.approx(2.0)
    assert v.points_per_revolution(10.0) == pytest.approx(30000)
    assert v.horizontal_resolution(10.0) == pytest.approx(0.192)      # data sheet: 0.1–0.4°
    assert v.horizontal_resolution(5.0) == pytest.approx(0.096)
    assert v.horizontal_resolution(20.0) == pytest.approx(0.384)
    dh, dv = v.point_spacing(50.0, 10.0)
    assert dh == pytest.approx(0.168, abs=1e-3) and dv == pytest.approx(1.745, abs=1e-3)
    with pytest.raises(ValueError, match="5.0–20.0 Hz"):
        v.points_per_revolution(30.0)
