"""Coordinates: WGS-84 geodetic and ECEF, local ENU and NED frames, azimuth and elevation.
"""

from __future__ import annotations

import numpy as np

from .. import validation
from ._constants import _E2, WGS84_A


# ---- coordinates ----------------------------------------------------------------------------

def geodetic_to_ecef(llh) -> np.ndarray:
    """WGS-84 geodetic ``[lat, lon, h]`` (rad, rad, m) to ECEF (m), shape ``(3,)`` or ``(N, 3)``.

    Examples
    --------
    >>> geodetic_to_ecef([0.0, 0.0, 0.0])
    array([6378137.,       0.,       0.])
    >>> np.round(geodetic_to_ecef([np.pi / 2, 0.0, 0.0]), 3)
    array([      0.   ,       0.   , 6356752.314])
    """
    llh = validation.trailing3(llh, "llh")
    lat, lon, h = llh[..., 0], llh[..., 1], llh[..., 2]
    s, c = np.sin(lat), np.cos(lat)
    n = WGS84_A / np.sqrt(1.0 - _E2 * s * s)
    return np.stack([(n + h) * c * np.cos(lon), (n + h) * c * np.sin(lon), (n * (1.0 - _E2) + h) * s], axis=-1)


def ecef_to_geodetic(xyz) -> np.ndarray:
    """ECEF (m) to WGS-84 geodetic ``[lat, lon, h]`` (rad, rad, m), shape ``(3,)`` or ``(N, 3)``.

    Iterates the latitude to 1e-12 rad (sub-millimetre); exact at the poles.

    Examples
    --------
    >>> llh = ecef_to_geodetic([-3976219.5082, 3382372.5671, 3652512.9849])
    >>> np.round(np.degrees(llh[:2]), 6).tolist(), round(float(llh[2]), 3)
    ([35.160875, 139.613837], 70.153)
    """
    xyz = validation.trailing3(xyz, "xyz")
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - _E2))
    for _ in range(10):
        s = np.sin(lat)
        n = WGS84_A / np.sqrt(1.0 - _E2 * s * s)
        new = np.arctan2(z + _E2 * n * s, p)
        if np.all(np.abs(new - lat) < 1e-12):
            lat = new
            break
        lat = new
    s, c = np.sin(lat), np.cos(lat)
    n = WGS84_A / np.sqrt(1.0 - _E2 * s * s)
    # h from the component along the normal: well conditioned everywhere, poles included.
    h = p * c + z * s - n * (1.0 - _E2 * s * s)
    return np.stack([lat, np.arctan2(y, x), h], axis=-1)


def enu_matrix(lat, lon) -> np.ndarray:
    """Rotation from ECEF to local East-North-Up at ``(lat, lon)`` (rad): ``enu = R @ d_ecef``.

    Examples
    --------
    >>> enu_matrix(0.0, 0.0) + 0.0      # at lat = lon = 0: east is y, north is z, up is x
    array([[0., 1., 0.],
           [0., 0., 1.],
           [1., 0., 0.]])
    """
    sl, cl = np.sin(lat), np.cos(lat)
    so, co = np.sin(lon), np.cos(lon)
    return np.array([[-so, co, 0.0 * so], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])


def _enu_matrix_of(ref: np.ndarray) -> np.ndarray:
    lat, lon, _ = ecef_to_geodetic(ref)
    return enu_matrix(lat, lon)


def ecef_to_enu(xyz, ref) -> np.ndarray:
    """ECEF positions (m) to local ENU coordinates (m) about the ECEF point ``ref``.

    Examples
    --------
    >>> ref = geodetic_to_ecef([np.radians(35.0), np.radians(139.6), 50.0])
    >>> up = geodetic_to_ecef([np.radians(35.0), np.radians(139.6), 60.0])
    >>> np.round(ecef_to_enu(up, ref), 6) + 0.0
    array([ 0.,  0., 10.])
    """
    ref = validation.vector(ref, "ref", what="one ECEF position")
    return (validation.trailing3(xyz, "xyz") - ref) @ _enu_matrix_of(ref).T


def enu_to_ecef(enu, ref) -> np.ndarray:
    """Local ENU coordinates (m) about the ECEF point ``ref`` back to ECEF (m)."""
    ref = validation.vector(ref, "ref", what="one ECEF position")
    return validation.trailing3(enu, "enu") @ _enu_matrix_of(ref) + ref


_ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def ecef_to_ned(xyz, ref) -> np.ndarray:
    """ECEF positions (m) to local North-East-Down (m) about ``ref`` (the course's earth frame).

    Examples
    --------
    >>> ref = geodetic_to_ecef([np.radians(35.0), np.radians(139.6), 50.0])
    >>> up = geodetic_to_ecef([np.radians(35.0), np.radians(139.6), 60.0])
    >>> np.round(ecef_to_ned(up, ref), 6) + 0.0
    array([  0.,   0., -10.])
    """
    return ecef_to_enu(xyz, ref) @ _ENU_TO_NED.T


def ned_to_ecef(ned, ref) -> np.ndarray:
    """Local North-East-Down (m) about the ECEF point ``ref`` back to ECEF (m)."""
    return enu_to_ecef(validation.trailing3(ned, "ned") @ _ENU_TO_NED, ref)


def azimuth_elevation(receiver_pos, sat_pos):
    """Azimuth (from north, clockwise) and elevation of satellites seen from a receiver (rad).

    Parameters
    ----------
    receiver_pos : array_like, shape (3,)
        ECEF receiver position (m); must be near the Earth's surface to mean anything.
    sat_pos : array_like, shape (N, 3) or (3,)
        ECEF satellite positions (m).

    Returns
    -------
    az, el : ndarray
        ``az`` in ``[0, 2π)``, ``el`` in ``[−π/2, π/2]``.

    Examples
    --------
    >>> rx = geodetic_to_ecef([0.0, 0.0, 0.0])
    >>> az, el = azimuth_elevation(rx, [[26_000e3, 0.0, 0.0], [rx[0], 1e6, 1e6]])
    >>> np.round(np.degrees(az), 3).tolist(), np.round(np.degrees(el), 3).tolist()
    ([0.0, 45.0], [90.0, 0.0])
    """
    rx = validation.vector(receiver_pos, "receiver_pos", what="one ECEF position")
    enu = ecef_to_enu(sat_pos, rx)
    az = np.mod(np.arctan2(enu[..., 0], enu[..., 1]), 2 * np.pi)
    el = np.arctan2(enu[..., 2], np.hypot(enu[..., 0], enu[..., 1]))
    return az, el


def _az_el_batch(rx: np.ndarray, sat: np.ndarray):
    """``rx`` (M, 3), ``sat`` (M, S, 3) -> az, el (M, S) and geodetic llh (M, 3)."""
    llh = ecef_to_geodetic(rx)
    R = np.moveaxis(enu_matrix(llh[:, 0], llh[:, 1]), -1, 0)        # (M, 3, 3)
    d = sat - rx[:, None, :]
    enu = np.einsum("mij,msj->msi", R, d)
    az = np.mod(np.arctan2(enu[..., 0], enu[..., 1]), 2 * np.pi)
    el = np.arctan2(enu[..., 2], np.hypot(enu[..., 0], enu[..., 1]))
    return az, el, llh
