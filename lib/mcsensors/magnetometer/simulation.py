"""Simulated readings: field directions of a calibration dance, distorted raw readings, the measurement model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import noise, validation
from ..results import ShortRepr

__all__ = ["field_directions", "simulate_raw", "Measurement", "measure", "fit_current_gain"]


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
    validation.generator(rng)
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
    u = validation.samples(directions, "directions")
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    S = np.eye(3) if soft_iron is None else np.asarray(soft_iron, dtype=float)
    if S.shape != (3, 3):
        raise ValueError(f"soft_iron must be a 3×3 matrix, got shape {S.shape}")
    raw = field * u @ S.T + np.asarray(hard_iron, dtype=float)
    if noise_std:
        validation.generator(rng)
        raw = raw + noise_std * rng.standard_normal(raw.shape)
    return raw



@dataclass
class Measurement(ShortRepr):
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
    >>> from mcsensors.magnetometer import earth_field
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
    y = validation.samples(m, "m")
    i = np.asarray(current, dtype=float).reshape(-1)
    if i.shape != (len(y),):
        raise ValueError(f"current must have one value per sample, shape ({len(y)},); got {i.shape}")
    if np.ptp(i) == 0:
        raise ValueError("the current never changes, so its effect cannot be separated: vary the throttle")
    X = np.c_[np.ones_like(i), i]
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return coef[0], coef[1]
