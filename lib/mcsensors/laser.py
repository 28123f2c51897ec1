r"""Laser scanner (2-D LiDAR): height from a scan, line extraction, specifications.

Principle (lecture section 6, 激光扫描测距雷达). A laser range finder measures
the time of flight of a light pulse (or the phase of a modulated beam); a
rotating mirror sweeps the beam through a plane, so one revolution gives ranges
``ρ_i`` at scan angles ``φ_i``.

Height model. A scanner looking down, its scan plane containing the body ``z``
axis, sees the ground at ``φ_i ∈ [−φ_max, φ_max]`` (measured from body ``z``). The
lecture averages the vertical components of the rays:

.. math:: d_{LASER} = \frac1n \sum_{i=1}^{n} \rho_i \cos\varphi_i
          = -\frac{1}{\cos\theta\cos\phi}\, p_{z_e} + n_{l,p}.

The relation is exact when the vehicle tilts only *across* the scan plane (roll
for a scanner sweeping in the body ``x–z`` plane): every ray then gives
``ρ_i cos φ_i = −p_z / cos φ``. A tilt *within* the scan plane turns the fan
over the ground; the average is then biased upwards (at second order in the
tilt, and strongly for a wide fan): :func:`scan_model_bias`. The exact
per-ray height is ``ρ_i e_3ᵀ R b_i`` with the ray direction ``b_i`` in the body
frame (:func:`ray_heights`), and :func:`robust_height` uses it to reject
obstacles.

Conventions: body frame FRD, earth frame NED (height ``−p_z``), ``R`` from
:func:`mcsensors.rotation.euler_to_matrix`. For a downward scanner
``plane="xz"`` puts ray ``i`` at ``b_i = (sin φ_i, 0, cos φ_i)``, ``plane="yz"`` at
``(0, sin φ_i, cos φ_i)``. A free-standing 2-D scan (the 360° data) uses
:func:`polar_to_cartesian`: ``x = ρ cos a``, ``y = ρ sin a``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import validation
from ._compat import keyword_only
from .results import FitResult, free_covariance
from .rotation import euler_to_matrix
from .ultrasonic import MAX_TILT, _tilt_cos

__all__ = [
    "scan_angles", "ray_directions", "Box", "random_boxes", "simulate_scan", "Scan",
    "laser_distance", "height_from_scan", "scan_model_bias", "ray_heights", "robust_height",
    "polar_to_cartesian", "fit_line", "Line", "split_and_merge", "ransac_line",
    "LidarSpec", "VLP16",
]


# ---- input checks ---------------------------------------------------------------------------

def _scan(rho, angles, *, allow_nan=False):
    try:
        rho = np.asarray(rho, dtype=float)
        angles = np.asarray(angles, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("rho and angles must be arrays of numbers") from None
    if rho.ndim != 1 or angles.ndim != 1:
        raise ValueError(f"rho and angles must be 1-D, got shapes {rho.shape} and {angles.shape}")
    if len(rho) != len(angles):
        raise ValueError(f"rho has {len(rho)} ranges but angles has {len(angles)}: "
                         "a scan needs one angle per range")
    if len(rho) == 0:
        raise ValueError("the scan is empty: no range to average (did every return get filtered out?)")
    if not np.isfinite(angles).all():
        raise ValueError("angles contains NaN or inf")
    if allow_nan:
        if np.isinf(rho).any():
            raise ValueError("rho contains inf; mark missing returns with NaN")
    elif not np.isfinite(rho).all():
        raise ValueError("rho contains NaN or inf (missing returns): drop them first, "
                         "e.g. keep = np.isfinite(rho)")
    if (rho[np.isfinite(rho)] < 0).any():
        raise ValueError("rho must not be negative (ranges are distances)")
    return rho, angles


def scan_angles(phi_max: float, n: int) -> np.ndarray:
    """``n`` scan angles ``φ_i`` evenly spread over ``[−φ_max, φ_max]`` (rad).

    Examples
    --------
    >>> np.degrees(scan_angles(np.deg2rad(30), 5))
    array([-30., -15.,   0.,  15.,  30.])
    """
    if not 0 <= phi_max < np.pi / 2:
        raise ValueError("phi_max must lie in [0, π/2) rad for a downward scan (the rays must reach the ground)")
    if int(n) < 1:
        raise ValueError("n must be at least 1")
    return np.linspace(-phi_max, phi_max, int(n)) if n > 1 else np.zeros(1)


@keyword_only(1)
def ray_directions(angles, *, plane: str = "xz") -> np.ndarray:
    """Unit ray directions ``b_i`` in the body frame (FRD), shape ``(n, 3)``.

    Examples
    --------
    >>> ray_directions([0.0, np.pi / 2], plane="xz").round(12)
    array([[0., 0., 1.],
           [1., 0., 0.]])
    """
    a = np.asarray(angles, dtype=float)
    if plane == "xz":
        return np.c_[np.sin(a), np.zeros_like(a), np.cos(a)]
    if plane == "yz":
        return np.c_[np.zeros_like(a), np.sin(a), np.cos(a)]
    raise ValueError(f"plane must be 'xz' (sweeps forward–down) or 'yz' (sideways–down), got {plane!r}")


# ---- simulation -----------------------------------------------------------------------------

@dataclass
class Box:
    """An obstacle on the ground: ``x``/``y`` extent (m, NED, relative to the point below the
    vehicle) and ``height`` (m) above the ground."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    height: float


def random_boxes(height: float, *, n: int = 2, rng: np.random.Generator, reach: float = 0.7,
                 width=(0.05, 0.2), tall=(0.1, 0.4)) -> list:
    """``n`` random obstacles under a scan that sweeps along the earth ``x`` axis.

    Boxes are centred within ``±reach · height`` of the point below the vehicle,
    ``width`` (× height) long in ``x``, and ``tall`` (× height) high; they span
    ``y`` widely so that the scan line crosses them.

    Examples
    --------
    >>> [round(b.height, 2) for b in random_boxes(2.0, n=2, rng=np.random.default_rng(0))]
    [0.22, 0.75]
    """
    validation.generator(rng)
    if not height > 0:
        raise ValueError("height must be positive")
    boxes = []
    for _ in range(int(n)):
        c = rng.uniform(-reach, reach) * height
        w = rng.uniform(*width) * height
        boxes.append(Box(c - w / 2, c + w / 2, -3 * height, 3 * height, rng.uniform(*tall) * height))
    return boxes


@dataclass
class Scan:
    """A simulated scan: ``angles`` ``φ_i`` (rad), ranges ``rho`` ``ρ_i`` (m, NaN: no return),
    ``on_ground`` (the return came from the ground, not an obstacle)."""

    angles: np.ndarray
    rho: np.ndarray
    on_ground: np.ndarray


def _hit_box(origin, dirs, box: Box):
    """Range along each ray (NED) to ``box`` (slab method); inf where it misses."""
    lo = np.array([box.x_min, box.y_min, -box.height])
    hi = np.array([box.x_max, box.y_max, 0.0])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - origin) / dirs
        t2 = (hi - origin) / dirs
    t1 = np.where(np.isnan(t1), -np.inf, t1)
    t2 = np.where(np.isnan(t2), np.inf, t2)
    tmin = np.minimum(t1, t2)
    tmax = np.maximum(t1, t2)
    # a ray parallel to a slab and outside it never enters
    outside = (dirs == 0) & ((origin < lo) | (origin > hi))
    tmin = np.where(outside, np.inf, tmin)
    near = tmin.max(axis=1)
    far = tmax.min(axis=1)
    return np.where((near <= far) & (near > 0), near, np.inf)


def simulate_scan(height, theta, phi, angles, *, psi: float = 0.0, plane: str = "xz",
                  noise_std: float = 0.0, max_range: float = np.inf, obstacles=(),
                  rng: np.random.Generator | None = None) -> Scan:
    """Ranges ``ρ_i`` of a downward 2-D scan over flat ground (and boxes), from a tilted vehicle.

    Parameters
    ----------
    height : float
        Height ``−p_z`` of the scanner above the ground (m).
    theta, phi : float
        Pitch ``θ`` and roll ``φ`` (rad); ``psi`` is the yaw (rad), which only
        matters with obstacles.
    angles : array_like, shape (n,)
        Scan angles ``φ_i`` (rad) from the body ``z`` axis, e.g. :func:`scan_angles`.
    plane : {"xz", "yz"}
        Scan plane in the body frame.
    noise_std : float
        White range noise (m).
    max_range : float
        Returns beyond this are lost (NaN).
    obstacles : sequence of Box
    rng : numpy.random.Generator, required when ``noise_std > 0``

    Examples
    --------
    >>> s = simulate_scan(2.0, 0.0, np.deg2rad(10), scan_angles(np.deg2rad(30), 3))
    >>> np.round(s.rho * np.cos(s.angles), 4)      # roll across an xz scan: every ray gives h / cos φ
    array([2.0309, 2.0309, 2.0309])
    """
    h = float(height)
    if not h > 0:
        raise ValueError("height must be positive (the scanner is above the ground)")
    angles = np.asarray(angles, dtype=float)
    if angles.ndim != 1 or len(angles) == 0:
        raise ValueError("angles must be a non-empty 1-D array")
    validation.generator(rng, needed=noise_std > 0)
    R = euler_to_matrix(psi, theta, phi)
    dirs = ray_directions(angles, plane=plane) @ R.T          # NED
    down = dirs[:, 2]
    with np.errstate(divide="ignore"):
        rho = np.where(down > 1e-12, h / np.where(down > 1e-12, down, 1.0), np.inf)
    origin = np.array([0.0, 0.0, -h])
    on_ground = np.isfinite(rho)
    for box in obstacles:
        if not box.height < h:
            raise ValueError(f"an obstacle of height {box.height} m reaches the scanner at {h} m")
        rb = _hit_box(origin, dirs, box)
        closer = rb < rho
        rho = np.where(closer, rb, rho)
        on_ground &= ~closer
    if noise_std > 0:
        rho = rho + noise_std * rng.standard_normal(len(rho))
    lost = ~np.isfinite(rho) | (rho > max_range)
    rho = np.where(lost, np.nan, rho)
    return Scan(angles=angles, rho=rho, on_ground=on_ground & ~lost)


# ---- height from a scan ---------------------------------------------------------------------------

def laser_distance(rho, angles) -> float:
    """The lecture's ``d_LASER = (1/n) Σ ρ_i cos φ_i`` (m).

    Raises
    ------
    ValueError
        An empty scan, mismatched lengths, NaN (missing returns) or negative ranges.

    Examples
    --------
    >>> laser_distance([2.0, 2.0 / np.cos(0.5)], [0.0, 0.5])
    2.0
    """
    rho, angles = _scan(rho, angles)
    return float(np.mean(rho * np.cos(angles)))


def height_from_scan(rho, angles, theta, phi, *, max_tilt: float = MAX_TILT) -> float:
    """Height ``−p_z = cos θ cos φ · d_LASER`` (m), the lecture's model inverted.

    Parameters
    ----------
    rho, angles : array_like, shape (n,)
        Ranges ``ρ_i`` (m) and scan angles ``φ_i`` (rad) of the returns from the ground.
    theta, phi : float
        Pitch ``θ`` and roll ``φ`` (rad).
    max_tilt : float
        Larger tilts raise ``ValueError``.

    Examples
    --------
    >>> s = simulate_scan(2.0, 0.0, np.deg2rad(10), scan_angles(np.deg2rad(30), 11))
    >>> round(height_from_scan(s.rho, s.angles, 0.0, np.deg2rad(10)), 9)
    2.0
    """
    c = _tilt_cos(theta, phi, max_tilt, what="the scanner")
    if np.ndim(c) != 0:
        raise ValueError("theta and phi must be scalars: one attitude per scan")
    return float(c) * laser_distance(rho, angles)


def scan_model_bias(height, theta, phi, angles, *, plane: str = "xz") -> float:
    """Bias (m) of :func:`height_from_scan` on a noise-free flat ground: estimate − true height.

    Zero when the tilt is across the scan plane; positive and growing with the
    fan's width when the vehicle tilts within it.

    Examples
    --------
    >>> a = scan_angles(np.deg2rad(45), 91)
    >>> round(scan_model_bias(2.0, 0.0, np.deg2rad(10), a), 12)          # roll, xz scan
    0.0
    >>> round(scan_model_bias(2.0, np.deg2rad(10), 0.0, a), 3)           # pitch within the plane
    0.018
    """
    s = simulate_scan(height, theta, phi, angles, plane=plane)
    if not np.isfinite(s.rho).all():
        raise ValueError("some rays do not reach the ground at this tilt: narrow the fan or the tilt")
    return height_from_scan(s.rho, s.angles, theta, phi, max_tilt=np.pi / 2 - 1e-9) - float(height)


def ray_heights(rho, angles, theta, phi, *, plane: str = "xz") -> np.ndarray:
    """Exact height of the scanner above each return, ``h_i = ρ_i e_3ᵀ R b_i`` (m).

    On flat ground every ray gives the same ``h_i`` whatever the tilt; a return
    from an obstacle gives less (height minus the obstacle's).

    Examples
    --------
    >>> s = simulate_scan(2.0, np.deg2rad(15), np.deg2rad(-5), scan_angles(np.deg2rad(40), 5))
    >>> ray_heights(s.rho, s.angles, np.deg2rad(15), np.deg2rad(-5)).round(9)
    array([2., 2., 2., 2., 2.])
    """
    rho, angles = _scan(rho, angles, allow_nan=True)
    R = euler_to_matrix(0.0, theta, phi)
    return rho * (ray_directions(angles, plane=plane) @ R[2])


def robust_height(rho, angles, theta, phi, *, plane: str = "xz", threshold: float = 0.05,
                  max_tilt: float = MAX_TILT) -> float:
    """Height ``−p_z`` (m) from a scan with obstacles in it.

    Each return gives its exact height :func:`ray_heights`; obstacles show up
    as returns that are *too short*. The estimate is the mean of the largest
    group of returns that agree within ``±threshold`` (a one-dimensional
    consensus, as in RANSAC); of two groups of nearly the same size the farther
    one wins, since nothing lies below the ground. Missing returns (NaN) are ignored.

    Raises
    ------
    ValueError
        Empty scan, mismatched lengths, tilt beyond ``max_tilt``, or no return at all.

    Examples
    --------
    >>> a = scan_angles(np.deg2rad(40), 41)
    >>> s = simulate_scan(3.0, 0.1, -0.05, a, obstacles=[Box(0.5, 1.5, -1, 1, 1.2)])
    >>> round(robust_height(s.rho, s.angles, 0.1, -0.05), 9), round(height_from_scan(s.rho, s.angles, 0.1, -0.05), 2)
    (3.0, 2.57)
    """
    _tilt_cos(theta, phi, max_tilt, what="the scanner")
    if threshold <= 0:
        raise ValueError("threshold must be positive (m)")
    h = ray_heights(rho, angles, theta, phi, plane=plane)
    h = np.sort(h[np.isfinite(h)])
    if len(h) == 0:
        raise ValueError("no return in the scan (all NaN)")
    lo = np.searchsorted(h, h - threshold, side="left")
    hi = np.searchsorted(h, h + threshold, side="right")
    count = hi - lo
    # Prefer the farthest of the (nearly) largest groups: the ground is the farthest surface.
    best = np.flatnonzero(count >= 0.9 * count.max())[-1]
    return float(np.mean(h[lo[best]:hi[best]]))


# ---- a scan in the plane: points and lines ------------------------------------------------------------

def polar_to_cartesian(rho, angles) -> np.ndarray:
    """Points ``(x, y) = ρ (cos a, sin a)`` of a 2-D scan, shape ``(n, 2)`` (m).

    Examples
    --------
    >>> polar_to_cartesian([1.0, 2.0], [0.0, np.pi / 2]).round(12)
    array([[1., 0.],
           [0., 2.]])
    """
    rho, angles = _scan(rho, angles, allow_nan=True)
    return np.c_[rho * np.cos(angles), rho * np.sin(angles)]


@dataclass(repr=False)
class Line(FitResult):
    """A line in Hesse normal form ``x cos α + y sin α = r`` (``r ≥ 0``, the distance from the origin).

    A :class:`~mcsensors.results.FitResult` with ``params = (alpha, r)`` (rad, m).

    Attributes
    ----------
    alpha, r : float
        Direction of the normal (rad) and distance from the origin (m).
    start, end : ndarray, shape (2,)
        The two outermost points used, projected on the line (m).
    indices : ndarray of int
        Which points were used.
    residuals : ndarray, shape (n,)
        Signed orthogonal distance of each point used from the line (m); ``rms`` is their RMS.
    std, covariance
        1σ and covariance of ``(alpha, r)`` from the scatter of the points about the line.

    Examples
    --------
    >>> ln = Line(params=np.array([0.0, 1.0]), start=[1.0, -1.0], end=[1.0, 2.0])
    >>> ln.length, Line.from_dict(ln.to_dict()).end.tolist()
    (3.0, [1.0, 2.0])
    """

    start: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    end: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    indices: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)
    names: tuple = field(default=("alpha", "r"), kw_only=True)

    _saved: ClassVar[tuple] = ("start", "end")
    _rms_unit: ClassVar[str] = "m"

    def __post_init__(self):
        # from_dict hands back lists
        self.start = np.asarray(self.start, dtype=float)
        self.end = np.asarray(self.end, dtype=float)
        self.indices = np.asarray(self.indices)

    @property
    def alpha(self) -> float:
        """Direction of the normal (rad)."""
        return float(self.params[0])

    @property
    def r(self) -> float:
        """Distance of the line from the origin (m)."""
        return float(self.params[1])

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))

    @property
    def normal(self) -> np.ndarray:
        return np.array([np.cos(self.alpha), np.sin(self.alpha)])

    def distance(self, points) -> np.ndarray:
        """Signed orthogonal distance of ``points`` (n, 2) from the line (m)."""
        return np.asarray(points, float) @ self.normal - self.r


def _points(points, min_points=2):
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2), got {p.shape}")
    if not np.isfinite(p).all():
        raise ValueError("points contain NaN or inf: drop the missing returns first")
    if len(p) < min_points:
        raise ValueError(f"need at least {min_points} points to fit a line, got {len(p)}")
    return p


@keyword_only(1)
def fit_line(points, *, indices=None) -> Line:
    """Total-least-squares line through ``points`` (n, 2): minimises the orthogonal distances.

    ``indices`` (optional) says which points of a larger scan these are; it is kept in
    :attr:`Line.indices`. The 1σ of ``(alpha, r)`` come from the scatter of the
    distances (``Σ d² / (n − 2)``) and the Jacobian ``∂d/∂(α, r)``.

    Examples
    --------
    >>> ln = fit_line([[1.0, -1.0], [1.0, 0.0], [1.0, 2.0]])
    >>> round(ln.r, 12), round(float(np.degrees(ln.alpha)), 9), round(ln.length, 9)
    (1.0, 0.0, 3.0)
    """
    p = _points(points)
    c = p.mean(axis=0)
    _, s, vt = np.linalg.svd(p - c, full_matrices=False)
    if s[0] == 0:
        raise ValueError("all points coincide: the line's direction is undefined")
    n = vt[-1]
    r = float(c @ n)
    if r < 0:
        n, r = -n, -r
    alpha = float(np.arctan2(n[1], n[0]))
    d = p @ n - r
    proj = p - np.outer(d, n)
    along = proj @ np.array([-n[1], n[0]])
    J = np.c_[p @ np.array([-n[1], n[0]]), -np.ones(len(p))]     # ∂d/∂α, ∂d/∂r
    std, cov = free_covariance(J.T @ J, d, np.ones(2, bool), len(p))
    return Line(params=np.array([alpha, r]), std=std, covariance=cov, residuals=d,
                start=proj[np.argmin(along)], end=proj[np.argmax(along)],
                indices=np.arange(len(p)) if indices is None else np.asarray(indices))


def _split(p, idx, threshold, min_points, out):
    a, b = p[idx[0]], p[idx[-1]]
    chord = b - a
    norm = np.hypot(*chord)
    if norm == 0:
        dist = np.linalg.norm(p[idx] - a, axis=1)
    else:
        dist = np.abs(chord[0] * (p[idx, 1] - a[1]) - chord[1] * (p[idx, 0] - a[0])) / norm
    k = int(np.argmax(dist))
    if dist[k] > threshold and 0 < k < len(idx) - 1:
        _split(p, idx[:k + 1], threshold, min_points, out)
        _split(p, idx[k:], threshold, min_points, out)
    elif len(idx) >= min_points:
        out.append(idx)


def split_and_merge(points, *, threshold: float = 0.02, gap: float = 0.1, min_points: int = 5,
                    merge_angle: float = np.deg2rad(5.0), merge_distance: float = 0.03,
                    closed: bool = False) -> list:
    """Extract straight walls from an ordered scan (iterative end-point fit, then merging).

    1. Cut the scan where two consecutive points are more than ``gap`` apart.
    2. Split each piece at the point farthest from the chord between its ends
       while that distance exceeds ``threshold`` (Douglas–Peucker).
    3. Fit each piece of at least ``min_points`` with :func:`fit_line`.
    4. Merge lines whose normals differ by less than ``merge_angle`` and distances
       by less than ``merge_distance`` (also across a gap: a wall seen on both
       sides of an object in front of it), if the merged fit stays within ``threshold``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Points in scan order (m).
    closed : bool
        The scan goes all the way round (360°): the last point neighbours the first.

    Returns
    -------
    list of Line
        Longest first.

    Examples
    --------
    >>> x = np.linspace(0, 1, 21)
    >>> corner = np.r_[np.c_[x, np.zeros(21)], np.c_[np.ones(20), x[1:]]]   # an L, 1 m each way
    >>> [(round(ln.r, 3), round(float(np.degrees(ln.alpha)), 1)) for ln in split_and_merge(corner)]
    [(0.0, 90.0), (1.0, 0.0)]
    """
    p = _points(points, min_points=max(min_points, 2))
    n = len(p)
    order = np.arange(n)
    jumps = np.linalg.norm(np.diff(p, axis=0), axis=1) > gap
    if closed:
        breaks = np.flatnonzero(jumps) + 1
        if np.linalg.norm(p[0] - p[-1]) <= gap and len(breaks):
            # start at a break so that no wall is cut at the seam of the revolution
            order = np.roll(order, -breaks[0])
            jumps = np.linalg.norm(np.diff(p[order], axis=0), axis=1) > gap
    pieces = np.split(order, np.flatnonzero(jumps) + 1)
    segs = []
    for piece in pieces:
        if len(piece) >= 2:
            _split(p, piece, threshold, min_points, segs)
    lines = [fit_line(p[s], indices=s) for s in segs]
    merged = True
    while merged and len(lines) > 1:
        merged = False
        for i in range(len(lines)):
            for j in range(i + 1, len(lines)):
                a, b = lines[i], lines[j]
                dang = abs((a.alpha - b.alpha + np.pi) % (2 * np.pi) - np.pi)
                if dang < merge_angle and abs(a.r - b.r) < merge_distance:
                    idx = np.r_[a.indices, b.indices]
                    new = fit_line(p[idx], indices=idx)
                    if new.rms <= threshold:
                        lines[i] = new
                        del lines[j]
                        merged = True
                        break
            if merged:
                break
    return sorted(lines, key=lambda ln: -len(ln.indices))


def ransac_line(points, *, threshold: float = 0.02, n_iter: int = 200, rng: np.random.Generator):
    """The line supported by most points (RANSAC), refined by :func:`fit_line` on its inliers.

    Returns
    -------
    line : Line
    inliers : ndarray of bool, shape (n,)

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = np.linspace(-1, 1, 40)
    >>> pts = np.c_[x, 0.5 + 0.002 * rng.standard_normal(40)]
    >>> pts[::5, 1] -= 0.3                                  # 8 outliers
    >>> ln, inl = ransac_line(pts, threshold=0.01, rng=rng)
    >>> round(ln.r, 2), int(inl.sum())
    (0.5, 32)
    """
    p = _points(points)
    validation.generator(rng)
    best = None
    for _ in range(int(n_iter)):
        i, j = rng.choice(len(p), 2, replace=False)
        d = p[j] - p[i]
        nrm = np.hypot(*d)
        if nrm == 0:
            continue
        normal = np.array([-d[1], d[0]]) / nrm
        inl = np.abs((p - p[i]) @ normal) <= threshold
        if best is None or inl.sum() > best.sum():
            best = inl
    if best is None or best.sum() < 2:
        raise ValueError("no two distinct points: cannot fit a line")
    idx = np.flatnonzero(best)
    line = fit_line(p[idx], indices=idx)
    inliers = np.abs(line.distance(p)) <= threshold
    idx = np.flatnonzero(inliers)
    return fit_line(p[idx], indices=idx), inliers


# ---- specifications --------------------------------------------------------------------------------

@dataclass(frozen=True)
class LidarSpec:
    """What a LiDAR data sheet lists (the slides' performance indices, 性能指标).

    ``channels``: laser emitter–receiver pairs, one per elevation; ``points_per_second``
    in single-return mode; ``rotation_hz``: the range of spin rates; ``vfov_deg``:
    lowest and highest elevation of the channels.
    """

    name: str
    mass_kg: float
    range_m: float
    power_w: float
    hfov_deg: float
    vfov_deg: tuple
    points_per_second: float
    rotation_hz: tuple
    accuracy_m: float
    channels: int

    def vertical_resolution(self) -> float:
        """Angle between neighbouring channels (deg), assuming they are evenly spread."""
        return (self.vfov_deg[1] - self.vfov_deg[0]) / (self.channels - 1)

    def _check_rate(self, rotation_hz):
        lo, hi = self.rotation_hz
        if not lo <= rotation_hz <= hi:
            raise ValueError(f"{self.name} spins at {lo}–{hi} Hz, not {rotation_hz}")

    def points_per_revolution(self, rotation_hz: float) -> float:
        """Points in one revolution, all channels."""
        self._check_rate(rotation_hz)
        return self.points_per_second / rotation_hz

    def horizontal_resolution(self, rotation_hz: float) -> float:
        """Azimuth step between two firings of one channel (deg)."""
        return self.hfov_deg / (self.points_per_revolution(rotation_hz) / self.channels)

    def point_spacing(self, range_m: float, rotation_hz: float) -> tuple:
        """Distance (m) between neighbouring points at ``range_m``: (horizontal, vertical)."""
        return (range_m * np.deg2rad(self.horizontal_resolution(rotation_hz)),
                range_m * np.deg2rad(self.vertical_resolution()))


#: Velodyne VLP-16 (Puck) as the slides quote it: 0.83 kg, 100 m, 8 W, 360° × ±15°,
#: 300 000 points/s, 5–20 Hz, ±3 cm, 16 channels.
VLP16 = LidarSpec(name="Velodyne VLP-16", mass_kg=0.83, range_m=100.0, power_w=8.0, hfov_deg=360.0,
                  vfov_deg=(-15.0, 15.0), points_per_second=300_000.0, rotation_hz=(5.0, 20.0),
                  accuracy_m=0.03, channels=16)
