"""The three-axis error model ``T K (x' + b')`` and its norm-based fit.

The accelerometer, gyroscope and magnetometer sections of the lecture share one
error model. For the accelerometer it reads

.. math:: {}^b\\mathbf a_m = \\mathbf h_a(\\Theta_a, {}^b\\mathbf a'_m)
          = \\mathbf T_a \\mathbf K_a ({}^b\\mathbf a'_m + \\mathbf b'_a)

where ``a'_m`` is the raw reading, ``a_m`` the calibrated one and

* ``T_a = [[1, Δψ, −Δθ], [−Δψ, 1, Δφ], [Δθ, −Δφ, 1]]`` (small misalignment angles),
* ``K_a = diag(s_x, s_y, s_z)`` (scale factors),
* ``b'_a = (b'_x, b'_y, b'_z)`` (offset, added *before* scaling).

The parameter vector is ``Θ = [Δψ Δθ Δφ s_x s_y s_z b'_x b'_y b'_z]`` as on the
slides (``model="lecture"``). Two other parameterisations of the same model:

* ``"triangular"``: ``T = [[1, −α_yz, α_zy], [0, 1, −α_zx], [0, 0, 1]]``, the
  form of Tedaldi et al. (2014) and imu_tk, where the body frame is taken to be
  the sensor frame (its x axis along the sensor's x axis, its y axis in the
  sensor's x–y plane). All nine parameters are observable from norms.
* ``"diagonal"``: ``T = I``, six parameters ``[s_x s_y s_z b'_x b'_y b'_z]``.

This module holds what the three sensors share: building ``T`` and ``K`` from
``Θ``, applying the model, validating samples, and the Levenberg–Marquardt fit
of ``Σ_k (‖h(Θ, x'_k)‖ − r)²`` with an analytic Jacobian.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from . import validation
from ._compat import deprecated_alias, keyword_only, warn_deprecated
from .optimize import ConvergenceWarning, solve
from .results import FitResult, free_covariance, normalised_singular_values, parameter_table

__all__ = [
    "MODELS",
    "PARAM_NAMES",
    "TriaxialCalibration",
    "UnobservableWarning",
    "check_samples",
    "default_x0",
    "distinct_orientations",
    "fit_norm",
    "free_covariance",
    "infer_model",
    "misalignment_matrix",
    "model_matrices",
    "param_names",
    "parameter_table",
]

#: Names of the parameters of each model, in the order of ``Θ``.
_SCALE_OFFSET = ("s_x", "s_y", "s_z", "b_x", "b_y", "b_z")
PARAM_NAMES = {
    "lecture": ("dpsi", "dtheta", "dphi", *_SCALE_OFFSET),
    "triangular": ("alpha_yz", "alpha_zy", "alpha_zx", *_SCALE_OFFSET),
    "diagonal": _SCALE_OFFSET,
}
MODELS = tuple(PARAM_NAMES)

# T = I + Σ_i angle_i D_i: the derivative of T with respect to each angle.
_DT = {
    # [[1, Δψ, −Δθ], [−Δψ, 1, Δφ], [Δθ, −Δφ, 1]]
    "lecture": np.array([
        [[0, 1, 0], [-1, 0, 0], [0, 0, 0]],
        [[0, 0, -1], [0, 0, 0], [1, 0, 0]],
        [[0, 0, 0], [0, 0, 1], [0, -1, 0]],
    ], dtype=float),
    # [[1, −α_yz, α_zy], [0, 1, −α_zx], [0, 0, 1]]
    "triangular": np.array([
        [[0, -1, 0], [0, 0, 0], [0, 0, 0]],
        [[0, 0, 1], [0, 0, 0], [0, 0, 0]],
        [[0, 0, 0], [0, 0, -1], [0, 0, 0]],
    ], dtype=float),
}


class UnobservableWarning(UserWarning):
    """Some parameters cannot be determined from the data and the cost used."""


def param_names(model: str) -> tuple[str, ...]:
    """Names of the parameters of ``model`` (``"lecture"``, ``"triangular"`` or ``"diagonal"``)."""
    return PARAM_NAMES[validation.choice(model, MODELS, "model")]


#: The model a bare parameter vector belongs to, by its length (``h_a(cal.params, raw)``).
#: 9 is the lecture's (the slides' Θ_a, and the default before models were inferred).
_MODEL_OF_SIZE = {6: "diagonal", 9: "lecture"}


def infer_model(params, model: str | None = None):
    """``(params, model)``: ``model`` if given, else that of a calibration result, else by ``len(params)``.

    6 parameters are ``"diagonal"``, 9 the lecture's ``"lecture"`` (the slides' ``Θ_a``;
    pass ``model="triangular"`` for Tedaldi's form). A calibration result (anything
    with ``.params`` and ``.model``) gives its own.

    Examples
    --------
    >>> infer_model([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])[1]
    'diagonal'
    >>> infer_model(np.zeros(9), model="triangular")[1]
    'triangular'
    """
    if hasattr(params, "params") and hasattr(params, "model"):
        model = params.model if model is None else model
        params = params.params
    if model is None:
        n = np.shape(params)[0] if np.ndim(params) == 1 else None
        if n not in _MODEL_OF_SIZE:
            raise ValueError(
                f"cannot tell the model from parameters of shape {np.shape(params)}: 6 are 'diagonal' and "
                "9 'lecture'; pass model= (e.g. model='triangular')")
        model = _MODEL_OF_SIZE[n]
    return params, model


def misalignment_matrix(dpsi: float, dtheta: float, dphi: float) -> np.ndarray:
    """The lecture's misalignment matrix ``T`` from the angles ``Δψ, Δθ, Δφ`` (rad).

    Examples
    --------
    >>> misalignment_matrix(0.01, 0.0, 0.0)
    array([[ 1.  ,  0.01, -0.  ],
           [-0.01,  1.  ,  0.  ],
           [ 0.  , -0.  ,  1.  ]])
    """
    return np.array(
        [[1.0, dpsi, -dtheta], [-dpsi, 1.0, dphi], [dtheta, -dphi, 1.0]], dtype=float
    )


def _matrices(p, model):
    """``(T, K, b')`` of ``Θ`` for a known model, unchecked (the fits call it every iteration)."""
    p = np.asarray(p, dtype=float)
    if model in _DT:
        T = np.eye(3) + np.tensordot(p[:3], _DT[model], axes=1)
        p = p[3:]
    else:
        T = np.eye(3)
    return T, np.diag(p[:3]), p[3:6].copy()


@keyword_only(1)
def model_matrices(params, *, model: str | None = None):
    """Split ``Θ`` into ``(T, K, b')`` for ``model``.

    Parameters
    ----------
    params : array_like or TriaxialCalibration
        ``Θ`` in the order of :data:`PARAM_NAMES` ``[model]``, or a calibration result.
    model : {"lecture", "triangular", "diagonal"}, optional
        Default: that of a calibration result, else inferred from ``len(params)``
        (6 ``"diagonal"``, 9 ``"lecture"``, see :func:`infer_model`).

    Returns
    -------
    T, K : ndarray, shape (3, 3)
    b : ndarray, shape (3,)

    Examples
    --------
    >>> T, K, b = model_matrices([1.1, 1.0, 0.9, 0.1, 0.0, -0.2], model="diagonal")
    >>> np.diag(K), b
    (array([1.1, 1. , 0.9]), array([ 0.1,  0. , -0.2]))
    """
    params, model = infer_model(params, model)
    names = param_names(model)
    p = np.asarray(params, dtype=float)
    if p.shape != (len(names),):
        raise ValueError(
            f"model {model!r} has {len(names)} parameters {names}, got an array of shape {p.shape}"
        )
    return _matrices(p, model)


#: The shape check of every 3-axis function, :func:`mcsensors.validation.samples` (kept importable here).
check_samples = validation.samples


def distinct_orientations(samples, min_angle: float = np.deg2rad(10.0)) -> np.ndarray:
    """Unit directions of ``samples`` that differ from each other by at least ``min_angle``.

    A greedy clustering: each sample direction joins the first kept direction
    closer than ``min_angle`` (rad) or becomes a new one. Used to tell whether
    a set of static readings covers enough orientations to calibrate.

    Examples
    --------
    >>> x = np.array([[0, 0, -9.8], [0, 0, -9.7], [9.8, 0, 0]])
    >>> len(distinct_orientations(x))
    2
    """
    x = check_samples(samples)
    x = x[:: max(1, len(x) // 20_000)]  # coverage needs no more than a dense subsample
    norms = np.linalg.norm(x, axis=1)
    u = x[norms > 0] / norms[norms > 0, None]
    kept: list[np.ndarray] = []
    cos_min = np.cos(min_angle)
    remaining = u
    while len(remaining):
        d = remaining[0]
        kept.append(d)
        remaining = remaining[remaining @ d < cos_min]
    return np.array(kept).reshape(-1, 3)


class _AcceptsParamNames(type):
    """Metaclass: ``TriaxialCalibration(param_names=...)`` (the old field) still builds, with a warning.

    A metaclass because every ``@dataclass`` subclass (MagCalibration, DorveauxCalibration)
    generates its own ``__init__``, so a shim in one ``__init__`` would not reach them.
    """

    def __call__(cls, *args, **kwargs):
        if "param_names" in kwargs:
            if "names" in kwargs:
                raise TypeError(f"{cls.__name__}() got both param_names= (deprecated) and names=: pass only names=")
            warn_deprecated(f"{cls.__name__}(param_names=)", f"{cls.__name__}(names=)")
            kwargs["names"] = kwargs.pop("param_names")
        return super().__call__(*args, **kwargs)


@dataclass(repr=False, kw_only=True)
class TriaxialCalibration(FitResult, metaclass=_AcceptsParamNames):
    """Result of a three-axis calibration ``x = T K (x' + b')``.

    Besides the fields of :class:`mcsensors.results.FitResult` (``params`` in the
    order of ``names``, ``std``, ``covariance``, ``residuals``, ``converged``,
    ``message``, ``iterations``, and the derived ``rms``, ``passed``, ``correlation``,
    ``condition``):

    Attributes
    ----------
    model : str
        ``"lecture"`` or ``"triangular"`` (9 parameters), or ``"diagonal"`` (6).
    T, K : ndarray, shape (3, 3)
        Misalignment and scale matrices (default: from ``params`` and ``model``).
    b : ndarray, shape (3,)
        Offset ``b'`` in raw units, added before scaling.
    A : ndarray, shape (3, 3)
        ``T K``, the matrix :meth:`apply` multiplies by (a property).
    target_norm : float
        The norm the calibrated samples should have (``g`` or 1).
    residuals : ndarray, shape (N,)
        ``‖h(Θ, x'_k)‖ − target_norm`` at the solution, so ``rms`` is in the unit of ``target_norm``.
    cost_before, cost_after : float
        ``Σ_k (‖·‖ − target_norm)²`` for the raw samples and after calibration.
    std : ndarray
        1σ of every parameter from ``(JᵀJ)⁻¹ σ̂²`` (``inf`` where unobservable).
    singular_values : ndarray
        Singular values of the column-normalised Jacobian at the solution
        (scale-free, so raw counts and m/s² compare alike).
    rank : int
        Numerical rank of that Jacobian (relative tolerance 1e-6); less than
        ``len(params)`` means some parameters are not determined by the data
        (see ``unobservable``).
    unobservable : tuple of str
        Parameters the cost cannot see.
    iterations : int
        Function evaluations used by the optimiser.

    ``param_names`` is the deprecated spelling of ``names``.

    Examples
    --------
    >>> cal = TriaxialCalibration(model="diagonal", params=np.array([1.0, 1.0, 1.0, 0.1, 0.0, 0.0]),
    ...                           target_norm=9.8)
    >>> cal.names[:2], cal.apply([[0.0, 0.0, -9.8]]).tolist()
    (('s_x', 's_y'), [[0.1, 0.0, -9.8]])
    """

    model: str = "diagonal"
    T: np.ndarray | None = None
    K: np.ndarray | None = None
    b: np.ndarray | None = None
    target_norm: float = 1.0
    cost_before: float = float("nan")
    cost_after: float = float("nan")
    singular_values: np.ndarray | None = None
    rank: int | None = None
    unobservable: tuple = ()

    _saved = ("model", "target_norm", "cost_before", "cost_after", "unobservable")

    param_names = deprecated_alias("param_names", "names")

    def __post_init__(self):
        self.params = np.asarray(self.params, dtype=float)
        self.unobservable = tuple(self.unobservable)
        n = len(self.params)
        if not self.names and self.model in PARAM_NAMES:
            self.names = param_names(self.model)
        if self.T is None or self.K is None or self.b is None:
            if self.model not in PARAM_NAMES:
                raise ValueError(f"a {self.model!r} calibration needs T, K and b: pass them")
            T, K, b = _matrices(self.params, self.model)
            self.T = T if self.T is None else self.T
            self.K = K if self.K is None else self.K
            self.b = b if self.b is None else self.b
        if len(self.std) != n:
            self.std = np.full(n, np.inf)
        if np.shape(self.covariance) != (n, n):
            self.covariance = np.full((n, n), np.nan)
        if self.singular_values is None:
            self.singular_values = np.full(n, np.nan)
        if self.rank is None:
            self.rank = n - len(self.unobservable)

    @property
    def A(self) -> np.ndarray:
        """``T K``: the correction matrix, ``apply(raw) = A (raw + b')``."""
        return self.T @ self.K

    def apply(self, raw) -> np.ndarray:
        """Correct raw samples: ``T K (raw + b')``, rows in, rows out."""
        x = check_samples(raw, "raw")
        return (x + self.b) @ (self.T @ self.K).T

    @classmethod
    def from_dict(cls, d: dict) -> "TriaxialCalibration":
        """Rebuild a calibration from :meth:`to_dict` output (fit diagnostics are not kept).

        Dicts saved before the ``"type"`` key existed load too.

        Examples
        --------
        >>> cal = TriaxialCalibration.from_dict({"model": "diagonal", "target_norm": 9.8,
        ...     "params": {"s_x": 1, "s_y": 1, "s_z": 1, "b_x": 0.1, "b_y": 0, "b_z": 0}})
        >>> cal.apply([[0.0, 0.0, -9.8]]).tolist()
        [[0.1, 0.0, -9.8]]
        """
        if not isinstance(d, dict) or "params" not in d or "model" not in d:
            raise ValueError("from_dict needs a dict with 'model' and 'params' entries, as to_dict() writes it")
        kind = d.get("type", cls.__name__)
        sub = _registered(kind)
        if kind != cls.__name__ and sub is not None and issubclass(sub, cls) \
                and sub.from_dict.__func__ is not TriaxialCalibration.from_dict.__func__:
            return sub.from_dict(d)      # its own saved form (MagCalibration)
        names = param_names(d["model"])
        try:
            params = {n: float(d["params"][n]) for n in names}
        except KeyError as e:
            raise ValueError(f"model {d['model']!r} needs parameter {e.args[0]!r}") from None
        std = d.get("std") or {}
        # In the model's order (the base takes the dict's), then the base checks type and version.
        return super().from_dict({**d, "type": kind, "params": params,
                                   "std": {n: std.get(n) for n in names}})


def _registered(kind):
    from . import results
    return results._REGISTRY.get(kind)


def _model(p, x, model):
    """``h = T K (x' + b')`` and the pieces the Jacobian reuses."""
    T, K, b = _matrices(p, model)
    u = x + b                       # x' + b'
    v = u * np.diag(K)              # K (x' + b')
    h = v if model == "diagonal" else v @ T.T  # T K (x' + b')
    return h, u, v, T, K


def _norm_residuals(p, x, model, target):
    h = _model(p, x, model)[0]
    return np.sqrt(np.einsum("ij,ij->i", h, h)) - target


def _norm_jacobian(p, x, model, target):
    """``∂(‖h_k‖ − r)/∂Θ``, shape ``(N, n_params)``, without forming ``∂h/∂Θ``.

    With ``n_k = ‖h_k‖`` and ``w_k = Tᵀ h_k / n_k``: ``∂/∂s_i = w_ki u_ki``,
    ``∂/∂b'_i = w_ki s_i`` and, for each misalignment angle with
    ``∂T/∂α = D``, ``∂/∂α = h_k · (D v_k) / n_k``.
    """
    h, u, v, T, K = _model(p, x, model)
    inv_n = 1.0 / np.sqrt(np.einsum("ij,ij->i", h, h))
    w = (h if model == "diagonal" else h @ T) * inv_n[:, None]
    dts = _DT.get(model, ())
    # Filled row by row of Jᵀ (contiguous), returned as its transpose: JᵀJ is then one BLAS call.
    Jt = np.empty((len(dts) + 6, len(x)))
    for k, D in enumerate(dts):
        Jt[k] = np.einsum("ij,ij->i", h, v @ D.T) * inv_n
    k0 = len(dts)
    for i, s_i in enumerate(np.diag(K)):
        Jt[k0 + i] = w[:, i] * u[:, i]
        Jt[k0 + 3 + i] = w[:, i] * s_i
    return Jt.T


def default_x0(samples, target_norm: float, model: str) -> np.ndarray:
    """A start close enough for LM, in closed form, for readings in any unit.

    An axis-aligned ellipsoid fit: ``‖K (x + b')‖ = r`` expands to
    ``Σ_i a_i x_i² + β_i x_i = 1``, linear in ``a_i = s_i²/D`` and
    ``β_i = 2 s_i² b'_i / D`` with ``D = r² − Σ s_i² b'_i²``. Solved by linear
    least squares, it copes with raw ADC counts (offsets of tens of thousands).
    Falls back to one common scale and no offset when that fit is degenerate.
    Misalignment starts at zero.

    Examples
    --------
    >>> x = np.vstack([np.eye(3), -np.eye(3)]) * 100.0 + 32768.0    # raw counts
    >>> np.round(default_x0(x, 9.8, "diagonal"), 6)
    array([ 9.8000e-02,  9.8000e-02,  9.8000e-02, -3.2768e+04, -3.2768e+04,
           -3.2768e+04])
    """
    x = np.asarray(samples, dtype=float)
    c = np.median(x, axis=0)  # conditioning: fit around the data
    xc = x - c
    A = np.c_[xc ** 2, xc]
    try:  # normal equations: 6×6, fast for millions of samples
        sol = np.linalg.solve(A.T @ A, A.sum(axis=0))
    except np.linalg.LinAlgError:
        sol = np.zeros(6)
    a, beta = sol[:3], sol[3:]
    start = None
    if np.all(a > 0):
        b = beta / (2 * a) - c
        bc = b + c
        D = target_norm ** 2 / (1 + np.sum(a * bc ** 2))
        if D > 0 and np.all(np.isfinite(b)):
            start = np.r_[np.sqrt(a * D), b]
    if start is None:
        start = np.r_[np.full(3, target_norm / np.mean(np.linalg.norm(x, axis=1))), np.zeros(3)]
    return np.r_[np.zeros(3), start] if model in _DT else start


@keyword_only(2)
def fit_norm(samples, target_norm: float, *, model: str = "diagonal", x0=None,
             what: str = "samples", min_orientations: int = 6, solver: str = "lm") -> TriaxialCalibration:
    """Fit ``Θ`` so that ``‖T K (x'_k + b')‖`` equals ``target_norm`` for every sample.

    Levenberg–Marquardt on the residuals ``‖h(Θ, x'_k)‖ − target_norm`` with an
    analytic Jacobian, through :func:`mcsensors.optimize.solve`: the lecture's
    :func:`mcsensors.optimize.levenberg_marquardt` by default (its default options),
    or scipy's MINPACK (``solver="minpack"``), which gives the same answer. The
    sensor-specific front ends are :func:`mcsensors.accelerometer.calibrate`
    and, later, the magnetometer's.

    Parameters
    ----------
    samples : array_like, shape (N, 3)
        Raw static readings ``x'_k``, one per row.
    target_norm : float
        The norm every calibrated reading should have.
    model : {"diagonal", "triangular", "lecture"}
    x0 : array_like, optional
        Start for ``Θ``; default: :func:`default_x0`, a closed-form ellipsoid fit.
    what : str
        Name used in error messages.
    min_orientations : int
        Fewest distinct (≥ 10° apart) orientations accepted.
    solver : {"lm", "minpack"}

    Returns
    -------
    TriaxialCalibration
        ``converged`` and ``message`` say whether the solver stopped on its tolerance.

    Raises
    ------
    ValueError
        On bad shapes, NaN/inf, too few samples or orientations, or an axis
        whose share of the reference vector never changes.

    Warns
    -----
    ConvergenceWarning
        When the solver stops on its iteration limit (the result has ``converged=False``).
    UnobservableWarning
        For ``model="lecture"``: with the skew-symmetric ``T = I + S`` one has
        ``‖T v‖² = ‖v‖² + ‖S v‖²``, even in ``Δψ, Δθ, Δφ`` and flat at ``S = 0``,
        so a norm-only cost cannot determine them (a fit that lets them move
        just fits noise, with either sign). They are held at ``x0`` and the
        result reports ``rank`` and ``unobservable``.
    """
    names = param_names(model)
    x = check_samples(samples, what, min_rows=len(names))
    if not np.isfinite(target_norm) or target_norm <= 0:
        raise ValueError(f"the target norm must be a positive number, got {target_norm!r}")
    p0 = default_x0(x, target_norm, model) if x0 is None else np.asarray(x0, dtype=float)
    if p0.shape != (len(names),):
        raise ValueError(f"x0 must have {len(names)} entries {names}, got shape {p0.shape}")
    # With the lecture's skew T = I + S the norm is ‖(I + S) v‖² = ‖v‖² + ‖S v‖²: even in
    # (Δψ, Δθ, Δφ) and flat at S = 0, so no norm cost can fix them. Hold them at x0.
    free = np.ones(len(names), dtype=bool)
    if model == "lecture":
        free[:3] = False

    def full(q):
        p = p0.copy()
        p[free] = q
        return p

    args = (x, model, target_norm)
    r0 = np.linalg.norm(x, axis=1) - target_norm
    residual = lambda q: _norm_residuals(full(q), *args)  # noqa: E731
    jacobian = ((lambda q: _norm_jacobian(full(q), *args)) if free.all()  # noqa: E731
                else (lambda q: _norm_jacobian(full(q), *args)[:, free]))
    fitted = f"the fit of the {what}"
    # Today's options of both solvers, passed explicitly, so results stay what they were.
    # warn=False: a fit that also fails the coverage checks below raises instead, and one warning is enough.
    sol = solve(residual, jacobian, p0[free], solver=solver, what=fitted, lm={}, warn=False,
                minpack=dict(x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200 * len(p0)))
    params = full(sol.x)
    h_fit = _model(params, x, model)[0]
    r = sol.fun
    J = _norm_jacobian(params, *args)
    JtJ = J.T @ J  # 9×9 at most: singular values and covariance from it, not from J itself
    sv, rank = normalised_singular_values(JtJ)
    std, covariance = free_covariance(JtJ, r, free, len(x))
    # Coverage is judged on the calibrated directions: raw counts all point one way, and a
    # degenerate fit (one pose, three poses) collapses them to a few directions.
    dirs = distinct_orientations(h_fit)
    if len(dirs) < min_orientations:
        raise ValueError(
            f"the {what} cover only {len(dirs)} distinct orientation(s) (10 degrees apart); "
            f"at least {min_orientations} are needed: hold the sensor still in more poses, "
            "for example with each axis pointing up and then down"
        )
    span = dirs.max(axis=0) - dirs.min(axis=0)
    flat = [ax for ax, s_ in zip("xyz", span) if s_ < 0.3]
    if flat:
        raise ValueError(
            f"the share of the reference vector on axis {', '.join(flat)} barely changes across "
            f"the {what} (range of the unit direction < 0.3), so its scale and offset cannot be "
            "separated: add poses where that axis points up and down"
        )
    sn = sv[np.argsort(-sv)][: int(free.sum())]  # the held angles are the zero ones
    if sn[-1] < 1e-4 * sn[0]:
        raise ValueError(
            f"the {what} do not separate all parameters (relative conditioning {sn[-1] / sn[0]:.1e}): "
            "add poses that spread the reference direction over the whole sphere"
        )
    unobs = tuple(n for n, f in zip(names, free) if not f)
    if unobs:
        warnings.warn(
            f"a norm cost cannot determine {', '.join(unobs)} (Jacobian rank {rank} of {len(names)}): "
            "the norm of (I + S) v is even in the angles and flat at S = 0, so a small rotation "
            "after the correction is invisible. They are held at x0 (default 0); use "
            "model='triangular' (the observable form of Tedaldi et al.) or model='diagonal' "
            "(see the lecture notebook on identifiability).",
            UnobservableWarning,
            stacklevel=3,
        )
    message = ""
    if not sol.converged:
        message = (f"{fitted}: {sol.solver} stopped after {sol.nfev} evaluations without converging "
                   f"({sol.message}); check the data or start from a better x0")
        warnings.warn(message, ConvergenceWarning, stacklevel=3)
    T, K, b = _matrices(params, model)
    return TriaxialCalibration(
        model=model, params=params, names=names, T=T, K=K, b=b,
        target_norm=float(target_norm), residuals=r,
        cost_before=float(r0 @ r0), cost_after=float(r @ r),
        std=std, covariance=covariance, singular_values=sv, rank=rank, unobservable=unobs,
        iterations=int(sol.nfev), converged=bool(sol.converged), message=message,
    )
