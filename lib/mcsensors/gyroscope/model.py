r"""The gyroscope's error model ``ω = T_g K_g (ω' + b'_g)``: parameter names, matrices, ``h_g`` and its inverse.

Models of ``T_g`` (``Θ_g`` always ends with ``s_x s_y s_z b'_x b'_y b'_z``): ``"full"``
(12 parameters, imu_tk's six small angles), ``"lecture"`` (9, the slides' ``Δψ Δθ Δφ``)
and ``"diagonal"`` (6, ``T_g = I``). ``model=None`` infers the model from the number of
parameters, so ``h_g(cal.params, raw)`` works for every model.
"""

from __future__ import annotations

import numpy as np

from .. import validation
from .._compat import keyword_only

__all__ = ["PARAM_NAMES", "param_names", "model_matrices", "h_g", "raw_from_rate"]

_SCALE_BIAS = ("s_x", "s_y", "s_z", "b_x", "b_y", "b_z")
#: Names of the parameters of each gyroscope model, in the order of ``Θ_g``.
PARAM_NAMES = {
    "full": ("gamma_yz", "gamma_zy", "gamma_zx", "gamma_xz", "gamma_xy", "gamma_yx", *_SCALE_BIAS),
    "lecture": ("dpsi", "dtheta", "dphi", *_SCALE_BIAS),
    "diagonal": _SCALE_BIAS,
}

# T = I + Σ_k angle_k D_k for each model.
_E = np.zeros((3, 3, 3, 3))
for _i in range(3):
    for _j in range(3):
        _E[_i, _j, _i, _j] = 1.0
_DT = {
    # [[1, −γ_yz, γ_zy], [γ_xz, 1, −γ_zx], [−γ_xy, γ_yx, 1]]  (imu_tk's CalibratedTriad)
    "full": np.array([-_E[0, 1], _E[0, 2], -_E[1, 2], _E[1, 0], -_E[2, 0], _E[2, 1]]),
    # [[1, Δψ, −Δθ], [−Δψ, 1, Δφ], [Δθ, −Δφ, 1]]
    "lecture": np.array([_E[0, 1] - _E[1, 0], _E[2, 0] - _E[0, 2], _E[1, 2] - _E[2, 1]]),
    "diagonal": np.zeros((0, 3, 3)),
}


def param_names(model: str) -> tuple[str, ...]:
    """Names of the parameters of gyroscope ``model`` (``"full"``, ``"lecture"`` or ``"diagonal"``).

    Examples
    --------
    >>> param_names("diagonal")
    ('s_x', 's_y', 's_z', 'b_x', 'b_y', 'b_z')
    """
    return PARAM_NAMES[validation.choice(model, PARAM_NAMES, "gyroscope model")]


_BY_SIZE = {len(v): k for k, v in PARAM_NAMES.items()}


def _model_of(params, model):
    """``model``, or the model with ``len(params)`` parameters (6 diagonal, 9 lecture, 12 full)."""
    if model is not None:
        return model
    n = np.size(params)
    if n not in _BY_SIZE:
        raise ValueError(f"a gyroscope calibration has 6 (diagonal), 9 (lecture) or 12 (full) parameters, "
                         f"got {n}: pass model=")
    return _BY_SIZE[n]


@keyword_only(1)
def model_matrices(params, *, model: str | None = None):
    """Split ``Θ_g`` into ``(T_g, K_g, b'_g)``.

    ``model=None`` infers the model from ``len(params)`` (12: ``"full"``, 9: ``"lecture"``, 6: ``"diagonal"``).

    Examples
    --------
    >>> T, K, b = model_matrices([0.01, 0, 0, 0, 0, 0, 2.0, 2.0, 2.0, 1.0, 0, 0])
    >>> float(T[0, 1]), np.diag(K), b
    (-0.01, array([2., 2., 2.]), array([1., 0., 0.]))
    """
    model = _model_of(params, model)
    names = param_names(model)
    p = np.asarray(params, dtype=float)
    if p.shape != (len(names),):
        raise ValueError(f"gyroscope model {model!r} has {len(names)} parameters {names}, "
                         f"got an array of shape {p.shape}")
    na = len(names) - 6
    T = np.eye(3) + np.tensordot(p[:na], _DT[model], axes=1)
    return T, np.diag(p[na:na + 3]), p[na + 3:].copy()


def _as_rows(x, name):
    # Not validation.samples alone: one reading (3,) is accepted and given back as one.
    x = np.asarray(x, dtype=float)
    single = x.ndim == 1
    return validation.samples(np.atleast_2d(x), name), single


@keyword_only(2)
def h_g(params, raw, *, model: str | None = None) -> np.ndarray:
    """The lecture's ``h_g(Θ_g, ω'_m) = T_g K_g (ω'_m + b'_g)``.

    ``model=None`` infers the model from ``len(params)`` (see :func:`model_matrices`).

    Examples
    --------
    >>> h_g([0, 0, 0, 1e-3, 1e-3, 1e-3, -100.0, 0, 0], [[100.0, 0, 1000.0]])
    array([[0., 0., 1.]])
    """
    T, K, b = model_matrices(params, model=model)
    x, single = _as_rows(raw, "raw")
    out = (x + b) @ (T @ K).T
    return out[0] if single else out


@keyword_only(2)
def raw_from_rate(params, omega, *, model: str | None = None) -> np.ndarray:
    """The inverse of :func:`h_g`: the raw reading ``(T_g K_g)⁻¹ ω − b'_g`` of a true rate ``ω``.

    Examples
    --------
    >>> p = [0.01, -0.02, 0.005, 0.0, 0.01, -0.01, 1e-3, 2e-3, 1e-3, 5.0, -3.0, 1.0]
    >>> w = np.array([[0.1, -0.2, 0.3]])
    >>> np.allclose(h_g(p, raw_from_rate(p, w)), w)
    True
    """
    T, K, b = model_matrices(params, model=model)
    w, single = _as_rows(omega, "omega")
    out = w @ np.linalg.inv(T @ K).T - b
    return out[0] if single else out
