"""The closed-form (algebraic) ellipsoid through raw readings: the start of the iterative fit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import validation
from .._compat import keyword_only
from ..results import ShortRepr
from .model import _old_options

__all__ = ["AlgebraicEllipsoid", "fit_ellipsoid_algebraic"]


@dataclass
class AlgebraicEllipsoid(ShortRepr):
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

    @_old_options("target_norm", n=1)
    def correction(self, *, target_norm: float = 1.0) -> np.ndarray:
        """Symmetric ``A = target_norm · M^{1/2}``: ``‖A (x − c)‖ = target_norm`` on the ellipsoid."""
        w, V = np.linalg.eigh(self.M)
        if w[0] <= 0:
            raise ValueError("the fitted quadric is not an ellipsoid (M is not positive definite), "
                             "so it has no square root: the samples do not surround the centre")
        return target_norm * (V * np.sqrt(w)) @ V.T


@keyword_only(1)
def fit_ellipsoid_algebraic(samples, *, method: str = "li-griffiths", k: float = 4.0) -> AlgebraicEllipsoid:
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
    >>> from mcsensors.magnetometer import field_directions, simulate_raw
    >>> rng = np.random.default_rng(0)
    >>> raw = simulate_raw(field_directions(500, rng=rng), field=100.0, hard_iron=[300, -50, 20],
    ...                    soft_iron=np.diag([1.2, 1.0, 0.8]), rng=rng)
    >>> e = fit_ellipsoid_algebraic(raw)
    >>> np.round(e.center, 6), np.round(np.sort(e.semi_axes), 6)
    (array([300., -50.,  20.]), array([ 80., 100., 120.]))
    """
    x = validation.samples(samples, "samples", min_rows=10)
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
