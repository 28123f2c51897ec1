"""Hidden checks of assignment 08 (instructors' edition only; see mcsensors_instructor.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.

Task 7 asks that ``K_ours`` be what the student's own ``homography`` and ``zhang_intrinsics`` give on
the real corners: the composition runs in the kernel through a small adapter that the test cell's
hidden part defines before ``grading.answer_checks``, ``_calibrate_views(board_xy, views)`` =
``zhang_intrinsics([homography(board_xy, v) for v in views])``; the grader passes the board and the
corners (detected here, as the set-up cell does) and compares with OpenCV's calibration computed here.
The real images are fixed data, as in the old hidden test.
"""

import numpy as np

from mcsensors import camera, datasets
from mcsensors_instructor.verdicts import check

# the set-up cell draws no random data (tasks 1-6 are checked on cameras drawn here; 7 is real data)
SEEDS = ()
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library (the
# camera functions the tasks ask for, plus _divide_by_depth, the division of task 1). The set-up cell takes
# K_opencv from OpenCV's own calibration file of these views, so no calibration runs in the kernel and
# homography and calibrate_opencv can go too.
FORBIDDEN = {"camera": ("project", "intrinsic_matrix", "earth_to_camera", "camera_to_image", "image_to_pixels",
                        "_divide_by_depth", "zhang_constraints", "intrinsics_from_homographies",
                        "extrinsics_from_homography", "zhang", "calibrate_chessboard", "homography",
                        "calibrate_opencv")}
# OpenCV functions that do a task's job, removed from cv2 in the grading kernel (cv2 cannot be stubbed):
#   projectPoints              task 1 (project) and task 3 (it also returns d(u, v)/d(fx, fy, cx, cy))
#   findHomography             task 5 (homography)
#   calibrateCamera*, initCameraMatrix2D
#                              task 6 (K from homographies: project a synthetic board with each H and
#                              calibrate) and task 7
# The set-up cell calls imread, cvtColor, findChessboardCorners, cornerSubPix (camera.detect_corners) and
# FileStorage (datasets.load_opencv_left_9x6); none of them does a task's job.
FORBIDDEN_CV2 = ("projectPoints", "findHomography", "calibrateCamera", "calibrateCameraRO",
                 "calibrateCameraROExtended", "calibrateCameraExtended", "initCameraMatrix2D")


def real_views(c):
    """``(board, corners, K_opencv)`` as the set-up cell makes them."""
    def make():
        data = datasets.load_opencv_left_9x6()
        board = camera.board_points(pattern_size=data.pattern_size, square_size=data.square_size)
        det = camera.detect_corners(data.paths, pattern_size=data.pattern_size)
        K = np.asarray(data.reference["K"], dtype=float)
        return board, [np.asarray(x, dtype=float) for x in det.image_points], K
    return c.cached("real_views", make)


@check("08-t1-tests")
def t1(c):
    r = c.rng()
    for _ in range(5):
        K = camera.intrinsic_matrix(alpha_x=r.uniform(300, 1200), alpha_y=r.uniform(300, 1200),
                                    u_0=r.uniform(200, 400), v_0=r.uniform(150, 300))
        R = camera.rotation_matrix(r.normal(0, 0.5, 3))
        T = np.r_[r.normal(0, 0.2, 2), r.uniform(1.5, 4.0)]
        P = r.uniform(-0.5, 0.5, (30, 3))
        got = c.call("project", P, K, R, T)
        c.close("project(P_e, K, R, T)", got, camera.project(P, K, R_ce=R, T_ce=T), atol=1e-6, rtol=1e-9)


@check("08-t2-tests")
def t2(c):
    r = c.rng()
    for _ in range(3):
        f, dX, dY = r.uniform(2e-3, 8e-3), r.uniform(2e-6, 8e-6), r.uniform(2e-6, 8e-6)
        u, v = r.uniform(200, 400, 2)
        got = c.call("intrinsic_matrix", f, dX, dY, u, v)
        c.close("intrinsic_matrix(f, dX, dY, u_0, v_0)", got,
                camera.intrinsic_matrix(f=f, dX=dX, dY=dY, u_0=u, v_0=v), rtol=1e-12)


@check("08-t3-tests")
def t3(c):
    r = c.rng()
    Pc = np.c_[r.uniform(-1, 1, (20, 2)), r.uniform(1, 5, 20)]
    p0 = np.array([600.0, 550.0, 320.0, 240.0])

    def uv(p):
        return camera.project(Pc, camera.intrinsic_matrix(alpha_x=p[0], alpha_y=p[1], u_0=p[2], v_0=p[3]))

    want = np.stack([(uv(p0 + e) - uv(p0 - e)) / 2.0 for e in np.eye(4)], axis=-1)
    c.close("intrinsic_jacobian(P_c)", c.call("intrinsic_jacobian", Pc), want, atol=1e-7)


@check("08-t4-tests")
def t4(c):
    r = c.rng()
    for _ in range(5):
        H = r.normal(0, 1, (3, 3)) * [[500], [500], [1]]
        c.close("zhang_rows(H)", c.call("zhang_rows", H), camera.zhang_constraints(H), rtol=1e-9, atol=1e-9)


def _transfer_rms(H, X, x):
    p = np.c_[X, np.ones(len(X))] @ np.asarray(H, dtype=float).T
    return np.sqrt(np.mean(np.sum((p[:, :2] / p[:, 2:] - x) ** 2, axis=1)))


@check("08-t5-tests")
def t5(c):
    board = real_views(c)[0]
    r = c.rng()
    for _ in range(4):
        R = camera.rotation_matrix(r.normal(0, 0.4, 3))
        K = camera.intrinsic_matrix(alpha_x=r.uniform(400, 900), alpha_y=r.uniform(400, 900), u_0=320, v_0=240)
        H = K @ np.c_[R[:, :2], [-0.1, -0.06, r.uniform(0.4, 0.8)]]
        H = H / H[2, 2]
        x = np.c_[board[:, :2], np.ones(len(board))] @ H.T
        x = x[:, :2] / x[:, 2:]
        got = c.call("homography", board[:, :2], x)
        c.close("homography(X, uv), exact points", got, H, rtol=1e-6, atol=1e-9 * np.abs(H).max())
        xn = x + r.normal(0, 0.5, x.shape)
        got = c.call("homography", board[:, :2], xn)
        if c.judging:
            got = c.shape("homography(X, uv)", got, (3, 3))
            c.close("H[2, 2]", got[2, 2], 1.0, rtol=1e-9)
            best = _transfer_rms(camera.homography(board, xn), board[:, :2], xn)
            c.close("transfer RMS of your H on noisy points (px)", _transfer_rms(got, board[:, :2], xn), best,
                    rtol=0.02)


@check("08-t6-tests")
def t6(c):
    r = c.rng()
    for _ in range(4):
        K = np.array([[r.uniform(300, 1500), r.uniform(-3, 3), r.uniform(200, 400)],
                      [0.0, r.uniform(300, 1500), r.uniform(150, 300)], [0.0, 0.0, 1.0]])
        Hs = [r.choice([-1, 1]) * r.uniform(0.01, 100) * K @ np.c_[camera.rotation_matrix(r.normal(0, 0.4, 3))[:, :2],
                                                                 [0.1, -0.1, r.uniform(0.5, 2)]]
              for _ in range(r.integers(3, 6))]
        got = c.call("zhang_intrinsics", Hs)
        c.close("zhang_intrinsics(Hs)", got, camera.intrinsics_from_homographies(Hs), rtol=1e-6, atol=1e-6)


@check("08-t7-tests")
def t7(c):
    board, corners, K_opencv = real_views(c)
    K_ours = c.value("K_ours")
    again = c.call("_calibrate_views", board[:, :2], corners)
    if c.judging:
        again = c.shape("zhang_intrinsics([homography(board[:, :2], c) for c in corners])", again, (3, 3))
        c.close("K_ours (your homography and zhang_intrinsics on the real corners)", K_ours, again, rtol=1e-7)
        K_ours = np.asarray(K_ours, dtype=float)
        c.close("focal lengths of K_ours against OpenCV's", np.diag(K_ours)[:2], np.diag(K_opencv)[:2], rtol=0.03)
        c.close("principal point of K_ours against OpenCV's", K_ours[:2, 2], K_opencv[:2, 2], atol=25)
