r"""The compass's error model ``h_c`` and its four parameterisations (lecture section 3).

``m = T_c K_c (m' + b'_c)`` as in :mod:`mcsensors.triaxial` (``"diagonal"``,
``"lecture"``), plus the magnetometer's own ``"sphere"`` (``K_c = s I``) and
``"ellipsoid"`` (``T_c K_c = A`` symmetric).
"""

from __future__ import annotations

import functools
import inspect
import numbers

import numpy as np

from .. import validation
from .._compat import keyword_only, warn_deprecated
from ..triaxial import model_matrices, param_names

__all__ = ["PARAM_NAMES", "MODELS", "ellipsoid_matrix", "ellipsoid_params", "h_c"]

#: Parameter names of the magnetometer's own models (the others are in :mod:`mcsensors.triaxial`).
PARAM_NAMES = {
    "sphere": ("s", "b_x", "b_y", "b_z"),
    "ellipsoid": ("a_xx", "a_yy", "a_zz", "a_xy", "a_xz", "a_yz", "b_x", "b_y", "b_z"),
}
MODELS = ("diagonal", "lecture", "sphere", "ellipsoid")

# The model a bare parameter vector has, by its length: 9 is the lecture's (the ellipsoid's
# 9 must be asked for by name), as h_c's default was before the model could be inferred.
_BY_SIZE = {4: "sphere", 6: "diagonal", 9: "lecture"}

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
    T, K, b = model_matrices(params, model=model)
    return T @ K, b


def _names(model):
    if model in PARAM_NAMES:
        return PARAM_NAMES[model]
    return param_names(validation.choice(model, MODELS, "model"))


@keyword_only(2)
def h_c(params, raw, *, model: str | None = None) -> np.ndarray:
    """The lecture's ``h_c(Θ_c, m'_m) = T_c K_c (m'_m + b'_c)``, for any of :data:`MODELS`.

    Parameters
    ----------
    params : array_like or MagCalibration
        ``Θ_c`` in the order of the model's parameter names (``"lecture"``:
        ``[Δψ Δθ Δφ s_x s_y s_z b'_x b'_y b'_z]``; ``"ellipsoid"``: the six
        entries of the symmetric ``A`` then ``b'``), or a calibration result
        (its ``model`` is used).
    raw : array_like, shape (N, 3) or (3,)
    model : {"lecture", "diagonal", "sphere", "ellipsoid"}, optional
        Default: inferred from the number of parameters, 4 ``"sphere"``,
        6 ``"diagonal"``, 9 ``"lecture"`` (an ellipsoid must be named).

    Examples
    --------
    >>> h_c([0.5, 1.0, 2.0, -2.0, 0.0, 0.0], [4.0, 1.0, 0.5])          # 6 parameters: diagonal
    array([1., 1., 1.])
    """
    if hasattr(params, "params"):                      # a calibration result knows its model
        params, model = params.params, params.model if model is None else model
    if model is None:
        n = np.size(params)
        if n not in _BY_SIZE:
            raise ValueError(f"cannot tell the model from {n} parameters (4: 'sphere', 6: 'diagonal', "
                             "9: 'lecture'): pass model=")
        model = _BY_SIZE[n]
    A, b = _matrices(params, model)
    x = np.asarray(raw, dtype=float)
    single = x.ndim == 1
    x = validation.samples(np.atleast_2d(x), "raw")
    out = (x + b) @ A.T
    return out[0] if single else out


def _old_options(*names, n: int = 1):
    """Decorator: for one release, accept the options ``names`` by position (their old order)
    after the first ``n`` arguments, and ``field_norm=`` for ``target_norm=``, each with a warning.

    A number where ``model`` went (``calibrate(raw, 1.0)``, which meant the norm and used to fail
    with "unknown model 1.0") is taken as ``target_norm``, and the warning says so. One wrapper for
    all of it, so that every warning points at the caller's line.
    """

    def decorate(func):
        name = func.__qualname__        # AlgebraicEllipsoid.correction for a method
        shown = ", ".join(p for p in list(inspect.signature(func).parameters)[:n] if p != "self")

        def call(items):
            return f"{name}({', '.join(filter(None, [shown, *items]))})"

        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            extra = args[n:]
            if len(extra) > len(names):
                raise TypeError(f"{name}() takes {n} positional argument(s) and the options "
                                f"{', '.join(names)} by keyword; {len(args)} were given by position")
            moved = dict(zip(names, extra))
            note = ""
            if (names[0] == "model" and len(extra) == 1 and isinstance(extra[0], numbers.Real)
                    and not isinstance(extra[0], bool)):
                moved, note = {"target_norm": extra[0]}, " (a number where the model goes: taken as target_norm)"
            if "field_norm" in kwargs:
                if "target_norm" in kwargs or "target_norm" in moved:
                    raise TypeError(f"{name}() got both field_norm= (deprecated) and target_norm=: "
                                    "pass only target_norm=")
                warn_deprecated(f"{name}(field_norm=)", f"{name}(target_norm=)")
                kwargs["target_norm"] = kwargs.pop("field_norm")
            for k in moved:
                if k in kwargs:
                    raise TypeError(f"{name}() got {k} both by position and by keyword: pass {k}= only")
            if moved:
                warn_deprecated(call(map(repr, extra)) + note, call(f"{k}={v!r}" for k, v in moved.items()))
            return func(*args[:n], **moved, **kwargs)

        return wrapper

    return decorate
