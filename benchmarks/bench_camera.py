"""Camera calibration: Zhang from scratch against OpenCV, on the real 13-view data set; HD chessboards.

Run ``python benchmarks/bench_camera.py`` (``--hd`` for the HD part only). Every row is timed in this process
(best of several runs) and given as a ratio to its OpenCV baseline, measured
here too, so the numbers compare across machines (OpenCV on one thread). Accuracy is against the
OpenCV pipeline on the same corners, and against OpenCV's published
``left_intrinsics.yml``.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from mcsensors import camera, datasets
from mcsensors.widgets.camera import IntrinsicsApp


def best(fn, repeat=5):
    out, ts = None, []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), out


def main():
    # One thread for OpenCV, as numpy is effectively single-threaded on these small problems
    # (and the machines running this are shared).
    cv2.setNumThreads(1)
    data = datasets.load_opencv_left_9x6()
    ref = data.reference
    t_det, det = best(lambda: camera.detect_corners(data.paths, pattern_size=data.pattern_size), 3)
    board = camera.board_points(pattern_size=data.pattern_size, square_size=data.square_size)
    obj = [board] * len(det.image_points)
    size = det.image_size

    rows = []
    for far in (False, True):
        tag = "fx=fy" if far else "fx,fy"
        t_cv, cv = best(lambda: camera.calibrate_opencv(obj, det.image_points, size, fix_aspect_ratio=far))
        t_z, z = best(lambda: camera.zhang(obj, det.image_points, size, fix_aspect_ratio=far))
        rows.append((f"calibrateCameraExtended ({tag})", t_cv, t_cv, cv.rms, cv.fx, 0.0))
        rows.append((f"zhang from scratch ({tag})", t_z, t_cv, z.rms, z.fx, abs(z.fx - cv.fx) / cv.fx))
    t_h, Hs = best(lambda: [camera.homography(board, i) for i in det.image_points])
    t_hc, _ = best(lambda: [cv2.findHomography(board[:, :2], i, 0) for i in det.image_points])
    t_k, K_cf = best(lambda: camera.intrinsics_from_homographies(Hs, size))
    rows.append(("homographies, cv2.findHomography", t_hc, t_hc, np.nan, np.nan, np.nan))
    rows.append(("homographies, normalised DLT", t_h, t_hc, np.nan, np.nan, np.nan))
    rows.append(("closed form only (no LM, no dist.)", t_h + t_k, t_cv, np.nan, K_cf[0, 0],
                 abs(K_cf[0, 0] - cv.fx) / cv.fx))

    img = cv2.imread(str(data.paths[0]), cv2.IMREAD_GRAYSCALE)
    t_uc, a = best(lambda: cv2.undistort(img, ref["K"], ref["dist"]))
    t_uo, b = best(lambda: camera.undistort_image(img, ref["K"], ref["dist"]))
    uv = np.random.default_rng(0).uniform([0, 0], [640, 480], (5000, 2))
    t_pc, pc = best(lambda: cv2.undistortPoints(uv.reshape(-1, 1, 2), ref["K"], ref["dist"], None, ref["K"]))
    t_po, po = best(lambda: camera.undistort_points(uv, ref["K"], ref["dist"]))

    print(f"corner detection + cornerSubPix, {len(data.paths)} images: {1e3 * t_det:.0f} ms\n")
    print(f"{'method':40s} {'time ms':>9s} {'x base':>7s} {'RMS px':>8s} {'fx px':>9s} {'|dfx|/fx':>9s}")
    for name, t, base, rms, fx, dfx in rows:
        print(f"{name:40s} {1e3 * t:9.2f} {t / base:7.2f} {rms:8.4f} {fx:9.3f} {dfx:9.1e}")
    print(f"{'OpenCV published yml (fx=fy)':40s} {'':>9s} {'':>7s} {ref['rms']:8.4f} {ref['K'][0, 0]:9.3f} "
          f"{abs(ref['K'][0, 0] - rows[2][4]) / ref['K'][0, 0]:9.1e}")
    print()
    print(f"{'undistort':40s} {'time ms':>9s} {'x base':>7s} {'vs OpenCV':>12s}")
    print(f"{'cv2.undistort (image 640x480)':40s} {1e3 * t_uc:9.2f} {1.0:7.2f}")
    print(f"{'undistort_image (ours, remap)':40s} {1e3 * t_uo:9.2f} {t_uo / t_uc:7.2f} "
          f"{np.mean(np.abs(a.astype(int) - b.astype(int))):8.3f} grey")
    print(f"{'cv2.undistortPoints (5000 pts, 5 iter.)':40s} {1e3 * t_pc:9.2f} {1.0:7.2f}")
    print(f"{'undistort_points (ours, Newton)':40s} {1e3 * t_po:9.2f} {t_po / t_pc:7.2f} "
          f"{np.abs(pc.reshape(-1, 2) - po).max():8.1e} px")

    app = IntrinsicsApp(background=img)
    ts = []
    for k, f in enumerate(np.linspace(2.0, 6.0, 30)):
        app.update(f_mm=f, k1=-0.01 * k)
        ts.append(app.state["compute_s"])
    t_full, _ = best(lambda: app.update(f_mm=3.0), 10)
    print(f"\nwidget update: compute median {1e3 * np.median(ts):.1f} ms, max {1e3 * max(ts):.1f} ms; "
          f"with PNG encoding {1e3 * t_full:.1f} ms (budget 50 ms)")


# ---- HD chessboards: calibrate_chessboard against the plain OpenCV pipeline ---------------------

HD = (1920, 1080)
HD_PATTERN = (9, 6)          # a board of 10 × 7 squares
HD_SQUARE = 0.04             # m
HD_K = np.array([[1400.0, 0, 965.0], [0, 1400.0, 538.0], [0, 0, 1]])


def render_hd_views(folder, n=29, seed=7):
    """``n`` photograph-like 1920×1080 JPEG views of a 10×7-square board (seeded), with their true poses."""
    import pathlib

    rng = np.random.default_rng(seed)
    tex, origin = camera.chessboard_texture(HD_PATTERN, px_per_square=100, margin_squares=0.6)
    texel = HD_SQUARE / 100
    centre = np.array([(HD_PATTERN[0] - 1) / 2, (HD_PATTERN[1] - 1) / 2, 0.0]) * HD_SQUARE
    paths = []
    for k in range(n):
        # tilts up to ~55°, distances 0.55–1.6 m, the board anywhere in the frame
        tilt = rng.uniform(0, np.deg2rad(55)) * rng.choice([-1, 1], 2) * rng.uniform(0.3, 1.0, 2)
        R = camera.rotation_matrix([tilt[0], tilt[1], rng.uniform(-0.5, 0.5)])
        z = rng.uniform(0.55, 1.6)
        uv = rng.uniform([0.3, 0.3], [0.7, 0.7]) * HD
        c = z * np.linalg.solve(HD_K, [uv[0], uv[1], 1.0])
        T = c - R @ centre
        img = camera.render_planar_target(
            tex, texel, origin, HD_K, R, T, HD, rng=rng, blur_sigma=rng.uniform(0.6, 2.2),
            noise_std=rng.uniform(2.0, 7.0), light_gradient=rng.uniform(0.1, 0.7), vignetting=0.35,
            background=rng.uniform(60, 170))
        p = pathlib.Path(folder) / f"hd{k:02d}.jpg"
        cv2.imwrite(str(p), img, [cv2.IMWRITE_JPEG_QUALITY, 92])
        paths.append(p)
    return paths


def plain_pipeline(paths, flags):
    """OpenCV as a user writes it: read, findChessboardCorners, cornerSubPix, calibrateCamera."""
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)
    board = camera.board_points(pattern_size=HD_PATTERN, square_size=HD_SQUARE).astype(np.float32)
    obj, img = [], []
    for p in paths:
        g = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        ok, c = cv2.findChessboardCorners(g, HD_PATTERN, flags=flags)
        if ok:
            img.append(cv2.cornerSubPix(g, c, (11, 11), (-1, -1), crit))
            obj.append(board)
    rms, K, *_ = cv2.calibrateCamera(obj, img, HD, None, None)
    return len(img), K


def sb_found(paths):
    return sum(cv2.findChessboardCornersSB(cv2.imread(str(p), cv2.IMREAD_GRAYSCALE), HD_PATTERN,
                                           flags=cv2.CALIB_CB_NORMALIZE_IMAGE)[0] for p in paths)


def hd_main(n=29, repeat=2):
    import tempfile
    import warnings

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        paths = render_hd_views(tmp, n)
        print(f"\nHD chessboards: {n} rendered views 1920×1080 of a 10×7-square board (perspective, blur, noise, "
              f"uneven light, JPEG), rendered in {time.perf_counter() - t:.1f} s; OpenCV threads: "
              f"{cv2.getNumThreads()}, cores: {__import__('os').cpu_count()}")
        default = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        t_plain, (n_plain, K_plain) = best(lambda: plain_pipeline(paths, default), repeat)
        t_fast, (n_fast, _) = best(lambda: plain_pipeline(paths, default | cv2.CALIB_CB_FAST_CHECK), repeat)
        n_sb = sb_found(paths)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            runs = {}
            for workers in (1, None):
                runs[workers] = best(lambda: camera.calibrate_chessboard(
                    paths, pattern_size=HD_PATTERN, square_size=HD_SQUARE, workers=workers, progress=False), repeat)
        print(f"{'pipeline':58s} {'time s':>7s} {'plain/this':>10s} {'boards':>7s} {'|fx-true|/fx':>12s}")
        print(f"{'plain: findChessboardCorners + cornerSubPix + calibrate':58s} {t_plain:7.2f} {1.0:10.2f} "
              f"{n_plain:3d}/{n} {abs(K_plain[0, 0] - HD_K[0, 0]) / HD_K[0, 0]:12.1e}")
        print(f"{'  the same with CALIB_CB_FAST_CHECK (the old flags)':58s} {t_fast:7.2f} {t_plain / t_fast:10.2f} "
              f"{n_fast:3d}/{n}")
        print(f"{'  findChessboardCornersSB finds':58s} {'':7s} {'':10s} {n_sb:3d}/{n}")
        for workers, (t, cal) in runs.items():
            label = f"calibrate_chessboard (downscaled + full-res refine, {'1 thread' if workers else 'threads'})"
            print(f"{label:58s} {t:7.2f} {t_plain / t:10.2f} {len(cal.used):3d}/{n} "
                  f"{abs(cal.fx - HD_K[0, 0]) / HD_K[0, 0]:12.1e}")


if __name__ == "__main__":
    import sys

    if "--hd" not in sys.argv:
        main()
    hd_main()
