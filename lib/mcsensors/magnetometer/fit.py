"""Fitting a magnetometer calibration: hard and soft iron from a calibration dance (lecture section 3).

``calibrate`` minimises ``Σ_k (‖h_c(Θ_c, m'_k)‖ − target_norm)²``: the diagonal and the
lecture's model through :func:`mcsensors.triaxial.fit_norm`, the sphere and the ellipsoid in
stages (closed form, sphere, ellipsoid) with their own analytic Jacobians, every stage through
:func:`mcsensors.optimize.solve`. ``check_quality`` judges a result as the flight stacks do.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields

import numpy as np

from .. import validation
from .._compat import deprecated_alias
from ..optimize import ConvergenceWarning, solve
from ..results import ShortRepr, _cut, free_covariance, normalised_singular_values
from ..triaxial import TriaxialCalibration, UnobservableWarning, _norm_jacobian, default_x0, fit_norm, model_matrices
from .coverage import coverage
from .ellipsoid import AlgebraicEllipsoid, fit_ellipsoid_algebraic
from .model import PARAM_NAMES, _SYM, _matrices, _names, _old_options, ellipsoid_matrix, ellipsoid_params

__all__ = ["PoorCoverageWarning", "CalibrationQualityWarning", "UnobservableWarning", "Quality",
           "MagCalibration", "params_from_distortion", "check_quality", "calibrate"]


class PoorCoverageWarning(UnobservableWarning):
    """The samples cover too little of the sphere: some parameters are badly determined."""


class CalibrationQualityWarning(UserWarning):
    """A calibration did not pass its quality checks (see ``cal.quality.reasons``)."""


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
    """Levenberg–Marquardt on the norm residuals: the :func:`mcsensors.optimize.solve` result.

    The options are this fit's own (a larger start damping than the default; MINPACK with
    Jacobian scaling and tight tolerances). It does not warn: the early stages are only starts,
    and :func:`calibrate` warns about the last one once its data passed the checks that refuse
    a fit outright.
    """
    xT = np.ascontiguousarray(x.T)
    return solve(lambda p: _residuals_t(p, xT, model, target), lambda p: _jacobian_t(p, xT, model, target),
                 p0, solver=solver, what=f"the magnetometer's {model!r} fit", lm=dict(lam0=1e-2),
                 minpack=dict(x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200 * len(p0)),
                 warn=False)


def _polar(A):
    """The symmetric positive semi-definite factor ``(AᵀA)^{1/2}``: same norms ``‖A u‖``."""
    w, V = np.linalg.eigh(A.T @ A)
    return (V * np.sqrt(np.clip(w, 0, None))) @ V.T


@_old_options("soft_iron", "field", "target_norm")
def params_from_distortion(hard_iron, *, soft_iron=None, field: float = 1.0, target_norm: float = 1.0) -> np.ndarray:
    """The ellipsoid parameters that undo ``raw = field · S u + o``.

    For hard iron ``o`` and soft iron ``S`` the calibration is
    ``A = (target_norm/field) (S Sᵀ)^{−1/2}`` (symmetric: a rotation in ``S`` is
    invisible to norms) and ``b' = −o``. ``field`` is the simulated strength
    (as in :func:`simulate_raw`), ``target_norm`` the norm of the calibrated field.

    Examples
    --------
    >>> np.round(params_from_distortion([10, 0, 0], soft_iron=np.diag([2.0, 1.0, 0.5])), 3)
    array([  0.5,   1. ,   2. ,   0. ,   0. ,   0. , -10. ,  -0. ,  -0. ])
    """
    S = np.eye(3) if soft_iron is None else np.asarray(soft_iron, dtype=float)
    if S.shape != (3, 3):
        raise ValueError(f"soft_iron must be a 3×3 matrix, got shape {S.shape}")
    w, V = np.linalg.eigh(S @ S.T)
    if w[0] <= 0:
        raise ValueError("soft_iron must be invertible")
    A = target_norm / field * (V / np.sqrt(w)) @ V.T
    return ellipsoid_params((A + A.T) / 2, -np.asarray(hard_iron, dtype=float))


# ---- the result and its quality ----------------------------------------------------------------

@dataclass
class Quality(ShortRepr):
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
    checks : dict of str to bool
        Each check by name (``samples``, ``coverage``, ``fitness``, ``radius`` when a
        ``field_range`` is given, ``positive_definite``): ``passed`` is ``all(checks.values())``.
    """

    n_samples: int
    coverage: float
    fitness: float
    radius: float
    passed: bool
    reasons: tuple
    thresholds: dict
    checks: dict = field(default_factory=dict)


@dataclass
class MagCalibration(TriaxialCalibration):
    """A magnetometer calibration ``m = T_c K_c (m' + b'_c)`` with its fitted radius and quality.

    Everything of :class:`mcsensors.triaxial.TriaxialCalibration` (``.T .K .b
    .params .std .covariance .residuals .rms .apply``) plus:

    Attributes
    ----------
    radius : float
        Field strength in the sensor's unit: the geometric mean of the raw
        ellipsoid's semi-axes, ``target_norm / det(T K)^{1/3}``.
    coverage : float
        Share of equal-area sphere sectors holding calibrated samples.
    quality : Quality
        The flight-stack checks with their thresholds and ``reasons``.
    stages : dict
        RMS norm residual (calibrated units) after each stage of the fit.
    algebraic : AlgebraicEllipsoid or None
        The closed-form start (``"ellipsoid"`` only).
    converged : bool
        The last stage of the fit stopped on its tolerance.
    checks : dict of str to bool
        The quality checks by name (``quality.checks``).
    passed : bool
        ``converged`` and every check passed (what ``quality.passed`` says, and convergence).
    message : str
        Why it did not pass (``''`` when it passed).

    For ``"ellipsoid"``, ``K = det(A)^{1/3} I`` and ``T = A / det(A)^{1/3}``
    (symmetric, determinant 1), so ``T K = A``. ``offset`` is the deprecated
    spelling of ``center``.
    """

    radius: float = float("nan")
    coverage: float = float("nan")
    quality: Quality | None = None
    stages: dict = field(default_factory=dict)
    algebraic: AlgebraicEllipsoid | None = None
    @property
    def center(self) -> np.ndarray:
        """Hard-iron offset as flight stacks store it: the centre of the raw ellipsoid, ``−b'_c`` (raw units)."""
        return -self.b

    offset = deprecated_alias("offset", "center")

    @property
    def soft_iron(self) -> np.ndarray:
        """``T_c K_c`` scaled to determinant 1: ``soft_iron @ (raw − center)`` has norm ≈ ``radius``."""
        return self.A * (self.radius / self.target_norm)

    @property
    def fitness(self) -> float:
        """RMS norm residual in the sensor's unit."""
        return self.rms * self.radius / self.target_norm

    def __repr__(self) -> str:
        state = ("converged" if self.converged else "NOT converged") + (", passed" if self.passed else ", NOT passed")
        rms = "" if math.isnan(self.rms) else f"rms={self.rms:.4g}, "
        return _cut(f"{type(self).__name__}(model={self.model!r}, {len(self.params)} params, {rms}"
                    f"radius={self.radius:.6g}, coverage={self.coverage:.3g}, center={np.round(self.center, 4)}, "
                    f"{state}; .as_table() for all)")

    def to_dict(self) -> dict:
        """A JSON-safe summary: the base's (model, parameters by name, 1σ, ...) plus radius and coverage."""
        d = super().to_dict()
        d.setdefault("type", type(self).__name__)
        d.setdefault("version", 1)
        d.update(model=self.model, target_norm=float(self.target_norm), converged=bool(self.converged),
                 message=self.message, radius=self.radius, coverage=self.coverage)
        for k in ("rms", "cost_before", "cost_after", "radius", "coverage"):   # strict JSON: None, not NaN
            d[k] = None if d.get(k) is None else _finite(d[k])
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "MagCalibration":
        """Rebuild from :meth:`to_dict` (fit diagnostics are not kept).

        Examples
        --------
        >>> from mcsensors.magnetometer import calibrate, field_directions, simulate_raw
        >>> rng = np.random.default_rng(3)
        >>> raw = simulate_raw(field_directions(300, rng=rng), field=50.0, hard_iron=[5, 1, -2], rng=rng)
        >>> cal = calibrate(raw, model="ellipsoid")
        >>> back = MagCalibration.from_dict(cal.to_dict())
        >>> np.allclose(back.apply(raw), cal.apply(raw)), round(back.radius, 6)
        (True, 50.0)
        """
        kind = d.get("type")
        if kind not in (None, cls.__name__):
            raise ValueError(f"this dict holds a {kind!r}, not a {cls.__name__}: load it with {kind}.from_dict")
        if d.get("version", 1) > 1:
            raise ValueError(f"this {cls.__name__} was saved by a newer mcsensors (version {d['version']}, this one "
                             "reads up to 1): update mcsensors")
        model = d["model"]
        names = _names(model)
        try:
            params = np.array([float(d["params"][n]) for n in names])
        except KeyError as e:
            raise ValueError(f"model {model!r} needs parameter {e.args[0]!r}") from None
        std = np.array([np.inf if (d.get("std") or {}).get(n) is None else d["std"][n] for n in names], float)
        target = float(d.get("target_norm", 1.0))
        radius = d.get("radius")
        unobs = tuple(d.get("unobservable", ()))
        return _calibration(model, params, target_norm=target, std=std,
                            cost_before=_nan(d.get("cost_before")), cost_after=_nan(d.get("cost_after")),
                            rank=len(names) - len(unobs), unobservable=unobs,
                            radius=_radius(_matrices(params, model)[0], target) if radius is None else float(radius),
                            coverage=_nan(d.get("coverage")),
                            converged=bool(d.get("converged", True)), message=str(d.get("message", "")))


_INIT = {f.name for f in fields(MagCalibration) if f.init}


def _finite(v):
    """``v`` as a float, ``None`` when NaN (strict JSON)."""
    v = float(v)
    return v if np.isfinite(v) else None


def _nan(v) -> float:
    """A saved float back: ``None`` (or a missing key) is NaN."""
    return float("nan") if v is None else float(v)


def _calibration(model, params, *, target_norm, std=None, **kw) -> MagCalibration:
    """A :class:`MagCalibration` of ``params`` (``T``, ``K``, ``b`` from them; no fit diagnostics unless given)."""
    names = _names(model)
    n = len(names)
    T, K, b = _split(params, model)
    args = dict(model=model, params=np.asarray(params, dtype=float), T=T, K=K, b=b, target_norm=float(target_norm),
                residuals=np.zeros(0), cost_before=np.nan, cost_after=np.nan,
                std=np.full(n, np.inf) if std is None else std, covariance=np.full((n, n), np.nan),
                singular_values=np.full(n, np.nan), rank=n, unobservable=())
    args.update(kw)
    args["names"] = names
    unknown = set(args) - _INIT
    if unknown:
        raise TypeError(f"MagCalibration has no field(s) {sorted(unknown)}")
    return MagCalibration(**args)


def _split(params, model):
    """``(T, K, b')`` of the result for any model (``T K = A``)."""
    if model in ("diagonal", "lecture"):
        return model_matrices(params, model=model)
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
        range, a non-positive-definite fit; ``checks`` says which passed.
    """
    x = validation.samples(samples, "samples")
    return _quality(cal, len(x), cal.apply(x), min_samples=min_samples, min_coverage=min_coverage,
                    max_fitness=max_fitness, field_range=field_range, n_sectors=n_sectors)


def _quality(cal, n, calibrated, *, min_samples, min_coverage, max_fitness, field_range, n_sectors):
    reasons, checks = [], {}
    checks["samples"] = n >= min_samples
    if not checks["samples"]:
        reasons.append(f"too few samples: {n} < {min_samples}; record longer while rotating the sensor")
    cov = coverage(calibrated, n=n_sectors)
    checks["coverage"] = cov >= min_coverage
    if not checks["coverage"]:
        reasons.append(f"poor coverage: samples in {100 * cov:.0f} % of {n_sectors} equal-area sectors "
                       f"(need {100 * min_coverage:.0f} %); turn the sensor through every orientation, "
                       "upside down included")
    limit = 0.05 * cal.radius if max_fitness is None else float(max_fitness)
    checks["fitness"] = bool(cal.fitness <= limit)
    if not checks["fitness"]:
        reasons.append(f"fitness {cal.fitness:.4g} above the threshold {limit:.4g} (RMS norm residual in "
                       "sensor units): a model too simple for the data (a sphere where there is soft iron; try "
                       "model='ellipsoid'), moving iron or currents nearby, or a disturbed sensor")
    if field_range is not None:
        lo, hi = field_range
        checks["radius"] = bool(lo <= cal.radius <= hi)
        if not checks["radius"]:
            reasons.append(f"radius {cal.radius:.4g} outside the plausible Earth-field range [{lo:g}, {hi:g}]: "
                           "a wrong sensitivity, strong local disturbance, or a poor fit")
    ev = np.linalg.eigvalsh((cal.A + cal.A.T) / 2)
    alg = cal.algebraic
    checks["positive_definite"] = bool(ev[0] > 1e-6 * ev[-1] and (alg is None or alg.is_ellipsoid))
    if ev[0] <= 1e-6 * ev[-1]:
        reasons.append(f"non-positive-definite fit: the correction matrix has eigenvalues {np.round(ev, 6)}")
    elif alg is not None and not alg.is_ellipsoid:
        reasons.append("non-positive-definite fit: the closed-form quadric is not an ellipsoid (eigenvalues "
                       f"{np.array2string(alg.eigenvalues, precision=3)}); the samples do not surround the "
                       "centre, so the soft iron rests on the iterative fit alone")
    thresholds = dict(min_samples=min_samples, min_coverage=min_coverage, max_fitness=limit,
                      field_range=field_range, n_sectors=n_sectors)
    return Quality(n_samples=n, coverage=cov, fitness=cal.fitness, radius=cal.radius,
                   passed=not reasons, reasons=tuple(reasons), thresholds=thresholds, checks=checks)


#: The closed form and the early stages run on at most this many (evenly spaced) samples.
_SUBSAMPLE = 20_000


def _fit_own(x, model, target, x0, solver, algebraic):
    """Staged fit: closed form, sphere, then (for ``"ellipsoid"``) the ellipsoid.

    The closed form and the sphere stage run on an evenly spaced subsample of at most
    ``_SUBSAMPLE`` readings; the last stage converges on it too and is then polished
    on all samples, so 10⁶ samples cost a few passes over the data.

    Returns params, residuals (all samples), nfev, stages (RMS after each stage), algebraic fit,
    the Jacobian at the solution (``None`` when it must be recomputed), and the last stage's
    ``converged`` and ``message``.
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
            A_alg = alg.correction(target_norm=target)
            stages["algebraic"] = rms(_residuals(ellipsoid_params(A_alg, -centre), sub, "ellipsoid", target))
        else:
            p = default_x0(sub, target, "diagonal")
            centre, r0 = -p[3:], target / np.cbrt(np.prod(p[:3]))
        # Stage 1: sphere (hard iron only), as the flight stacks start.
        sphere = _lm(sub, "sphere", target, np.r_[target / r0, -centre], solver)
        ps, nfev = sphere.x, int(sphere.nfev)
        stages["sphere"] = rms(sphere.fun)
        if model == "sphere":
            p0 = ps
        else:
            # Stage 2: the ellipsoid, from whichever of the closed form and the sphere fits better
            # (the closed form is poor when the samples cover little of the sphere).
            p0 = ellipsoid_params(ps[0] * np.eye(3), ps[1:])
            if A_alg is not None and stages["algebraic"] < stages["sphere"]:
                p0 = ellipsoid_params(A_alg, -centre)
            if len(sub) < len(x):
                on_sub = _lm(sub, model, target, p0, solver)
                p0, nfev = on_sub.x, nfev + int(on_sub.nfev)
    else:
        p0 = np.asarray(x0, dtype=float)
        if p0.shape != (len(PARAM_NAMES[model]),):
            raise ValueError(f"x0 must have {len(PARAM_NAMES[model])} entries {PARAM_NAMES[model]}, "
                             f"got shape {p0.shape}")
    last = _lm(x, model, target, p0, solver)
    p, r, J = last.x, last.fun, last.jac
    stages[model] = rms(r)
    flipped = p.copy()
    if model == "ellipsoid":                     # sign flips of A's eigenvalues are invisible to norms
        A, b = ellipsoid_matrix(p)
        flipped = ellipsoid_params(_polar(A), b)
    elif p[0] < 0:
        flipped[0] = -p[0]
    if not np.allclose(flipped, p, rtol=1e-12, atol=0):
        p, J = flipped, None                     # same residuals, another Jacobian
    return p, r, nfev + int(last.nfev), stages, alg, J, last.converged, last.message


@_old_options("model", "target_norm")
def calibrate(samples, *, model: str = "diagonal", target_norm: float | None = None, x0=None,
              solver: str = "lm", algebraic: str = "li-griffiths", min_samples: int = 100,
              min_coverage: float = 0.6, max_fitness: float | None = None, field_range: tuple | None = None,
              n_sectors: int = 100, strict: bool = False) -> MagCalibration:
    """Calibrate a magnetometer from readings taken while it is turned in every direction.

    Minimises ``Σ_k (‖h_c(Θ_c, m'_k)‖ − target_norm)²`` by Levenberg–Marquardt
    (:func:`mcsensors.optimize.solve`, analytic Jacobian).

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
        sphere, then ellipsoid). The default is the accelerometer's: the lecture's
        scales and offsets, which a norm determines from any full-sphere recording.
    target_norm : float, optional
        The norm of the calibrated field. Default 1, as in the lecture.
        (``field_norm=`` is its deprecated spelling.)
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
        plus ``.radius`` (field strength in sensor units), ``.coverage``, ``.passed``
        (converged and every quality check passed), ``.checks``, ``.message``,
        ``.quality`` (with ``.reasons``), ``.center``, ``.soft_iron``, ``.fitness``.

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
    mcsensors.optimize.ConvergenceWarning
        The last stage of the fit stopped on its iteration limit (``cal.converged`` is False).

    Examples
    --------
    >>> from mcsensors.magnetometer import field_directions, simulate_raw
    >>> rng = np.random.default_rng(0)
    >>> S = np.array([[1.1, 0.05, 0.0], [0.05, 0.9, 0.02], [0.0, 0.02, 1.0]])   # soft iron
    >>> raw = simulate_raw(field_directions(2000, rng=rng), field=480.0, hard_iron=[120, -40, 300],
    ...                    soft_iron=S, noise_std=2.0, rng=rng)                  # e.g. milligauss
    >>> cal = calibrate(raw, model="ellipsoid")
    >>> np.round(cal.center), round(cal.radius), cal.passed    # radius 480 · det(S)^(1/3)
    (array([120., -40., 300.]), 478, True)
    >>> bool(abs(np.linalg.norm(cal.apply(raw), axis=1) - 1).max() < 0.03)
    True
    """
    names = _names(model)
    target = 1.0 if target_norm is None else validation.positive(target_norm, "target_norm")
    x = validation.samples(samples, "magnetometer samples", min_rows=len(names) + 1)
    _check_not_planar(x)
    r0 = np.linalg.norm(x, axis=1) - target
    alg = None
    if model in ("diagonal", "lecture"):
        base = fit_norm(x, target, model=model, x0=x0, what="magnetometer samples", solver=solver)
        params, r, nfev = base.params, base.residuals, base.iterations
        # the classic TriaxialCalibration has no convergence flag (a FitResult-based one has)
        converged, why = base.converged, base.message
        stages = {model: base.rms}
        free = np.ones(len(names), bool)
        if model == "lecture":
            free[:3] = False
    else:
        params, r, nfev, stages, alg, J, converged, why = _fit_own(x, model, target, x0, solver, algebraic)
        free = np.ones(len(names), bool)
    stop = "" if converged else f"the magnetometer's {model!r} fit did not converge ({why})"
    # Diagnostics: covariance, rank, and what the data cannot separate.
    if model not in PARAM_NAMES:
        J = _norm_jacobian(params, x, model, target)
    elif J is None:
        J = _jacobian(params, x, model, target)
    JtJ = J.T @ J
    sv, rank = normalised_singular_values(JtJ)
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
    if stop and model in PARAM_NAMES:         # (fit_norm warns about its own)
        warnings.warn(stop + ": the result is where the solver stopped. Check the data: turn the sensor "
                      "through every orientation", ConvergenceWarning, stacklevel=2)
    unobs = tuple(n for n, f in zip(names, free) if not f)
    cal = _calibration(model, params, target_norm=target, std=std, residuals=r, cost_before=float(r0 @ r0),
                       cost_after=float(r @ r), covariance=covariance, singular_values=sv, rank=rank,
                       unobservable=unobs, iterations=nfev, radius=_radius(A, target), stages=stages,
                       algebraic=alg, converged=converged)
    q = _quality(cal, len(x), u, min_samples=min_samples, min_coverage=min_coverage, max_fitness=max_fitness,
                 field_range=field_range, n_sectors=n_sectors)
    cal.quality, cal.coverage, cal.checks = q, q.coverage, dict(q.checks)
    cal.message = "; ".join(filter(None, [stop, *q.reasons]))
    if not q.passed:
        msg = "the magnetometer calibration failed its checks: " + "; ".join(q.reasons)
        if strict:
            raise ValueError(msg)
        warnings.warn(msg, CalibrationQualityWarning, stacklevel=2)
    return cal
