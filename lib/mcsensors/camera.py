"""Camera: the pinhole measurement model, distortion, and calibration (lecture section 8).

The lecture's measurement model takes a point ``P`` through three transforms:

1. earth frame → camera frame, a rotation and a translation
   (``R_ce``, ``T_ce``, "camera from earth": ``ᶜP = R_ce ᵉP + T_ce``, OpenCV's convention;
   the lecture writes them ``R``, ``T``);
2. camera frame → image plane, the central projection with focal length ``f``:

   .. math:: P_{x_i} = \\frac{f P_{x_c}}{P_{z_c}}, \\qquad
             P_{y_i} = \\frac{f P_{y_c}}{P_{z_c}} ;

3. image plane → pixels, with pixel pitches ``dX``, ``dY`` (m per pixel) and
   principal point ``(u_0, v_0)``:

   .. math:: u = \\frac{P_{x_i}}{dX} + u_0, \\qquad v = \\frac{P_{y_i}}{dY} + v_0 .

Together, with ``α_x = f / dX`` and ``α_y = f / dY``,

.. math:: s \\begin{bmatrix} u \\\\ v \\\\ 1 \\end{bmatrix}
          = \\mathbf K \\,[\\mathbf R \\;\\; \\mathbf T]
            \\begin{bmatrix} {}^e\\mathbf P \\\\ 1 \\end{bmatrix},
          \\qquad
          \\mathbf K = \\begin{bmatrix} \\alpha_x & 0 & u_0 \\\\ 0 & \\alpha_y & v_0 \\\\
                                      0 & 0 & 1 \\end{bmatrix},
          \\qquad s = P_{z_c} .

Real lenses add radial (``k1``, ``k2``, ``k3``) and tangential (``p1``, ``p2``)
distortion of the normalised coordinates ``x = P_{x_c}/P_{z_c}``,
``y = P_{y_c}/P_{z_c}`` before ``K`` applies; coefficients are kept in OpenCV's
order ``dist = [k1, k2, p1, p2, k3]``.

Calibration: :func:`zhang` is Zhang's planar method written out here
(normalised DLT homographies, the closed form from the image of the absolute
conic, extrinsics per view, then Levenberg–Marquardt on the reprojection
error); :func:`calibrate_chessboard` is the OpenCV pipeline
(``findChessboardCorners``, ``cornerSubPix``, ``calibrateCameraExtended``), which
searches HD views downscaled, refines at full resolution and falls back to the full
image and ``findChessboardCornersSB``; :func:`calibrate_charuco` does the same with
ChArUco boards, whose numbered corners let partial views count. All return a
:class:`CameraCalibration`. :func:`render_planar_target` renders photograph-like
views of a target with known intrinsics and pose, for tests and benchmarks.

Conventions: points are rows, ``(N, 3)`` in metres (``(N, 2)`` pixels in the
image); the camera frame has ``x`` right, ``y`` down, ``z`` along the optical
axis (OpenCV's); ``R_ce`` rotates earth-frame coordinates into the camera frame
and may be given as a 3×3 matrix or as a rotation vector (Rodrigues, as
OpenCV's ``rvec``). A bare ``R`` in mcsensors means body → earth, hence the frame
suffixes here; the old keywords ``R=``, ``T=`` still work for one release, with a
warning. ``rvecs``/``tvecs`` of a :class:`CameraCalibration` keep OpenCV's names (board → camera).
Image sizes are ``(width, height)`` in pixels.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from . import validation
from ._compat import keyword_only, renamed, warn_deprecated
from .optimize import SOLVERS, solve
from .results import FitResult

__all__ = [
    "CameraCalibration",
    "CornerDetections",
    "DETECT_WIDTH",
    "DIST_NAMES",
    "STD_NAMES",
    "board_points",
    "calibrate_chessboard",
    "calibrate_opencv",
    "camera_to_image",
    "detect_corners",
    "distort",
    "earth_to_camera",
    "extrinsics_from_homography",
    "find_corners",
    "homography",
    "image_to_pixels",
    "intrinsic_matrix",
    "intrinsics_from_homographies",
    "project",
    "rotation_matrix",
    "undistort",
    "undistort_image",
    "undistort_points",
    "zhang",
    "zhang_constraints",
]

#: Names of the distortion coefficients, OpenCV's order.
DIST_NAMES = ("k1", "k2", "p1", "p2", "k3")
#: Names of the parameters of a :class:`CameraCalibration` (``params``, ``std``), OpenCV's order.
STD_NAMES = ("fx", "fy", "cx", "cy", *DIST_NAMES)

# Relative RMS residual of a per-view homography above which the object and
# image points cannot be the same planar grid (a swapped pattern size or a wrong
# corner order gives ~30 %; lens distortion of the real data gives < 0.5 %).
_MISMATCH_RTOL = 0.05


# ---- validation helpers -------------------------------------------------------------------

def _points(a, cols, name) -> np.ndarray:
    """``a`` as a finite float array of shape ``(N, cols)`` (accepts OpenCV's ``(N, 1, cols)``)."""
    try:
        x = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} should be an array of numbers") from None
    if x.ndim == 3 and x.shape[1] == 1:
        x = x[:, 0, :]
    if x.ndim == 1 and x.shape == (cols,):
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != cols:
        raise ValueError(f"{name} should have shape (N, {cols}) (one point per row), got {np.shape(a)}")
    if not np.isfinite(x).all():
        raise ValueError(f"{name} contains NaN or inf; drop those points first")
    return x


def _matrix_K(K) -> np.ndarray:
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3) or not np.isfinite(K).all():
        raise ValueError(f"K should be a finite 3x3 intrinsic matrix, got shape {K.shape}")
    if not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
        raise ValueError(
            "K should look like [[alpha_x, 0, u_0], [0, alpha_y, v_0], [0, 0, 1]] "
            f"(is it transposed?), got\n{K}")
    return K


def _dist(dist) -> np.ndarray:
    """Distortion coefficients padded to ``[k1, k2, p1, p2, k3]``."""
    if dist is None:
        return np.zeros(5)
    d = np.asarray(dist, dtype=float).ravel()
    if d.size not in (0, 1, 2, 4, 5) or not np.isfinite(d).all():
        raise ValueError(
            f"dist should hold [k1], [k1, k2], [k1, k2, p1, p2] or [k1, k2, p1, p2, k3], got {d.size} values")
    return np.r_[d, np.zeros(5 - d.size)]


def _image_size(image_size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in image_size)
    except (TypeError, ValueError):
        raise ValueError(f"image_size should be (width, height) in pixels, got {image_size!r}") from None
    if w <= 0 or h <= 0:
        raise ValueError(f"image_size should be positive (width, height), got {image_size!r}")
    return w, h


def rotation_matrix(R) -> np.ndarray:
    """``R`` as a 3×3 rotation matrix; a length-3 ``R`` is a rotation vector (rad).

    Examples
    --------
    >>> np.round(rotation_matrix([0.0, 0.0, np.pi / 2]) @ [1.0, 0.0, 0.0], 12)
    array([0., 1., 0.])
    """
    R = np.asarray(R, dtype=float)
    if R.shape in ((3,), (3, 1), (1, 3)):
        return Rotation.from_rotvec(R.ravel()).as_matrix()
    if R.shape != (3, 3) or not np.isfinite(R).all():
        raise ValueError(f"R should be a 3x3 rotation matrix or a rotation vector of length 3, got shape {R.shape}")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ValueError("R is not a rotation matrix (R R^T should be I and det R = +1)")
    return R


# ---- the measurement model ----------------------------------------------------------------

def intrinsic_matrix(*, u_0, v_0, alpha_x=None, alpha_y=None, f=None, dX=None, dY=None) -> np.ndarray:
    """The intrinsic matrix ``K`` from ``α_x, α_y`` or from ``f, dX, dY`` (``α_x = f/dX``, ``α_y = f/dY``).

    Parameters
    ----------
    u_0, v_0 : float
        Principal point (pixels).
    alpha_x, alpha_y : float, optional
        Normalised focal lengths along ``u`` and ``v`` (pixels).
    f : float, optional
        Focal length (m); with ``dX``, ``dY``, the pixel pitch (m per pixel).

    Examples
    --------
    >>> intrinsic_matrix(f=4e-3, dX=5e-6, dY=5e-6, u_0=320, v_0=240)
    array([[800.,   0., 320.],
           [  0., 800., 240.],
           [  0.,   0.,   1.]])
    """
    by_alpha = alpha_x is not None or alpha_y is not None
    by_sensor = f is not None or dX is not None or dY is not None
    if by_alpha == by_sensor:
        raise ValueError("give either alpha_x and alpha_y, or f, dX and dY (alpha_x = f/dX, alpha_y = f/dY)")
    if by_sensor:
        if f is None or dX is None or dY is None:
            raise ValueError("f, dX and dY are needed together")
        if dX <= 0 or dY <= 0 or f <= 0:
            raise ValueError(f"f, dX, dY must be positive (m, m/pixel), got f={f}, dX={dX}, dY={dY}")
        alpha_x, alpha_y = f / dX, f / dY
    if alpha_x is None or alpha_y is None or alpha_x <= 0 or alpha_y <= 0:
        raise ValueError(f"alpha_x and alpha_y must both be positive, got {alpha_x}, {alpha_y}")
    return np.array([[alpha_x, 0.0, u_0], [0.0, alpha_y, v_0], [0.0, 0.0, 1.0]], dtype=float)


@renamed(R="R_ce", T="T_ce")
def earth_to_camera(P_e, R_ce, T_ce) -> np.ndarray:
    """Transform (1): ``ᶜP = R_ce ᵉP + T_ce`` for points in rows, ``(N, 3)``.

    ``R_ce`` (3×3 matrix or rotation vector) rotates earth-frame coordinates into the
    camera frame; ``T_ce`` (m) is the earth origin in the camera frame.

    Examples
    --------
    >>> earth_to_camera([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], np.eye(3), [0.0, 0.0, 2.0])
    array([[0., 0., 2.],
           [1., 0., 2.]])
    """
    P = _points(P_e, 3, "P_e")
    T = np.asarray(T_ce, dtype=float).ravel()
    if T.shape != (3,):
        raise ValueError(f"T should be a translation of length 3 (m), got shape {np.shape(T_ce)}")
    return P @ rotation_matrix(R_ce).T + T


def _divide_by_depth(P_c, behind):
    z = P_c[:, 2]
    bad = z <= 0
    if bad.any():
        if behind == "raise":
            k = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{int(bad.sum())} point(s) are not in front of the camera (P_z_c <= 0; first: row {k}, "
                f"P_z_c = {z[k]:.3g} m): check R and T, or pass behind='nan'")
        if behind != "nan":
            raise ValueError("behind should be 'raise' or 'nan'")
    with np.errstate(divide="ignore", invalid="ignore"):
        x = P_c[:, :2] / z[:, None]
    x[bad] = np.nan
    return x


@keyword_only(2)
def camera_to_image(P_c, f, *, behind: str = "raise") -> np.ndarray:
    """Transform (2): ``P_x_i = f P_x_c / P_z_c``, ``P_y_i = f P_y_c / P_z_c`` (m on the image plane).

    Points with ``P_z_c <= 0`` raise ``ValueError`` (``behind="raise"``) or give NaN (``"nan"``).

    Examples
    --------
    >>> camera_to_image([[0.1, -0.2, 2.0]], f=4e-3)
    array([[ 0.0002, -0.0004]])
    """
    return f * _divide_by_depth(_points(P_c, 3, "P_c"), behind)


def image_to_pixels(P_i, dX, dY, u_0, v_0) -> np.ndarray:
    """Transform (3): ``u = P_x_i/dX + u_0``, ``v = P_y_i/dY + v_0``.

    Examples
    --------
    >>> image_to_pixels([[0.0002, -0.0004]], 5e-6, 5e-6, 320, 240)
    array([[360., 160.]])
    """
    P = _points(P_i, 2, "P_i")
    return P / [dX, dY] + [u_0, v_0]


def distort(x, dist) -> np.ndarray:
    """Apply radial and tangential distortion to normalised coordinates ``(N, 2)``.

    With ``r² = x² + y²`` and ``dist = [k1, k2, p1, p2, k3]``::

        x_d = x (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2 x²)
        y_d = y (1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2 y²) + 2 p2 x y

    Examples
    --------
    >>> distort([[0.5, 0.0]], [-0.2, 0.0])
    array([[0.475, 0.   ]])
    """
    x = _points(x, 2, "x")
    return _distort(x, _dist(dist))


def _distort(x, d):
    k1, k2, p1, p2, k3 = d
    X, Y = x[:, 0], x[:, 1]
    r2 = X * X + Y * Y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = X * radial + 2 * p1 * X * Y + p2 * (r2 + 2 * X * X)
    yd = Y * radial + p1 * (r2 + 2 * Y * Y) + 2 * p2 * X * Y
    return np.column_stack([xd, yd])


@keyword_only(2)
def undistort(x_d, dist, *, iterations: int = 20, tol: float = 1e-12) -> np.ndarray:
    """Invert :func:`distort`: the normalised coordinates whose distorted image is ``x_d``.

    Newton's method on the 2×2 system of each point, started at ``x_d``.

    Raises
    ------
    ValueError
        If the iteration does not converge (a point beyond where the
        distortion polynomial is invertible).

    Examples
    --------
    >>> d = [-0.27, 0.05, 0.001, -0.0005, 0.01]
    >>> x = np.array([[0.3, -0.2], [-0.5, 0.4]])
    >>> np.allclose(undistort(distort(x, d), d), x)
    True
    """
    xd = _points(x_d, 2, "x_d")
    d = _dist(dist)
    if not d.any():
        return xd.copy()
    k1, k2, p1, p2, k3 = d
    x = xd.copy()
    for _ in range(iterations):
        X, Y = x[:, 0], x[:, 1]
        r2 = X * X + Y * Y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dR = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d radial / d r²
        res = _distort(x, d) - xd
        a = radial + 2 * X * X * dR + 2 * p1 * Y + 6 * p2 * X
        b = 2 * X * Y * dR + 2 * p1 * X + 2 * p2 * Y
        c = 2 * X * Y * dR + 2 * p1 * X + 2 * p2 * Y
        e = radial + 2 * Y * Y * dR + 6 * p1 * Y + 2 * p2 * X
        det = a * e - b * c
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.column_stack([e * res[:, 0] - b * res[:, 1], -c * res[:, 0] + a * res[:, 1]]) / det[:, None]
        x = x - step
        if np.nanmax(np.abs(step), initial=0.0) < tol:
            break
    if not np.isfinite(x).all() or np.abs(_distort(x, d) - xd).max() > 1e-9:
        raise ValueError("undistortion did not converge: some points lie where the distortion "
                         "model is not invertible (far outside the calibrated field of view)")
    return x


@renamed(R="R_ce", T="T_ce")
@keyword_only(2)
def project(P_e, K, *, R_ce=None, T_ce=None, dist=None, behind: str = "raise") -> np.ndarray:
    """Project 3-D points to pixels in one call: ``s [u v 1]ᵀ = K [R_ce T_ce] [ᵉP 1]ᵀ`` (plus distortion).

    Parameters
    ----------
    P_e : array_like, shape (N, 3)
        Points in the earth (world, board) frame (m).
    K : array_like, shape (3, 3)
        Intrinsic matrix ``[[α_x, 0, u_0], [0, α_y, v_0], [0, 0, 1]]``.
    R_ce : array_like, shape (3, 3) or (3,), optional
        Rotation earth → camera (matrix or rotation vector); default identity.
    T_ce : array_like, shape (3,), optional
        Translation (m): the earth origin in the camera frame; default zero.
    dist : array_like, optional
        ``[k1, k2, p1, p2, k3]`` (or a prefix); default none.
    behind : {"raise", "nan"}
        What to do with points not in front of the camera.

    Returns
    -------
    ndarray, shape (N, 2)
        Pixel coordinates ``(u, v)``.

    Examples
    --------
    >>> K = intrinsic_matrix(alpha_x=800, alpha_y=800, u_0=320, v_0=240)
    >>> project([[0.1, -0.05, 2.0]], K)
    array([[360., 220.]])
    >>> project([[0.1, -0.05, 0.0]], K, T_ce=[0, 0, 4.0])   # twice as far: half the offset
    array([[340., 230.]])
    """
    K = _matrix_K(K)
    P = _points(P_e, 3, "P_e")
    if R_ce is not None or T_ce is not None:
        P = earth_to_camera(P, np.eye(3) if R_ce is None else R_ce, np.zeros(3) if T_ce is None else T_ce)
    x = _divide_by_depth(P, behind)
    d = _dist(dist)
    if d.any():
        x = _distort(x, d)
    return x @ K[:2, :2].T + K[:2, 2]


@keyword_only(3)
def undistort_points(uv, K, dist, *, new_K=None) -> np.ndarray:
    """Pixels with the distortion removed: where the points would be seen by the ideal camera ``new_K``.

    Examples
    --------
    >>> K = intrinsic_matrix(alpha_x=500, alpha_y=500, u_0=320, v_0=240)
    >>> d = [-0.25, 0.05]
    >>> P = [[0.2, 0.1, 1.0], [-0.3, 0.2, 1.5]]
    >>> np.allclose(undistort_points(project(P, K, dist=d), K, d), project(P, K))
    True
    """
    K = _matrix_K(K)
    new_K = K if new_K is None else _matrix_K(new_K)
    uv = _points(uv, 2, "uv")
    xd = np.linalg.solve(K[:2, :2], (uv - K[:2, 2]).T).T
    x = undistort(xd, dist)
    return x @ new_K[:2, :2].T + new_K[:2, 2]


@keyword_only(3)
def undistort_image(image, K, dist, *, new_K=None, interpolation: str = "linear") -> np.ndarray:
    """The image the ideal pinhole camera ``new_K`` (default ``K``) would have taken.

    For every output pixel the model is run forwards (normalise with ``new_K``,
    :func:`distort`, apply ``K``) to find where to sample the input, then
    ``cv2.remap`` interpolates. The same result as ``cv2.undistort``.

    Examples
    --------
    >>> img = np.zeros((48, 64), np.uint8); img[20:28, 28:36] = 255
    >>> K = intrinsic_matrix(alpha_x=60, alpha_y=60, u_0=31.5, v_0=23.5)
    >>> out = undistort_image(img, K, [-0.2, 0.0])
    >>> out.shape, out.dtype, int(out[24, 32])
    ((48, 64), dtype('uint8'), 255)
    """
    import cv2

    img = np.asarray(image)
    if img.ndim not in (2, 3) or img.size == 0:
        raise ValueError("image should be an array of shape (height, width) or (height, width, channels), "
                         f"got {img.shape}")
    K = _matrix_K(K)
    new_K = K if new_K is None else _matrix_K(new_K)
    h, w = img.shape[:2]
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    uv = np.column_stack([u.ravel(), v.ravel()])
    x = np.linalg.solve(new_K[:2, :2], (uv - new_K[:2, 2]).T).T
    src = _distort(x, _dist(dist)) @ K[:2, :2].T + K[:2, 2]
    flags = {"linear": cv2.INTER_LINEAR, "nearest": cv2.INTER_NEAREST, "cubic": cv2.INTER_CUBIC}
    if interpolation not in flags:
        raise ValueError(f"interpolation should be one of {sorted(flags)}")
    mx = src[:, 0].reshape(h, w).astype(np.float32)
    my = src[:, 1].reshape(h, w).astype(np.float32)
    return cv2.remap(img, mx, my, flags[interpolation], borderMode=cv2.BORDER_CONSTANT, borderValue=0)


# ---- Zhang's method -----------------------------------------------------------------------

def _normaliser(p):
    """Similarity ``N`` that moves the centroid of ``p`` to 0 and its mean distance to √2 (Hartley)."""
    c = p.mean(axis=0)
    s = np.sqrt(2) / max(np.mean(np.linalg.norm(p - c, axis=1)), 1e-300)
    return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1]])


def homography(object_xy, image_uv) -> np.ndarray:
    """The planar homography ``H`` with ``s [u v 1]ᵀ = H [X Y 1]ᵀ``, by the normalised DLT.

    Both point sets are first normalised (centroid at the origin, mean distance
    √2); the 2N×9 system ``A h = 0`` is solved by SVD; the result is
    de-normalised and scaled so that ``H[2, 2] = 1``.

    Parameters
    ----------
    object_xy : array_like, shape (N, 2) or (N, 3)
        Points on the plane (``Z = 0``; a third column must be zero).
    image_uv : array_like, shape (N, 2)
        Their pixels.

    Examples
    --------
    >>> H_true = np.array([[2.0, 0.1, 5.0], [0.0, 1.5, -3.0], [1e-3, 2e-3, 1.0]])
    >>> X = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0.5, 0.3]], float)
    >>> x = np.c_[X, np.ones(5)] @ H_true.T
    >>> np.allclose(homography(X, x[:, :2] / x[:, 2:]), H_true)
    True
    """
    X = _plane_points(object_xy, "object_xy")
    x = _points(image_uv, 2, "image_uv")
    if len(X) != len(x):
        raise ValueError(f"object_xy has {len(X)} points but image_uv has {len(x)}")
    if len(X) < 4:
        raise ValueError(f"a homography needs at least 4 point pairs, got {len(X)}")
    NX, Nx = _normaliser(X), _normaliser(x)
    Xn = np.c_[X, np.ones(len(X))] @ NX.T
    xn = np.c_[x, np.ones(len(x))] @ Nx.T
    zero = np.zeros_like(Xn)
    A = np.vstack([
        np.hstack([Xn, zero, -xn[:, :1] * Xn]),
        np.hstack([zero, Xn, -xn[:, 1:2] * Xn]),
    ])
    _, s, Vt = np.linalg.svd(A, full_matrices=False)
    if s[-2] < 1e-10 * s[0]:
        raise ValueError("the points do not determine a homography (are they collinear, or repeated?)")
    Hn = Vt[-1].reshape(3, 3)
    H = np.linalg.solve(Nx, Hn @ NX)
    if abs(H[2, 2]) < 1e-12 * np.abs(H).max():
        raise ValueError("H[2, 2] is zero: the plane's origin maps to infinity; move the origin onto the board")
    return H / H[2, 2]


def _plane_points(a, name):
    X = np.asarray(a, dtype=float)
    if X.ndim == 3 and X.shape[1] == 1:
        X = X[:, 0, :]
    if X.ndim == 2 and X.shape[1] == 3:
        X = _points(X, 3, name)
        if np.abs(X[:, 2]).max() > 1e-9 * max(1.0, np.abs(X).max()):
            raise ValueError(f"{name} should lie on the plane Z = 0 (Zhang's method needs a planar target)")
        return X[:, :2]
    return _points(X, 2, name)


def zhang_constraints(H) -> np.ndarray:
    """The two rows that one homography adds to ``V b = 0`` in Zhang's closed form.

    With ``h_i`` the ``i``-th column of ``H`` and ``b = [B11, B12, B22, B13, B23, B33]``
    the entries of ``B = K⁻ᵀ K⁻¹`` (the image of the absolute conic),
    ``h_iᵀ B h_j = v_ijᵀ b`` with::

        v_ij = [h_i1 h_j1, h_i1 h_j2 + h_i2 h_j1, h_i2 h_j2,
                h_i3 h_j1 + h_i1 h_j3, h_i3 h_j2 + h_i2 h_j3, h_i3 h_j3]

    and ``r1 ⟂ r2``, ``‖r1‖ = ‖r2‖`` give the rows ``v_12ᵀ`` and ``(v_11 − v_22)ᵀ``.

    Returns
    -------
    ndarray, shape (2, 6)

    Examples
    --------
    >>> K = intrinsic_matrix(alpha_x=500, alpha_y=500, u_0=320, v_0=240)
    >>> B = np.linalg.inv(K).T @ np.linalg.inv(K)
    >>> b = B[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]
    >>> H = K @ np.c_[rotation_matrix([0.3, -0.2, 0.1])[:, :2], [0.1, 0.0, 1.0]]
    >>> np.allclose(zhang_constraints(H) @ b, 0)
    True
    """
    H = np.asarray(H, dtype=float)
    if H.shape != (3, 3) or not np.isfinite(H).all():
        raise ValueError(f"H should be a finite 3x3 homography, got shape {H.shape}")

    def v(i, j):
        a, b = H[:, i], H[:, j]
        return np.array([a[0] * b[0], a[0] * b[1] + a[1] * b[0], a[1] * b[1],
                         a[2] * b[0] + a[0] * b[2], a[2] * b[1] + a[1] * b[2], a[2] * b[2]])

    return np.vstack([v(0, 1), v(0, 0) - v(1, 1)])


def intrinsics_from_homographies(homographies, image_size=None) -> np.ndarray:
    """Zhang's closed form: ``K`` from three or more plane homographies.

    Stacks :func:`zhang_constraints` of every view into ``V``, takes ``b`` as the
    right singular vector of the smallest singular value, and reads ``K`` off
    ``B = λ K⁻ᵀ K⁻¹`` (Zhang 2000, appendix B). The skew ``γ`` is estimated too.

    Parameters
    ----------
    homographies : sequence of (3, 3) arrays
    image_size : (width, height), optional
        If given, pixel coordinates are first scaled to about ``[-1, 1]``, which
        conditions ``V`` and makes the degeneracy check meaningful. Noise-free
        homographies give the same ``K`` either way.

    Raises
    ------
    ValueError
        Fewer than three views, or views that do not constrain ``K``
        (all fronto-parallel, or all alike: ``V`` has rank < 5, or ``B`` is not definite).

    Examples
    --------
    >>> K = intrinsic_matrix(alpha_x=520, alpha_y=510, u_0=330, v_0=250)
    >>> Hs = [K @ np.c_[rotation_matrix(r)[:, :2], [0.0, 0.0, 1.0]]
    ...       for r in ([0.4, 0, 0], [0, 0.4, 0], [0.3, 0.3, 0.2])]
    >>> np.allclose(intrinsics_from_homographies(Hs), K)
    True
    """
    Hs = [np.asarray(H, dtype=float) for H in homographies]
    if len(Hs) < 3:
        raise ValueError(f"Zhang's closed form needs homographies of at least 3 views (5 unknowns in B), got {len(Hs)}")
    N = np.eye(3)
    if image_size is not None:
        w, h = _image_size(image_size)
        s = 2.0 / max(w, h)
        N = np.array([[s, 0, -s * w / 2], [0, s, -s * h / 2], [0, 0, 1]])
    rows = []
    for H in Hs:
        Hn = N @ H
        Hn = Hn / np.linalg.norm(Hn)
        rows.append(zhang_constraints(Hn))
    V = np.vstack(rows)
    _, sv, Vt = np.linalg.svd(V)
    if sv[4] < 1e-9 * sv[0]:
        raise ValueError(
            "the views do not constrain the intrinsics (V has rank < 5): all boards fronto-parallel "
            "or all views alike; tilt the board by different angles in different views")
    b = Vt[-1]
    B11, B12, B22, B13, B23, B33 = b
    if B11 < 0:
        B11, B12, B22, B13, B23, B33 = -b
    den = B11 * B22 - B12 ** 2
    msg = ("the homographies are inconsistent with any camera (B is not positive definite): "
           "check the point correspondences, or add views with more tilt")
    if B11 <= 0 or den <= 0:
        raise ValueError(msg)
    v0 = (B12 * B13 - B11 * B23) / den
    lam = B33 - (B13 ** 2 + v0 * (B12 * B13 - B11 * B23)) / B11
    if lam <= 0:
        raise ValueError(msg)
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / den)
    gamma = -B12 * alpha ** 2 * beta / lam
    u0 = gamma * v0 / beta - B13 * alpha ** 2 / lam
    Kn = np.array([[alpha, gamma, u0], [0, beta, v0], [0, 0, 1.0]])
    return np.linalg.solve(N, Kn)


def extrinsics_from_homography(H, K) -> tuple[np.ndarray, np.ndarray]:
    """``R_ce``, ``T_ce`` of one view from its homography: ``[r1 r2 T_ce] = λ K⁻¹ H``, ``r3 = r1 × r2``.

    The sign of ``λ`` puts the board in front of the camera; the estimate is
    made an exact rotation by SVD (the closest in Frobenius norm).

    Returns
    -------
    R_ce : ndarray, shape (3, 3)
        Rotation from the board (earth) frame into the camera frame.
    T_ce : ndarray, shape (3,)
        The board origin in the camera frame, in the units of the plane coordinates used for ``H``.

    Examples
    --------
    >>> K = intrinsic_matrix(alpha_x=500, alpha_y=500, u_0=320, v_0=240)
    >>> R0, T0 = rotation_matrix([0.2, -0.1, 0.05]), np.array([0.1, -0.05, 0.8])
    >>> H = K @ np.c_[R0[:, :2], T0]
    >>> R_ce, T_ce = extrinsics_from_homography(H, K)
    >>> np.allclose(R_ce, R0), np.allclose(T_ce, T0)
    (True, True)
    """
    K = np.asarray(K, dtype=float)
    H = np.asarray(H, dtype=float)
    if K.shape != (3, 3) or H.shape != (3, 3):
        raise ValueError(f"H and K should both be 3x3, got {H.shape} and {K.shape}")
    A = np.linalg.solve(K, H)
    lam = 2.0 / (np.linalg.norm(A[:, 0]) + np.linalg.norm(A[:, 1]))
    if A[2, 2] * lam < 0:
        lam = -lam
    r1, r2, T = lam * A[:, 0], lam * A[:, 1], lam * A[:, 2]
    Q = np.column_stack([r1, r2, np.cross(r1, r2)])
    U, _, Vt = np.linalg.svd(Q)
    R = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt
    return R, T


# ---- the result ---------------------------------------------------------------------------

class _ViewResiduals(np.ndarray):
    """The stacked residuals ``(N_points, 2)``, still callable as the old ``residuals(view)`` method.

    For one release only: ``cal.residuals(k)`` warns and returns ``cal.view_residuals(k)``.
    """

    def __array_finalize__(self, obj):
        self._offsets = getattr(obj, "_offsets", None)

    def __call__(self, view: int) -> np.ndarray:
        warn_deprecated("CameraCalibration.residuals(view)", "CameraCalibration.view_residuals(view)")
        return _view_slice(np.asarray(self), self._offsets, view)


def _view_slice(r, offsets, view):
    """Rows of view ``view`` (negative counts from the end) of the stacked residuals ``r``."""
    n = 0 if offsets is None else len(offsets) - 1
    if not -n <= view < n:
        raise IndexError(f"view {view} is out of range: the residuals hold {n} views")
    k = int(view) % n
    return r[offsets[k]:offsets[k + 1]]


@dataclass
class CameraCalibration(FitResult):
    """Result of a camera calibration (:func:`zhang`, :func:`calibrate_opencv`, :func:`calibrate_chessboard`).

    Attributes
    ----------
    params : ndarray (9,)
        ``fx fy cx cy k1 k2 p1 p2 k3`` (``names`` = :data:`STD_NAMES`), pixels and unitless.
    std : ndarray (9,)
        Their 1σ (``inf`` for coefficients held at zero by ``n_dist``). :func:`zhang` computes
        them from ``σ² (JᵀJ)⁻¹``; :func:`calibrate_opencv` takes OpenCV's ``stdDeviationsIntrinsics``.
    covariance : ndarray (9, 9)
        Of ``params``, from the Jacobian of the reprojection errors at the solution (NaN rows and
        columns for the fixed coefficients). For OpenCV's calibrations it is scaled to OpenCV's 1σ.
    residuals : ndarray (N_points, 2)
        Reprojection errors ``projected − detected`` of every point of every view, in the
        order of ``used`` (pixels); :meth:`view_residuals` gives one view's.
    rms : float
        Overall reprojection error ``sqrt(Σ ‖e‖² / number of points)`` (pixels), as OpenCV
        reports it (the base's ``sqrt(mean_k ‖r_k‖²)`` over the rows of ``residuals``).
    K : ndarray (3, 3)
        Intrinsic matrix ``[[α_x, 0, u_0], [0, α_y, v_0], [0, 0, 1]]`` (pixels), from ``params``.
    dist : ndarray (5,)
        ``[k1, k2, p1, p2, k3]``, from ``params``.
    per_view_rms : ndarray (n_views,)
        The RMS of each view.
    rvecs, tvecs : ndarray (n_views, 3)
        Extrinsics of each view (OpenCV's names): rotation vector and translation (m) of the board
        in the camera frame, the ``R_ce``, ``T_ce`` of :func:`project`.
    image_size : (width, height)
    used : list of str
        Names of the views used, in the order of ``rvecs``.
    rejected : list of str
        Names of the images where no board was found.
    object_points, image_points : list of ndarray
        The correspondences per used view, ``(N, 3)`` m and ``(N, 2)`` pixels.
    method : str
        ``"zhang"`` or ``"opencv"``.

    Examples
    --------
    >>> cal = CameraCalibration(params=np.array([536.0, 536.0, 320.0, 240.0, -0.28, 0.1, 0, 0, 0]),
    ...                         names=STD_NAMES, image_size=(640, 480), method="opencv")
    >>> cal.K[0], cal.dist[:2]
    (array([536.,   0., 320.]), array([-0.28,  0.1 ]))
    >>> CameraCalibration.from_dict(cal.to_dict()).image_size
    (640, 480)
    """

    per_view_rms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rvecs: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tvecs: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    image_size: tuple = ()
    used: list = field(default_factory=list)
    rejected: list = field(default_factory=list)
    object_points: list = field(default_factory=list, repr=False)
    image_points: list = field(default_factory=list, repr=False)
    method: str = ""

    _saved = ("image_size", "method")
    _rms_unit = "px"

    def __post_init__(self):
        self.image_size = tuple(self.image_size)
        self.residuals = np.asarray(self.residuals, dtype=float).view(_ViewResiduals)
        self.residuals._offsets = self._offsets()

    def _offsets(self):
        """Where each view's rows start in ``residuals`` (and where the last ends)."""
        return np.cumsum([0, *(len(x) for x in self.image_points)])

    @property
    def K(self) -> np.ndarray:
        fx, fy, cx, cy = (float(v) for v in self.params[:4])
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])

    @property
    def dist(self) -> np.ndarray:
        return np.asarray(self.params[4:9], dtype=float).copy()

    @property
    def fx(self) -> float:
        return float(self.params[0])

    @property
    def fy(self) -> float:
        return float(self.params[1])

    @property
    def cx(self) -> float:
        return float(self.params[2])

    @property
    def cy(self) -> float:
        return float(self.params[3])

    @property
    def std_intrinsics(self) -> np.ndarray:
        """Deprecated spelling of ``std``; as before, 0 (not ``inf``) for fixed coefficients."""
        warn_deprecated("CameraCalibration.std_intrinsics", "CameraCalibration.std")
        std = np.asarray(self.std, dtype=float)
        return np.where(np.isinf(std), 0.0, std)

    def reproject(self, view: int) -> np.ndarray:
        """Pixels of view ``view``'s object points through the calibrated model, ``(N, 2)``."""
        return project(self.object_points[view], self.K, R_ce=self.rvecs[view], T_ce=self.tvecs[view],
                       dist=self.dist)

    def view_residuals(self, view: int) -> np.ndarray:
        """Reprojection errors ``projected − detected`` of one view, ``(N, 2)`` pixels (rows of ``residuals``)."""
        return _view_slice(np.asarray(self.residuals), self._offsets(), view)

    def as_dict(self) -> dict:
        """Deprecated: ``fx fy cx cy k1 k2 p1 p2 k3 rms`` as plain floats; use ``to_dict()``."""
        warn_deprecated("CameraCalibration.as_dict()", "CameraCalibration.to_dict() (params by name, and rms)")
        return {**dict(zip(STD_NAMES, map(float, self.params))), "rms": float(self.rms)}


def _check_views(object_points, image_points, image_size, names):
    """Validate the correspondences of a calibration; return clean lists and names."""
    if isinstance(object_points, np.ndarray) and object_points.ndim == 2:
        raise ValueError("object_points should be a list with one (N, 3) array per view")
    obj, img = list(object_points), list(image_points)
    if len(obj) != len(img):
        raise ValueError(f"object_points has {len(obj)} views but image_points has {len(img)}")
    names = [f"view {k}" for k in range(len(obj))] if names is None else [str(n) for n in names]
    if len(names) != len(obj):
        raise ValueError(f"names has {len(names)} entries for {len(obj)} views")
    if len(obj) < 3:
        raise ValueError(f"calibration needs at least 3 views of the board (tilted differently), got {len(obj)}")
    w, h = _image_size(image_size)
    O, I, Hs = [], [], []
    for k, (o, i) in enumerate(zip(obj, img)):
        X = _plane_points(o, f"object_points[{k}]")
        x = _points(i, 2, f"image_points[{k}]")
        if len(X) != len(x):
            raise ValueError(f"{names[k]}: {len(X)} object points but {len(x)} image points")
        if len(X) < 6:
            raise ValueError(f"{names[k]}: needs at least 6 points, got {len(X)}")
        outside = (x[:, 0] < -1) | (x[:, 0] > w) | (x[:, 1] < -1) | (x[:, 1] > h)
        if outside.any():
            hint = ""
            if (x[:, 0] <= h).all() and (x[:, 1] <= w).all():
                hint = " image_size is (width, height); did you pass image.shape[:2], which is (height, width)?"
            raise ValueError(f"{names[k]}: image points fall outside image_size {(w, h)}.{hint}")
        H = homography(X, x)
        p = np.c_[X, np.ones(len(X))] @ H.T
        err = np.sqrt(np.mean(np.sum((p[:, :2] / p[:, 2:] - x) ** 2, axis=1)))
        extent = max(np.ptp(x, axis=0).max(), 1e-9)
        if err > _MISMATCH_RTOL * extent:
            raise ValueError(
                f"{names[k]}: the image points are not a perspective image of the object points "
                f"(homography residual {err:.1f} px for a board {extent:.0f} px wide). The corner order does "
                "not match the object grid: was the pattern size given as (rows, columns) on one side and "
                "(columns, rows) on the other? pattern_size is (corners per row, corners per column)")
        O.append(np.c_[X, np.zeros(len(X))])
        I.append(x)
        Hs.append(H)
    return O, I, (w, h), names, Hs


def _flags_n_dist(n_dist):
    if n_dist not in (0, 2, 4, 5):
        raise ValueError(f"n_dist should be 0, 2 (k1 k2), 4 (k1 k2 p1 p2) or 5 (k1 k2 p1 p2 k3), got {n_dist!r}")
    return n_dist


def _rms(errors_per_view):
    """Per-view RMS reprojection errors (pixels)."""
    return np.array([np.sqrt(np.sum(e ** 2) / len(e)) for e in errors_per_view])


class _Reprojection:
    """Reprojection errors of all views over ``fx fy cx cy``, ``n_dist`` coefficients and the extrinsics.

    The parameter vector is ``[f (fx, fy or one shared), cx, cy, dist[:n_dist], (rvec, tvec) per view]``.
    The Jacobian is by central differences, exploiting that a view's extrinsics move only its
    own points (15 evaluations per Jacobian whatever the number of views).
    """

    def __init__(self, O, I, n_dist, fix_aspect_ratio):
        self.n = len(O)
        self.X = np.vstack(O)
        self.uv = np.vstack(I)
        self.view = np.repeat(np.arange(self.n), [len(o) for o in O])
        self.n_dist, self.fix = n_dist, fix_aspect_ratio
        self.n_f = 1 if fix_aspect_ratio else 2
        self.n_in = self.n_f + 2 + n_dist

    def pack(self, fx, fy, cx, cy, d, rv, tv):
        f = [np.sqrt(fx * fy)] if self.fix else [fx, fy]
        return np.r_[f, cx, cy, d[:self.n_dist], np.column_stack([rv, tv]).ravel()]

    def unpack(self, p):
        n_f, n_in = self.n_f, self.n_in
        f = p[:n_f]
        fx, fy = (f[0], f[0]) if self.fix else (f[0], f[1])
        cx, cy = p[n_f], p[n_f + 1]
        d = np.r_[p[n_f + 2:n_in], np.zeros(5 - self.n_dist)]
        ex = p[n_in:].reshape(self.n, 6)
        return fx, fy, cx, cy, d, ex[:, :3], ex[:, 3:]

    def residual(self, p):
        fx, fy, cx, cy, d, rv, tv = self.unpack(p)
        Rm = Rotation.from_rotvec(rv).as_matrix()
        Pc = np.einsum("kij,kj->ki", Rm[self.view], self.X) + tv[self.view]
        x = _distort(Pc[:, :2] / Pc[:, 2:], d)
        return (np.column_stack([fx * x[:, 0] + cx, fy * x[:, 1] + cy]) - self.uv).ravel()

    def jac(self, p):
        residual, view, n, n_in = self.residual, self.view, self.n, self.n_in
        J = np.zeros((2 * len(self.X), p.size))
        for j in range(n_in):
            h = 1e-6 * max(1.0, abs(p[j]))
            e = np.zeros_like(p)
            e[j] = h
            J[:, j] = (residual(p + e) - residual(p - e)) / (2 * h)
        rows = np.arange(2 * len(self.X))
        owner = np.repeat(view, 2)
        for j in range(6):
            cols = n_in + 6 * np.arange(n) + j
            h = 1e-6 * np.maximum(1.0, np.abs(p[cols]))
            e = np.zeros_like(p)
            e[cols] = h
            J[rows, n_in + 6 * owner + j] = (residual(p + e) - residual(p - e)) / (2 * h[owner])
        return J

    def intrinsic_covariance(self, cov):
        """The 9×9 covariance of ``fx fy cx cy k1 k2 p1 p2 k3`` from that of the parameter vector.

        A shared focal length fills both ``fx`` and ``fy``; coefficients held at zero get NaN.
        """
        where = [0, 0 if self.fix else 1, self.n_f, self.n_f + 1,
                 *range(self.n_f + 2, self.n_in), *[-1] * (5 - self.n_dist)]
        where = np.array(where)
        # pinv of the badly scaled JᵀJ is symmetric only to ~1e-5; the mean keeps the diagonal exactly
        out = (cov[np.ix_(where, where)] + cov[np.ix_(where, where)].T) / 2
        fixed = where < 0
        out[fixed, :] = np.nan
        out[:, fixed] = np.nan
        return out


def _std(cov9):
    """1σ from a 9×9 covariance: ``inf`` where it is NaN (fixed coefficients)."""
    d = np.diag(cov9)
    return np.where(np.isnan(d), np.inf, np.sqrt(np.clip(d, 0, None)))


def _check_plausible(K, image_size, rms, method):
    w, h = image_size
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    if not (fx > 0 and fy > 0) or max(fx / fy, fy / fx) > 3 or not (-0.5 * w < cx < 1.5 * w) \
            or not (-0.5 * h < cy < 1.5 * h):
        raise ValueError(
            f"the {method} calibration is implausible (fx={fx:.4g}, fy={fy:.4g}, cx={cx:.4g}, cy={cy:.4g}, "
            f"RMS {rms:.3g} px): check that the object points match the corner order and that "
            "image_size is (width, height)")


def zhang(object_points, image_points, image_size, *, n_dist: int = 5, fix_aspect_ratio: bool = False,
          names=None, solver: str = "lm", max_iter: int = 200) -> CameraCalibration:
    """Zhang's calibration from scratch: homographies, closed form, extrinsics, then LM on all parameters.

    1. a homography per view by the normalised DLT (:func:`homography`);
    2. ``K`` from the image of the absolute conic (:func:`intrinsics_from_homographies`),
       skew then set to zero (as OpenCV);
    3. ``R_ce``, ``T_ce`` of each view (:func:`extrinsics_from_homography`), distortion zero;
    4. Levenberg–Marquardt (the course's own, :func:`mcsensors.optimize.levenberg_marquardt`,
       or MINPACK's) on the reprojection errors of all points over ``fx fy cx cy``, the first ``n_dist``
       of ``k1 k2 p1 p2 k3`` and the 6 extrinsics of every view. The Jacobian is
       by central differences, exploiting that a view's extrinsics move only its
       own points (15 evaluations per Jacobian whatever the number of views).

    The 1σ of the intrinsics (``std``) and their ``covariance`` come from ``σ² (JᵀJ)⁻¹``
    with ``σ²`` the residual variance, as OpenCV computes them. A fit that stops on
    ``max_iter`` warns (:class:`mcsensors.optimize.ConvergenceWarning`) and has
    ``converged`` False.

    Parameters
    ----------
    object_points : list of (N, 3) or (N, 2) arrays
        Board points of each view (m), on the plane ``Z = 0``.
    image_points : list of (N, 2) arrays
        Their detected pixels (OpenCV's ``(N, 1, 2)`` is accepted).
    image_size : (width, height)
    n_dist : {5, 4, 2, 0}
        How many of ``k1 k2 p1 p2 k3`` to estimate (the rest are zero).
    fix_aspect_ratio : bool
        Estimate one focal length, ``fx = fy`` (OpenCV's ``CALIB_FIX_ASPECT_RATIO`` with ratio 1).
    names : list of str, optional
        Names of the views (for messages and :attr:`CameraCalibration.used`).
    solver : {"lm", "minpack"}
        :func:`mcsensors.optimize.levenberg_marquardt` (the lecture's LM, written
        out) or ``scipy.optimize.least_squares(method="lm")``.
    max_iter : int
        Iterations (Jacobian evaluations) at most.

    Raises
    ------
    ValueError
        Fewer than 3 views, mismatched or non-planar points, points outside the
        image, object and image points in different orders (swapped pattern
        size), views that do not constrain ``K`` (fronto-parallel), or an
        implausible result.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> K = intrinsic_matrix(alpha_x=540, alpha_y=535, u_0=330, v_0=240)
    >>> board = board_points(pattern_size=(9, 6), square_size=0.025)
    >>> obj, img = [], []
    >>> for r in ([0.3, -0.2, 0.0], [-0.3, 0.1, 0.3], [0.1, 0.4, -0.2], [0.45, 0.0, 0.1]):
    ...     uv = project(board, K, R_ce=r, T_ce=[-0.1, -0.06, 0.4], dist=[-0.2, 0.05])
    ...     obj.append(board); img.append(uv + rng.normal(0, 0.1, uv.shape))
    >>> cal = zhang(obj, img, (640, 480))
    >>> err = np.array([cal.fx, cal.fy, cal.cx, cal.cy]) - [540, 535, 330, 240]
    >>> bool(np.all(np.abs(err) < 3 * cal.std[:4])), bool(cal.rms < 0.2), cal.converged
    (True, True, True)
    """
    _flags_n_dist(n_dist)
    if solver not in SOLVERS:
        solve(None, None, None, solver=solver)        # raises its one message, before any work
    O, I, size, names, Hs = _check_views(object_points, image_points, image_size, names)
    K0 = intrinsics_from_homographies(Hs, image_size=size)
    K0[0, 1] = 0.0
    ext = [extrinsics_from_homography(H, K0) for H in Hs]
    rv0 = np.array([Rotation.from_matrix(R).as_rotvec() for R, _ in ext])
    tv0 = np.array([T for _, T in ext])

    prob = _Reprojection(O, I, n_dist, fix_aspect_ratio)
    p0 = prob.pack(K0[0, 0], K0[1, 1], K0[0, 2], K0[1, 2], np.zeros(5), rv0, tv0)
    sol = solve(prob.residual, prob.jac, p0, solver=solver, what="Zhang's calibration",
                lm={"max_iter": max_iter},
                minpack={"x_scale": "jac", "max_nfev": max_iter * (p0.size + 1)})
    x = sol.x
    # lm returns the Jacobian at its solution; MINPACK's is scaled, so it is evaluated again
    J = sol.jac if solver == "lm" else prob.jac(x)
    fx, fy, cx, cy, d, rv, tv = prob.unpack(x)
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    r = prob.residual(x).reshape(-1, 2)
    pv = _rms([r[prob.view == k] for k in range(prob.n)])
    cal = CameraCalibration(params=np.r_[fx, fy, cx, cy, d], names=STD_NAMES, residuals=r, per_view_rms=pv,
                            rvecs=rv.copy(), tvecs=tv.copy(), image_size=size, used=names,
                            object_points=O, image_points=I, method="zhang",
                            converged=sol.converged, message="" if sol.converged else sol.message,
                            iterations=sol.nfev)
    _check_plausible(K, size, cal.rms, "Zhang")

    dof = max(r.size - x.size, 1)
    sigma2 = float(np.sum(r ** 2)) / dof
    cal.covariance = prob.intrinsic_covariance(sigma2 * np.linalg.pinv(J.T @ J))
    cal.std = _std(cal.covariance)
    return cal


# ---- the OpenCV chessboard pipeline -------------------------------------------------------

@keyword_only(0)
def board_points(*, pattern_size=(9, 6), square_size: float = 0.025) -> np.ndarray:
    """Inner corners of a chessboard in its own frame, OpenCV's order, ``(N, 3)`` m with ``Z = 0``.

    ``pattern_size = (columns, rows)`` of inner corners; corner ``k`` is at
    ``X = (k mod columns) · square_size``, ``Y = (k div columns) · square_size``.

    Examples
    --------
    >>> board_points(pattern_size=(3, 2), square_size=0.1)[:4]
    array([[0. , 0. , 0. ],
           [0.1, 0. , 0. ],
           [0.2, 0. , 0. ],
           [0. , 0.1, 0. ]])
    """
    cols, rows = _pattern(pattern_size)
    if not square_size > 0:
        raise ValueError(f"square_size should be positive (m), got {square_size}")
    j, i = np.meshgrid(np.arange(cols), np.arange(rows))
    return np.column_stack([j.ravel() * square_size, i.ravel() * square_size, np.zeros(cols * rows)])


def _pattern(pattern_size):
    try:
        cols, rows = (int(v) for v in pattern_size)
    except (TypeError, ValueError):
        raise ValueError(f"pattern_size should be (columns, rows) of inner corners, got {pattern_size!r}") from None
    if cols < 2 or rows < 2:
        raise ValueError(f"pattern_size counts inner corners and needs at least (2, 2), got {pattern_size!r}")
    return cols, rows


def _read_image(img, name):
    import cv2

    if isinstance(img, (str, Path)):
        p = Path(img)
        if not p.is_file():
            raise FileNotFoundError(f"image {p} does not exist")
        a = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        if a is None:
            raise ValueError(f"{p} could not be read as an image")
        return a
    a = np.asarray(img)
    if a.ndim == 3 and a.shape[2] in (3, 4):
        a = cv2.cvtColor(a.astype(np.uint8) if a.dtype != np.uint8 else a,
                         cv2.COLOR_BGR2GRAY if a.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"{name} should be a grayscale (H, W) or colour (H, W, 3) image, got shape {a.shape}")
    if a.dtype != np.uint8:
        if a.dtype.kind == "f" and a.max() <= 1.0:
            a = a * 255.0
        a = np.clip(a, 0, 255).astype(np.uint8)
    return a


#: Images wider than this (pixels) are searched for the board on a downscaled copy first.
DETECT_WIDTH = 1000

_SUBPIX_CRITERIA = (3, 30, 1e-3)  # cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30 iterations, 1e-3 px


def _find_board(gray, pattern, subpix_window, detect_width):
    """``(corners (N, 2) or None, how)``: the board found by the first detector that finds it.

    1. ``findChessboardCorners`` (OpenCV's default flags, adaptive threshold and normalised
       image, *no* fast check) on a copy downscaled to ``detect_width`` (images wider than it
       only), the corners refined with ``cornerSubPix`` at full resolution: ``"downscaled"``;
    2. the same detector at full resolution: ``"full"``;
    3. ``findChessboardCornersSB`` (sector-based, sub-pixel accurate by itself): ``"sb"``.

    Nothing is rejected early: a board any of these finds is kept.
    """
    import cv2

    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    win = tuple(int(v) for v in subpix_window)
    h, w = gray.shape
    if detect_width and w > detect_width:
        scale = detect_width / w
        small = cv2.resize(gray, (detect_width, max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
        ok, c = cv2.findChessboardCorners(small, pattern, flags=flags)
        if ok:
            # pixel centres: x_full + 0.5 = (x_small + 0.5) / scale
            c = ((c.astype(np.float32) + 0.5) / np.float32(scale) - 0.5).astype(np.float32)
            c = cv2.cornerSubPix(gray, c, win, (-1, -1), _SUBPIX_CRITERIA)
            return c.reshape(-1, 2).astype(float), "downscaled"
    ok, c = cv2.findChessboardCorners(gray, pattern, flags=flags)
    if ok:
        c = cv2.cornerSubPix(gray, c, win, (-1, -1), _SUBPIX_CRITERIA)
        return c.reshape(-1, 2).astype(float), "full"
    ok, c = cv2.findChessboardCornersSB(gray, pattern, flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    if ok:
        return c.reshape(-1, 2).astype(float), "sb"
    return None, None


@keyword_only(1)
def find_corners(image, *, pattern_size=(9, 6), subpix_window=(11, 11), detect_width: int | None = DETECT_WIDTH):
    """Inner chessboard corners of one image, sub-pixel refined, ``(N, 2)`` pixels, or ``None``.

    ``cv2.findChessboardCorners`` with OpenCV's default flags (adaptive threshold,
    normalised image), then ``cv2.cornerSubPix`` with half-window ``subpix_window``
    (OpenCV's calibration sample uses ``(11, 11)``; boards imaged small want less).
    Images wider than ``detect_width`` are searched on a downscaled copy and refined at
    full resolution; if that fails the full image is searched, then
    ``cv2.findChessboardCornersSB`` is tried, so no board either OpenCV detector finds is
    lost (``detect_width=None`` searches the full image only).

    Examples
    --------
    >>> from mcsensors import datasets
    >>> uv = find_corners(datasets.load_opencv_left_9x6().paths[0])
    >>> uv.shape
    (54, 2)
    """
    pattern = _pattern(pattern_size)
    return _find_board(_read_image(image, "image"), pattern, subpix_window, detect_width)[0]


@dataclass
class CornerDetections:
    """Chessboard corners found in a set of images (:func:`detect_corners`).

    ``how[name]`` says which detector found each board (``"downscaled"``, ``"full"``, ``"sb"``).
    """

    names: list
    image_points: list
    image_size: tuple
    rejected: list
    pattern_size: tuple
    how: dict = field(default_factory=dict)

    @property
    def used(self) -> list:
        """Names of the images where the board was found, in the order of ``image_points``."""
        return [n for n in self.names if n not in self.rejected]


def _names(images):
    out = []
    for k, img in enumerate(images):
        out.append(Path(img).name if isinstance(img, (str, Path)) else f"image {k}")
    return out


def _progress(iterable, total, show, desc):
    import os

    if show is None:
        show = total >= 10 and not os.environ.get("NBGRADER_EXECUTION")
    if not show:
        return iterable
    from tqdm.auto import tqdm

    return tqdm(iterable, total=total, desc=desc, unit="image")


def _map_views(fn, items, workers, progress, desc):
    """``[fn(x) for x in items]`` in order, on ``workers`` threads (OpenCV releases the GIL)."""
    import os
    from concurrent.futures import ThreadPoolExecutor

    n = len(items)
    if workers is None:
        workers = min(n, os.cpu_count() or 1)
    if int(workers) != workers or workers < 1:
        raise ValueError(f"workers should be a positive integer (or None for one per core), got {workers!r}")
    if workers == 1 or n == 1:
        return [fn(x) for x in _progress(items, n, progress, desc)]
    with ThreadPoolExecutor(max_workers=int(workers)) as pool:
        return list(_progress(pool.map(fn, items), n, progress, desc))


@keyword_only(1)
def detect_corners(images, *, pattern_size=(9, 6), subpix_window=(11, 11), detect_width: int | None = DETECT_WIDTH,
                   workers: int | None = 1, progress: bool | None = None) -> CornerDetections:
    """Run :func:`find_corners` on every image; images without a board are reported, not fatal.

    Parameters
    ----------
    images : sequence of paths or arrays
    pattern_size, subpix_window, detect_width
        As in :func:`find_corners`.
    workers : int or None
        Threads that read and search the views in parallel (``None``: one per core). The
        default is one: OpenCV already uses the cores inside each search, and on the shared
        two-core machine of ``benchmarks/bench_camera.py`` threads made it slower.
    progress : bool, optional
        Show a progress bar (default: for ten images or more, not under nbgrader).

    Raises
    ------
    ValueError
        No images, images of different sizes, or no board found in any image
        (with a hint when another pattern size would have found it).
    """
    images = list(images) if not isinstance(images, (str, Path)) else [images]
    if not images:
        raise ValueError("no images given")
    pattern = _pattern(pattern_size)
    names = _names(images)

    def one(item):
        img, name = item
        g = _read_image(img, name)
        uv, how = _find_board(g, pattern, subpix_window, detect_width)
        return (g.shape[1], g.shape[0]), uv, how

    results = _map_views(one, list(zip(images, names)), workers, progress, "chessboards")
    sizes: dict = {}
    for (size, _uv, _how), name in zip(results, names):
        sizes.setdefault(size, []).append(name)
    if len(sizes) > 1:
        desc = "; ".join(f"{w}x{h}: {', '.join(ns[:3])}{' …' if len(ns) > 3 else ''}"
                         for (w, h), ns in sizes.items())
        raise ValueError(f"the images have different sizes ({desc}); calibrate one camera at one resolution")
    found, rejected, how = [], [], {}
    for (_size, uv, h), name in zip(results, names):
        if uv is None:
            rejected.append(name)
        else:
            found.append(uv)
            how[name] = h
    if not found:
        hint = ""
        cols, rows = pattern
        grays = [_read_image(img, name) for img, name in zip(images[:3], names[:3])]
        for alt, why in (((cols - 1, rows - 1), "pattern_size counts inner corners, not squares"),
                         ((cols + 1, rows + 1), "pattern_size counts inner corners (one fewer than squares)")):
            # OpenCV's detectors refuse patterns with a side of 2 or less
            if min(alt) > 2 and any(_find_board(g, alt, subpix_window, detect_width)[0] is not None
                                     for g in grays):
                hint = f" {why}: pattern_size={alt} finds the board."
                break
        raise ValueError(f"no chessboard with pattern_size={pattern} (inner corners: columns, rows) was found "
                         f"in any of the {len(names)} images.{hint}")
    (size,) = sizes
    return CornerDetections(names=names, image_points=found, image_size=size, rejected=rejected,
                            pattern_size=pattern, how=how)


def calibrate_opencv(object_points, image_points, image_size, *, n_dist: int = 5,
                     fix_aspect_ratio: bool = False, names=None) -> CameraCalibration:
    """``cv2.calibrateCameraExtended`` on given correspondences, with the checks of :func:`zhang`.

    Same parameters and result type as :func:`zhang`; the 1σ of the intrinsics
    are OpenCV's ``stdDeviationsIntrinsics`` (``inf`` for coefficients held at zero) and
    ``per_view_rms`` its per-view errors. The ``covariance`` is that of :func:`zhang`'s
    Jacobian at OpenCV's solution, scaled to those 1σ; ``residuals`` are the reprojection
    errors of the points there.
    """
    import cv2

    _flags_n_dist(n_dist)
    O, I, size, names, _ = _check_views(object_points, image_points, image_size, names)
    flags = {0: cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST,
             2: cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST,
             4: cv2.CALIB_FIX_K3, 5: 0}[n_dist]
    K0 = None
    if fix_aspect_ratio:
        flags |= cv2.CALIB_FIX_ASPECT_RATIO
        K0 = np.eye(3)
    rms, K, dist, rvecs, tvecs, std_in, _std_ex, per_view = cv2.calibrateCameraExtended(
        [o.astype(np.float32) for o in O], [i.astype(np.float32).reshape(-1, 1, 2) for i in I],
        size, K0, None, flags=flags)
    K = np.asarray(K, dtype=float)
    dist = _dist(np.asarray(dist).ravel()[:5])
    rv = np.array([np.ravel(r) for r in rvecs], dtype=float)
    tv = np.array([np.ravel(t) for t in tvecs], dtype=float)
    std_in = np.asarray(std_in, dtype=float).ravel()
    # OpenCV's order: fx fy cx cy k1 k2 p1 p2 k3 k4 ...
    std = std_in[:9].copy()
    if fix_aspect_ratio:  # OpenCV reports the one free focal length under fy
        std[0] = std[1]
    _check_plausible(K, size, rms, "OpenCV")
    prob = _Reprojection(O, I, n_dist, fix_aspect_ratio)
    p = prob.pack(K[0, 0], K[1, 1], K[0, 2], K[1, 2], dist, rv, tv)
    J = prob.jac(p)
    cov = prob.intrinsic_covariance(np.linalg.pinv(J.T @ J))
    free = ~np.isnan(np.diag(cov))
    std[~free] = np.inf
    scale = np.where(free, std, np.nan) / np.sqrt(np.where(free, np.diag(cov), np.nan))
    # at the float32 points OpenCV calibrated with, so that rms is OpenCV's (to 1e-14; 3e-7 with the float64 ones)
    r = [project(o.astype(np.float32), K, R_ce=a, T_ce=b, dist=dist) - i for o, i, a, b in zip(O, I, rv, tv)]
    return CameraCalibration(params=np.r_[K[0, 0], K[1, 1], K[0, 2], K[1, 2], dist], names=STD_NAMES, std=std,
                             covariance=cov * np.outer(scale, scale), residuals=np.vstack(r),
                             per_view_rms=np.asarray(per_view, float).ravel(), rvecs=rv, tvecs=tv, image_size=size,
                             used=names, object_points=O, image_points=I, method="opencv")


@keyword_only(1)
def calibrate_chessboard(images, *, pattern_size=(9, 6), square_size: float = 0.025,
                         method: str = "opencv", n_dist: int = 5, fix_aspect_ratio: bool = False,
                         subpix_window=(11, 11), detect_width: int | None = DETECT_WIDTH,
                         workers: int | None = 1, progress: bool | None = None) -> CameraCalibration:
    """Calibrate a camera from chessboard images: detect corners, then calibrate.

    Parameters
    ----------
    images : sequence of paths or arrays
        The views (grayscale or BGR arrays, or image files). Those in which the
        board is not found are listed in ``.rejected`` (and a warning names them).
    pattern_size : (columns, rows)
        Inner corners of the board (a board of 10×7 squares has (9, 6)).
    square_size : float
        Side of a square (m); sets the unit of ``tvecs``.
    method : {"opencv", "zhang"}
        ``cv2.calibrateCameraExtended`` or this module's :func:`zhang` on the same corners.
    n_dist, fix_aspect_ratio
        As in :func:`zhang`.
    subpix_window : (int, int)
        Half-size of the ``cornerSubPix`` search window (pixels).
    detect_width, workers, progress
        As in :func:`detect_corners`: HD views are searched downscaled and refined at full
        resolution, several at once, with a progress bar over many images.

    Returns
    -------
    CameraCalibration
        ``.K``, ``.dist``, ``.rms``, ``.per_view_rms``, ``.std``, ``.residuals``,
        ``.rvecs``, ``.tvecs``, ``.image_size``, ``.used``, ``.rejected``.

    Raises
    ------
    ValueError
        No board found anywhere, fewer than 3 usable views, images of different
        sizes, or correspondences that do not fit a pinhole camera.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> data = datasets.load_opencv_left_9x6()
    >>> cal = calibrate_chessboard(data.paths, pattern_size=data.pattern_size, square_size=data.square_size)
    >>> len(cal.used), cal.image_size, round(cal.fx), bool(cal.rms < 0.5)
    (13, (640, 480), 536, True)
    """
    if method not in ("opencv", "zhang"):
        raise ValueError(f"method should be 'opencv' or 'zhang', got {method!r}")
    det = detect_corners(images, pattern_size=pattern_size, subpix_window=subpix_window,
                         detect_width=detect_width, workers=workers, progress=progress)
    if len(det.image_points) < 3:
        raise ValueError(
            f"the board was found in only {len(det.image_points)} image(s) ({', '.join(det.used)}); "
            f"calibration needs at least 3 (not found in: {', '.join(det.rejected)})")
    if det.rejected:
        warnings.warn(f"no chessboard {det.pattern_size} found in: {', '.join(det.rejected)} "
                      "(these images are left out)", stacklevel=2)
    board = board_points(pattern_size=det.pattern_size, square_size=square_size)
    fit = zhang if method == "zhang" else calibrate_opencv
    cal = fit([board] * len(det.image_points), det.image_points, det.image_size, n_dist=n_dist,
              fix_aspect_ratio=fix_aspect_ratio, names=det.used)
    cal.rejected = list(det.rejected)
    return cal


# ---- synthetic views of planar targets ----------------------------------------------------------

def chessboard_texture(pattern_size=(9, 6), px_per_square: int = 60, margin_squares: float = 1.0):
    """A chessboard image of ``pattern_size`` inner corners and where its first inner corner is.

    Returns
    -------
    texture : ndarray, uint8, shape (H, W)
        Black and white squares on a white margin of ``margin_squares`` squares.
    origin_px : (float, float)
        Texture pixel (x, y) of the first inner corner, the origin of :func:`board_points`.

    Examples
    --------
    >>> tex, origin = chessboard_texture((3, 2), px_per_square=10, margin_squares=1)
    >>> tex.shape, origin
    ((50, 60), (19.5, 19.5))
    """
    cols, rows = _pattern(pattern_size)
    if int(px_per_square) != px_per_square or px_per_square < 4:
        raise ValueError(f"px_per_square should be an integer of at least 4, got {px_per_square!r}")
    s = int(px_per_square)
    m = int(round(margin_squares * s))
    sq = (np.indices((rows + 1, cols + 1)).sum(axis=0) % 2).astype(np.uint8)   # 0 black first
    board = np.kron(sq, np.ones((s, s), np.uint8)) * 255
    tex = np.full((board.shape[0] + 2 * m, board.shape[1] + 2 * m), 255, np.uint8)
    tex[m:m + board.shape[0], m:m + board.shape[1]] = board
    # inner corner (0, 0) lies between texture pixels m + s - 1 and m + s (pixel centres at integers)
    return tex, (m + s - 0.5, m + s - 0.5)


@renamed(R="R_ce", T="T_ce")
def render_planar_target(texture, texel_size: float, origin_px, K, R_ce, T_ce, image_size, *, dist=None,
                         rng: np.random.Generator | None = None, blur_sigma: float = 0.0, noise_std: float = 0.0,
                         light_gradient: float = 0.0, vignetting: float = 0.0, background: float = 110.0,
                         supersample: int = 2) -> np.ndarray:
    """Render a photograph-like grey view of a planar target (a chessboard, a ChArUco board) with known pose.

    The target lies in its plane ``Z = 0``; texture pixel ``(x, y)`` is the board point
    ``((x − origin_px[0]) · texel_size, (y − origin_px[1]) · texel_size, 0)`` (m). The camera
    ``K``, pose ``R_ce``, ``T_ce`` (board into camera frame, as :func:`project`) and distortion ``dist``
    map it to pixels exactly as :func:`project` maps points, so corners of the render lie where
    :func:`project` puts them. Then, like a photograph: anti-aliasing (``supersample``), uneven
    light (a linear gradient of relative size ``light_gradient`` in a random direction and
    ``vignetting`` towards the corners), a textured background, Gaussian blur of
    ``blur_sigma`` pixels and Gaussian noise of ``noise_std`` grey levels.

    Parameters
    ----------
    texture : ndarray, uint8, (H, W)
    texel_size : float
        Side of one texture pixel on the board (m).
    origin_px : (float, float)
        Texture coordinates of the board frame's origin.
    K, R_ce, T_ce, dist
        Intrinsics, pose (rotation matrix or vector; translation in m), distortion ``[k1 k2 p1 p2 k3]``.
    image_size : (width, height)
    rng : numpy.random.Generator
        Always required: the background texture is random (and so are the light gradient and noise).

    Returns
    -------
    ndarray, uint8, shape (height, width)

    Examples
    --------
    >>> tex, o = chessboard_texture((9, 6), 20)
    >>> K = intrinsic_matrix(alpha_x=500.0, alpha_y=500.0, u_0=320.0, v_0=240.0)
    >>> img = render_planar_target(tex, 0.025 / 20, o, K, [0.1, -0.2, 0.0], [-0.1, -0.06, 0.5], (640, 480),
    ...                            rng=np.random.default_rng(0), noise_std=2.0)
    >>> uv = find_corners(img, pattern_size=(9, 6))
    >>> truth = project(board_points(pattern_size=(9, 6)), K, R_ce=[0.1, -0.2, 0.0], T_ce=[-0.1, -0.06, 0.5])
    >>> bool(np.abs(uv - truth).max() < 0.3)
    True
    """
    import cv2

    tex = np.asarray(texture)
    if tex.ndim != 2 or tex.dtype != np.uint8:
        raise ValueError(f"texture should be a grey uint8 image (H, W), got {tex.dtype} {tex.shape}")
    if not texel_size > 0:
        raise ValueError(f"texel_size should be positive (m per texture pixel), got {texel_size}")
    validation.generator(rng)   # the background texture is random, so always needed
    if int(supersample) != supersample or supersample < 1:
        raise ValueError(f"supersample should be a positive integer, got {supersample!r}")
    w, h = _image_size(image_size)
    Km = _matrix_K(K)
    Rm = rotation_matrix(R_ce)
    t = np.asarray(T_ce, float).reshape(3)
    ox, oy = (float(v) for v in origin_px)
    A = np.array([[texel_size, 0, -ox * texel_size], [0, texel_size, -oy * texel_size], [0, 0, 1.0]])
    Hb = np.column_stack([Rm[:, 0], Rm[:, 1], t])           # board (X, Y, 1) -> camera, up to depth
    ss = int(supersample)
    S = np.array([[ss, 0, (ss - 1) / 2], [0, ss, (ss - 1) / 2], [0, 0, 1.0]])  # pixel -> supersampled pixel
    W, H = w * ss, h * ss
    if dist is None or not np.any(_dist(dist)):
        Hfull = S @ Km @ Hb @ A                              # texture -> supersampled image
        img = cv2.warpPerspective(tex.astype(np.float32), Hfull, (W, H), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_CONSTANT, borderValue=-1.0)
    else:
        # every output pixel: undistort to normalised coordinates, then into the texture
        # pixel -> texture is smooth: compute it at the centres of step × step blocks, then
        # cv2.resize (bilinear, exactly aligned with those centres) fills in every pixel
        step = 4
        Hc, Wc = -(-H // step), -(-W // step)
        gy, gx = (np.mgrid[0:Hc, 0:Wc].astype(np.float64) + 0.5) * step - 0.5
        pix = np.stack([(gx - (ss - 1) / 2) / ss, (gy - (ss - 1) / 2) / ss], axis=-1).reshape(-1, 1, 2)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-9)
        xn = cv2.undistortPoints(pix, Km, _dist(dist), None, None, None, crit).reshape(-1, 2).astype(float)
        G = np.linalg.inv(Hb @ A)                            # normalised camera coords -> texture
        q = np.c_[xn, np.ones(len(xn))] @ G.T
        mx = cv2.resize((q[:, 0] / q[:, 2]).reshape(Hc, Wc).astype(np.float32), (Wc * step, Hc * step),
                        interpolation=cv2.INTER_LINEAR)[:H, :W]
        my = cv2.resize((q[:, 1] / q[:, 2]).reshape(Hc, Wc).astype(np.float32), (Wc * step, Hc * step),
                        interpolation=cv2.INTER_LINEAR)[:H, :W]
        img = cv2.remap(tex.astype(np.float32), mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                        borderValue=-1.0)
    inside = img >= 0
    # a textured background: smooth blotches around `background`
    coarse = rng.normal(0.0, 25.0, (max(2, H // 80), max(2, W // 80))).astype(np.float32)
    bg = background + cv2.resize(coarse, (W, H), interpolation=cv2.INTER_CUBIC)
    img = np.where(inside, img, bg)
    if ss > 1:
        img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    light = np.ones((h, w), np.float32)
    if light_gradient:
        a = rng.uniform(0, 2 * np.pi)
        light += light_gradient * (((xx - w / 2) * np.cos(a) + (yy - h / 2) * np.sin(a)) / max(w, h))
    if vignetting:
        light -= vignetting * (((xx - w / 2) / (w / 2)) ** 2 + ((yy - h / 2) / (h / 2)) ** 2) / 2
    img = img * np.clip(light, 0.05, None)
    if blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
    if noise_std > 0:
        img = img + rng.normal(0.0, noise_std, img.shape).astype(np.float32)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


__all__ += ["chessboard_texture", "render_planar_target"]


# ---- ChArUco boards -------------------------------------------------------------------------------

def charuco_board(squares=(7, 5), square_size: float = 0.04, marker_size: float = 0.03,
                  dictionary: str = "DICT_5X5_100"):
    """A ChArUco board (``cv2.aruco.CharucoBoard``): a chessboard with an ArUco marker in every white square.

    Each inner corner has an id, so a corner is known even when much of the board is hidden
    or outside the image: partial views still calibrate, which is why most calibration rigs
    use them. ``squares = (columns, rows)`` of squares (inner corners ``(columns − 1) ×
    (rows − 1)``), sizes in metres, ``dictionary`` a ``cv2.aruco`` predefined dictionary name.

    Examples
    --------
    >>> b = charuco_board((7, 5), 0.04, 0.03)
    >>> b.getChessboardCorners().shape, b.getChessboardSize()
    ((24, 3), (7, 5))
    """
    import cv2

    cols, rows = _pattern(squares)
    if not (square_size > 0 and 0 < marker_size < square_size):
        raise ValueError(f"need 0 < marker_size < square_size (m), got marker {marker_size}, square {square_size}")
    d = getattr(cv2.aruco, dictionary, None)
    if not isinstance(d, int) or not dictionary.startswith("DICT_"):
        raise ValueError(f"unknown ArUco dictionary {dictionary!r}; e.g. 'DICT_4X4_50', 'DICT_5X5_100', 'DICT_6X6_250'")
    board = cv2.aruco.CharucoBoard((cols, rows), float(square_size), float(marker_size),
                                   cv2.aruco.getPredefinedDictionary(d))
    if len(board.getIds()) > len(board.getDictionary().bytesList):
        raise ValueError(f"{dictionary} has fewer markers than the board needs ({len(board.getIds())})")
    return board


def charuco_texture(board, px_per_square: int = 60, margin_px: int = 30):
    """The board as an image, and the texture pixel of its frame's origin (the outer corner of square (0, 0)).

    Returns ``(texture, origin_px)`` for :func:`render_planar_target` (texel size
    ``board.getSquareLength() / px_per_square``).
    """
    cols, rows = board.getChessboardSize()
    s, m = int(px_per_square), int(margin_px)
    img = board.generateImage((cols * s + 2 * m, rows * s + 2 * m), marginSize=m)
    return img, (m - 0.5, m - 0.5)


@dataclass
class CharucoDetection:
    """ChArUco corners of one view: ``ids`` (N,), pixels ``corners`` (N, 2), board points ``object_points`` (N, 3)."""

    ids: np.ndarray
    corners: np.ndarray
    object_points: np.ndarray
    n_markers: int


def detect_charuco(image, board, *, min_corners: int = 6) -> CharucoDetection | None:
    """Find the ChArUco corners visible in one view (``cv2.aruco.CharucoDetector.detectBoard``).

    Works with part of the board hidden or outside the image: only the corners next to
    found markers are returned, each with its id and board position. ``None`` when fewer
    than ``min_corners`` are found or they lie on one line (useless for calibration).

    Examples
    --------
    >>> board = charuco_board()
    >>> tex, o = charuco_texture(board, 40)
    >>> K = intrinsic_matrix(alpha_x=600.0, alpha_y=600.0, u_0=320.0, v_0=240.0)
    >>> img = render_planar_target(tex, 0.04 / 40, o, K, [0.2, 0.1, 0.0], [-0.14, -0.1, 0.6], (640, 480),
    ...                            rng=np.random.default_rng(1), noise_std=2.0)
    >>> img[:, :300] = 128                                      # hide the left part of the board
    >>> det = detect_charuco(img, board)
    >>> truth = project(det.object_points, K, R_ce=[0.2, 0.1, 0], T_ce=[-0.14, -0.1, 0.6])
    >>> 6 <= len(det.ids) < 24, bool(np.abs(det.corners - truth).max() < 0.5)
    (True, True)
    """
    import cv2

    gray = _read_image(image, "image")
    det = cv2.aruco.CharucoDetector(board)
    corners, ids, _mc, mids = det.detectBoard(gray)
    if ids is None or len(ids) < max(4, int(min_corners)):
        return None
    ids = np.asarray(ids).ravel().astype(int)
    if board.checkCharucoCornersCollinear(ids.reshape(-1, 1)):
        return None
    obj = np.asarray(board.getChessboardCorners(), float)[ids]
    return CharucoDetection(ids=ids, corners=np.asarray(corners, float).reshape(-1, 2), object_points=obj,
                            n_markers=0 if mids is None else len(mids))


def calibrate_charuco(images, board, *, min_corners: int = 6, n_dist: int = 5, fix_aspect_ratio: bool = False,
                      workers: int | None = 1, progress: bool | None = None) -> CameraCalibration:
    """Calibrate a camera from ChArUco views (partial views welcome): detect, then ``calibrateCameraExtended``.

    Views with fewer than ``min_corners`` corners (or collinear ones) are listed in
    ``.rejected``; ``.object_points[k]`` holds the board points of the corners seen in view ``k``.

    Raises
    ------
    ValueError
        Fewer than 3 usable views, or images of different sizes.
    """
    images = list(images) if not isinstance(images, (str, Path)) else [images]
    if not images:
        raise ValueError("no images given")
    names = _names(images)

    def one(item):
        img, name = item
        g = _read_image(img, name)
        return (g.shape[1], g.shape[0]), detect_charuco(g, board, min_corners=min_corners)

    results = _map_views(one, list(zip(images, names)), workers, progress, "ChArUco boards")
    sizes = {size for size, _ in results}
    if len(sizes) > 1:
        raise ValueError(f"the images have different sizes {sorted(sizes)}; calibrate one camera at one resolution")
    used = [(n, d) for n, (_s, d) in zip(names, results) if d is not None]
    rejected = [n for n, (_s, d) in zip(names, results) if d is None]
    if len(used) < 3:
        raise ValueError(f"ChArUco corners (at least {min_corners}, not on one line) were found in only {len(used)} "
                         f"view(s); calibration needs at least 3. Check the board's squares, dictionary and "
                         f"legacy pattern (boards printed before OpenCV 4.6 with an even number of rows need "
                         f"board.setLegacyPattern(True))")
    if rejected:
        warnings.warn(f"too few ChArUco corners in: {', '.join(rejected)} (these views are left out)", stacklevel=2)
    (size,) = sizes
    cal = calibrate_opencv([d.object_points for _, d in used], [d.corners for _, d in used], size,
                           n_dist=n_dist, fix_aspect_ratio=fix_aspect_ratio, names=[n for n, _ in used])
    cal.rejected = rejected
    return cal


__all__ += ["charuco_board", "charuco_texture", "CharucoDetection", "detect_charuco", "calibrate_charuco"]
