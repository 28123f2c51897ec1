r"""Three-axis magnetometer: error model, hard/soft-iron calibration, coverage, heading (lecture section 3).

The lecture's error model of the compass (subscript ``c``) is the accelerometer's,

.. math:: {}^b\mathbf m_m = \mathbf h_c(\Theta_c, {}^b\mathbf m'_m)
          = \mathbf T_c \mathbf K_c ({}^b\mathbf m'_m + \mathbf b'_c),

calibrated from the principle that, however the compass is placed, the field it
senses has the same magnitude; the lecture normalises it to one:

.. math:: \Theta_c^* = \arg\min_{\Theta_c} \sum_k
          \left(\lVert \mathbf h_c(\Theta_c, {}^b\mathbf m'_{m,k})\rVert - 1\right)^2 .

Near a vehicle the field is distorted. **Hard iron** (magnetised parts, the
field of steady currents) adds a constant vector: the offset ``b'_c``. **Soft
iron** (ferromagnetic material that the Earth's field magnetises) bends and
stretches it: a 3×3 matrix. Raw readings of a rotated sensor therefore lie on an
ellipsoid ``(m' − c)ᵀ M (m' − c) = 1`` with centre ``c = −b'_c``. Its
correction ``A`` (``A² = M`` up to scale) is symmetric positive definite: a
symmetric ``A`` is the form a norm can determine, because any ``Q A`` with
``Q`` orthogonal gives the same norms (the identifiability argument of the
accelerometer section, see :mod:`mcsensors.triaxial`). The models are

* ``"diagonal"``: ``T_c = I``, ``K_c = diag(s)``: 6 parameters (an axis-aligned ellipsoid);
* ``"lecture"``: the slides' 9 parameters; the three angles of ``T_c`` are
  invisible to the norm, so they are held at zero with an :class:`UnobservableWarning`;
* ``"sphere"``: hard iron only, ``K_c = s I``: 4 parameters (a flight stack's first stage);
* ``"ellipsoid"``: hard and soft iron, ``T_c K_c = A`` symmetric: 9 parameters,
  fitted in stages as the flight stacks do: a closed-form algebraic ellipsoid
  (Li and Griffiths, 2004), a sphere by Levenberg–Marquardt, then the full ellipsoid.

The measurement model is ``ᵇm_m = Rᵀ ᵉm + b_m + n_m`` with a random-walk bias
``ḃ_m = n_{b_m}`` and, on a multicopter, an interference that follows the motor
current. The tilt-compensated heading uses pitch and roll from the calibrated
accelerometer; the declination ``D`` turns the magnetic heading into the true one.

Conventions: samples are rows ``(N, 3)`` in the sensor's unit (counts, gauss,
µT); the calibrated field has norm ``field_norm`` (1 by default, as in the
lecture). Earth frame NED, body frame FRD, angles in radians.
"""

from __future__ import annotations

import datetime
import functools
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from . import noise
from .optimize import levenberg_marquardt
from .triaxial import (
    TriaxialCalibration,
    UnobservableWarning,
    _norm_jacobian,
    check_samples,
    default_x0,
    fit_norm,
    free_covariance,
    model_matrices,
    param_names,
)

__all__ = [
    "MODELS", "PARAM_NAMES", "EARTH_FIELD_GA", "EARTH_FIELD_UT", "PX4_LM_FIT_QMC5883L",
    "MagCalibration", "Quality", "AlgebraicEllipsoid",
    "PoorCoverageWarning", "CalibrationQualityWarning", "UnobservableWarning",
    "h_c", "calibrate", "fit_ellipsoid_algebraic", "ellipsoid_matrix", "ellipsoid_params",
    "params_from_distortion",
    "sphere_sectors", "sector_index", "coverage", "sector_counts", "check_quality",
    "field_directions", "simulate_raw", "earth_field", "GeomagneticField", "geomagnetic_field",
    "HorizontalFieldWarning", "measure", "Measurement", "fit_current_gain",
    "tilt_compensate", "heading", "wrap_angle",
]

#: Parameter names of the magnetometer's own models (the others are in :mod:`mcsensors.triaxial`).
PARAM_NAMES = {
    "sphere": ("s", "b_x", "b_y", "b_z"),
    "ellipsoid": ("a_xx", "a_yy", "a_zz", "a_xy", "a_xz", "a_yz", "b_x", "b_y", "b_z"),
}
MODELS = ("diagonal", "lecture", "sphere", "ellipsoid")

#: The Earth's field strength at the surface, about 22 to 67 µT (0.22 to 0.67 gauss) anywhere on Earth.
EARTH_FIELD_UT = (22.0, 67.0)
EARTH_FIELD_GA = (0.22, 0.67)

#: What PX4's own fit (``lm_fit.cpp`` of its commander, PX4-Autopilot @ 25ed6b67, built here with
#: g++ 12; float32) gives on the QMC5883L recording (raw counts, all 22 745 samples), called as
#: ``mag_calibration.cpp`` does: sphere from offset 0 and PX4's start radius, then the ellipsoid.
#: Corrected field ``S (m − offset)`` with ``S = [[d0, o0, o1], [o0, d1, o2], [o1, o2, d2]]``
#: normalised to ``sphere_radius``. PX4 itself would reject this recording: its sphere stage stops
#: off the centre (``sphere_offset``) and reports failure, so its commander never runs the ellipsoid
#: ("unable to fit mag"; its radius window 0.2–0.7 assumes gauss, and in gauss, counts / 3000, the
#: sphere from offset 0 wanders off to a 25 G sphere). Run on from the sphere anyway, the ellipsoid
#: stage settles after 4 iterations at the values below.
PX4_LM_FIT_QMC5883L = {
    "commit": "25ed6b67fb1174d88b4834076ec812c3fabd139d",
    "sphere_radius": 1233.7371826171875,
    "sphere_offset": (6230.41455078125, 479.1904296875, 3507.16259765625),
    "accepted_by_px4": False,
    "offset": (6194.85546875, 251.53813171386719, 3476.475830078125),
    "diag": (1.1396421194076538, 1.7205694913864136, 0.77785766124725342),
    "offdiag": (-0.035132378339767456, -0.0074113938026130199, -0.050681676715612411),
    "seconds": 0.22,
}


class PoorCoverageWarning(UnobservableWarning):
    """The samples cover too little of the sphere: some parameters are badly determined."""


class CalibrationQualityWarning(UserWarning):
    """A calibration did not pass its quality checks (see ``cal.quality.reasons``)."""


# ---- the models --------------------------------------------------------------------------------

_SYM = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def ellipsoid_matrix(params) -> tuple[np.ndarray, np.ndarray]:
    """``(A, b')`` from the ellipsoid parameters ``[a_xx a_yy a_zz a_xy a_xz a_yz b_x b_y b_z]``.

    Examples
    --------
    >>> A, b = ellipsoid_matrix([2, 1, 1, 0.1, 0, 0, 5, 0, 0])
    >>> A[0], b
    (array([2. , 0.1, 0. ]), array([5., 0., 0.]))
    """
    p = np.asarray(params, dtype=float)
    if p.shape != (9,):
        raise ValueError(f"the ellipsoid model has 9 parameters {PARAM_NAMES['ellipsoid']}, got shape {p.shape}")
    A = np.empty((3, 3))
    for k, (i, j) in enumerate(_SYM):
        A[i, j] = A[j, i] = p[k]
    return A, p[6:].copy()


def ellipsoid_params(A, b) -> np.ndarray:
    """Inverse of :func:`ellipsoid_matrix`; ``A`` must be symmetric."""
    A = np.asarray(A, dtype=float)
    if A.shape != (3, 3) or not np.allclose(A, A.T, rtol=1e-10, atol=1e-12 * np.abs(A).max()):
        raise ValueError("the soft-iron matrix A must be a symmetric 3×3 matrix")
    return np.r_[[A[i, j] for i, j in _SYM], np.asarray(b, dtype=float).reshape(3)]


def _matrices(params, model):
    """``(A = T K, b')`` for any of the four models."""
    if model == "ellipsoid":
        return ellipsoid_matrix(params)
    if model == "sphere":
        p = np.asarray(params, dtype=float)
        if p.shape != (4,):
            raise ValueError(f"the sphere model has 4 parameters {PARAM_NAMES['sphere']}, got shape {p.shape}")
        return p[0] * np.eye(3), p[1:].copy()
    T, K, b = model_matrices(params, model)
    return T @ K, b


def _names(model):
    if model in PARAM_NAMES:
        return PARAM_NAMES[model]
    if model in ("diagonal", "lecture"):
        return param_names(model)
    raise ValueError(f"unknown model {model!r}: choose one of {', '.join(map(repr, MODELS))}")


def h_c(params, raw, model: str = "lecture") -> np.ndarray:
    """The lecture's ``h_c(Θ_c, m'_m) = T_c K_c (m'_m + b'_c)``, for any of :data:`MODELS`.

    Parameters
    ----------
    params : array_like
        ``Θ_c`` in the order of the model's parameter names (``"lecture"``:
        ``[Δψ Δθ Δφ s_x s_y s_z b'_x b'_y b'_z]``; ``"ellipsoid"``: the six
        entries of the symmetric ``A`` then ``b'``).
    raw : array_like, shape (N, 3) or (3,)
    model : {"lecture", "diagonal", "sphere", "ellipsoid"}

    Examples
    --------
    >>> h_c([0.5, 1.0, 2.0, -2.0, 0.0, 0.0], [4.0, 1.0, 0.5], model="diagonal")
    array([1., 1., 1.])
    """
    A, b = _matrices(params, model)
    x = np.asarray(raw, dtype=float)
    single = x.ndim == 1
    x = check_samples(np.atleast_2d(x), "raw")
    out = (x + b) @ A.T
    return out[0] if single else out


# ---- equal-area sectors and coverage -------------------------------------------------------------

def sphere_sectors(n: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Leopardi's recursive zonal equal-area partition of the sphere into ``n`` sectors.

    Two polar caps and collars between them; collar ``i`` is cut into
    ``counts[i]`` sectors of equal longitude. Every sector has area ``4π/n``
    exactly: the collar edges are placed where the area above them is a whole
    number of sectors (Archimedes: the area above ``z`` is ``2π(1 − z)``).

    Returns
    -------
    z_edges : ndarray, shape (n_zones + 1,)
        ``z = cos(colatitude)`` of the zone edges, from 1 (north pole) to −1.
    counts : ndarray of int, shape (n_zones,)
        Sectors per zone (1 for each cap); ``counts.sum() == n``.

    Examples
    --------
    >>> z, counts = sphere_sectors(100)
    >>> counts.tolist(), int(counts.sum())
    ([1, 6, 11, 15, 17, 17, 15, 11, 6, 1], 100)
    >>> np.allclose(2 * np.pi * -np.diff(z) / counts, 4 * np.pi / 100)   # equal areas
    True
    """
    n = int(n)
    if n < 2:
        raise ValueError(f"a partition needs at least 2 sectors, got {n}")
    if n == 2:
        return np.array([1.0, 0.0, -1.0]), np.array([1, 1])
    area = 4 * np.pi / n
    theta_c = 2 * np.arcsin(np.sqrt(1.0 / n))          # polar cap of one sector's area
    n_collars = max(1, int(round((np.pi - 2 * theta_c) / np.sqrt(area))))
    delta = (np.pi - 2 * theta_c) / n_collars
    ideal = [(2 * np.pi * (np.cos(theta_c + i * delta) - np.cos(theta_c + (i + 1) * delta))) / area
             for i in range(n_collars)]
    counts, carry = [], 0.0
    for y in ideal:                                     # round, carrying the remainder along
        m = int(round(y + carry))
        carry += y - m
        counts.append(m)
    counts = np.array([1, *counts, 1])
    counts[-2] += n - counts.sum()                      # guard: the total is exactly n
    z_edges = 1 - 2 * np.r_[0, np.cumsum(counts)] / n   # area above = (sectors so far) × area
    return z_edges, counts


def sector_index(directions, n: int = 100) -> np.ndarray:
    """Index (0 … n−1) of the equal-area sector (:func:`sphere_sectors`) each direction falls in.

    Examples
    --------
    >>> sector_index([[0, 0, 1], [0, 0, -1], [1, 0, 0]], n=100).tolist()
    [0, 99, 50]
    """
    u = check_samples(directions, "directions")
    norms = np.linalg.norm(u, axis=1)
    if np.any(norms == 0):
        raise ValueError("a direction of length zero has no sector")
    u = u / norms[:, None]
    z_edges, counts = sphere_sectors(n)
    zone = np.searchsorted(-z_edges[1:-1], -u[:, 2], side="right")
    lon = np.mod(np.arctan2(u[:, 1], u[:, 0]), 2 * np.pi)
    k = np.minimum((lon / (2 * np.pi) * counts[zone]).astype(int), counts[zone] - 1)
    return np.r_[0, np.cumsum(counts)][zone] + k


def sector_counts(directions, n: int = 100) -> np.ndarray:
    """Number of directions in each of the ``n`` equal-area sectors, shape ``(n,)``."""
    return np.bincount(sector_index(directions, n), minlength=n)


def coverage(directions, n: int = 100, min_count: int = 1) -> float:
    """Share of the ``n`` equal-area sphere sectors holding at least ``min_count`` directions.

    Use it on *calibrated* readings (or raw readings minus the fitted centre):
    raw counts all point one way.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> round(coverage(field_directions(5000, rng=rng)), 2)
    1.0
    >>> round(coverage(field_directions(5000, rng=rng, kind="hemisphere")), 2)
    0.5
    """
    return float(np.mean(sector_counts(directions, n) >= min_count))


# ---- closed-form (algebraic) ellipsoid fit -------------------------------------------------------

@dataclass
class AlgebraicEllipsoid:
    """A quadric ``(x − c)ᵀ M (x − c) = 1`` fitted in closed form.

    ``M`` is an ellipsoid when positive definite (``is_ellipsoid``);
    ``semi_axes`` are ``1/√eig(M)`` (NaN where an eigenvalue is not positive).
    """

    center: np.ndarray
    M: np.ndarray
    method: str

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvalsh(self.M)

    @property
    def is_ellipsoid(self) -> bool:
        ev = self.eigenvalues
        return bool(np.all(np.isfinite(ev)) and ev[0] > 1e-9 * abs(ev[-1]) and ev[0] > 0)

    @property
    def semi_axes(self) -> np.ndarray:
        ev = self.eigenvalues
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(ev > 0, 1 / np.sqrt(np.abs(ev)), np.nan)

    @property
    def radius(self) -> float:
        """Geometric mean of the semi-axes: the radius of the sphere of the same volume."""
        return float(np.prod(self.semi_axes) ** (1 / 3))

    def correction(self, field_norm: float = 1.0) -> np.ndarray:
        """Symmetric ``A = field_norm · M^{1/2}``: ``‖A (x − c)‖ = field_norm`` on the ellipsoid."""
        w, V = np.linalg.eigh(self.M)
        if w[0] <= 0:
            raise ValueError("the fitted quadric is not an ellipsoid (M is not positive definite), "
                             "so it has no square root: the samples do not surround the centre")
        return field_norm * (V * np.sqrt(w)) @ V.T


def fit_ellipsoid_algebraic(samples, method: str = "li-griffiths", k: float = 4.0) -> AlgebraicEllipsoid:
    """Closed-form ellipsoid through raw readings: the start for the iterative fit.

    The quadric ``xᵀ M x + 2 nᵀ x + d = 0`` is linear in its ten coefficients
    and is fitted by linear least squares (the *algebraic* distance; the data
    are centred and scaled first so raw counts are well conditioned).

    * ``"li-griffiths"`` (Li and Griffiths, 2004): minimise the algebraic
      distance subject to ``k J − I² = 1`` with ``I = a + b + c`` and
      ``J = ab + bc + ca − f² − g² − h²``. With ``k = 4`` the solution is always
      an ellipsoid: a generalised eigenproblem, no iteration. It is biased
      towards rounder shapes when the true ellipsoid is very elongated (shortest
      semi-axis below half the longest), which the iterative fit then removes.
    * ``"quadric"``: the general quadric with ``d`` fixed at −1 (the data's mean
      lies inside), nine unknowns. May return a hyperboloid when the samples do
      not surround the centre; ``is_ellipsoid`` says so.

    Returns
    -------
    AlgebraicEllipsoid

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> raw = simulate_raw(field_directions(500, rng=rng), field=100.0, hard_iron=[300, -50, 20],
    ...                    soft_iron=np.diag([1.2, 1.0, 0.8]), rng=rng)
    >>> e = fit_ellipsoid_algebraic(raw)
    >>> np.round(e.center, 6), np.round(np.sort(e.semi_axes), 6)
    (array([300., -50.,  20.]), array([ 80., 100., 120.]))
    """
    x = check_samples(samples, "samples", min_rows=10)
    c0 = x.mean(axis=0)
    s = np.sqrt(np.mean(np.sum((x - c0) ** 2, axis=1)))
    if not s > 0:
        raise ValueError("all samples are identical: rotate the sensor while recording")
    y = (x - c0) / s
    X, Y, Z = y.T
    if method == "li-griffiths":
        D = np.c_[X * X, Y * Y, Z * Z, 2 * Y * Z, 2 * X * Z, 2 * X * Y, 2 * X, 2 * Y, 2 * Z, np.ones(len(y))]
        S = D.T @ D
        S11, S12, S22 = S[:6, :6], S[:6, 6:], S[6:, 6:]
        C = np.zeros((6, 6))
        C[:3, :3] = k / 2 - 1
        np.fill_diagonal(C[:3, :3], -1)
        C[3:, 3:] = -k * np.eye(3)
        try:
            T = np.linalg.solve(S22, S12.T)
            E = np.linalg.solve(C, S11 - S12 @ T)
        except np.linalg.LinAlgError:
            raise ValueError("the algebraic fit is singular: the samples lie on a plane or a line; "
                             "rotate the sensor about more than one axis") from None
        w, V = np.linalg.eig(E)
        w = np.real(w)
        i = int(np.argmax(w))
        v1 = np.real(V[:, i])
        v = np.r_[v1, -T @ v1]
        a, b, c, f, g, h, p, q, r, d = v
        Mq = np.array([[a, h, g], [h, b, f], [g, f, c]])
        n_ = np.array([p, q, r])
    elif method == "quadric":
        D = np.c_[X * X, Y * Y, Z * Z, 2 * X * Y, 2 * X * Z, 2 * Y * Z, 2 * X, 2 * Y, 2 * Z]
        try:
            v = np.linalg.solve(D.T @ D, D.sum(axis=0))
        except np.linalg.LinAlgError:
            raise ValueError("the algebraic fit is singular: the samples lie on a plane or a line; "
                             "rotate the sensor about more than one axis") from None
        Mq = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
        n_ = v[6:]
        d = -1.0
    else:
        raise ValueError(f"unknown method {method!r}: use 'li-griffiths' or 'quadric'")
    try:
        cy = -np.linalg.solve(Mq, n_)
    except np.linalg.LinAlgError:
        raise ValueError("the algebraic fit has no centre (a degenerate quadric): "
                         "the samples do not constrain an ellipsoid; rotate the sensor over the whole sphere") from None
    rhs = cy @ Mq @ cy - d                           # (y − c)ᵀ M (y − c) = cᵀMc − d
    if rhs < 0:                                      # overall sign of the quadric is free
        Mq, rhs = -Mq, -rhs
    if rhs == 0:
        raise ValueError("the algebraic fit is degenerate (a cone): rotate the sensor over the whole sphere")
    M = Mq / rhs / s ** 2
    return AlgebraicEllipsoid(center=c0 + s * cy, M=(M + M.T) / 2, method=method)


# ---- iterative fits: sphere and ellipsoid -------------------------------------------------------

def _residuals(p, x, model, target):
    """``‖A (x_k + b')‖ − target`` for samples ``x`` of shape ``(N, 3)``."""
    return _residuals_t(p, np.ascontiguousarray(x.T), model, target)


def _jacobian(p, x, model, target):
    """``∂(‖A (x + b')‖ − r)/∂Θ`` for the sphere and ellipsoid models, shape ``(N, n)``."""
    return _jacobian_t(p, np.ascontiguousarray(x.T), model, target)


# The fits work on the transposed samples ``xT`` (3, N): every row is contiguous, and the
# 3×3 products go through einsum, which stays fast where small BLAS calls thread badly.

def _residuals_t(p, xT, model, target):
    A, b = _matrices(p, model)
    hT = np.einsum("ij,jn->in", A, xT + b[:, None])
    return np.sqrt(np.einsum("in,in->n", hT, hT)) - target


def _jacobian_t(p, xT, model, target):
    A, b = _matrices(p, model)
    uT = xT + b[:, None]
    hT = np.einsum("ij,jn->in", A, uT)
    gT = hT / np.sqrt(np.einsum("in,in->n", hT, hT))      # unit vectors h/‖h‖, as rows
    if model == "sphere":
        Jt = np.empty((4, uT.shape[1]))
        Jt[0] = np.einsum("in,in->n", gT, uT)              # ‖u‖ (for s > 0)
        Jt[1:] = p[0] * gT
        return Jt.T
    Jt = np.empty((9, uT.shape[1]))
    for k, (i, j) in enumerate(_SYM):
        if i == j:
            np.multiply(gT[i], uT[j], out=Jt[k])
        else:
            np.multiply(gT[i], uT[j], out=Jt[k])
            Jt[k] += gT[j] * uT[i]
    Jt[6:] = np.einsum("ji,jn->in", A, gT)                  # Aᵀ g
    return Jt.T


def _lm(x, model, target, p0, solver):
    """Levenberg–Marquardt on the norm residuals; returns ``(params, residuals, nfev, final Jacobian)``."""
    xT = np.ascontiguousarray(x.T)
    res = lambda p: _residuals_t(p, xT, model, target)  # noqa: E731
    jac = lambda p: _jacobian_t(p, xT, model, target)   # noqa: E731
    if solver == "lm":
        sol = levenberg_marquardt(res, jac, p0, lam0=1e-2)
        return sol.x, sol.fun, int(sol.nfev), sol.jac
    if solver == "minpack":
        sol = least_squares(res, p0, jac=jac, method="lm", x_scale="jac",
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200 * len(p0))
        return sol.x, sol.fun, int(sol.nfev), sol.jac
    raise ValueError(f"unknown solver {solver!r}: use 'lm' (mcsensors.optimize) or 'minpack' (scipy)")


def _polar(A):
    """The symmetric positive semi-definite factor ``(AᵀA)^{1/2}``: same norms ``‖A u‖``."""
    w, V = np.linalg.eigh(A.T @ A)
    return (V * np.sqrt(np.clip(w, 0, None))) @ V.T


def params_from_distortion(hard_iron, soft_iron=None, field: float = 1.0, field_norm: float = 1.0) -> np.ndarray:
    """The ellipsoid parameters that undo ``raw = field · S u + o``.

    For hard iron ``o`` and soft iron ``S`` the calibration is
    ``A = (field_norm/field) (S Sᵀ)^{−1/2}`` (symmetric: a rotation in ``S`` is
    invisible to norms) and ``b' = −o``.

    Examples
    --------
    >>> np.round(params_from_distortion([10, 0, 0], np.diag([2.0, 1.0, 0.5])), 3)
    array([  0.5,   1. ,   2. ,   0. ,   0. ,   0. , -10. ,  -0. ,  -0. ])
    """
    S = np.eye(3) if soft_iron is None else np.asarray(soft_iron, dtype=float)
    if S.shape != (3, 3):
        raise ValueError(f"soft_iron must be a 3×3 matrix, got shape {S.shape}")
    w, V = np.linalg.eigh(S @ S.T)
    if w[0] <= 0:
        raise ValueError("soft_iron must be invertible")
    A = field_norm / field * (V / np.sqrt(w)) @ V.T
    return ellipsoid_params((A + A.T) / 2, -np.asarray(hard_iron, dtype=float))


# ---- the result and its quality ----------------------------------------------------------------

@dataclass
class Quality:
    """Quality of a magnetometer calibration, flight-stack style.

    Attributes
    ----------
    n_samples : int
    coverage : float
        Share of equal-area sphere sectors with samples (calibrated directions).
    fitness : float
        RMS of the norm residuals in the *sensor's* unit (ArduPilot's "fitness").
    radius : float
        Fitted field strength in the sensor's unit.
    passed : bool
    reasons : tuple of str
        Why it failed (empty when it passed).
    thresholds : dict
        The limits used.
    """

    n_samples: int
    coverage: float
    fitness: float
    radius: float
    passed: bool
    reasons: tuple
    thresholds: dict


@dataclass
class MagCalibration(TriaxialCalibration):
    """A magnetometer calibration ``m = T_c K_c (m' + b'_c)`` with its fitted radius and quality.

    Everything of :class:`mcsensors.triaxial.TriaxialCalibration` (``.T .K .b
    .params .std .covariance .residuals .rms .apply``) plus:

    Attributes
    ----------
    radius : float
        Field strength in the sensor's unit: the geometric mean of the raw
        ellipsoid's semi-axes, ``field_norm / det(T K)^{1/3}``.
    coverage : float
        Share of equal-area sphere sectors holding calibrated samples.
    quality : Quality
    stages : dict
        RMS norm residual (calibrated units) after each stage of the fit.
    algebraic : AlgebraicEllipsoid or None
        The closed-form start (``"ellipsoid"`` only).

    For ``"ellipsoid"``, ``K = det(A)^{1/3} I`` and ``T = A / det(A)^{1/3}``
    (symmetric, determinant 1), so ``T K = A``.
    """

    radius: float = float("nan")
    coverage: float = float("nan")
    quality: Quality | None = None
    stages: dict = field(default_factory=dict)
    algebraic: AlgebraicEllipsoid | None = None

    @property
    def A(self) -> np.ndarray:
        """The whole correction matrix ``T_c K_c``."""
        return self.T @ self.K

    @property
    def offset(self) -> np.ndarray:
        """Hard-iron offset (centre of the raw ellipsoid) as flight stacks store it: ``−b'_c``."""
        return -self.b

    @property
    def soft_iron(self) -> np.ndarray:
        """``T_c K_c`` scaled to determinant 1: ``soft_iron @ (raw − offset)`` has norm ≈ ``radius``."""
        return self.A * (self.radius / self.target_norm)

    @property
    def fitness(self) -> float:
        """RMS norm residual in the sensor's unit."""
        return self.rms * self.radius / self.target_norm

    def to_dict(self) -> dict:
        d = super().to_dict()
        d.update(radius=self.radius, coverage=self.coverage)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "MagCalibration":
        """Rebuild from :meth:`to_dict` (fit diagnostics are not kept).

        Examples
        --------
        >>> rng = np.random.default_rng(3)
        >>> raw = simulate_raw(field_directions(300, rng=rng), field=50.0, hard_iron=[5, 1, -2], rng=rng)
        >>> cal = calibrate(raw, model="ellipsoid")
        >>> back = MagCalibration.from_dict(cal.to_dict())
        >>> np.allclose(back.apply(raw), cal.apply(raw)), round(back.radius, 6)
        (True, 50.0)
        """
        model = d["model"]
        names = _names(model)
        try:
            params = np.array([float(d["params"][n]) for n in names])
        except KeyError as e:
            raise ValueError(f"model {model!r} needs parameter {e.args[0]!r}") from None
        std = np.array([np.inf if d.get("std", {}).get(n) is None else d["std"][n] for n in names], float)
        target = float(d.get("target_norm", 1.0))
        T, K, b = _split(params, model)
        n = len(names)
        return cls(model=model, params=params, param_names=names, T=T, K=K, b=b, target_norm=target,
                   residuals=np.zeros(0), cost_before=float(d.get("cost_before", np.nan)),
                   cost_after=float(d.get("cost_after", np.nan)), std=std,
                   covariance=np.full((n, n), np.nan), singular_values=np.full(n, np.nan),
                   rank=n - len(d.get("unobservable", ())), unobservable=tuple(d.get("unobservable", ())),
                   radius=float(d.get("radius", _radius(T @ K, target))),
                   coverage=float(d.get("coverage", np.nan)))


def _split(params, model):
    """``(T, K, b')`` of the result for any model (``T K = A``)."""
    if model in ("diagonal", "lecture"):
        return model_matrices(params, model)
    A, b = _matrices(params, model)
    s = np.cbrt(np.linalg.det(A))
    return A / s, s * np.eye(3), b


def _radius(A, target):
    return float(target / np.cbrt(abs(np.linalg.det(A))))


def _hemisphere(u):
    """``(one_hemisphere, axis)``: do unit directions ``u`` all lie within about 95° of their mean?"""
    mean = u.mean(axis=0)
    r = np.linalg.norm(mean)
    axis = mean / r if r > 0 else np.array([0.0, 0.0, 1.0])
    return bool(r > 0.2 and np.min(u @ axis) > -0.1), axis


def _check_not_planar(x, what="magnetometer samples"):
    """Raw readings of a sensor turned about one axis lie on an ellipse in one plane."""
    w, V = np.linalg.eigh(np.cov(x.T))
    if not w[-1] > 0:
        raise ValueError(f"all {what} are identical: rotate the sensor while recording")
    if w[0] < 1e-3 * w[-1]:
        raise ValueError(
            f"the {what} lie on one plane (normal {np.round(V[:, 0], 2)} in sensor axes, thickness "
            f"{np.sqrt(w[0] / w[-1]):.1%} of the width): the sensor was turned about one axis only, which "
            "leaves the offset and scale along that axis undetermined. Rotate it about all three axes, "
            "through every orientation (upside down included)")


def _combination(vec, names, top=3):
    """A parameter combination as text, e.g. ``0.71 b_z − 0.70 a_zz``."""
    order = np.argsort(-np.abs(vec))[:top]
    order = [i for i in order if abs(vec[i]) > 0.1 * abs(vec[order[0]])]
    sign = np.sign(vec[order[0]])
    out = ""
    for k, i in enumerate(order):
        c = sign * vec[i]
        out += (f"{c:.2f} " if k == 0 else (" + " if c >= 0 else " − ") + f"{abs(c):.2f} ") + names[i]
    return out


def check_quality(cal: MagCalibration, samples, *, min_samples: int = 100, min_coverage: float = 0.6,
                  max_fitness: float | None = None, field_range: tuple | None = None,
                  n_sectors: int = 100) -> Quality:
    """Judge a calibration as the flight stacks do, and say why it fails.

    Parameters
    ----------
    cal : MagCalibration
    samples : array_like, shape (N, 3)
        The raw readings it was fitted to.
    min_samples : int
        Fewest samples accepted.
    min_coverage : float
        Smallest accepted share of the ``n_sectors`` equal-area sectors holding
        calibrated samples.
    max_fitness : float, optional
        Largest accepted RMS norm residual in the sensor's unit; default 5 % of
        the fitted radius.
    field_range : (float, float), optional
        Plausible field strength in the sensor's unit, e.g. :data:`EARTH_FIELD_GA`
        for readings in gauss; ``None`` skips the check (raw counts with an
        unknown sensitivity).
    n_sectors : int

    Returns
    -------
    Quality
        ``reasons`` lists every failed check: too few samples, poor coverage,
        fitness above the threshold, radius outside the plausible Earth-field
        range, a non-positive-definite fit.
    """
    x = check_samples(samples, "samples")
    return _quality(cal, len(x), cal.apply(x), min_samples=min_samples, min_coverage=min_coverage,
                    max_fitness=max_fitness, field_range=field_range, n_sectors=n_sectors)


def _quality(cal, n, calibrated, *, min_samples, min_coverage, max_fitness, field_range, n_sectors):
    reasons = []
    if n < min_samples:
        reasons.append(f"too few samples: {n} < {min_samples}; record longer while rotating the sensor")
    cov = coverage(calibrated, n_sectors)
    if cov < min_coverage:
        reasons.append(f"poor coverage: samples in {100 * cov:.0f} % of {n_sectors} equal-area sectors "
                       f"(need {100 * min_coverage:.0f} %); turn the sensor through every orientation, "
                       "upside down included")
    limit = 0.05 * cal.radius if max_fitness is None else float(max_fitness)
    if not cal.fitness <= limit:
        reasons.append(f"fitness {cal.fitness:.4g} above the threshold {limit:.4g} (RMS norm residual in "
                       "sensor units): a model too simple for the data (a sphere where there is soft iron; try "
                       "model='ellipsoid'), moving iron or currents nearby, or a disturbed sensor")
    if field_range is not None:
        lo, hi = field_range
        if not lo <= cal.radius <= hi:
            reasons.append(f"radius {cal.radius:.4g} outside the plausible Earth-field range [{lo:g}, {hi:g}]: "
                           "a wrong sensitivity, strong local disturbance, or a poor fit")
    ev = np.linalg.eigvalsh((cal.A + cal.A.T) / 2)
    alg = cal.algebraic
    if ev[0] <= 1e-6 * ev[-1]:
        reasons.append(f"non-positive-definite fit: the correction matrix has eigenvalues {np.round(ev, 6)}")
    elif alg is not None and not alg.is_ellipsoid:
        reasons.append("non-positive-definite fit: the closed-form quadric is not an ellipsoid (eigenvalues "
                       f"{np.array2string(alg.eigenvalues, precision=3)}); the samples do not surround the "
                       "centre, so the soft iron rests on the iterative fit alone")
    thresholds = dict(min_samples=min_samples, min_coverage=min_coverage, max_fitness=limit,
                      field_range=field_range, n_sectors=n_sectors)
    return Quality(n_samples=n, coverage=cov, fitness=cal.fitness, radius=cal.radius,
                   passed=not reasons, reasons=tuple(reasons), thresholds=thresholds)


#: The closed form and the early stages run on at most this many (evenly spaced) samples.
_SUBSAMPLE = 20_000


def _fit_own(x, model, target, x0, solver, algebraic):
    """Staged fit: closed form, sphere, then (for ``"ellipsoid"``) the ellipsoid.

    The closed form and the sphere stage run on an evenly spaced subsample of at most
    ``_SUBSAMPLE`` readings; the last stage converges on it too and is then polished
    on all samples, so 10⁶ samples cost a few passes over the data.

    Returns params, residuals (all samples), nfev, stages (RMS after each stage), algebraic fit, and
    the Jacobian at the solution (``None`` when it must be recomputed).
    """
    stages = {}
    alg = None
    nfev = 0
    sub = x[:: max(1, len(x) // _SUBSAMPLE)]
    rms = lambda r: float(np.sqrt(np.mean(r ** 2)))  # noqa: E731
    if x0 is None:
        # Stage 0: a closed-form start. The Li–Griffiths ellipsoid when it is one,
        # else the axis-aligned ellipsoid of triaxial.default_x0.
        try:
            alg = fit_ellipsoid_algebraic(sub, method=algebraic)
        except ValueError:
            alg = None
        A_alg = None
        if alg is not None and alg.is_ellipsoid:
            centre, r0 = alg.center, alg.radius
            A_alg = alg.correction(target)
            stages["algebraic"] = rms(_residuals(ellipsoid_params(A_alg, -centre), sub, "ellipsoid", target))
        else:
            p = default_x0(sub, target, "diagonal")
            centre, r0 = -p[3:], target / np.cbrt(np.prod(p[:3]))
        # Stage 1: sphere (hard iron only), as the flight stacks start.
        ps, rs, nfev, _ = _lm(sub, "sphere", target, np.r_[target / r0, -centre], solver)
        stages["sphere"] = rms(rs)
        if model == "sphere":
            p0 = ps
        else:
            # Stage 2: the ellipsoid, from whichever of the closed form and the sphere fits better
            # (the closed form is poor when the samples cover little of the sphere).
            p0 = ellipsoid_params(ps[0] * np.eye(3), ps[1:])
            if A_alg is not None and stages["algebraic"] < stages["sphere"]:
                p0 = ellipsoid_params(A_alg, -centre)
            if len(sub) < len(x):
                p0, _, n1, _ = _lm(sub, model, target, p0, solver)
                nfev += n1
    else:
        p0 = np.asarray(x0, dtype=float)
        if p0.shape != (len(PARAM_NAMES[model]),):
            raise ValueError(f"x0 must have {len(PARAM_NAMES[model])} entries {PARAM_NAMES[model]}, "
                             f"got shape {p0.shape}")
    p, r, n2, J = _lm(x, model, target, p0, solver)
    stages[model] = rms(r)
    flipped = p.copy()
    if model == "ellipsoid":                     # sign flips of A's eigenvalues are invisible to norms
        A, b = ellipsoid_matrix(p)
        flipped = ellipsoid_params(_polar(A), b)
    elif p[0] < 0:
        flipped[0] = -p[0]
    if not np.allclose(flipped, p, rtol=1e-12, atol=0):
        p, J = flipped, None                     # same residuals, another Jacobian
    return p, r, nfev + n2, stages, alg, J


def calibrate(samples, model: str = "diagonal", field_norm: float | None = None, *, x0=None,
              solver: str = "lm", algebraic: str = "li-griffiths", min_samples: int = 100,
              min_coverage: float = 0.6, max_fitness: float | None = None, field_range: tuple | None = None,
              n_sectors: int = 100, strict: bool = False) -> MagCalibration:
    """Calibrate a magnetometer from readings taken while it is turned in every direction.

    Minimises ``Σ_k (‖h_c(Θ_c, m'_k)‖ − field_norm)²`` by Levenberg–Marquardt
    (:func:`mcsensors.optimize.levenberg_marquardt`, analytic Jacobian).

    ``"diagonal"`` and ``"lecture"`` go through :func:`mcsensors.triaxial.fit_norm`
    (closed-form axis-aligned start). ``"sphere"`` and ``"ellipsoid"`` are fitted in
    stages: the Li–Griffiths ellipsoid (:func:`fit_ellipsoid_algebraic`) and a
    sphere on an evenly spaced subsample of at most 20 000 readings, then the
    requested model from whichever start fits better, converged on the subsample
    and polished on all readings. ``cal.stages`` lists the RMS after each stage.

    Parameters
    ----------
    samples : array_like, shape (N, 3)
        Raw readings ``m'_m`` in the sensor's unit (counts, gauss, µT), one per row.
    model : {"diagonal", "lecture", "sphere", "ellipsoid"}, default "diagonal"
        ``"diagonal"`` (6 parameters, ``T_c = I``), ``"lecture"`` (the slides' 9;
        the angles are held at 0 with an :class:`UnobservableWarning`),
        ``"sphere"`` (hard iron and one scale, 4) or ``"ellipsoid"`` (hard and
        soft iron: offset and a symmetric 3×3 matrix, 9; closed-form start, then
        sphere, then ellipsoid).
    field_norm : float, optional
        The norm of the calibrated field. Default 1, as in the lecture.
    x0 : array_like, optional
        Start for ``Θ_c`` (skips the closed-form start and the sphere stage).
    solver : {"lm", "minpack"}
    algebraic : {"li-griffiths", "quadric"}
        The closed-form start of the ellipsoid fit (:func:`fit_ellipsoid_algebraic`).
    min_samples, min_coverage, max_fitness, field_range, n_sectors
        Quality thresholds, see :func:`check_quality`.
    strict : bool
        Raise ``ValueError`` instead of warning when the quality checks fail.

    Returns
    -------
    MagCalibration
        ``.T .K .b .params .std .residuals .apply(raw)`` like the accelerometer's,
        plus ``.radius`` (field strength in sensor units), ``.coverage``,
        ``.quality`` (with ``.reasons``), ``.offset``, ``.soft_iron``, ``.fitness``.

    Raises
    ------
    ValueError
        Wrong shape, NaN/inf, fewer samples than parameters, directions on one
        plane or otherwise not separating the parameters; with ``strict=True``
        also a failed quality check.

    Warns
    -----
    PoorCoverageWarning
        All directions lie in one hemisphere, or the parameters are poorly
        separated: the message names the worst-determined combination.
    CalibrationQualityWarning
        A quality check failed (see ``cal.quality.reasons``).
    UnobservableWarning
        ``model="lecture"``: its angles cannot be seen by a norm.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> S = np.array([[1.1, 0.05, 0.0], [0.05, 0.9, 0.02], [0.0, 0.02, 1.0]])   # soft iron
    >>> raw = simulate_raw(field_directions(2000, rng=rng), field=480.0, hard_iron=[120, -40, 300],
    ...                    soft_iron=S, noise_std=2.0, rng=rng)                  # e.g. milligauss
    >>> cal = calibrate(raw, model="ellipsoid")
    >>> np.round(cal.offset), round(cal.radius), cal.quality.passed    # radius 480 · det(S)^(1/3)
    (array([120., -40., 300.]), 478, True)
    >>> bool(abs(np.linalg.norm(cal.apply(raw), axis=1) - 1).max() < 0.03)
    True
    """
    names = _names(model)
    target = 1.0 if field_norm is None else float(field_norm)
    if not np.isfinite(target) or target <= 0:
        raise ValueError(f"field_norm must be a positive number, got {field_norm!r}")
    x = check_samples(samples, "magnetometer samples", min_rows=len(names) + 1)
    _check_not_planar(x)
    r0 = np.linalg.norm(x, axis=1) - target
    alg = None
    if model in ("diagonal", "lecture"):
        base = fit_norm(x, target, model=model, x0=x0, what="magnetometer samples", solver=solver)
        params, r, nfev = base.params, base.residuals, base.iterations
        stages = {model: base.rms}
        free = np.ones(len(names), bool)
        if model == "lecture":
            free[:3] = False
    else:
        params, r, nfev, stages, alg, J = _fit_own(x, model, target, x0, solver, algebraic)
        free = np.ones(len(names), bool)
    # Diagnostics: covariance, rank, and what the data cannot separate.
    if model not in PARAM_NAMES:
        J = _norm_jacobian(params, x, model, target)
    elif J is None:
        J = _jacobian(params, x, model, target)
    JtJ = J.T @ J
    sv = np.sqrt(np.clip(np.linalg.eigvalsh(JtJ)[::-1], 0, None))
    rank = int(np.sum(sv > sv[0] * max(J.shape) * 1e-8))
    Jf = JtJ[np.ix_(free, free)]
    d = np.sqrt(np.diag(Jf))
    d[d == 0] = 1.0
    w, V = np.linalg.eigh(Jf / np.outer(d, d))
    rel_cond = float(np.sqrt(max(w[0], 0) / w[-1]))
    fnames = [n for n, f in zip(names, free) if f]
    weakest = _combination(V[:, 0], fnames)
    if rel_cond < 1e-5:
        raise ValueError(
            f"the magnetometer samples do not separate the parameters of the {model!r} model (relative "
            f"conditioning {rel_cond:.1e}): the combination {weakest} is not determined. Rotate the sensor "
            "about all three axes, through every orientation (upside down included)")
    T, K, b = _split(params, model)
    A = T @ K
    u = np.einsum("ij,nj->ni", A, x + b)                  # calibrated readings
    u /= np.linalg.norm(u, axis=1, keepdims=True)          # … and their directions
    one_hemi, axis = _hemisphere(u)
    std, covariance = free_covariance(JtJ, r, free, len(x))
    if one_hemi or rel_cond < 1e-2:
        where = (f"all calibrated directions lie in one hemisphere (around {np.round(axis, 2)})" if one_hemi
                 else "the directions are poorly spread")
        warnings.warn(
            f"{where}: the {model!r} fit is poorly determined (relative conditioning {rel_cond:.1e}); "
            f"the combination {weakest} is nearly unobservable (offsets and scales trade against each other "
            "where no samples are). Add samples from the other side: turn the sensor upside down",
            PoorCoverageWarning, stacklevel=2)
    unobs = tuple(n for n, f in zip(names, free) if not f)
    cal = MagCalibration(
        model=model, params=params, param_names=names, T=T, K=K, b=b, target_norm=target, residuals=r,
        cost_before=float(r0 @ r0), cost_after=float(r @ r), std=std, covariance=covariance,
        singular_values=sv, rank=rank, unobservable=unobs, iterations=nfev,
        radius=_radius(A, target), stages=stages, algebraic=alg)
    q = _quality(cal, len(x), u, min_samples=min_samples, min_coverage=min_coverage, max_fitness=max_fitness,
                 field_range=field_range, n_sectors=n_sectors)
    cal.quality, cal.coverage = q, q.coverage
    if not q.passed:
        msg = "the magnetometer calibration failed its checks: " + "; ".join(q.reasons)
        if strict:
            raise ValueError(msg)
        warnings.warn(msg, CalibrationQualityWarning, stacklevel=2)
    return cal


# ---- simulation --------------------------------------------------------------------------------

def field_directions(n: int, *, rng: np.random.Generator, kind: str = "sphere", axis: int = 2,
                     height: float = 0.0, max_angle: float | None = None) -> np.ndarray:
    """``n`` unit directions of the field in the body frame, as a rotated sensor sees it.

    Parameters
    ----------
    kind : {"sphere", "hemisphere", "plane", "cap"}
        ``"sphere"``: uniform over all directions (a full calibration dance);
        ``"hemisphere"``: uniform with component ``axis`` ≥ 0 (never turned over);
        ``"plane"``: a circle with component ``axis`` equal to ``height`` (turned
        about that axis only, e.g. yaw on a table gives ``height = sin(inclination)``);
        ``"cap"``: uniform within ``max_angle`` (rad) of ``+axis`` (only tilted a little).
    axis : {0, 1, 2}

    Examples
    --------
    >>> u = field_directions(4, rng=np.random.default_rng(0), kind="plane", height=0.5)
    >>> np.allclose(u[:, 2], 0.5), np.allclose(np.linalg.norm(u, axis=1), 1)
    (True, True)
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError("rng must be a numpy.random.Generator, e.g. np.random.default_rng(0)")
    if axis not in (0, 1, 2):
        raise ValueError("axis must be 0, 1 or 2")
    if kind in ("sphere", "hemisphere"):
        v = rng.standard_normal((n, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        if kind == "hemisphere":
            v[:, axis] = np.abs(v[:, axis])
        return v
    if kind == "plane":
        if not -1 < height < 1:
            raise ValueError("height must be between -1 and 1")
        a = rng.uniform(0, 2 * np.pi, n)
        rho = np.sqrt(1 - height ** 2)
        v = np.c_[rho * np.cos(a), rho * np.sin(a), np.full(n, float(height))]
    elif kind == "cap":
        if max_angle is None or not 0 < max_angle <= np.pi:
            raise ValueError("kind='cap' needs max_angle in (0, π] (radians)")
        z = rng.uniform(np.cos(max_angle), 1.0, n)
        a = rng.uniform(0, 2 * np.pi, n)
        rho = np.sqrt(1 - z ** 2)
        v = np.c_[rho * np.cos(a), rho * np.sin(a), z]
    else:
        raise ValueError(f"unknown kind {kind!r}: use 'sphere', 'hemisphere', 'plane' or 'cap'")
    return np.roll(v, axis - 2, axis=1)


def simulate_raw(directions, *, field: float = 1.0, hard_iron=(0.0, 0.0, 0.0), soft_iron=None,
                 noise_std: float = 0.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """Raw readings ``m' = field · S u + o + noise`` of a distorted magnetometer.

    Parameters
    ----------
    directions : array_like, shape (N, 3)
        Direction of the true field in the body frame (normalised here).
    field : float
        Field strength in the sensor's unit.
    hard_iron : array_like, shape (3,)
        The offset ``o`` (sensor units); the lecture's ``b'_c = −o``.
    soft_iron : array_like, shape (3, 3), optional
        The distortion ``S`` (default identity).
    noise_std : float
        White noise per axis, sensor units (needs ``rng``).

    Examples
    --------
    >>> simulate_raw([[0, 0, 2.0]], field=50.0, hard_iron=[1, 2, 3])
    array([[ 1.,  2., 53.]])
    """
    u = check_samples(directions, "directions")
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    S = np.eye(3) if soft_iron is None else np.asarray(soft_iron, dtype=float)
    if S.shape != (3, 3):
        raise ValueError(f"soft_iron must be a 3×3 matrix, got shape {S.shape}")
    raw = field * u @ S.T + np.asarray(hard_iron, dtype=float)
    if noise_std:
        if not isinstance(rng, np.random.Generator):
            raise ValueError("noise needs rng=np.random.default_rng(seed)")
        raw = raw + noise_std * rng.standard_normal(raw.shape)
    return raw


def earth_field(strength: float = 1.0, inclination: float = 0.0, declination: float = 0.0) -> np.ndarray:
    """The Earth's field in NED: ``F [cos I cos D, cos I sin D, sin I]``.

    ``inclination`` ``I`` (rad) is positive when the field points down (northern
    hemisphere), ``declination`` ``D`` (rad) from true north to magnetic north,
    positive east.

    Examples
    --------
    >>> np.round(earth_field(1.0, np.deg2rad(60.0), 0.0), 3)   # Beijing-like dip, no declination
    array([0.5  , 0.   , 0.866])
    """
    return strength * np.array([np.cos(inclination) * np.cos(declination),
                                np.cos(inclination) * np.sin(declination), np.sin(inclination)])


class HorizontalFieldWarning(UserWarning):
    """The horizontal field is weak (near a magnetic pole): a compass heading is unreliable there."""


@dataclass(frozen=True)
class GeomagneticField:
    """The Earth's main field at one place and time, from the World Magnetic Model.

    Attributes
    ----------
    vector : ndarray, shape (3,)
        ``ᵉm`` in NED (T): north ``X``, east ``Y``, down ``Z``.
    declination : float
        ``D`` (rad), from true north to magnetic north, positive east.
    inclination : float
        ``I`` (rad), positive when the field points down.
    intensity : float
        ``F = ‖ᵉm‖`` (T).
    horizontal : float
        ``H = F cos I`` (T): what a level compass senses.
    declination_uncertainty : float
        One standard error of ``D`` (rad) from the model's published error
        model; it grows as ``H`` shrinks.
    model : str
        The model and its epoch, e.g. ``"WMM-2025"``.
    year : float
        The decimal year the field was computed for.
    """

    vector: np.ndarray
    declination: float
    inclination: float
    intensity: float
    horizontal: float
    declination_uncertainty: float
    model: str
    year: float


#: The World Magnetic Model's horizontal-field limits (T): below ``H_BLACKOUT`` a compass is
#: unusable, below ``H_CAUTION`` its heading is degraded.
H_BLACKOUT, H_CAUTION = 2000e-9, 6000e-9
_WMM_YEARS = (2015.0, 2030.0)


def _decimal_year(date) -> float:
    """A decimal year from a float, a ``datetime``/``date``, a ``numpy.datetime64`` or an ISO string."""
    if isinstance(date, (int, float, np.integer, np.floating)) and not isinstance(date, bool):
        return float(date)
    if isinstance(date, str):
        try:
            date = datetime.datetime.fromisoformat(date)
        except ValueError:
            raise ValueError(f"date {date!r} is not an ISO date such as '2026-10-01'") from None
    if isinstance(date, np.datetime64):
        date = date.astype("datetime64[us]").item()
    if isinstance(date, datetime.date) and not isinstance(date, datetime.datetime):
        date = datetime.datetime(date.year, date.month, date.day)
    if not isinstance(date, datetime.datetime):
        raise TypeError("date must be a decimal year, a datetime.date/datetime, a numpy.datetime64 "
                        f"or an ISO string, got {type(date).__name__}")
    date = date.replace(tzinfo=None)
    start = datetime.datetime(date.year, 1, 1)
    length = datetime.datetime(date.year + 1, 1, 1) - start
    return date.year + (date - start) / length


@functools.lru_cache(maxsize=None)
def _world_magnetic_model(year: int):
    """The WMM whose five-year span holds ``year``, its coefficients loaded once (a map needs thousands of points)."""
    from pygeomag import GeoMag   # imported here: only geomagnetic_field needs it

    return GeoMag(base_year=year)


def geomagnetic_field(lat: float, lon: float, height: float = 0.0, *, date) -> GeomagneticField:
    """The Earth's main field ``ᵉm`` at a place and date: declination, inclination, intensity.

    Evaluates the World Magnetic Model (NOAA/NCEI and BGS; WMM-2015 to WMM-2025,
    2015.0 to 2030.0) through :mod:`pygeomag`. The model describes the field of
    the Earth's core only: local anomalies (iron in the ground, buildings, the
    vehicle itself) are not in it, so a calibrated compass can still disagree
    with it by a degree or more.

    Parameters
    ----------
    lat, lon : float
        Geodetic latitude and longitude (rad), WGS-84, as :func:`mcsensors.gnss.ecef_to_geodetic`
        returns them.
    height : float
        Height above the WGS-84 ellipsoid (m), −1 km to 850 km.
    date : float, str, datetime.date, datetime.datetime or numpy.datetime64
        When: a decimal year (``2026.75``) or a date (``"2026-10-01"``). Required,
        because the field drifts (in Beijing ``D`` moves about 0.07°, 4′, a year) and a
        fixed date keeps a notebook's numbers reproducible.

    Returns
    -------
    GeomagneticField
        ``vector`` feeds :func:`measure`; ``declination`` feeds :func:`heading`.

    Raises
    ------
    ValueError
        For a latitude or longitude out of range (a common cause: degrees where
        radians are expected), a height out of the model's range, or a date the
        shipped models do not cover.

    Warns
    -----
    HorizontalFieldWarning
        Where the horizontal field is below 6000 nT (the model's caution zone,
        near the magnetic poles): there a compass heading is unreliable.

    Examples
    --------
    NOAA's published WMM-2025 test point (2025.0, 80° N, 0° E, sea level):

    >>> g = geomagnetic_field(np.deg2rad(80.0), 0.0, 0.0, date=2025.0)
    >>> np.round(g.vector * 1e9, 1)                     # nT
    array([ 6521.6,   145.9, 54791.5])
    >>> round(float(np.rad2deg(g.declination)), 2), round(float(np.rad2deg(g.inclination)), 2)
    (1.28, 83.21)

    Beihang University on 1 October 2026:

    >>> g = geomagnetic_field(np.deg2rad(39.98), np.deg2rad(116.35), 50.0, date="2026-10-01")
    >>> round(float(np.rad2deg(g.declination)), 1), round(g.intensity * 1e6, 1), g.model
    (-7.6, 55.0, 'WMM-2025')
    """
    values = {"lat": lat, "lon": lon, "height": height}
    for name, v in values.items():
        if np.ndim(v) != 0:
            raise ValueError(f"{name} must be one number (one place at a time), got shape {np.shape(v)}")
        if not np.isfinite(float(v)):
            raise ValueError(f"{name} is {v}: it must be finite")
    lat, lon, height = float(lat), float(lon), float(height)
    if abs(lat) > np.pi / 2:
        raise ValueError(f"latitude {lat} is outside ±π/2: latitude is in radians "
                         f"(did you pass degrees? use np.deg2rad({lat}))")
    if abs(lon) > 2 * np.pi:
        raise ValueError(f"longitude {lon} is outside ±2π: longitude is in radians "
                         f"(did you pass degrees? use np.deg2rad({lon}))")
    if not -1e3 <= height <= 850e3:
        raise ValueError(f"height {height} m is outside the model's range, −1 km to 850 km above the ellipsoid")
    year = _decimal_year(date)
    if not _WMM_YEARS[0] <= year < _WMM_YEARS[1]:
        raise ValueError(f"date {year:.2f} is outside the World Magnetic Models shipped with pygeomag "
                         f"({_WMM_YEARS[0]:.0f}.0 to {_WMM_YEARS[1]:.0f}.0); for other dates use the IGRF")
    wmm = _world_magnetic_model(int(year))
    lon_deg = (np.rad2deg(lon) + 180.0) % 360.0 - 180.0
    r = wmm.calculate(glat=np.rad2deg(lat), glon=lon_deg, alt=height / 1e3, time=year)
    h = r.h * 1e-9
    if h < H_CAUTION:
        zone, limit = ("blackout", H_BLACKOUT) if h < H_BLACKOUT else ("caution", H_CAUTION)
        warnings.warn(f"the horizontal field here is {r.h:.0f} nT, in the model's {zone} zone "
                      f"(below {limit * 1e9:.0f} nT): a compass heading is unreliable this close "
                      "to a magnetic pole",
                      HorizontalFieldWarning, stacklevel=2)
    return GeomagneticField(
        vector=np.array([r.x, r.y, r.z]) * 1e-9,
        declination=float(np.deg2rad(r.d)),
        inclination=float(np.deg2rad(r.i)),
        intensity=r.f * 1e-9,
        horizontal=h,
        declination_uncertainty=float(np.deg2rad(r.calculate_uncertainty().d)),
        model=wmm.model,
        year=year,
    )


@dataclass
class Measurement:
    """Simulated magnetometer output ``m_m = Rᵀ ᵉm + b_m + k I + n_m`` and its parts."""

    m_m: np.ndarray
    bias: np.ndarray
    interference: np.ndarray


def measure(R, m_earth, dt: float, *, noise_density: float = 4e-4, bias_density: float = 1e-5,
            bias0=0.0, current=None, current_gain=None, rng: np.random.Generator) -> Measurement:
    """The measurement model ``ᵇm_m = Rᵀ ᵉm + b_m + n_m`` with ``ḃ_m = n_{b_m}`` and motor-current interference.

    Parameters
    ----------
    R : array_like, shape (N, 3, 3) or (3, 3)
        Body-to-earth rotations (one is repeated when ``current`` gives the length).
    m_earth : array_like, shape (3,)
        Earth's field in NED (e.g. :func:`earth_field`; norm 1 when normalised).
    dt : float
        Sample interval (s).
    noise_density : float
        White noise ``n_m`` (field unit/√Hz). The default, in normalised units,
        is about 2 mG RMS at 100 Hz for a 0.5 G field.
    bias_density : float
        Random walk of ``b_m`` (field unit·√Hz⁻¹ per s).
    bias0 : float or array_like, shape (3,)
    current : array_like, shape (N,), optional
        Motor (battery) current in A; adds ``current_gain · current`` (the field
        of the power wires and motors, which PX4 and ArduPilot compensate per ampere).
    current_gain : array_like, shape (3,)
        Interference per ampere, body frame (field unit/A).

    Examples
    --------
    >>> m = measure(np.eye(3), earth_field(1.0, 1.0), 0.01, current=np.full(100, 10.0),
    ...             current_gain=[0.01, 0, 0], noise_density=0, bias_density=0, rng=np.random.default_rng(0))
    >>> np.round(m.m_m[0] - earth_field(1.0, 1.0), 6)
    array([0.1, 0. , 0. ])
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3) or R.ndim not in (2, 3):
        raise ValueError(f"R must have shape (3, 3) or (N, 3, 3), got {R.shape}")
    m_e = np.asarray(m_earth, dtype=float)
    if m_e.shape != (3,):
        raise ValueError(f"m_earth must have shape (3,), got {m_e.shape}")
    if R.ndim == 2:
        n = 1 if current is None else len(np.atleast_1d(current))
        R = np.broadcast_to(R, (n, 3, 3))
    n = len(R)
    true = np.einsum("nji,j->ni", R, m_e)             # Rᵀ ᵉm
    bias = noise.random_walk(n, bias_density, dt, rng=rng, x0=bias0)
    interference = np.zeros((n, 3))
    if current is not None:
        i = np.asarray(current, dtype=float).reshape(-1)
        if i.shape != (n,):
            raise ValueError(f"current must have shape ({n},), one value per sample; got {i.shape}")
        if current_gain is None:
            raise ValueError("current needs current_gain (field unit per ampere, shape (3,))")
        interference = i[:, None] * np.asarray(current_gain, dtype=float).reshape(1, 3)
    m_m = true + bias + interference + noise.white_noise(n, noise_density, dt, rng=rng)
    return Measurement(m_m=m_m, bias=bias, interference=interference)


def fit_current_gain(m, current) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares ``m ≈ m₀ + k I`` at a fixed attitude: returns ``(m₀, k)`` (per axis).

    The flight stacks' "compass-motor" calibration: hold the vehicle still,
    run the motors through a range of currents, regress each axis on the
    current, then subtract ``k I`` in flight.

    Examples
    --------
    >>> I = np.linspace(0, 20, 50)
    >>> m0, k = fit_current_gain(np.c_[0.4 + 0.002 * I, np.zeros(50), 0.8 - 0.001 * I], I)
    >>> np.round(k, 6)
    array([ 0.002,  0.   , -0.001])
    """
    y = check_samples(m, "m")
    i = np.asarray(current, dtype=float).reshape(-1)
    if i.shape != (len(y),):
        raise ValueError(f"current must have one value per sample, shape ({len(y)},); got {i.shape}")
    if np.ptp(i) == 0:
        raise ValueError("the current never changes, so its effect cannot be separated: vary the throttle")
    X = np.c_[np.ones_like(i), i]
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return coef[0], coef[1]


# ---- heading -----------------------------------------------------------------------------------

def wrap_angle(a):
    """Angles wrapped to ``[−π, π)``."""
    return np.mod(np.asarray(a, dtype=float) + np.pi, 2 * np.pi) - np.pi


def tilt_compensate(m, theta, phi) -> np.ndarray:
    """Rotate body-frame field readings into the level frame: ``R_y(θ) R_x(φ) ᵇm``.

    With ``R = R_z(ψ) R_y(θ) R_x(φ)`` (ZYX, body to NED) the result is
    ``R_z(ψ)ᵀ ᵉm``: the field seen by a level sensor with the same heading.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(m_hx, m_hy, m_hz)`` with ``m_hx = m_x cos θ + (m_y sin φ + m_z cos φ) sin θ``
        and ``m_hy = m_y cos φ − m_z sin φ``.
    """
    m = np.asarray(m, dtype=float)
    if m.shape[-1] != 3:
        raise ValueError(f"m must have shape (3,) or (N, 3), got {m.shape}")
    th, ph = np.asarray(theta, dtype=float), np.asarray(phi, dtype=float)
    mx, my, mz = m[..., 0], m[..., 1], m[..., 2]
    y1 = my * np.cos(ph) - mz * np.sin(ph)
    z1 = my * np.sin(ph) + mz * np.cos(ph)
    return np.stack([mx * np.cos(th) + z1 * np.sin(th), y1, -mx * np.sin(th) + z1 * np.cos(th)], axis=-1)


def heading(m, f=None, *, theta=None, phi=None, declination: float = 0.0):
    """Tilt-compensated heading ``ψ = atan2(−m_hy, m_hx) + D`` (rad, in ``[−π, π)``).

    Parameters
    ----------
    m : array_like, shape (3,) or (N, 3)
        Calibrated magnetometer readings, body frame FRD (any scale).
    f : array_like, shape (3,) or (N, 3), optional
        Calibrated specific force at rest (accelerometer); pitch and roll come
        from :func:`mcsensors.accelerometer.tilt`. Or give ``theta`` and ``phi``.
    declination : float
        ``D`` (rad, east positive): added to the magnetic heading to give the
        true heading. ``0`` returns the magnetic heading.

    Examples
    --------
    >>> from mcsensors.accelerometer import specific_force
    >>> from mcsensors.rotation import euler_to_matrix
    >>> D = np.deg2rad(-7.0)                                  # Beijing, roughly
    >>> R = euler_to_matrix(np.deg2rad(40.0), 0.3, -0.2)      # true heading 40°, tilted
    >>> m = R.T @ earth_field(1.0, np.deg2rad(58.0), D)
    >>> round(float(np.rad2deg(heading(m, specific_force(R), declination=D))), 9)
    40.0
    """
    if f is not None:
        from .accelerometer import tilt

        theta, phi = tilt(f)
    elif theta is None or phi is None:
        raise ValueError("heading needs the specific force f, or both theta and phi")
    mh = tilt_compensate(m, theta, phi)
    return wrap_angle(np.arctan2(-mh[..., 1], mh[..., 0]) + declination)


# ---- ArduPilot's compass parameters ---------------------------------------------------------------

_AP_SUFFIX = {0: "", 1: "2", 2: "3"}


def _ap_names(instance):
    if instance not in _AP_SUFFIX:
        raise ValueError(f"ArduPilot has compass instances 0, 1 and 2, got {instance!r}")
    s = _AP_SUFFIX[instance]
    return ([f"COMPASS_OFS{s}_{ax}" for ax in "XYZ"], [f"COMPASS_DIA{s}_{ax}" for ax in "XYZ"],
            [f"COMPASS_ODI{s}_{ax}" for ax in "XYZ"])


def to_ardupilot(cal: MagCalibration, instance: int = 0) -> dict:
    """ArduPilot's ``COMPASS_OFS*``, ``COMPASS_DIA*``, ``COMPASS_ODI*`` for a calibration.

    ArduPilot corrects a reading (milligauss) as ``M (m' + ofs)`` with the symmetric
    ``M = [[DIA_X, ODI_X, ODI_Y], [ODI_X, DIA_Y, ODI_Z], [ODI_Y, ODI_Z, DIA_Z]]``: the lecture's
    ``T_c K_c (m'_m + b'_c)`` with **the same sign** of the offset, ``ofs = b'_c`` (unlike its
    accelerometer, which subtracts). ``M`` keeps the sensor's unit, so it is the calibration's
    :attr:`MagCalibration.soft_iron` (``T_c K_c`` rescaled by ``radius / field_norm``). Only a
    symmetric ``T_c K_c`` fits (models ``"ellipsoid"``, ``"sphere"``, ``"diagonal"``).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> raw = simulate_raw(field_directions(400, rng=rng), field=500.0, hard_iron=[-97, 118, 213],
    ...                    noise_std=0.5, rng=rng)
    >>> p = to_ardupilot(calibrate(raw, model="ellipsoid"))
    >>> [round(p[f"COMPASS_OFS_{ax}"]) for ax in "XYZ"]
    [97, -118, -213]
    """
    A = cal.soft_iron
    if not np.allclose(A, A.T, atol=1e-9 * np.abs(A).max()):
        raise ValueError(f"ArduPilot stores a symmetric correction matrix, but model {cal.model!r} gave a "
                         "non-symmetric T_c K_c: calibrate with model='ellipsoid' (or 'diagonal') for it")
    ofs, dia, odi = _ap_names(instance)
    out = {n: float(v) for n, v in zip(ofs, cal.b)}
    out.update({n: float(v) for n, v in zip(dia, np.diag(A))})
    out.update({n: float(v) for n, v in zip(odi, (A[0, 1], A[0, 2], A[1, 2]))})
    return out


def from_ardupilot(params: dict, instance: int = 0, field_norm: float = 1.0) -> MagCalibration:
    """The lecture's ``T_c K_c``, ``b'_c`` from ArduPilot's compass parameters (inverse of :func:`to_ardupilot`).

    Parameters
    ----------
    params : dict
        ArduPilot parameters (for instance ``read_dataflash(...).params``); ``COMPASS_OFS*`` are
        required, ``COMPASS_DIA*`` / ``COMPASS_ODI*`` default to the identity (older firmware,
        or ``DIA`` all zero, which ArduPilot also reads as the identity).
    instance : {0, 1, 2}
    field_norm : float
        The norm ArduPilot's corrected field has (the local field in milligauss, e.g. the mean
        norm of the log's ``MAG`` readings). It sets ``target_norm`` and ``radius`` only (both
        equal to it, so that ``soft_iron`` is ``M`` again); ``apply`` gives milligauss either way.

    Returns
    -------
    MagCalibration
        Model ``"ellipsoid"``, ``T_c K_c = M``, ``b'_c = COMPASS_OFS``.

    Examples
    --------
    >>> p = {"COMPASS_OFS_X": -97.8, "COMPASS_OFS_Y": 118.1, "COMPASS_OFS_Z": 213.2}
    >>> cal = from_ardupilot(p)
    >>> cal.b.tolist(), cal.apply([[100.0, 0.0, 0.0]]).round(1).tolist()
    ([-97.8, 118.1, 213.2], [[2.2, 118.1, 213.2]])
    """
    ofs, dia, odi = _ap_names(instance)
    try:
        b = np.array([float(params[n]) for n in ofs])
    except KeyError as e:
        raise ValueError(f"ArduPilot parameter {e.args[0]} is missing (is compass {instance} configured?)") from None
    d = np.array([float(params.get(n, 1.0)) for n in dia])
    o = np.array([float(params.get(n, 0.0)) for n in odi])
    if np.all(d == 0):
        d = np.ones(3)
    M = np.array([[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]])
    if not np.all(np.linalg.eigvalsh(M) > 0):
        raise ValueError(f"COMPASS_DIA/ODI of instance {instance} do not form a positive definite matrix: {M.tolist()}")
    target = float(field_norm)
    if not (np.isfinite(target) and target > 0):
        raise ValueError(f"field_norm must be a positive number (milligauss), got {field_norm!r}")
    # M keeps milligauss: T K = M, and radius = target_norm makes soft_iron = M (to_ardupilot's inverse).
    params_e = ellipsoid_params(M, b)
    T, K, bb = _split(params_e, "ellipsoid")
    n = 9
    return MagCalibration(model="ellipsoid", params=params_e, param_names=PARAM_NAMES["ellipsoid"], T=T, K=K,
                          b=bb, target_norm=target, residuals=np.zeros(0), cost_before=np.nan,
                          cost_after=np.nan, std=np.full(n, np.inf), covariance=np.full((n, n), np.nan),
                          singular_values=np.full(n, np.nan), rank=n, radius=target)


__all__ += ["to_ardupilot", "from_ardupilot"]
