"""mcsensors.camera: the pinhole model, distortion, Zhang's method and the OpenCV pipeline."""

import json
import warnings

import cv2
import numpy as np
import pytest

from mcsensors import camera, datasets
from mcsensors.optimize import ConvergenceWarning
from mcsensors.results import FitResult

K0 = camera.intrinsic_matrix(alpha_x=540.0, alpha_y=530.0, u_0=330.0, v_0=245.0)
DIST0 = np.array([-0.25, 0.08, 0.001, -0.0008, -0.02])
BOARD = camera.board_points(pattern_size=(9, 6), square_size=0.025)


def random_views(rng, n=8, K=K0, dist=DIST0, noise=0.1, board=BOARD):
    """Simulated detections of a board seen from n well-spread tilted poses."""
    obj, img, poses = [], [], []
    while len(obj) < n:
        axis = rng.normal(size=3)
        axis[2] *= 0.3
        rvec = rng.uniform(0.2, 0.6) * axis / np.linalg.norm(axis)
        R = camera.rotation_matrix(rvec)
        centre = board.mean(axis=0)
        T = -R @ centre + [rng.uniform(-0.04, 0.04), rng.uniform(-0.03, 0.03), rng.uniform(0.35, 0.6)]
        uv = camera.project(board, K, R_ce=rvec, T_ce=T, dist=dist)
        if not ((uv > 5).all() and (uv[:, 0] < 635).all() and (uv[:, 1] < 475).all()):
            continue
        obj.append(board)
        img.append(uv + rng.normal(0, noise, uv.shape))
        poses.append((rvec, T))
    return obj, img, poses


@pytest.fixture(scope="module")
def real():
    data = datasets.load_opencv_left_9x6()
    det = camera.detect_corners(data.paths, pattern_size=data.pattern_size)
    return data, det


# ---- the measurement model ----------------------------------------------------------------

def test_intrinsic_matrix_is_the_lectures():
    K = camera.intrinsic_matrix(f=4e-3, dX=5e-6, dY=4e-6, u_0=320, v_0=240)
    np.testing.assert_allclose(K, [[800, 0, 320], [0, 1000, 240], [0, 0, 1]])
    np.testing.assert_allclose(camera.intrinsic_matrix(alpha_x=800, alpha_y=1000, u_0=320, v_0=240), K)


def test_three_transforms_equal_project():
    rng = np.random.default_rng(0)
    P_e = rng.uniform(-1, 1, (20, 3)) + [0, 0, 1]
    R, T = camera.rotation_matrix([0.1, -0.2, 0.3]), np.array([0.1, 0.2, 3.0])
    f, dX, dY, u0, v0 = 6e-3, 5e-6, 6e-6, 310.0, 250.0
    P_c = camera.earth_to_camera(P_e, R, T)
    P_i = camera.camera_to_image(P_c, f)
    uv = camera.image_to_pixels(P_i, dX, dY, u0, v0)
    K = camera.intrinsic_matrix(f=f, dX=dX, dY=dY, u_0=u0, v_0=v0)
    np.testing.assert_allclose(camera.project(P_e, K, R_ce=R, T_ce=T), uv, rtol=1e-12)
    # homogeneous form: s [u v 1] = K [R T] [P 1], s = P_z_c
    s_uv1 = (K @ np.c_[R, T] @ np.c_[P_e, np.ones(20)].T).T
    np.testing.assert_allclose(s_uv1[:, 2], P_c[:, 2])
    np.testing.assert_allclose(s_uv1[:, :2] / s_uv1[:, 2:], uv, rtol=1e-12)


def test_closer_camera_larger_image():
    # a 10 cm bar at depth z images as alpha * 0.1 / z pixels
    bar = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    lengths = [np.ptp(camera.project(bar, K0, T_ce=[0, 0, z])[:, 0]) for z in (0.5, 1.0, 2.0)]
    np.testing.assert_allclose(lengths, [108.0, 54.0, 27.0])


def test_project_matches_opencv():
    rng = np.random.default_rng(1)
    P = rng.uniform(-0.3, 0.3, (50, 3))
    rvec, tvec = np.array([0.2, -0.3, 0.1]), np.array([0.05, -0.02, 1.2])
    ours = camera.project(P, K0, R_ce=rvec, T_ce=tvec, dist=DIST0)
    theirs, _ = cv2.projectPoints(P, rvec, tvec, K0, DIST0)
    np.testing.assert_allclose(ours, theirs.reshape(-1, 2), atol=1e-9)


def test_distort_matches_opencv_and_undistort_inverts():
    rng = np.random.default_rng(2)
    x = rng.uniform(-0.6, 0.6, (200, 2))
    ours = camera.distort(x, DIST0)
    theirs, _ = cv2.projectPoints(np.c_[x, np.ones(200)], np.zeros(3), np.zeros(3), np.eye(3), DIST0)
    np.testing.assert_allclose(ours, theirs.reshape(-1, 2), atol=1e-12)
    np.testing.assert_allclose(camera.undistort(ours, DIST0), x, atol=1e-10)


def test_undistort_points_matches_opencv():
    rng = np.random.default_rng(3)
    uv = rng.uniform([0, 0], [640, 480], (300, 2))
    ours = camera.undistort_points(uv, K0, DIST0)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)
    theirs = cv2.undistortPoints(uv.reshape(-1, 1, 2), K0, DIST0, None, K0, criteria=crit).reshape(-1, 2)
    np.testing.assert_allclose(ours, theirs, atol=1e-6)


def test_undistort_image_matches_opencv(real):
    data, _ = real
    img = cv2.imread(str(data.paths[0]), cv2.IMREAD_GRAYSCALE)
    K, d = data.reference["K"], data.reference["dist"]
    ours = camera.undistort_image(img, K, d).astype(int)
    theirs = cv2.undistort(img, K, d).astype(int)
    assert ours.shape == img.shape
    assert np.mean(np.abs(ours - theirs)) < 0.5
    # undistortion straightens the board: a homography now fits the corners better
    uv = camera.find_corners(img)
    H = camera.homography(BOARD, uv)
    uv_u = camera.undistort_points(uv, K, d)
    Hu = camera.homography(BOARD, uv_u)

    def fit(H, uv):
        p = np.c_[BOARD[:, :2], np.ones(len(BOARD))] @ H.T
        return np.sqrt(np.mean(np.sum((p[:, :2] / p[:, 2:] - uv) ** 2, axis=1)))

    assert fit(Hu, uv_u) < 0.5 * fit(H, uv)


def test_zero_distortion_is_the_identity():
    x = np.array([[0.3, -0.2]])
    np.testing.assert_array_equal(camera.distort(x, None), x)
    np.testing.assert_array_equal(camera.undistort(x, [0, 0]), x)


# ---- error paths of the model -------------------------------------------------------------

def test_point_behind_camera_raises_or_gives_nan():
    P = [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]
    with pytest.raises(ValueError, match="not in front of the camera"):
        camera.project(P, K0)
    uv = camera.project(P, K0, behind="nan")
    assert np.isfinite(uv[0]).all() and np.isnan(uv[1]).all()


def test_transposed_K_is_refused():
    with pytest.raises(ValueError, match="transposed"):
        camera.project([[0.0, 0.0, 1.0]], K0.T)


@pytest.mark.parametrize("bad", [np.zeros((5, 2)), [[0.0, np.nan, 1.0]], "abc"])
def test_bad_points_raise(bad):
    with pytest.raises(ValueError):
        camera.project(bad, K0)


def test_intrinsic_matrix_needs_one_parametrisation():
    with pytest.raises(ValueError, match="either"):
        camera.intrinsic_matrix(u_0=0, v_0=0)
    with pytest.raises(ValueError, match="either"):
        camera.intrinsic_matrix(u_0=0, v_0=0, alpha_x=1, alpha_y=1, f=1e-3, dX=1e-6, dY=1e-6)
    with pytest.raises(ValueError, match="positive"):
        camera.intrinsic_matrix(u_0=0, v_0=0, f=1e-3, dX=0, dY=1e-6)


def test_bad_distortion_and_rotation():
    with pytest.raises(ValueError, match="dist"):
        camera.distort([[0.1, 0.1]], [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="rotation"):
        camera.rotation_matrix(np.diag([1.0, 1.0, -1.0]))


def test_undistort_outside_the_model_raises():
    # k1 = -1: x (1 - r^2) has its maximum at r = 1/sqrt(3) (0.385); beyond it no inverse exists
    with pytest.raises(ValueError, match="did not converge"):
        camera.undistort([[0.5, 0.0]], [-1.0, 0.0])


# ---- Zhang's method, piece by piece -------------------------------------------------------

def _transfer_rms(H, X, x):
    p = np.c_[X[:, :2], np.ones(len(X))] @ H.T
    return np.sqrt(np.mean(np.sum((p[:, :2] / p[:, 2:] - x) ** 2, axis=1)))


def test_homography_matches_opencv_on_noisy_points():
    # cv2.findHomography(method=0) is the same normalised DLT followed by a few LM steps on the
    # transfer error; the DLT alone is within a hair of it.
    rng = np.random.default_rng(4)
    obj, img, _ = random_views(rng, n=3, dist=None, noise=0.3)
    for o, i in zip(obj, img):
        ours = camera.homography(o, i)
        theirs, _ = cv2.findHomography(o[:, :2], i, 0)
        theirs = theirs / theirs[2, 2]
        assert _transfer_rms(ours, o, i) < 1.01 * _transfer_rms(theirs, o, i)
        np.testing.assert_allclose(ours, theirs, rtol=0.01, atol=0.01 * np.abs(theirs).max())


def test_homography_recovers_exact_one():
    rng = np.random.default_rng(5)
    H = np.array([[1.5, 0.2, 300], [-0.1, 1.2, 200], [1e-4, 3e-4, 1.0]])
    X = rng.uniform(0, 1, (10, 2))
    x = np.c_[X, np.ones(10)] @ H.T
    np.testing.assert_allclose(camera.homography(X, x[:, :2] / x[:, 2:]), H, rtol=1e-9)


def test_homography_error_paths():
    with pytest.raises(ValueError, match="at least 4"):
        camera.homography([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]])
    line = [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]]
    with pytest.raises(ValueError, match="collinear"):
        camera.homography(line, line)
    with pytest.raises(ValueError, match="plane Z = 0"):
        camera.homography([[0, 0, 1.0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.zeros((4, 2)))


@pytest.mark.parametrize("seed", range(3))
def test_closed_form_recovers_random_K_with_skew(seed):
    rng = np.random.default_rng(seed)
    K = np.array([[rng.uniform(300, 1500), rng.uniform(-2, 2), rng.uniform(200, 400)],
                  [0, rng.uniform(300, 1500), rng.uniform(150, 300)], [0, 0, 1.0]])
    Hs = []
    for _ in range(4):
        R = camera.rotation_matrix(rng.normal(0, 0.4, 3))
        Hs.append(rng.uniform(0.5, 2) * K @ np.c_[R[:, :2], [0.1, -0.1, 1.0]])
    np.testing.assert_allclose(camera.intrinsics_from_homographies(Hs), K, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(camera.intrinsics_from_homographies(Hs, (640, 480)), K, rtol=1e-7, atol=1e-7)
    b = np.linalg.inv(K).T @ np.linalg.inv(K)
    b = b[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]
    for H in Hs:
        np.testing.assert_allclose(camera.zhang_constraints(H) @ b, 0, atol=1e-12 * np.abs(H).max() ** 2)


def test_fronto_parallel_views_cannot_calibrate():
    Hs = [K0 @ np.c_[camera.rotation_matrix([0, 0, a])[:, :2], [0.1 * a, 0.0, 0.5 + a]]
          for a in (0.0, 0.5, 1.0, 1.5)]
    V = np.vstack([camera.zhang_constraints(H) for H in Hs])
    assert np.linalg.matrix_rank(V / np.abs(V).max(), tol=1e-10) == 2
    with pytest.raises(ValueError, match="fronto-parallel"):
        camera.intrinsics_from_homographies(Hs, (640, 480))


def test_closed_form_needs_three_views():
    with pytest.raises(ValueError, match="at least 3"):
        camera.intrinsics_from_homographies([np.eye(3), np.eye(3)])


def test_extrinsics_from_homography_recovers_pose():
    rng = np.random.default_rng(6)
    for _ in range(5):
        R0 = camera.rotation_matrix(rng.normal(0, 0.5, 3))
        T0 = np.r_[rng.normal(0, 0.1, 2), rng.uniform(0.3, 2)]
        R, T = camera.extrinsics_from_homography(-3.0 * K0 @ np.c_[R0[:, :2], T0], K0)
        np.testing.assert_allclose(R, R0, atol=1e-10)
        np.testing.assert_allclose(T, T0, atol=1e-10)


# ---- Zhang's method, whole, and against OpenCV --------------------------------------------

@pytest.mark.parametrize("seed", range(3))
def test_zhang_recovers_random_ground_truth(seed):
    rng = np.random.default_rng(10 + seed)
    K = camera.intrinsic_matrix(alpha_x=rng.uniform(400, 800), alpha_y=rng.uniform(400, 800),
                                u_0=rng.uniform(300, 340), v_0=rng.uniform(220, 260))
    dist = np.r_[rng.uniform(-0.3, 0.1), rng.uniform(-0.05, 0.1), rng.normal(0, 1e-3, 2), 0.0]
    obj, img, poses = random_views(rng, n=10, K=K, dist=dist, noise=0.1)
    cal = camera.zhang(obj, img, (640, 480))
    truth = np.r_[K[0, 0], K[1, 1], K[0, 2], K[1, 2], dist]
    est = np.r_[cal.fx, cal.fy, cal.cx, cal.cy, cal.dist]
    free = np.isfinite(cal.std)
    assert free.all()
    assert (np.abs(est - truth) < 6 * cal.std + 1e-9).all(), (est - truth) / cal.std
    # 0.1 px of noise per coordinate: the RMS of 2-D errors is 0.1·√2·√(1 − parameters/residuals)
    n_res, n_par = 2 * 54 * 10, 4 + 5 + 6 * 10
    assert cal.rms == pytest.approx(0.1 * np.sqrt(2) * np.sqrt(1 - n_par / n_res), rel=0.1)
    for k, (rvec, T) in enumerate(poses):
        np.testing.assert_allclose(cal.tvecs[k], T, atol=2e-3)
    assert cal.method == "zhang" and cal.used == [f"view {k}" for k in range(10)]


def test_zhang_agrees_with_opencv_on_simulated_data():
    rng = np.random.default_rng(20)
    obj, img, _ = random_views(rng, n=8)
    for kw in ({}, {"fix_aspect_ratio": True}, {"n_dist": 2}, {"n_dist": 0}):
        z = camera.zhang(obj, img, (640, 480), **kw)
        c = camera.calibrate_opencv(obj, img, (640, 480), **kw)
        np.testing.assert_allclose(z.K, c.K, rtol=1e-5)
        np.testing.assert_allclose(z.dist, c.dist, rtol=1e-3, atol=1e-5)
        np.testing.assert_allclose(z.per_view_rms, c.per_view_rms, rtol=1e-4)
        np.testing.assert_allclose(z.std, c.std, rtol=0.02, atol=1e-9)
        assert z.rms == pytest.approx(c.rms, rel=1e-5)
    assert z.dist.tolist() == [0, 0, 0, 0, 0]


def test_own_lm_and_minpack_agree():
    rng = np.random.default_rng(22)
    obj, img, _ = random_views(rng, n=6)
    a = camera.zhang(obj, img, (640, 480), solver="lm")
    b = camera.zhang(obj, img, (640, 480), solver="minpack")
    np.testing.assert_allclose(a.K, b.K, rtol=1e-6)
    np.testing.assert_allclose(a.dist, b.dist, rtol=1e-4, atol=1e-7)
    assert a.rms == pytest.approx(b.rms, rel=1e-8)
    with pytest.raises(ValueError, match="solver"):
        camera.zhang(obj, img, (640, 480), solver="gauss")


def test_result_residuals_agree_with_rms():
    rng = np.random.default_rng(21)
    obj, img, _ = random_views(rng, n=5)
    cal = camera.zhang(obj, img, (640, 480))
    r = [cal.view_residuals(k) for k in range(5)]
    np.testing.assert_allclose([np.sqrt(np.mean(np.sum(e ** 2, axis=1))) for e in r], cal.per_view_rms)
    assert cal.residuals.shape == (5 * 54, 2)
    np.testing.assert_array_equal(np.vstack(r), cal.residuals)
    np.testing.assert_allclose(cal.view_residuals(-1), cal.reproject(4) - cal.image_points[4], atol=1e-9)
    assert cal.rms == pytest.approx(np.sqrt(np.mean(np.sum(np.vstack(r) ** 2, axis=1))))
    with pytest.raises(IndexError, match="5 views"):
        cal.view_residuals(5)


def test_calibration_is_a_fit_result():
    rng = np.random.default_rng(23)
    obj, img, _ = random_views(rng, n=5)
    for cal in (camera.zhang(obj, img, (640, 480), n_dist=2),
                camera.calibrate_opencv(obj, img, (640, 480), n_dist=2)):
        assert isinstance(cal, FitResult) and cal.names == camera.STD_NAMES
        np.testing.assert_array_equal(cal.params, np.r_[cal.fx, cal.fy, cal.cx, cal.cy, cal.dist])
        np.testing.assert_array_equal(cal.K, [[cal.fx, 0, cal.cx], [0, cal.fy, cal.cy], [0, 0, 1]])
        # p1 p2 k3 held at zero: no 1σ, no covariance
        assert np.isinf(cal.std[6:]).all() and np.isfinite(cal.std[:6]).all()
        assert np.isnan(cal.covariance[6:]).all() and np.isnan(cal.covariance[:, 6:]).all()
        C = cal.covariance[:6, :6]
        np.testing.assert_allclose(C, C.T, rtol=1e-12, atol=0)
        np.testing.assert_allclose(np.sqrt(np.diag(C)), cal.std[:6], rtol=1e-9)
        assert cal.converged and cal.passed and cal.message == ""
        text = repr(cal)
        assert len(text) <= 300 and text.startswith("CameraCalibration(9 params, rms=") and " px" in text
        back = camera.CameraCalibration.from_dict(json.loads(json.dumps(cal.to_dict())))
        np.testing.assert_array_equal(back.K, cal.K)
        np.testing.assert_array_equal(back.dist, cal.dist)
        assert back.image_size == (640, 480) and back.method == cal.method
        assert np.isinf(back.std[6:]).all() and back.std[0] == cal.std[0]
        assert back.to_dict()["params"] == cal.to_dict()["params"]
    # the two fits of the same data: OpenCV's covariance is scaled to its 1σ, its correlation is Zhang's
    z, c = (camera.zhang(obj, img, (640, 480)), camera.calibrate_opencv(obj, img, (640, 480)))
    np.testing.assert_allclose(c.correlation, z.correlation, atol=1e-3)
    assert c.rms == pytest.approx(np.sqrt(np.mean(np.sum(c.residuals ** 2, axis=1))), rel=1e-15)


def test_non_convergence_warns():
    rng = np.random.default_rng(24)
    obj, img, _ = random_views(rng, n=4)
    with pytest.warns(ConvergenceWarning, match="Zhang's calibration: lm stopped after 2 evaluations"):
        cal = camera.zhang(obj, img, (640, 480), max_iter=1)
    assert not cal.converged and not cal.passed and cal.message == "the iteration limit max_iter=1 was reached"
    assert "NOT converged" in repr(cal)
    with pytest.warns(RuntimeWarning):               # what the old warning was, still caught
        camera.zhang(obj, img, (640, 480), max_iter=1)
    # MINPACK's status is no longer ignored (here it converges within max_iter * (n + 1) evaluations)
    cal = camera.zhang(obj, img, (640, 480), solver="minpack", max_iter=1)
    assert cal.converged and cal.iterations <= 34


# ---- the old spellings (one release, with a warning) ----------------------------------------------

def test_old_keywords_and_positional_options_warn_and_still_work():
    P = np.array([[0.1, -0.05, 0.3], [0.0, 0.1, -0.2]])
    rvec, tvec = np.array([0.2, -0.1, 0.05]), np.array([0.0, 0.0, 2.0])
    want = camera.project(P, K0, R_ce=rvec, T_ce=tvec, dist=DIST0)
    with pytest.warns(DeprecationWarning, match=r"mcsensors: project\(R=\) .*use project\(R_ce=\)"):
        np.testing.assert_array_equal(camera.project(P, K0, R=rvec, T_ce=tvec, dist=DIST0), want)
    with pytest.warns(DeprecationWarning, match=r"use project\(P_e, K, R_ce="):
        np.testing.assert_array_equal(camera.project(P, K0, rvec, tvec, DIST0), want)
    with pytest.warns(DeprecationWarning, match=r"use earth_to_camera\(T_ce=\)"):
        np.testing.assert_array_equal(camera.earth_to_camera(P, rvec, T=tvec), camera.earth_to_camera(P, rvec, tvec))
    with pytest.warns(DeprecationWarning, match="behind='nan'"):
        assert np.isnan(camera.camera_to_image([[0, 0, -1.0]], 1e-3, "nan")).all()
    x = camera.distort([[0.3, -0.2]], DIST0)
    with pytest.warns(DeprecationWarning, match="iterations=50"):
        np.testing.assert_array_equal(camera.undistort(x, DIST0, 50), camera.undistort(x, DIST0, iterations=50))
    uv = camera.project(P[:1], K0, T_ce=tvec)
    K2 = camera.intrinsic_matrix(alpha_x=400.0, alpha_y=400.0, u_0=320.0, v_0=240.0)
    with pytest.warns(DeprecationWarning, match="new_K="):
        np.testing.assert_array_equal(camera.undistort_points(uv, K0, DIST0, K2),
                                      camera.undistort_points(uv, K0, DIST0, new_K=K2))
    with pytest.warns(DeprecationWarning, match="new_K="):
        camera.undistort_image(np.zeros((8, 8), np.uint8), K2, [0.1], K2)
    with pytest.warns(DeprecationWarning, match=r"use board_points\(.*pattern_size=\(3, 2\), square_size=0.1\)"):
        np.testing.assert_array_equal(camera.board_points((3, 2), 0.1),
                                      camera.board_points(pattern_size=(3, 2), square_size=0.1))
    blank = np.full((60, 80), 128, np.uint8)
    with pytest.warns(DeprecationWarning, match=r"find_corners\(image, pattern_size=\(4, 3\)\)"):
        assert camera.find_corners(blank, (4, 3)) is None
    with pytest.warns(DeprecationWarning, match=r"detect_corners\(images, pattern_size="):
        with pytest.raises(ValueError, match="no chessboard"):
            camera.detect_corners([blank], (4, 3))
    with pytest.warns(DeprecationWarning, match=r"calibrate_chessboard\(images, pattern_size=\(4, 3\), square_size=0.1\)"):
        with pytest.raises(ValueError, match="no chessboard"):
            camera.calibrate_chessboard([blank], (4, 3), 0.1)
    tex, origin = camera.chessboard_texture((3, 2), 10)
    with pytest.warns(DeprecationWarning, match=r"use render_planar_target\(R_ce=\)"):
        old = camera.render_planar_target(tex, 0.001, origin, K0, R=rvec, T_ce=[0, 0, 0.5], image_size=(64, 48),
                                          rng=np.random.default_rng(0))
    new = camera.render_planar_target(tex, 0.001, origin, K0, rvec, [0, 0, 0.5], (64, 48), rng=np.random.default_rng(0))
    np.testing.assert_array_equal(old, new)
    with pytest.raises(TypeError, match="both"):
        camera.project(P, K0, R=rvec, R_ce=rvec)


def test_old_result_attributes_warn_and_keep_their_values():
    rng = np.random.default_rng(25)
    obj, img, _ = random_views(rng, n=4)
    cal = camera.zhang(obj, img, (640, 480), n_dist=2)
    with pytest.warns(DeprecationWarning, match=r"residuals\(view\) .*use CameraCalibration.view_residuals\(view\)"):
        np.testing.assert_array_equal(cal.residuals(2), cal.view_residuals(2))
    with pytest.warns(DeprecationWarning, match="use CameraCalibration.std"):
        old = cal.std_intrinsics
    np.testing.assert_array_equal(old, np.where(np.isinf(cal.std), 0.0, cal.std))   # 0 for fixed, as before
    assert old[6:].tolist() == [0, 0, 0]
    with pytest.warns(DeprecationWarning, match=r"use CameraCalibration.to_dict\(\)"):
        d = cal.as_dict()
    assert list(d) == ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "rms"]
    assert d["fx"] == cal.fx and d["rms"] == cal.rms and d["k3"] == 0.0


# ---- real data ----------------------------------------------------------------------------

def test_loader(real):
    data, _ = real
    assert len(data.paths) == 13 and "left10.jpg" not in data.names
    assert data.pattern_size == (9, 6) and data.square_size == 0.025 and data.image_size == (640, 480)
    assert data.reference["per_view_rms"].shape == (13,) and data.reference["flags"] == 2


def test_opencv_pipeline_reproduces_the_published_calibration(real):
    data, _ = real
    ref = data.reference
    cal = camera.calibrate_chessboard(data.paths, fix_aspect_ratio=True)
    assert cal.used == data.names and cal.rejected == []
    np.testing.assert_allclose(cal.K, ref["K"], rtol=1e-3)
    np.testing.assert_allclose(cal.dist[:2], ref["dist"][:2], atol=0.01)
    assert cal.rms == pytest.approx(ref["rms"], abs=0.03)
    assert np.argmax(cal.per_view_rms) == np.argmax(ref["per_view_rms"]) == 1   # left02, small and far
    assert cal.std.shape == (9,) and (cal.std[:4] > 0).all()
    assert cal.rvecs.shape == cal.tvecs.shape == (13, 3)
    np.testing.assert_allclose(cal.tvecs, ref["tvecs"], atol=5e-3)


def test_zhang_and_opencv_agree_on_real_corners(real):
    _, det = real
    obj = [BOARD] * len(det.image_points)
    z = camera.zhang(obj, det.image_points, det.image_size, names=det.used)
    c = camera.calibrate_opencv(obj, det.image_points, det.image_size, names=det.used)
    assert z.rms == pytest.approx(c.rms, rel=0.01)
    assert z.fx == pytest.approx(c.fx, rel=0.01) and z.fy == pytest.approx(c.fy, rel=0.01)
    # in fact far closer than the 1 % target
    np.testing.assert_allclose(z.K, c.K, rtol=1e-5)
    np.testing.assert_allclose(z.per_view_rms, c.per_view_rms, rtol=1e-4)


def test_chessboard_pipeline_accepts_arrays_and_zhang(real):
    data, _ = real
    imgs = [cv2.imread(str(p)) for p in data.paths[:5]]          # BGR arrays
    cal = camera.calibrate_chessboard(imgs, method="zhang", n_dist=2)
    assert cal.used == [f"image {k}" for k in range(5)] and cal.method == "zhang"
    assert cal.fx == pytest.approx(536, rel=0.02)


def test_find_corners_path_and_array_agree(real):
    data, det = real
    a = camera.find_corners(data.paths[0])
    b = camera.find_corners(cv2.imread(str(data.paths[0])))
    np.testing.assert_allclose(a, b)
    np.testing.assert_allclose(a, det.image_points[0])
    assert camera.find_corners(np.full((480, 640), 128, np.uint8)) is None


def test_swapped_pattern_size_is_consistent(real):
    # The pipeline builds the object grid from the same pattern_size as the detector, so
    # (6, 9) for a 9x6 board sees the board turned by 90 degrees: the same camera.
    data, _ = real
    a = camera.calibrate_chessboard(data.paths[:6], pattern_size=(9, 6))
    b = camera.calibrate_chessboard(data.paths[:6], pattern_size=(6, 9))
    np.testing.assert_allclose(b.K, a.K, rtol=1e-3)
    assert b.rms == pytest.approx(a.rms, rel=0.02)


# ---- bad input of the calibration ---------------------------------------------------------

def test_object_grid_in_the_other_order_is_refused(real):
    # OpenCV's classic silent failure: corners found with (9, 6) but the object grid
    # built as 6 per row. calibrateCamera returns nonsense without a word; we refuse.
    _, det = real
    swapped = np.c_[np.mgrid[0:6, 0:9].T.reshape(-1, 2) * 0.025, np.zeros(54)]
    for fit in (camera.zhang, camera.calibrate_opencv):
        with pytest.raises(ValueError, match="pattern size"):
            fit([swapped] * 13, det.image_points, det.image_size)


def test_no_board_anywhere(tmp_path):
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"blank{k}.png"), np.full((120, 160), 200, np.uint8))
    with pytest.raises(ValueError, match="no chessboard"):
        camera.calibrate_chessboard(sorted(tmp_path.glob("*.png")))


def test_squares_counted_instead_of_corners_gets_a_hint(real):
    data, _ = real
    with pytest.raises(ValueError, match=r"inner corners, not squares: pattern_size=\(9, 6\)"):
        camera.calibrate_chessboard(data.paths[:2], pattern_size=(10, 7))


def test_rejected_images_are_named_not_fatal(real):
    data, _ = real
    blank = np.full((480, 640), 255, np.uint8)
    imgs = [*data.paths[:4], blank]
    with pytest.warns(UserWarning, match="image 4"):
        cal = camera.calibrate_chessboard(imgs)
    assert cal.rejected == ["image 4"] and cal.used == data.names[:4]


def test_fewer_than_three_views(real):
    data, det = real
    blank = np.full((480, 640), 255, np.uint8)
    with pytest.raises(ValueError, match="only 2 image"):
        camera.calibrate_chessboard([*data.paths[:2], blank])
    with pytest.raises(ValueError, match="at least 3 views"):
        camera.zhang([BOARD] * 2, det.image_points[:2], (640, 480))


def test_inconsistent_image_sizes(real):
    data, _ = real
    small = cv2.resize(cv2.imread(str(data.paths[2])), (320, 240))
    with pytest.raises(ValueError, match="different sizes"):
        camera.calibrate_chessboard([*data.paths[:2], small])


def test_image_size_given_as_height_width(real):
    _, det = real
    with pytest.raises(ValueError, match=r"\(width, height\)"):
        camera.zhang([BOARD] * 13, det.image_points, (480, 640))


def test_mismatched_counts_and_non_planar_targets(real):
    _, det = real
    with pytest.raises(ValueError, match="54 object points but 53"):
        camera.zhang([BOARD] * 13, [det.image_points[0][:53], *det.image_points[1:]], (640, 480))
    lifted = BOARD + [0, 0, 0.01]
    with pytest.raises(ValueError, match="planar"):
        camera.zhang([lifted] * 13, det.image_points, (640, 480))
    with pytest.raises(ValueError, match="n_dist"):
        camera.zhang([BOARD] * 13, det.image_points, (640, 480), n_dist=3)
    with pytest.raises(ValueError, match="method"):
        camera.calibrate_chessboard([], method="matlab")


def test_unreadable_image(tmp_path):
    (tmp_path / "x.jpg").write_text("not an image")
    with pytest.raises(ValueError, match="could not be read"):
        camera.find_corners(tmp_path / "x.jpg")
    with pytest.raises(FileNotFoundError):
        camera.find_corners(tmp_path / "missing.jpg")


def test_nearly_fronto_parallel_real_views_warned_off():
    # every view of the board square on to the camera: the closed form must refuse
    rng = np.random.default_rng(30)
    obj, img = [], []
    for k in range(4):
        rvec = [0.0, 0.0, 0.4 * k]
        uv = camera.project(BOARD, K0, R_ce=rvec, T_ce=[-0.1, -0.06, 0.4 + 0.05 * k])
        obj.append(BOARD)
        img.append(uv + rng.normal(0, 1e-9, uv.shape))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="do not constrain|not positive definite"):
            camera.zhang(obj, img, (640, 480))


# ---- HD chessboards: downscaled detection, fallbacks, renders -------------------------------------

HD_K = np.array([[1400.0, 0, 965.0], [0, 1400.0, 538.0], [0, 0, 1]])


def _hd_view(rng, R, T, pattern=(9, 6), square=0.04, **kw):
    tex, origin = camera.chessboard_texture(pattern, px_per_square=60)
    opts = dict(blur_sigma=1.0, noise_std=4.0, light_gradient=0.4, vignetting=0.3)
    opts.update(kw)
    return camera.render_planar_target(tex, square / 60, origin, HD_K, R, T, (1920, 1080), rng=rng,
                                       supersample=1, **opts)


def test_hd_board_found_downscaled_and_refined_at_full_resolution():
    rng = np.random.default_rng(5)
    R, T = camera.rotation_matrix([0.4, -0.3, 0.1]), np.array([-0.15, -0.1, 0.9])
    img = _hd_view(rng, R, T)
    uv, how = camera._find_board(img, (9, 6), (11, 11), camera.DETECT_WIDTH)
    assert how == "downscaled"
    truth = camera.project(camera.board_points(pattern_size=(9, 6), square_size=0.04), HD_K, R_ce=R, T_ce=T)
    err = np.abs(uv - truth).max()
    assert err < 0.25                                        # full-resolution accuracy
    # the detection on the downscaled copy alone, scaled up, is much worse
    import cv2
    small = cv2.resize(img, (960, 540), interpolation=cv2.INTER_AREA)
    ok, c = cv2.findChessboardCorners(small, (9, 6), flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    assert ok and np.abs((c.reshape(-1, 2) + 0.5) * 2 - 0.5 - truth).max() > err
    # and the same corners as the full-resolution pipeline
    full, how_full = camera._find_board(img, (9, 6), (11, 11), None)
    assert how_full == "full" and np.abs(full - uv).max() < 0.05


def _same_board(uv, truth):
    """Largest corner error, either corner order (OpenCV may start from the opposite corner)."""
    return min(np.abs(uv - truth).max(), np.abs(uv[::-1] - truth).max())


def test_board_missed_downscaled_is_searched_at_full_resolution(monkeypatch):
    import cv2

    rng = np.random.default_rng(6)
    R, T = camera.rotation_matrix([0.2, 0.1, 0.0]), np.array([-0.15, -0.1, 1.2])
    img = _hd_view(rng, R, T)
    real_find = cv2.findChessboardCorners
    calls = []

    def misses_small_copies(image, *a, **k):          # as a board too small at half resolution
        calls.append(image.shape)
        return (False, None) if image.shape[1] < 1920 else real_find(image, *a, **k)

    monkeypatch.setattr(cv2, "findChessboardCorners", misses_small_copies)
    uv, how = camera._find_board(img, (9, 6), (11, 11), camera.DETECT_WIDTH)
    assert how == "full"
    assert calls[0][1] == camera.DETECT_WIDTH and calls[-1] == (1080, 1920)
    assert _same_board(uv, camera.project(camera.board_points(pattern_size=(9, 6), square_size=0.04), HD_K, R_ce=R, T_ce=T)) < 0.3


def test_findChessboardCornersSB_is_the_last_fallback(monkeypatch):
    import cv2

    rng = np.random.default_rng(7)
    R, T = camera.rotation_matrix([0.3, 0.2, 0.0]), np.array([-0.15, -0.1, 1.0])
    img = _hd_view(rng, R, T)
    monkeypatch.setattr(cv2, "findChessboardCorners", lambda *a, **k: (False, None))
    uv, how = camera._find_board(img, (9, 6), (11, 11), camera.DETECT_WIDTH)
    assert how == "sb"
    assert _same_board(uv, camera.project(camera.board_points(pattern_size=(9, 6), square_size=0.04), HD_K, R_ce=R, T_ce=T)) < 0.3
    det = camera.detect_corners([img, np.full_like(img, 128)], pattern_size=(9, 6), progress=True)
    assert det.how == {"image 0": "sb"} and det.rejected == ["image 1"]


def test_parallel_detection_keeps_the_order_and_checks_workers(real):
    data, _ = real
    one = camera.detect_corners(data.paths, pattern_size=data.pattern_size, workers=1)
    two = camera.detect_corners(data.paths, pattern_size=data.pattern_size, workers=2, progress=True)
    assert one.used == two.used
    for a, b in zip(one.image_points, two.image_points):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="workers"):
        camera.detect_corners(data.paths[:2], pattern_size=data.pattern_size, workers=0)


def test_render_with_distortion_puts_corners_where_project_does():
    rng = np.random.default_rng(8)
    K = np.array([[520.0, 0, 318.0], [0, 515.0, 243.0], [0, 0, 1]])
    dist = np.array([-0.25, 0.08, 0.001, -0.0005, 0.0])
    tex, origin = camera.chessboard_texture((9, 6), 40)
    R, T = camera.rotation_matrix([0.3, -0.25, 0.05]), np.array([-0.1, -0.06, 0.45])
    img = camera.render_planar_target(tex, 0.025 / 40, origin, K, R, T, (640, 480), dist=dist, rng=rng,
                                      noise_std=2.0, blur_sigma=0.6)
    uv = camera.find_corners(img, pattern_size=(9, 6), subpix_window=(5, 5))
    truth = camera.project(camera.board_points(pattern_size=(9, 6), square_size=0.025), K, R_ce=R, T_ce=T, dist=dist)
    assert np.abs(uv - truth).max() < 0.3
    assert np.abs(uv - camera.project(camera.board_points(pattern_size=(9, 6), square_size=0.025), K, R_ce=R, T_ce=T)).max() > 1   # distortion shows
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
        camera.render_planar_target(tex, 0.001, origin, K, R, T, (640, 480))
    with pytest.raises(ValueError, match="uint8"):
        camera.render_planar_target(tex.astype(float), 0.001, origin, K, R, T, (640, 480), rng=rng)


# ---- ChArUco ------------------------------------------------------------------------------------

def _charuco_views(n, rng, K, dist, board, occlude=True):
    tex, origin = camera.charuco_texture(board, 50)
    texel = board.getSquareLength() / 50
    cols, rows = board.getChessboardSize()
    centre = np.array([cols / 2, rows / 2, 0.0]) * board.getSquareLength()
    views, poses = [], []
    for k in range(n):
        R = camera.rotation_matrix([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-0.3, 0.3)])
        z = rng.uniform(0.45, 0.7)
        T = z * np.linalg.solve(K, [rng.uniform(250, 390), rng.uniform(190, 290), 1.0]) - R @ centre
        img = camera.render_planar_target(tex, texel, origin, K, R, T, (640, 480), dist=dist, rng=rng,
                                          noise_std=2.0, blur_sigma=0.6, light_gradient=0.3)
        if occlude:   # a hand, a clamp, the image edge: hide 40 % of the board, left or right
            u = camera.project(board.getChessboardCorners(), K, R_ce=R, T_ce=T)[:, 0]
            a, b = u.min(), u.max()
            x0, x1 = (a - 30, a + 0.4 * (b - a)) if k % 2 else (b - 0.4 * (b - a), b + 30)
            img[:, max(0, int(x0)):max(0, int(x1))] = rng.uniform(40, 200)
        views.append(img)
        poses.append((R, T))
    return views, poses


def test_charuco_detection_with_occlusion_gives_true_corners():
    rng = np.random.default_rng(11)
    K = np.array([[600.0, 0, 322.0], [0, 600.0, 236.0], [0, 0, 1]])
    board = camera.charuco_board((7, 5), 0.04, 0.03)
    views, poses = _charuco_views(4, rng, K, None, board)
    for img, (R, T) in zip(views, poses):
        det = camera.detect_charuco(img, board)
        assert det is not None and 6 <= len(det.ids) < 24          # partial, and still enough
        np.testing.assert_allclose(det.object_points, board.getChessboardCorners()[det.ids])
        assert np.abs(det.corners - camera.project(det.object_points, K, R_ce=R, T_ce=T)).max() < 0.5
    assert camera.detect_charuco(np.full((480, 640), 128, np.uint8), board) is None


def test_charuco_calibration_recovers_known_intrinsics():
    rng = np.random.default_rng(12)
    K = np.array([[610.0, 0, 322.0], [0, 605.0, 236.0], [0, 0, 1]])
    dist = np.array([-0.2, 0.05, 0.0, 0.0, 0.0])
    board = camera.charuco_board((7, 5), 0.04, 0.03)
    views, _ = _charuco_views(12, rng, K, dist, board)
    views.append(np.full((480, 640), 90, np.uint8))                  # no board: rejected, not fatal
    with pytest.warns(UserWarning, match="image 12"):
        cal = camera.calibrate_charuco(views, board, n_dist=2)
    assert cal.rejected == ["image 12"] and len(cal.used) == 12
    assert len({len(o) for o in cal.object_points}) > 1             # views saw different corners
    np.testing.assert_allclose([cal.fx, cal.fy, cal.cx, cal.cy], [610, 605, 322, 236], atol=4.0)
    assert cal.dist[0] == pytest.approx(-0.2, abs=0.03)
    assert cal.rms < 0.5


def test_charuco_error_paths():
    with pytest.raises(ValueError, match="marker_size"):
        camera.charuco_board((7, 5), 0.04, 0.05)
    with pytest.raises(ValueError, match="dictionary"):
        camera.charuco_board((7, 5), 0.04, 0.03, dictionary="DICT_9X9_1")
    board = camera.charuco_board()
    with pytest.raises(ValueError, match="only 0 view"):
        camera.calibrate_charuco([np.full((480, 640), 128, np.uint8)] * 3, board)
    with pytest.raises(ValueError, match="no images"):
        camera.calibrate_charuco([], board)
