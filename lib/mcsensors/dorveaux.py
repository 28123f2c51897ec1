r"""Dorveaux et al. (2009): iterative least-squares calibration on the sphere (the slides' reference [2]).

The lecture calibrates the accelerometer and the magnetometer by
Levenberg–Marquardt on the norm residuals (:func:`mcsensors.accelerometer.calibrate`).
Dorveaux, Vissière, Martin and Petit ("Iterative calibration method for
inertial and magnetic sensors", IEEE CDC 2009) reach the same goal with nothing
but *linear* least squares, repeated. With the calibrated samples of the
current iterate ``y_k^{(n)}`` (``y_k^{(0)} = x_k``, the raw readings):

1. **project** every sample on the sphere of the reference radius ``r``
   (``g`` for an accelerometer, the field strength or 1 for a magnetometer):
   ``p_k = r y_k^{(n)} / ‖y_k^{(n)}‖``;
2. **fit** the affine map that moves the samples closest to their projections,
   ``(A_n, B_n) = argmin Σ_k ‖A y_k^{(n)} + B − p_k‖²`` (linear least squares);
3. **compose**: ``y_k^{(n+1)} = A_n y_k^{(n)} + B_n``; the calibration so far is
   ``A = A_n ⋯ A_1``, ``B = A_n(⋯) + B_n``.

Each step lowers ``Σ_k (‖A x_k + B‖ − r)²`` (the distance of a point to the
sphere is ``|‖z‖ − r|``, and steps 1 and 2 are each a minimisation of
``Σ‖z_k − p_k‖²`` over one block of unknowns), so the iteration is a block
coordinate descent on *the same cost* as the lecture's LM fit, with a general
3×3 ``A``. It converges linearly, where LM converges quadratically near the
optimum, but each iteration is one small least-squares solve.

Because an affine map refitted on the raw samples spans the same family as one
refitted on the current calibrated ones, step 2 is computed on the raw samples
with a QR factorisation made once (``A y + B`` with ``y = A_tot x + B_tot`` is
again affine in ``x``); the iterates are identical to the composed form
(``tests/lib/test_dorveaux.py`` checks this against a literal implementation).

Relation to the lecture's model: ``‖A x + B‖`` does not change when ``A`` and
``B`` are rotated together, so only ``A`` up to a rotation is determined. The
QR factorisation ``A = Q U`` (``U`` upper triangular with a positive diagonal)
splits off that rotation ``Q``; ``U = T K`` is exactly the triangular model of
Tedaldi et al. (``model="triangular"`` in :mod:`mcsensors.triaxial`) and
``b' = A⁻¹ B``. So the result is a :class:`~mcsensors.triaxial.TriaxialCalibration`
directly comparable, parameter by parameter, with the LM result on the same
data. ``model="diagonal"`` restricts every ``A_n`` to a diagonal matrix
(``T = I``), the 6-parameter model.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ._compat import keyword_only, warn_deprecated
from .optimize import ConvergenceWarning
from .results import free_covariance, normalised_singular_values
from .triaxial import (
    TriaxialCalibration,
    _norm_jacobian,
    check_samples,
    default_x0,
    distinct_orientations,
    model_matrices,
    param_names,
)

__all__ = ["DorveauxCalibration", "ConvergenceWarning", "calibrate", "affine_to_params",
           "params_to_affine", "iterate_composed"]


@dataclass(repr=False, kw_only=True)
class DorveauxCalibration(TriaxialCalibration):
    """Result of :func:`calibrate`: a :class:`~mcsensors.triaxial.TriaxialCalibration` plus the iteration.

    Attributes (besides those of ``TriaxialCalibration``)
    ------------------------------------------------------
    A_composed : ndarray, shape (3, 3)
        The composed linear part ``Q T K``; the calibrated reading of the
        iteration is ``A_composed x + B_composed`` (``apply`` drops the rotation ``Q``).
    B_composed : ndarray, shape (3,)
    rotation : ndarray, shape (3, 3)
        ``Q`` of ``A_composed = Q T K``: the rotation that the norm cannot see (the
        identity for the diagonal model).
    cost_history : ndarray
        ``Σ_k (‖A x_k + B‖ − r)²`` at the start and after every iteration.
    converged : bool
        The cost settled before ``max_iter`` (the base field).

    ``A`` and ``B`` still return ``A_composed`` and ``B_composed`` for this release, with a
    warning; after it ``A`` is every calibration's ``T K``.
    """

    A_composed: np.ndarray = field(default_factory=lambda: np.eye(3))
    B_composed: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    cost_history: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def A(self) -> np.ndarray:
        """Deprecated: for this release still ``A_composed`` (``Q T K``); then ``T K`` as in every calibration."""
        warn_deprecated("DorveauxCalibration.A (= Q T K)",
                        "DorveauxCalibration.A_composed (after this release .A is T K, as for every calibration)")
        return self.A_composed

    @property
    def B(self) -> np.ndarray:
        """Deprecated: ``B_composed``."""
        warn_deprecated("DorveauxCalibration.B", "DorveauxCalibration.B_composed")
        return self.B_composed


@keyword_only(1)
def params_to_affine(params, *, model: str = "triangular"):
    """``(A, B)`` of the map ``x ↦ T K (x + b') = A x + B`` for ``Θ`` of ``model``.

    Examples
    --------
    >>> A, B = params_to_affine([2.0, 1.0, 0.5, 1.0, 0.0, -2.0], model="diagonal")
    >>> np.diag(A), B
    (array([2. , 1. , 0.5]), array([ 2.,  0., -1.]))
    """
    T, K, b = model_matrices(params, model=model)
    A = T @ K
    return A, A @ b


@keyword_only(2)
def affine_to_params(A, B, *, model: str = "triangular"):
    """Split ``x ↦ A x + B`` into ``Θ`` of ``model`` and the rotation the norm cannot see.

    ``A = Q U`` by QR with ``diag(U) > 0``; ``U = T K`` gives the triangular
    model's ``α_yz, α_zy, α_zx, s_x, s_y, s_z`` and ``b' = A⁻¹ B``. Then
    ``‖A x + B‖ = ‖T K (x + b')‖`` for every ``x``.

    Returns
    -------
    params : ndarray
    Q : ndarray, shape (3, 3)
        Orthogonal (``det Q = −1`` when ``A`` mirrors the axes).

    Raises
    ------
    ValueError
        If ``A`` is singular, or not diagonal for ``model="diagonal"``.

    Examples
    --------
    >>> theta = np.array([0.01, -0.02, 0.005, 1.1, 0.9, 1.05, 0.3, -0.1, 0.2])
    >>> A, B = params_to_affine(theta)
    >>> R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])   # hidden 90° turn
    >>> p, Q = affine_to_params(R @ A, R @ B)
    >>> np.allclose(p, theta), np.allclose(Q, R)
    (True, True)
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.shape != (3, 3) or B.shape != (3,):
        raise ValueError(f"A must be 3×3 and B of length 3, got shapes {A.shape} and {B.shape}")
    if not np.all(np.isfinite(A)) or abs(np.linalg.det(A)) < 1e-300:
        raise ValueError("A is singular: the samples were mapped onto a plane or a line; "
                         "check that they cover the sphere")
    b = np.linalg.solve(A, B)
    if model == "diagonal":
        if not np.allclose(A, np.diag(np.diag(A)), atol=1e-12 * np.abs(A).max()):
            raise ValueError("A is not diagonal: use model='triangular' for a general A")
        d = np.diag(A)
        return np.r_[np.abs(d), b], np.diag(np.sign(d))
    if model != "triangular":
        param_names(model)  # the standard message for an unknown name
        raise ValueError("the lecture's angles are unobservable from norms: use model='triangular' "
                         "(Tedaldi's observable form) or 'diagonal'")
    Q, U = np.linalg.qr(A)
    sign = np.sign(np.diag(U))
    sign[sign == 0] = 1.0
    Q, U = Q * sign, sign[:, None] * U
    s = np.diag(U)
    # U = T K with T = [[1, −α_yz, α_zy], [0, 1, −α_zx], [0, 0, 1]], K = diag(s).
    alpha_yz, alpha_zy, alpha_zx = -U[0, 1] / s[1], U[0, 2] / s[2], -U[1, 2] / s[2]
    return np.r_[alpha_yz, alpha_zy, alpha_zx, s, b], Q


def _affine(x, A, B):
    """``x Aᵀ + B`` for rows ``x`` (N, 3), as ``(A xᵀ)ᵀ``: much faster than ``x @ A.T`` for tall ``x``."""
    return (A @ np.ascontiguousarray(x.T)).T + B


def _norm_cost(z, r):
    n = np.sqrt(np.einsum("ij,ij->i", z, z))
    d = n - r
    return float(d @ d), n


@keyword_only(3)
def iterate_composed(samples, target_norm: float, n_iter: int, *, A0=None, B0=None, diagonal: bool = False):
    """The paper's loop written literally: project, fit on the *current* samples, compose.

    For teaching and testing; :func:`calibrate` computes the same iterates faster.

    Returns
    -------
    A, B : ndarray
    costs : ndarray, shape (n_iter + 1,)

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal((200, 3)); u /= np.linalg.norm(u, axis=1, keepdims=True)
    >>> x = u / [1.1, 0.9, 1.0] - [0.2, 0.0, 0.1]           # a stretched, shifted sphere
    >>> A, B, costs = iterate_composed(x, 1.0, 50)
    >>> bool(costs[-1] < 1e-8 * costs[0])
    True
    """
    x = check_samples(samples, "samples")
    A = np.eye(3) if A0 is None else np.array(A0, float)
    B = np.zeros(3) if B0 is None else np.array(B0, float)
    y = _affine(x, A, B)
    costs = [_norm_cost(y, target_norm)[0]]
    for _ in range(n_iter):
        p = target_norm * y / np.linalg.norm(y, axis=1, keepdims=True)
        if diagonal:
            An, Bn = np.eye(3), np.zeros(3)
            for i in range(3):
                (a, c), *_ = np.linalg.lstsq(np.c_[y[:, i], np.ones(len(y))], p[:, i], rcond=None)
                An[i, i], Bn[i] = a, c
        else:
            M, *_ = np.linalg.lstsq(np.c_[y, np.ones(len(y))], p, rcond=None)
            An, Bn = M[:3].T, M[3]
        y = _affine(y, An, Bn)
        A, B = An @ A, An @ B + Bn
        costs.append(_norm_cost(y, target_norm)[0])
    return A, B, np.array(costs)


def _diagnostics(params, x, model, target):
    """Residuals, covariance and rank exactly as :func:`mcsensors.triaxial.fit_norm` reports them."""
    names = param_names(model)
    J = _norm_jacobian(params, x, model, target)
    JtJ = J.T @ J
    sv, rank = normalised_singular_values(JtJ)
    T, K, b = model_matrices(params, model=model)
    h = _affine(x + b, T @ K, np.zeros(3))
    r = np.linalg.norm(h, axis=1) - target
    std, cov = free_covariance(JtJ, r, np.ones(len(names), bool), len(x))
    return r, h, sv, rank, std, cov


@keyword_only(1)
def calibrate(samples, *, target_norm: float = 1.0, model: str = "triangular", x0="ellipsoid",
              max_iter: int = 5000, tol: float = 1e-12, what: str = "samples",
              min_orientations: int = 6) -> DorveauxCalibration:
    """Calibrate a three-axis sensor by Dorveaux's iterated linear least squares on the sphere.

    Parameters
    ----------
    samples : array_like, shape (N, 3)
        Raw readings ``x_k`` of a still accelerometer (or of a magnetometer turned
        around), one per row, covering the sphere.
    target_norm : float, default 1
        Radius ``r`` of the sphere: ``g`` for an accelerometer in m/s², 1 to
        normalise, or the local field strength for a magnetometer.
    model : {"triangular", "diagonal"}, default "triangular"
        The default because the subject of the method is misalignment.
        ``"triangular"``: a general affine map per iteration (12 unknowns), reported
        as Tedaldi's 9 observable parameters plus the hidden rotation.
        ``"diagonal"``: per-axis gains and offsets only (6 unknowns).
    x0 : {"ellipsoid", "identity"} or array_like
        Start: ``"ellipsoid"`` (default) the closed-form axis-aligned ellipsoid fit
        that the LM calibration also starts from (:func:`mcsensors.triaxial.default_x0`),
        which copes with raw ADC counts; ``"identity"`` the paper's ``A = I, B = 0``
        (readings must already be roughly in the unit of ``target_norm``,
        centred near zero); or ``Θ`` of ``model``.
    max_iter : int
        Iterations at most; a :class:`ConvergenceWarning` is issued if reached.
    tol : float
        Stop when an iteration lowers the cost by less than ``tol`` relative
        (or the cost is below ``tol`` times the starting cost).
    what : str
        Name used in error messages.
    min_orientations : int
        Fewest distinct (≥ 10° apart) directions of the calibrated samples accepted.

    Returns
    -------
    DorveauxCalibration
        ``.params``, ``.T``, ``.K``, ``.b``, ``.std``, ``.apply`` as from
        :func:`mcsensors.accelerometer.calibrate`, and ``.A_composed``, ``.B_composed``,
        ``.rotation``, ``.cost_history``, ``.converged`` (``.message`` says why not);
        ``.iterations`` counts the least-squares solves.

    Raises
    ------
    ValueError
        Wrong shape or NaN, too few samples, samples in a plane (a magnetometer
        turned about one axis only), too few distinct orientations, an unknown or
        unobservable model, a non-positive target norm.

    Examples
    --------
    >>> from mcsensors import accelerometer
    >>> rng = np.random.default_rng(0)
    >>> truth = [0.004, -0.009, 0.02, 1.02, 0.98, 1.01, 0.1, -0.2, 0.05]
    >>> raw = accelerometer.simulate_static_poses(truth, n_poses=15, samples_per_pose=20,
    ...                                           noise_std=0.01, model="triangular", rng=rng)
    >>> cal = calibrate(raw, target_norm=9.8)
    >>> lm = accelerometer.calibrate(raw, g=9.8, model="triangular")
    >>> cal.converged, bool(np.allclose(cal.params, lm.params, atol=1e-6))
    (True, True)
    """
    names = param_names(model)
    if model == "lecture":
        raise ValueError("the lecture's angles are unobservable from norms: use model='triangular' "
                         "(Tedaldi's observable form) or 'diagonal'")
    x = check_samples(samples, what, min_rows=len(names) + 3)
    if not np.isfinite(target_norm) or target_norm <= 0:
        raise ValueError(f"the target norm must be a positive number, got {target_norm!r}")
    if not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")
    r = float(target_norm)
    diagonal = model == "diagonal"

    # Start.
    if isinstance(x0, str):
        if x0 == "ellipsoid":
            p0 = default_x0(x, r, "diagonal")
            A, B = np.diag(p0[:3]), p0[:3] * p0[3:]
        elif x0 == "identity":
            centre = np.linalg.norm(x.mean(axis=0))
            spread = np.mean(np.linalg.norm(x - x.mean(axis=0), axis=1))
            if centre > spread:
                raise ValueError(
                    f"x0='identity' needs readings centred near zero, but their mean lies {centre:.4g} from the "
                    f"origin while they spread over {spread:.4g} (raw ADC counts?): projecting them on the "
                    "sphere would send them all to one point. Use x0='ellipsoid' (the default)")
            A, B = np.eye(3), np.zeros(3)
        else:
            raise ValueError(f"x0 must be 'ellipsoid', 'identity' or a parameter vector, got {x0!r}")
    else:
        p0 = np.asarray(x0, dtype=float)
        if p0.shape != (len(names),):
            raise ValueError(f"x0 must have {len(names)} entries {names}, got shape {p0.shape}")
        A, B = params_to_affine(p0, model=model)

    # Fixed design: the affine map is refitted on the (centred, scaled) raw samples each time.
    c = x.mean(axis=0)
    s = x.std(axis=0)
    if np.any(s == 0):
        raise ValueError(f"the {what} are constant on an axis: they do not cover the sphere")
    # Samples as columns (3, N) inside the loop: contiguous rows, and a 3×3 @ 3×N product is fast.
    xsT = np.ascontiguousarray(((x - c) / s).T)
    xT = np.ascontiguousarray(x.T)
    if not diagonal:
        Q, R = np.linalg.qr(np.r_[xsT, np.ones((1, len(x)))].T)
        sv = np.linalg.svd(R, compute_uv=False)
        if sv[-1] < 1e-8 * sv[0]:
            raise ValueError(
                f"the {what} lie (almost) in a plane, so an affine map to the sphere is not determined: "
                "turn the sensor about all three axes (for a magnetometer: not only about the vertical)")
        QT = np.ascontiguousarray(Q.T)  # (4, N)

    def check_coverage(h):
        dirs = distinct_orientations(h)
        if len(dirs) < min_orientations:
            raise ValueError(
                f"the {what} cover only {len(dirs)} distinct orientation(s) (10 degrees apart); "
                f"at least {min_orientations} are needed: hold the sensor still in more poses, "
                "for example with each axis pointing up and then down")

    def apply(A, B):
        zT = A @ xT + B[:, None]
        n = np.sqrt(zT[0] ** 2 + zT[1] ** 2 + zT[2] ** 2)
        d = n - r
        return zT, n, float(d @ d)

    zT, n, cost = apply(A, B)
    if np.any(n == 0):
        raise ValueError("a sample maps to the origin at the start; use x0='ellipsoid'")
    check_coverage(zT.T)  # before iterating: with too few poses the iteration only wanders
    costs = [cost]
    cost0 = cost
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        pT = zT * (r / n)                                  # projections on the sphere, (3, N)
        if diagonal:
            # Per axis p_i ≈ a_i x̃_i + β_i; {1, x̃_i} is orthogonal (x̃ has zero mean, unit variance).
            a = np.einsum("ij,ij->i", xsT, pT) / len(x)
            beta = pT.mean(axis=1)
            A = np.diag(a / s)
            B = beta - a * c / s
        else:
            M = np.linalg.solve(R, QT @ pT.T)              # (4, 3): x̃-coefficients, then the constant
            A = M[:3].T / s
            B = M[3] - A @ c
        zT, n, cost = apply(A, B)
        costs.append(cost)
        if np.any(n == 0):
            raise ValueError("a calibrated sample collapsed to the origin: the data do not determine the "
                             "map; check that they cover the sphere")
        prev = costs[-2]
        if prev - cost <= tol * prev or cost <= tol * cost0:
            converged = True
            break
    message = ""
    if not converged:
        message = (f"Dorveaux's iteration did not settle in {max_iter} iterations "
                   f"(last relative decrease {(costs[-2] - costs[-1]) / costs[-2]:.1e}); "
                   "raise max_iter or check the coverage of the samples")
        warnings.warn(message, ConvergenceWarning, stacklevel=3)

    params, Qrot = affine_to_params(A, B, model=model)
    res, h, svals, rank, std, cov = _diagnostics(params, x, model, r)
    check_coverage(h)
    T, K, b = model_matrices(params, model=model)
    r0 = np.linalg.norm(x, axis=1) - r
    return DorveauxCalibration(
        model=model, params=params, names=names, T=T, K=K, b=b, target_norm=r,
        residuals=res, cost_before=float(r0 @ r0), cost_after=float(res @ res), std=std,
        covariance=cov, singular_values=svals, rank=rank, iterations=it,
        A_composed=A, B_composed=B, rotation=Qrot, cost_history=np.array(costs),
        converged=converged, message=message)
