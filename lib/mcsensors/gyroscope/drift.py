"""Checking a gyroscope calibration: drift of the predicted gravity direction over a whole record."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import validation
from ..results import ShortRepr
from .calibration import _bounds_of, _gravity_directions
from .quaternions import integrate

__all__ = ["GravityDrift", "gravity_drift"]

@dataclass
class GravityDrift(ShortRepr):
    """Angle between predicted and measured gravity directions in each static interval.

    ``t`` (s): time of each interval's gravity reading; ``angle`` (rad); ``predicted``
    and ``measured``: unit directions ``(M, 3)``.
    """

    t: np.ndarray
    angle: np.ndarray
    predicted: np.ndarray
    measured: np.ndarray


def gravity_drift(t, omega, acc, intervals, *, gravity_samples: int = 100, start: int = 0) -> GravityDrift:
    """Integrate ``omega`` through the whole record and compare gravity directions with the accelerometer.

    Starting from the gravity direction measured in interval ``start``, the
    body rates are integrated across everything that follows (motions *and*
    still periods, where a bias keeps turning the estimate), and the
    predicted direction ``R_kᵀ R_s u_s`` is compared with the measured one in
    every later interval. With a good calibration the angle stays at the
    level of the accelerometer's own error; with a wrong scale it jumps at
    every motion, with a bias it grows steadily.

    Examples
    --------
    >>> from mcsensors.gyroscope import simulate_session
    >>> s = simulate_session(n_poses=6, gyro_noise_density=0.0, rng=np.random.default_rng(1))
    >>> d = gravity_drift(s.t, s.gyro_true, s.acc_true, s.static_bounds)
    >>> bool(np.degrees(d.angle).max() < 0.01)
    True
    """
    w = validation.samples(omega, "omega")
    a = validation.samples(acc, "acc")
    if len(a) != len(w):
        raise ValueError(f"omega has {len(w)} rows but acc has {len(a)}")
    tt = validation.times(t, len(w), what="omega")
    b = _bounds_of(intervals, len(w))
    if not 0 <= start < len(b):
        raise ValueError(f"start must index one of the {len(b)} intervals, got {start}")
    b = b[start:]
    u = _gravity_directions(a, b, gravity_samples)
    k = np.minimum(b[:, 0] + gravity_samples // 2, b[:, 1] - 1)
    R = integrate(tt[k[0]:], w[k[0]:])
    Rk = R[k - k[0]].as_matrix()
    pred = np.einsum("kji,j->ki", Rk, u[0])
    ang = np.arccos(np.clip(np.einsum("ij,ij->i", pred, u), -1, 1))
    return GravityDrift(t=tt[k], angle=ang, predicted=pred, measured=u)

