"""Tilt-compensated heading from calibrated magnetometer and accelerometer readings."""

from __future__ import annotations

import numpy as np

__all__ = ["wrap_angle", "tilt_compensate", "heading"]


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
    >>> from mcsensors.magnetometer import earth_field
    >>> from mcsensors.rotation import euler_to_matrix
    >>> D = np.deg2rad(-7.0)                                  # Beijing, roughly
    >>> R = euler_to_matrix(np.deg2rad(40.0), 0.3, -0.2)      # true heading 40°, tilted
    >>> m = R.T @ earth_field(1.0, np.deg2rad(58.0), D)
    >>> round(float(np.rad2deg(heading(m, specific_force(R), declination=D))), 9)
    40.0
    """
    if f is not None:
        from ..accelerometer import tilt

        theta, phi = tilt(f)
    elif theta is None or phi is None:
        raise ValueError("heading needs the specific force f, or both theta and phi")
    mh = tilt_compensate(m, theta, phi)
    return wrap_angle(np.arctan2(-mh[..., 1], mh[..., 0]) + declination)
