r"""The lecture's gyroscope measurement model and a simulated Tedaldi-style recording with ground truth.

.. math:: {}^b\mathbf\omega_m = {}^b\mathbf\omega + \mathbf b_\omega + \mathbf n_\omega, \qquad
          \dot{\mathbf b}_\omega = \mathbf n_{b_\omega}.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import accelerometer, noise, validation
from .._compat import keyword_only
from ..constants import G
from ..results import ShortRepr
from .model import model_matrices, raw_from_rate

__all__ = ["Measurement", "measure", "ImuSession", "simulate_session"]

@dataclass
class Measurement(ShortRepr):
    """Simulated gyroscope output ``ω_m = ω + b_ω + n_ω`` and the bias behind it."""

    omega_m: np.ndarray
    bias: np.ndarray


def measure(omega, dt: float, *, noise_density: float = 1.7e-4, bias_density: float = 2e-5,
            bias0=0.0, bias_instability: float = 0.0, rng: np.random.Generator) -> Measurement:
    """The lecture's measurement model ``ω_m = ω + b_ω + n_ω`` with ``ḃ_ω = n_{b_ω}``.

    Parameters
    ----------
    omega : array_like, shape (N, 3)
        True body rate (rad/s).
    dt : float
        Sample interval (s).
    noise_density : float, default 1.7e-4 rad/s/√Hz
        Angle random walk (0.01 °/s/√Hz, a typical MEMS gyro).
    bias_density : float, default 2e-5 rad/s²/√Hz
        Density of the bias random walk ``n_{b_ω}``.
    bias0 : float or array_like, shape (3,)
        Initial bias (rad/s).
    bias_instability : float, default 0
        Add flicker noise of this bias instability ``B`` (rad/s) to the bias.
    rng : numpy.random.Generator

    Examples
    --------
    >>> m = measure(np.zeros((1000, 3)), 0.01, bias0=[0.01, 0, 0], rng=np.random.default_rng(0))
    >>> m.omega_m.shape, bool(abs(m.omega_m[:, 0].mean() - 0.01) < 1e-3)
    ((1000, 3), True)
    """
    w = validation.samples(omega, "omega")
    bias = noise.random_walk(len(w), bias_density, dt, rng=rng, x0=bias0)
    if bias_instability:
        bias = bias + noise.flicker_noise(len(w), bias_instability, dt, rng=rng)
    return Measurement(omega_m=w + bias + noise.white_noise(len(w), noise_density, dt, rng=rng), bias=bias)


@dataclass
class ImuSession(ShortRepr):
    """A simulated multi-position recording with ground truth.

    ``t`` (s); ``acc_raw`` and ``gyro_raw`` raw readings; ``acc_true``
    (specific force, m/s²) and ``gyro_true`` (body rate, rad/s); ``R`` body to
    earth; ``static`` mask of still samples; ``static_bounds`` ``(M, 2)`` the
    still periods as ``[start, stop)``, ``margin`` samples inside each (as a
    detector would find them); ``acc_params``/``gyro_params`` the truth and
    ``gyro_bias`` the bias path (rad/s).
    """

    t: np.ndarray
    acc_raw: np.ndarray
    gyro_raw: np.ndarray
    acc_true: np.ndarray
    gyro_true: np.ndarray
    R: np.ndarray
    static: np.ndarray
    static_bounds: np.ndarray
    acc_params: np.ndarray
    gyro_params: np.ndarray
    gyro_bias: np.ndarray


_DEFAULT_GYRO = np.array([0.004, -0.006, 0.003, 0.008, -0.005, 0.002, 1.02, 0.98, 1.01, 0.01, -0.02, 0.015])


@keyword_only(0)
def simulate_session(*, acc_params=None, gyro_params=None, n_poses: int = 20, acc_model: str = "diagonal",
                     gyro_model: str = "full", rate: float = 100.0, t_init: float = 20.0, t_still: float = 3.0,
                     t_move: float = 2.0, acc_noise_std: float = 0.02, g: float = G,
                     gyro_noise_density: float = 1.7e-4, gyro_bias_density: float = 0.0,
                     margin: int = 5, rng: np.random.Generator) -> ImuSession:
    """A Tedaldi-style recording of accelerometer and gyroscope with known parameters.

    Built on :func:`mcsensors.accelerometer.simulate_pose_session` (still for
    ``t_init``, then ``n_poses`` poses joined by smooth rotations); the raw gyro
    is the inverse error model of the true rate plus the measurement model's
    white noise and bias random walk (in rad/s, before the inverse model).

    Examples
    --------
    >>> s = simulate_session(n_poses=3, rng=np.random.default_rng(0))
    >>> s.gyro_raw.shape == s.acc_raw.shape, len(s.static_bounds)
    (True, 4)
    """
    if acc_params is None:
        acc_params = np.r_[np.zeros(len(accelerometer.param_names(acc_model)) - 6), 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    gp = _DEFAULT_GYRO if gyro_params is None else np.asarray(gyro_params, float)
    if gyro_params is None and gyro_model != "full":
        raise ValueError("pass gyro_params for a gyro_model other than 'full'")
    model_matrices(gp, model=gyro_model)
    s = accelerometer.simulate_pose_session(acc_params, n_poses=n_poses, model=acc_model, rate=rate, t_init=t_init,
                                            t_still=t_still, t_move=t_move, noise_std=acc_noise_std, g=g, rng=rng)
    dt = 1.0 / rate
    f = accelerometer.specific_force(s.R, g=g)
    m = measure(s.gyro, dt, noise_density=gyro_noise_density, bias_density=gyro_bias_density, rng=rng)
    raw = raw_from_rate(gp, m.omega_m, model=gyro_model)
    edges = np.diff(np.r_[0, s.static.astype(np.int8), 0])
    bounds = np.c_[np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)]
    # Like a detector, keep a margin inside every still period (the sample before a move already
    # carries the move's first forward-difference rate).
    bounds = bounds + [[margin, -margin]]
    bounds = bounds[bounds[:, 1] - bounds[:, 0] > 0]
    return ImuSession(t=s.t, acc_raw=s.acc_raw, gyro_raw=raw, acc_true=f, gyro_true=s.gyro, R=s.R,
                      static=s.static, static_bounds=bounds, acc_params=np.asarray(acc_params, float),
                      gyro_params=gp, gyro_bias=m.bias)

