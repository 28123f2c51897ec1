"""GPS: the pseudorange model, the least-squares fix, DOP, real RINEX data, DGPS and the
measurement model (lecture section 7, GPS模块).

The slides write the pseudorange equation of satellite ``k`` as

.. math:: \\lVert \\mathbf p_{s,k} - \\mathbf p_r\\rVert - \\delta_I
          = \\rho'_k + c\\,(\\delta_{t,k} + \\delta_T), \\qquad k = 1, \\dots, n_s ,

four unknowns (the receiver position ``p_r`` and its clock), so at least four
satellites. In code the same relation is written the way receivers and RTKLIB
write it, one measured pseudorange in terms of what makes it up:

.. math:: \\rho_k = \\lVert \\mathbf R_z(\\omega_e\\tau_k)\\,\\mathbf p_{s,k} - \\mathbf p_r\\rVert
          + b - c\\,\\delta t_{s,k} + I_k + T_k + \\varepsilon_k ,

with ``b = c δt_r`` the receiver clock bias in metres (positive when the
receiver clock is ahead of GPS time), ``δt_{s,k}`` the satellite clock offset
(from the broadcast ephemeris, with the relativistic term and the group delay),
``I_k`` and ``T_k`` the ionospheric and tropospheric delays, and ``R_z(ω_e τ_k)``
the Earth's rotation during the signal's flight time ``τ_k`` (Sagnac effect:
tens of metres if ignored). Once the satellite clock and the atmosphere are
removed, the *corrected* pseudorange is ``ρ_k = ‖R_z p_{s,k} − p_r‖ + b`` and
:func:`solve_position` finds ``p_r`` and ``b`` by Gauss–Newton.

Conventions: ECEF positions in metres (WGS-84), rows ``(N, 3)``; geodetic
``[lat, lon, h]`` in radians and metres; local frames ENU and NED (the course's
earth frame is NED); angles in radians; times in GPS seconds of the week.

What is implemented here (the lecture teaches it): the fix, DOP, the
coordinates, satellite orbits and clocks from the broadcast ephemeris
(IS-GPS-200), Klobuchar and Saastamoinen, DGPS and the measurement model
``ᵉp_GPS = ᵉp + b_p + n_p``. Reading RINEX uses georinex for RINEX 2 navigation
files and the course's own exact readers for the rest (see :mod:`mcsensors._rinex`).

Multi-GNSS: BeiDou (北斗; BDT = GPST − 14 s, its geostationary satellites' own
frame, ``T_GD1`` for B1I, its Klobuchar-type ionosphere coefficients) and
Galileo (I/NAV with ``BGD(E1, E5b)`` for E1) broadcast orbits and clocks;
:func:`single_point_positions` with ``systems="GC"``, ``"GEC"``, … estimates one
receiver clock plus an inter-system bias per further system; precise orbits
(SP3) and :func:`broadcast_orbit_errors` compare the broadcast ones with them.
Satellites are named ``"G05"``, ``"C05"``, ``"E11"``; a bare integer is a GPS PRN.
"""

from __future__ import annotations

import functools
import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

if __name__ == "__main__":          # python -m mcsensors.gnss: a program of small least-squares problems
    import os

    # one BLAS thread: OpenBLAS would otherwise start a thread per core when numpy is imported
    # (30-50 ms of CPU here), and none of these matrices is large enough to use them
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from ._rinex import (
    BDT_MINUS_GPST,
    SECONDS_PER_WEEK,
    BroadcastEphemerides,
    PreciseOrbits,
    RinexObservations,
    read_nav as _read_nav,
    read_obs as _read_obs,
    read_sp3 as _read_sp3,
)

__all__ = [
    "C", "OMEGA_E", "GM", "WGS84_A", "WGS84_F", "GPS_ORBIT_RADIUS",
    "PoorGeometryWarning",
    "geodetic_to_ecef", "ecef_to_geodetic", "enu_matrix", "ecef_to_enu", "enu_to_ecef",
    "ecef_to_ned", "ned_to_ecef", "azimuth_elevation",
    "sagnac_rotation", "pseudorange", "DOP", "dop", "PositionFix", "solve_position", "elevation_weights",
    "satellites_from_sky", "random_constellation",
    "read_rinex_obs", "read_rinex_nav", "RinexObservations", "BroadcastEphemerides",
    "satellite_position_clock", "klobuchar", "klobuchar_bds", "saastamoinen", "is_bds_geo",
    "read_sp3", "PreciseOrbits", "broadcast_orbit_errors", "OrbitErrors", "FREQUENCIES", "DEFAULT_CODES",
    "SYSTEM_NAMES", "BDT_MINUS_GPST",
    "PositionSolutions", "load_solutions", "EpochData", "prepare_epochs", "single_point_positions",
    "PseudorangeCorrections", "pseudorange_corrections", "dgps_positions",
    "GpsGrade", "GRADES", "Measurement", "measure",
]

#: Speed of light (m/s), IS-GPS-200.
C = 299_792_458.0
#: Earth's rotation rate (rad/s), WGS-84 as used by GPS.
OMEGA_E = 7.2921151467e-5
#: Earth's gravitational constant (m³/s²), as GPS uses it.
GM = 3.986005e14
#: WGS-84 semi-major axis (m) and flattening.
WGS84_A = 6_378_137.0
WGS84_F = 1.0 / 298.257223563
_E2 = WGS84_F * (2.0 - WGS84_F)
#: Radius of the GPS orbits (m), about 20 200 km above the ground.
GPS_ORBIT_RADIUS = 26_559_700.0
_F_REL = -4.442807633e-10           # relativistic clock term, s / sqrt(m)
_L1 = 1575.42e6                      # Hz


class PoorGeometryWarning(UserWarning):
    """The satellites are badly spread: the fix is valid but its error is amplified (large DOP)."""


# ---- input checks ---------------------------------------------------------------------------

def _rows3(x, name: str, min_rows: int = 1) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3) (one ECEF position per row, metres), got {a.shape}")
    if len(a) < min_rows:
        raise ValueError(f"{name} needs at least {min_rows} rows, got {len(a)}")
    if not np.isfinite(a).all():
        bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
        raise ValueError(f"{name} contains NaN or inf in rows {bad.tolist()}")
    return a


def _vec3(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"{name} must be one ECEF position of shape (3,), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or inf")
    return a


def _last3(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name} must have shape (3,) or (N, 3), got {a.shape}")
    return a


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
    llh = _last3(llh, "llh")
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
    xyz = _last3(xyz, "xyz")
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
    ref = _vec3(ref, "ref")
    return (_last3(xyz, "xyz") - ref) @ _enu_matrix_of(ref).T


def enu_to_ecef(enu, ref) -> np.ndarray:
    """Local ENU coordinates (m) about the ECEF point ``ref`` back to ECEF (m)."""
    ref = _vec3(ref, "ref")
    return _last3(enu, "enu") @ _enu_matrix_of(ref) + ref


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
    return enu_to_ecef(_last3(ned, "ned") @ _ENU_TO_NED, ref)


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
    rx = _vec3(receiver_pos, "receiver_pos")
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


# ---- the pseudorange model --------------------------------------------------------------------

def sagnac_rotation(sat_pos, flight_time) -> np.ndarray:
    """Satellite positions at transmission, expressed in the ECEF frame of the reception time.

    During the flight time ``τ`` (about 70 ms) the Earth turns by ``ω_e τ``; the
    satellite's ECEF position at transmission must be rotated by ``R_z(ω_e τ)``
    (the Sagnac or Earth-rotation correction, up to about 30 m in range).

    Examples
    --------
    >>> p = sagnac_rotation([[26e6, 0.0, 0.0]], 0.07)
    >>> np.round(p[0, 1], 1)                    # metres moved in y
    np.float64(-132.7)
    """
    sat = np.asarray(sat_pos, dtype=float)
    th = OMEGA_E * np.asarray(flight_time, dtype=float)
    c, s = np.cos(th), np.sin(th)
    x, y = sat[..., 0], sat[..., 1]
    return np.stack([c * x + s * y, -s * x + c * y, sat[..., 2]], axis=-1)


def _geometric_range(sat, rx, sagnac=True, iters=2):
    """Range from ``rx`` to satellites ``sat`` (broadcast over leading axes), with Earth rotation."""
    r = np.linalg.norm(sat - rx, axis=-1)
    if not sagnac:
        return r, sat
    for _ in range(iters):
        rot = sagnac_rotation(sat, r / C)
        r = np.linalg.norm(rot - rx, axis=-1)
    return r, rot


def pseudorange(sat_pos, receiver_pos, clock_bias: float = 0.0, *, sat_clock=0.0, iono=0.0, tropo=0.0,
                sagnac: bool = True) -> np.ndarray:
    """The pseudorange model ``ρ_k = ‖R_z(ω_e τ_k) p_{s,k} − p_r‖ + b − c δt_{s,k} + I_k + T_k``.

    Parameters
    ----------
    sat_pos : array_like, shape (N, 3)
        Satellite ECEF positions at transmission time (m).
    receiver_pos : array_like, shape (3,)
        Receiver ECEF position ``p_r`` (m).
    clock_bias : float
        Receiver clock bias ``b = c δt_r`` (m).
    sat_clock : float or array_like, shape (N,)
        Satellite clock offsets ``δt_{s,k}`` (s).
    iono, tropo : float or array_like, shape (N,)
        Ionospheric and tropospheric delays (m, positive: they lengthen the range).
    sagnac : bool
        Rotate the satellites by the Earth's rotation during the flight time.

    Returns
    -------
    ndarray, shape (N,)
        Pseudoranges (m). With ``sat_clock = iono = tropo = 0`` these are the
        *corrected* pseudoranges that :func:`solve_position` takes.

    Examples
    --------
    >>> pseudorange([[0.0, 0.0, 26e6]], [0.0, 0.0, 6.4e6], clock_bias=100.0)
    array([19600100.])
    """
    sat = _rows3(sat_pos, "sat_pos")
    rx = _vec3(receiver_pos, "receiver_pos")
    r, _ = _geometric_range(sat, rx, sagnac)
    return r + clock_bias - C * np.asarray(sat_clock, float) + np.asarray(iono, float) + np.asarray(tropo, float)


# ---- DOP and the least-squares fix ----------------------------------------------------------

@dataclass
class DOP:
    """Dilution of precision: how the geometry amplifies pseudorange errors into the fix.

    With ``H = [−u_k^T, 1]`` (unit line-of-sight vectors ``u_k`` in local ENU)
    and ``Q = (H^T H)^{-1}``: ``GDOP = √tr Q``, ``PDOP = √(Q_EE+Q_NN+Q_UU)``,
    ``HDOP = √(Q_EE+Q_NN)``, ``VDOP = √Q_UU``, ``TDOP = √Q_bb``. A pseudorange
    error of standard deviation σ gives a 3-D position error of about
    ``PDOP · σ``. Fields are floats for one fix, arrays for many.
    """

    gdop: float
    pdop: float
    hdop: float
    vdop: float
    tdop: float

    def as_array(self) -> np.ndarray:
        """``[GDOP, PDOP, HDOP, VDOP, TDOP]`` (last axis)."""
        return np.stack(np.broadcast_arrays(self.gdop, self.pdop, self.hdop, self.vdop, self.tdop), axis=-1)

    def __str__(self) -> str:
        a = self.as_array()
        if a.ndim > 1:
            return f"DOP of {len(a)} fixes (GDOP {np.nanmin(a[:, 0]):.2f} to {np.nanmax(a[:, 0]):.2f})"
        return "GDOP {:.2f}  PDOP {:.2f}  HDOP {:.2f}  VDOP {:.2f}  TDOP {:.2f}".format(*a)


def _dop_from_unit(u_enu: np.ndarray, w=None, isb=None) -> tuple[DOP, np.ndarray]:
    """DOP from ENU unit vectors ``(..., N, 3)`` (rows with w == 0 ignored); also cond(H^T H).

    ``isb`` (N, G − 1): indicator columns of inter-system biases, estimated with the fix;
    a system absent from a fix gets a unit constraint (it does not change the DOP).
    The DOP of a multi-system fix is that of position and the reference system's clock
    with the biases estimated too (GDOP² = PDOP² + TDOP²).
    """
    H = np.concatenate([-u_enu, np.ones(u_enu.shape[:-1] + (1,))], axis=-1)
    n_b = 0 if isb is None else isb.shape[1]
    if n_b:
        H = np.concatenate([H, np.broadcast_to(isb, u_enu.shape[:-1] + (n_b,))], axis=-1)
    Hw = H if w is None else H * (w > 0)[..., None]
    N = np.einsum("...ki,...kj->...ij", Hw, Hw)
    if n_b:
        wpos = np.ones(u_enu.shape[:-1]) if w is None else (w > 0) * 1.0
        seen = np.einsum("...k,kj->...j", wpos, isb) > 0
        for j in range(n_b):
            N[..., 4 + j, 4 + j] += np.where(seen[..., j], 0.0, 1.0)
    cond = np.linalg.cond(N)
    with np.errstate(all="ignore"):
        ok = np.isfinite(cond) & (cond < 1e12)
        Nsafe = np.where(ok[..., None, None], N, np.eye(N.shape[-1]))
        Q = np.linalg.inv(Nsafe)
        d = np.where(ok[..., None], np.einsum("...ii->...i", Q)[..., :4], np.inf)
        d = np.maximum(d, 0.0)
        vals = [np.sqrt(d.sum(-1)), np.sqrt(d[..., :3].sum(-1)), np.sqrt(d[..., :2].sum(-1)),
                np.sqrt(d[..., 2]), np.sqrt(d[..., 3])]
        if d.ndim == 1:
            vals = [float(v) for v in vals]
        dop = DOP(*vals)
    return dop, cond


def dop(sat_pos, receiver_pos) -> DOP:
    """GDOP, PDOP, HDOP, VDOP and TDOP of satellites seen from a receiver.

    Parameters
    ----------
    sat_pos : array_like, shape (N, 3)
        Satellite ECEF positions (m), ``N ≥ 4``.
    receiver_pos : array_like, shape (3,)
        Receiver ECEF position (m), near the surface (sets the local up).

    Returns
    -------
    DOP
        Infinite values if the geometry cannot give a fix (e.g. all satellites
        at one elevation: their directions lie on a cone).

    Examples
    --------
    One satellite overhead and three at the horizon, 120° apart:

    >>> rx = geodetic_to_ecef([0.5, 2.0, 0.0])
    >>> sats = satellites_from_sky(rx, np.radians([0, 0, 120, 240]), np.radians([90, 0, 0, 0]))
    >>> print(dop(sats, rx))
    GDOP 1.73  PDOP 1.63  HDOP 1.15  VDOP 1.15  TDOP 0.58
    """
    sat = _rows3(sat_pos, "sat_pos")
    rx = _vec3(receiver_pos, "receiver_pos")
    if len(sat) < 4:
        raise ValueError(f"DOP needs at least 4 satellites (3 position unknowns and the clock), got {len(sat)}")
    d = ecef_to_enu(sat, rx)
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    return _dop_from_unit(u)[0]


@dataclass
class PositionFix:
    """Result of :func:`solve_position`.

    Attributes
    ----------
    position : ndarray, shape (3,)
        Receiver ECEF position ``p_r`` (m).
    clock_bias : float
        Receiver clock bias ``b = c δt_r`` (m); divide by ``C`` for seconds.
    dop : DOP
        Of the satellites used, at ``position``.
    residuals : ndarray, shape (N,)
        ``ρ_k − (‖R_z p_{s,k} − p_r‖ + b)`` at the solution (m); NaN for an excluded satellite.
    iterations : int
        Gauss–Newton steps taken.
    used : ndarray of bool, shape (N,)
        Satellites in the fix (all unless RAIM excluded one).
    excluded : list of int
        Indices excluded by RAIM.
    chi2, chi2_threshold : float
        Test statistic ``Σ w_k v_k²`` and its threshold at false-alarm probability
        ``alpha`` for ``N − 4`` degrees of freedom (NaN when ``N = 4``: no redundancy).
    chi2_ok : bool
        True if the residuals are consistent with the assumed noise.
    covariance : ndarray, shape (4, 4) or (4 + G − 1, 4 + G − 1)
        ``(H^T W H)^{-1}`` of ``[x, y, z, b]`` (m²) (and the inter-system biases), with ``W``
        the weights (``1/σ²``).
    isb : dict
        With ``systems``: the inter-system bias of each further system (m), ``{"C": 12.3}``.
    """

    position: np.ndarray
    clock_bias: float
    dop: DOP
    residuals: np.ndarray
    iterations: int
    used: np.ndarray
    excluded: list = field(default_factory=list)
    chi2: float = float("nan")
    chi2_threshold: float = float("nan")
    chi2_ok: bool = True
    covariance: np.ndarray | None = None
    isb: dict = field(default_factory=dict)


def elevation_weights(elevation, a: float = 0.3, b: float = 0.3, iono=None, iono_fraction: float = 0.5):
    """Weights ``1/σ²`` of pseudoranges that grow noisier towards the horizon.

    ``σ² = a² + b²/sin²(el) + (iono_fraction · I)²``: receiver noise and
    multipath (``a``, ``b`` in m) plus, optionally, what a broadcast ionosphere
    model leaves (``I`` the modelled delay, m; Klobuchar removes about half).

    Examples
    --------
    >>> np.round(elevation_weights(np.radians([90.0, 30.0, 10.0])), 2)
    array([5.56, 2.22, 0.33])
    """
    s = np.sin(np.clip(np.asarray(elevation, float), np.radians(1.0), None))
    var = a * a + (b / s) ** 2
    if iono is not None:
        var = var + (iono_fraction * np.asarray(iono, float)) ** 2
    return 1.0 / var


def _isb_columns(groups, n_sats: int) -> np.ndarray:
    """(S, G−1) indicator columns of the inter-system biases: 1 where satellite s is of system g ≥ 1."""
    if groups is None:
        return np.zeros((n_sats, 0))
    g = np.asarray(groups)
    n = int(g.max()) + 1 if g.size else 1
    return (g[:, None] == np.arange(1, n)[None, :]).astype(float)


def _gn_step(sat, rho, w, x, r_prev, active, sagnac=True, isb=None):
    """One Gauss–Newton step for ``M`` epochs at once.

    ``sat`` (M, S, 3) satellites at transmission, ``rho`` (M, S) corrected pseudoranges
    (finite everywhere), ``w`` (M, S) weights with 0 for unused rows, ``x`` (M, 4 + G − 1)
    (position, receiver clock, then one inter-system bias per extra system), ``r_prev``
    (M, S) the ranges of the previous step (for the flight time of the Earth-rotation
    correction), ``active`` (M,) epochs to solve (others: step 0), ``isb`` (S, G − 1) the
    indicator columns of :func:`_isb_columns` (None: GPS only). An extra system with no
    satellite in an epoch gets the constraint "its bias stays 0" so the step is defined.
    Returns the step, ranges, residuals before the step and unit vectors.
    """
    p = x[:, None, :3]
    if sagnac:
        th = (OMEGA_E / C) * r_prev
        c, s_ = np.cos(th), np.sin(th)
        sx, sy = sat[..., 0], sat[..., 1]
        d = np.stack([c * sx + s_ * sy, c * sy - s_ * sx, sat[..., 2]], axis=-1) - p
    else:
        d = sat - p
    r = np.sqrt(np.einsum("msi,msi->ms", d, d))
    u = d / r[..., None]
    n_x = x.shape[1]
    if isb is None or isb.shape[1] == 0:
        v = rho - r - x[:, 3:4]
        H = np.concatenate([-u, np.ones(r.shape + (1,))], axis=-1)
    else:
        v = rho - r - x[:, 3:4] - x[:, 4:] @ isb.T
        H = np.concatenate([-u, np.ones(r.shape + (1,)), np.broadcast_to(isb, r.shape + (isb.shape[1],))], axis=-1)
    HwT = np.swapaxes(H * w[..., None], 1, 2)                     # (M, n_x, S)
    N = HwT @ H
    g = HwT @ v[..., None]
    if n_x > 4:
        seen = (w > 0) @ isb > 0                                   # (M, G-1): system present in the epoch
        for j in range(n_x - 4):
            miss = ~seen[:, j]
            N[miss, 4 + j, 4 + j] += 1.0
            g[miss, 4 + j, 0] -= x[miss, 4 + j]
    N[~active] = np.eye(n_x)
    g[~active] = 0.0
    return np.linalg.solve(N, g)[..., 0], r, v, u


def _gn_batch(sat, rho, w, x, active, *, sagnac=True, max_iter=20, tol=1e-4, isb=None):
    """Iterate :func:`_gn_step` until every active epoch's step is below ``tol`` (m)."""
    x = x.copy()
    r = np.sqrt(np.einsum("msi,msi->ms", sat - x[:, None, :3], sat - x[:, None, :3]))
    iters = np.zeros(len(x), dtype=int)
    todo = active.copy()
    for _ in range(max_iter):
        dx, r, _, _ = _gn_step(sat, rho, w, x, r, todo, sagnac, isb)
        x += dx
        iters += todo
        todo &= np.linalg.norm(dx, axis=1) >= tol
        if not todo.any():
            break
    return x, iters, ~todo


@functools.lru_cache(maxsize=256)
def _chi2_threshold(dof: int, alpha: float) -> float:
    from scipy.special import chdtri       # inverse survival function of chi-square (fast to import)

    return float(chdtri(dof, alpha)) if dof > 0 else float("nan")


def _gn_single(sat, rho, w, x, *, sagnac, fixed, max_iter, tol, isb=None):
    """Gauss–Newton for one epoch (the lean path of :func:`solve_position`).

    ``isb`` (N, G − 1): indicator columns of inter-system biases (``x[4:]``); a system
    without a used satellite gets the constraint that its bias stays put.
    Returns x (4 + G − 1,), residuals (N,), unit vectors (N, 3) to the (rotated) satellites,
    iterations, converged, condition number of the normal matrix.
    """
    x = x.copy()
    nb = 0 if isb is None else isb.shape[1]
    cols = np.array([0, 1, 2] + ([] if fixed else [3]) + list(range(4, 4 + nb)))
    it, ok, cond = 0, False, np.inf
    H = np.ones((len(sat), 4 + nb))
    if nb:
        H[:, 4:] = isb
        empty = ((w > 0)[:, None] * isb).sum(axis=0) == 0
    sx, sy = sat[:, 0], sat[:, 1]
    d = sat - x[:3]
    r = np.sqrt(np.einsum("ij,ij->i", d, d))

    def model_clock(x):
        return x[3] + (isb @ x[4:] if nb else 0.0)

    for it in range(1, max_iter + 1):
        d = sat - x[:3]
        if sagnac:   # Earth rotation during the flight time of the previous range estimate
            th = (OMEGA_E / C) * r
            c, s_ = np.cos(th), np.sin(th)
            d[:, 0] = c * sx + s_ * sy - x[0]
            d[:, 1] = c * sy - s_ * sx - x[1]
        r = np.sqrt(np.einsum("ij,ij->i", d, d))
        H[:, :3] = -d / r[:, None]
        v = rho - r - model_clock(x)
        Hn = H[:, cols]
        Hw = Hn * w[:, None]
        N = Hw.T @ Hn
        g = Hw.T @ v
        if nb and empty.any():
            k = np.flatnonzero(empty) + len(cols) - nb
            N[k, k] += 1.0
            g[k] -= x[4:][empty]
        try:
            dx = np.linalg.solve(N, g)
        except np.linalg.LinAlgError:
            return x, v, -H[:, :3], it, False, np.inf
        if not np.isfinite(dx).all():
            return x, v, -H[:, :3], it, False, np.inf
        x[cols] += dx
        if np.sqrt(dx @ dx) < tol:
            ok = True
            break
    # residuals and geometry at the final estimate
    d = sat - x[:3]
    r = np.sqrt(np.einsum("ij,ij->i", d, d))
    if sagnac:
        for _ in range(2):
            d = sagnac_rotation(sat, r / C) - x[:3]
            r = np.sqrt(np.einsum("ij,ij->i", d, d))
    u = d / r[:, None]
    H[:, :3] = -u
    Hn = H[:, cols] * (w > 0)[:, None]
    NN = Hn.T @ Hn
    if nb and empty.any():
        k = np.flatnonzero(empty) + len(cols) - nb
        NN[k, k] += 1.0
    cond = float(np.linalg.cond(NN))
    return x, rho - r - model_clock(x), u, it, ok, cond


def solve_position(sat_pos, pseudoranges, x0=None, weights=None, *, sagnac: bool = True, clock_bias=None,
                   sigma: float = 3.0, raim: bool = False, alpha: float = 1e-3, max_iter: int = 20,
                   tol: float = 1e-4, warn_gdop: float = 20.0, systems=None) -> PositionFix:
    """The least-squares fix: receiver position and clock from ≥ 4 pseudoranges (Gauss–Newton).

    Solves ``ρ_k = ‖R_z(ω_e τ_k) p_{s,k} − p_r‖ + b`` for ``p_r`` and ``b`` by
    linearising about the current estimate, ``ρ_k − ρ̂_k ≈ −u_k^T Δp + Δb``, and
    iterating the (weighted) least-squares step until it is below ``tol``.

    Parameters
    ----------
    sat_pos : array_like, shape (N, 3)
        Satellite ECEF positions at signal transmission time (m).
    pseudoranges : array_like, shape (N,)
        Pseudoranges corrected for the satellite clock and the atmosphere (m).
    x0 : array_like, shape (3,) or (4,), optional
        Initial ``[x, y, z]`` or ``[x, y, z, b]``; default the Earth's centre and ``b = 0``
        (Gauss–Newton converges from there for satellites above the horizon).
    weights : array_like, shape (N,), or "elevation", optional
        Weights ``1/σ_k²`` (m⁻²), or ``"elevation"`` for :func:`elevation_weights`
        at the solution. Default: equal weights ``1/sigma²``.
    sagnac : bool, default True
        Apply the Earth-rotation correction inside the iteration (it is worth
        tens of metres). Switch it off only for data simulated without it.
    clock_bias : float, optional
        If given, the clock is *not* estimated but fixed at this value (m): a
        3-unknown fix (what happens if the clock is ignored).
    sigma : float, default 3.0
        Pseudorange error (m) assumed by the χ² test when ``weights`` is None.
    raim : bool, default False
        If the χ² test fails and there are at least 6 satellites, exclude the
        one satellite whose removal makes the residuals consistent.
    alpha : float
        False-alarm probability of the χ² test.
    max_iter, tol : int, float
        Iteration limit and step size (m) at which to stop.
    warn_gdop : float
        Warn (:class:`PoorGeometryWarning`) if GDOP exceeds this.
    systems : array_like of str, shape (N,), optional
        The system of each satellite (``"G"``, ``"C"``, ``"E"``, …). With more than one,
        one inter-system bias per further system (in order of first appearance) is
        estimated beside the clock, and RAIM may exclude a satellite of any system.

    Returns
    -------
    PositionFix
        ``.position``, ``.clock_bias`` (m), ``.dop``, ``.residuals``, ``.iterations``, …

    Raises
    ------
    ValueError
        Fewer than 4 satellites (3 with ``clock_bias`` given); NaN or inf in the
        input; shapes that do not match; a geometry that cannot give a fix
        (e.g. all satellites at the same elevation, GDOP infinite); no convergence.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> truth = geodetic_to_ecef([np.radians(35.0), np.radians(139.6), 50.0])
    >>> sats = random_constellation(truth, 8, rng=rng)
    >>> rho = pseudorange(sats, truth, clock_bias=3000.0)
    >>> fix = solve_position(sats, rho)
    >>> np.round(fix.position - truth, 6) + 0.0, round(fix.clock_bias, 6), fix.iterations
    (array([0., 0., 0.]), 3000.0, 6)

    Two systems whose pseudoranges differ by an inter-system bias of 15 m:

    >>> sys_ = np.array(list("GGGGCCCC"))
    >>> fix = solve_position(sats, rho + np.where(sys_ == "C", 15.0, 0.0), systems=sys_)
    >>> round(fix.isb["C"], 6), bool(np.allclose(fix.position, truth, atol=1e-6))
    (15.0, True)
    """
    sat = _rows3(sat_pos, "sat_pos")
    rho = np.asarray(pseudoranges, dtype=float)
    n = len(sat)
    if rho.shape != (n,):
        raise ValueError(f"pseudoranges must have shape ({n},) to match sat_pos, got {rho.shape}")
    if not np.isfinite(rho).all():
        bad = np.flatnonzero(~np.isfinite(rho)).tolist()
        raise ValueError(f"pseudoranges {bad} are NaN or inf: drop those satellites (rows of sat_pos too)")
    need = 3 if clock_bias is not None else 4
    if n < need:
        raise ValueError(f"a fix needs at least {need} satellites ({need} unknowns: position"
                         f"{'' if need == 3 else ' and receiver clock'}), got {n}")
    if isinstance(weights, str):
        if weights != "elevation":
            raise ValueError(f"weights must be an array of 1/sigma^2, 'elevation' or None, got {weights!r}")
        w_mode = "elevation"
        w = np.full(n, 1.0 / sigma**2)
    elif weights is None:
        w_mode = None
        w = np.full(n, 1.0 / sigma**2)
    else:
        w_mode = "given"
        w = np.asarray(weights, dtype=float)
        if w.shape != (n,) or not np.isfinite(w).all() or (w <= 0).any():
            raise ValueError(f"weights must be {n} positive finite numbers (1/sigma^2), got {w}")
    x = np.zeros(4)
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape not in ((3,), (4,)) or not np.isfinite(x0).all():
            raise ValueError(f"x0 must be [x, y, z] or [x, y, z, b] (finite), got {x0}")
        x[:len(x0)] = x0
    if clock_bias is not None:
        x[3] = float(clock_bias)
    isb, order = None, ""
    if systems is not None:
        sy = np.asarray(systems).astype(str)
        if sy.shape != (n,):
            raise ValueError(f"systems must give one system letter per satellite, shape ({n},), got {sy.shape}")
        order = "".join(dict.fromkeys(sy.tolist()))
        if len(order) > 1:
            isb = _isb_columns(np.array([order.index(c) for c in sy]), n)
            x = np.r_[x, np.zeros(len(order) - 1)]
            need += len(order) - 1
            if n < need:
                raise ValueError(f"a fix with {len(order)} systems needs at least {need} satellites (position, "
                                 f"clock and {len(order) - 1} inter-system bias(es)), got {n}")
    fixed = clock_bias is not None

    def finish(u, xs, v, iters, used, wv):
        return _finish_fix(u, xs, v, iters, used, wv, alpha, fixed, isb, order)

    def run(mask, x_init, wv):
        xs, v, u, it, ok, cond = _gn_single(sat[mask], rho[mask], wv[mask], x_init, sagnac=sagnac,
                                            fixed=fixed, max_iter=max_iter, tol=tol,
                                            isb=None if isb is None else isb[mask])
        vv = np.full(n, np.nan)
        vv[mask] = v
        uu = np.full((n, 3), np.nan)
        uu[mask] = u
        return xs, vv, uu, it, ok, cond

    used = np.ones(n, dtype=bool)
    xs, v, u, iters, ok, cond = run(used, x, w)
    if w_mode == "elevation" and np.isfinite(xs).all():
        _, el = azimuth_elevation(xs[:3], sagnac_rotation(sat, np.linalg.norm(sat - xs[:3], axis=1) / C))
        w = elevation_weights(el)
        xs, v, u, more, ok, cond = run(used, xs, w)
        iters += more
    if not (np.isfinite(cond) and cond < 1e12) or not np.isfinite(xs).all():
        d = _fix_dop(sat, xs if np.isfinite(xs).all() else x, used, sagnac)
        raise ValueError(f"the satellite geometry cannot give a fix ({d}): the satellites' directions "
                         "are (nearly) on one cone, e.g. all at the same elevation. Use more or better "
                         "spread satellites.")
    if not ok:
        raise ValueError(f"Gauss-Newton did not converge in {max_iter} iterations (last step above {tol} m); "
                         "check that the pseudoranges match the satellites and are corrected")
    fix = finish(u, xs, v, iters, used, w)
    if raim and not fix.chi2_ok:
        fix = _raim(fix, xs, w, run, finish, need)
    if fix.dop.gdop > warn_gdop:
        warnings.warn(f"poor satellite geometry: {fix.dop}; the fix is valid but its errors are amplified",
                      PoorGeometryWarning, stacklevel=2)
    return fix


def _fix_dop(sat, x, used, sagnac):
    d = sat[used] - x[:3]
    if sagnac:
        d = sagnac_rotation(sat[used], np.linalg.norm(d, axis=1) / C) - x[:3]
    if np.linalg.norm(x[:3]) > 1e6:         # on the Earth: local ENU; else any frame will do
        d = d @ _enu_matrix_of(x[:3]).T
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    return _dop_from_unit(u)[0]


def _finish_fix(u, xs, v, iters, used, w, alpha, fixed, isb=None, order=""):
    """Covariance, DOP and the chi-square test of a converged fix (``u``: unit vectors, NaN if unused)."""
    nb = 0 if isb is None else isb.shape[1]
    present = np.ones(nb, bool) if not nb else isb[used].sum(axis=0) > 0
    n_par = (3 if fixed else 4) + int(present.sum())
    dof = int(used.sum()) - n_par
    chi2 = float(np.sum(w[used] * v[used] ** 2))
    thr = _chi2_threshold(dof, alpha)
    G = np.c_[-u[used], np.ones(int(used.sum()))]
    if nb:
        G = np.c_[G, isb[used][:, present]]
    cols = [0, 1, 2] + ([] if fixed else [3]) + list(range(4, 4 + int(present.sum())))
    Hn = G[:, cols]
    full = [0, 1, 2] + ([] if fixed else [3]) + [4 + j for j in np.flatnonzero(present)]
    cov = np.zeros((4 + nb, 4 + nb))
    cov[np.ix_(full, full)] = np.linalg.inv((Hn * w[used, None]).T @ Hn)
    # DOP of the unknowns actually estimated: with the clock given, TDOP = 0 and GDOP = PDOP
    GG = Hn.T @ Hn
    if np.linalg.cond(GG) > 1e12:
        d = DOP(*([float("inf")] * 5))
    else:
        Q = np.linalg.inv(GG)
        R = _enu_matrix_of(xs[:3]) if np.linalg.norm(xs[:3]) > 1e6 else np.eye(3)
        qp = np.maximum(np.einsum("ij,jk,ik->i", R, Q[:3, :3], R), 0.0)   # diag(R Q_pp R^T): E, N, U
        qt = max(Q[3, 3], 0.0) if not fixed else 0.0
        d = DOP(gdop=float(np.sqrt(qp.sum() + qt)), pdop=float(np.sqrt(qp.sum())),
                hdop=float(np.sqrt(qp[0] + qp[1])), vdop=float(np.sqrt(qp[2])), tdop=float(np.sqrt(qt)))
    res = np.where(used, v, np.nan)
    isb_d = {order[1 + j]: (float(xs[4 + j]) if present[j] else float("nan")) for j in range(nb)}
    return PositionFix(position=xs[:3].copy(), clock_bias=float(xs[3]), dop=d, residuals=res, iterations=iters,
                       used=used.copy(), chi2=chi2, chi2_threshold=thr, chi2_ok=bool(dof <= 0 or chi2 <= thr),
                       covariance=cov, isb=isb_d)


def _raim(fix, xs, w, run, finish, n_par):
    n = len(fix.used)
    if n - 1 < n_par + 2:
        warnings.warn(f"the chi-square test fails (chi2 = {fix.chi2:.1f} > {fix.chi2_threshold:.1f}) but "
                      f"{n} satellites are too few to tell which one is faulty (need {n_par + 3})",
                      RuntimeWarning, stacklevel=3)
        return fix
    best = None
    for k in range(n):
        mask = np.ones(n, dtype=bool)
        mask[k] = False
        xk, vk, uk, itk, okk, condk = run(mask, xs, w)
        if not okk or not (condk < 1e12):
            continue
        f = finish(uk, xk, vk, fix.iterations + itk, mask, w)
        if best is None or f.chi2 < best.chi2:
            best = f
            best.excluded = [k]
    if best is None or not best.chi2_ok:
        warnings.warn("the chi-square test fails and no single satellite explains it; the fix is kept "
                      "with all satellites", RuntimeWarning, stacklevel=3)
        return fix
    return best


# ---- simulated constellations -------------------------------------------------------------------

def satellites_from_sky(receiver_pos, azimuth, elevation, radius: float = GPS_ORBIT_RADIUS) -> np.ndarray:
    """ECEF positions of satellites on a sphere of ``radius`` seen at ``azimuth``, ``elevation`` (rad).

    Examples
    --------
    >>> rx = geodetic_to_ecef([0.0, 0.0, 0.0])
    >>> np.round(satellites_from_sky(rx, [0.0], [np.pi / 2]) / 1e3, 1)
    array([[26559.7,     0. ,     0. ]])
    """
    rx = _vec3(receiver_pos, "receiver_pos")
    az = np.atleast_1d(np.asarray(azimuth, float))
    el = np.atleast_1d(np.asarray(elevation, float))
    enu = np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=-1)
    u = enu @ _enu_matrix_of(rx)                                   # unit vectors in ECEF
    b = u @ rx
    dist = -b + np.sqrt(b * b - (rx @ rx - radius**2))
    return rx + dist[:, None] * u


def random_constellation(receiver_pos, n_sats: int, *, rng: np.random.Generator,
                         elevation_mask_deg: float = 10.0, radius: float = GPS_ORBIT_RADIUS) -> np.ndarray:
    """``n_sats`` satellites above the elevation mask, spread at random over the sky (simulation).

    Directions are uniform over the part of the sky above the mask (uniform in
    azimuth and in ``sin(el)``), at the GPS orbit radius.

    Examples
    --------
    >>> rx = geodetic_to_ecef([0.6, 2.4, 100.0])
    >>> sats = random_constellation(rx, 6, rng=np.random.default_rng(0), elevation_mask_deg=15.0)
    >>> sats.shape, bool(np.degrees(azimuth_elevation(rx, sats)[1]).min() >= 15.0)
    ((6, 3), True)
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError("rng must be a numpy.random.Generator, e.g. np.random.default_rng(0)")
    if n_sats < 1:
        raise ValueError(f"n_sats must be at least 1, got {n_sats}")
    if not 0.0 <= elevation_mask_deg < 90.0:
        raise ValueError(f"elevation_mask_deg must be in [0, 90), got {elevation_mask_deg}")
    s0 = np.sin(np.radians(elevation_mask_deg))
    el = np.arcsin(rng.uniform(s0, 1.0, n_sats))
    az = rng.uniform(0.0, 2 * np.pi, n_sats)
    return satellites_from_sky(receiver_pos, az, el, radius)


# ---- broadcast ephemeris ---------------------------------------------------------------------------

def read_rinex_obs(path, *, codes=None) -> RinexObservations:
    """Read a RINEX observation file (2.10/2.11 GPS; 3.0x/4.0x every system), keeping the time tags exact.

    Plain, gzip, zip or Hatanaka-compressed. RINEX 3 data are keyed by the
    three-character codes (``obs["C2I"]``) with NaN for satellites of systems
    that do not have them; ``.sats`` (``"C05"``, ``"G01"``…) names the columns.

    georinex 1.16.2 truncates some RINEX-2 time tags by a millisecond
    (``29.9990000`` s read as 29.998 s), which moves the fix by about 0.7 m; this
    reader (:func:`mcsensors._rinex.read_obs`) keeps them to the nanosecond.

    Returns
    -------
    RinexObservations
        ``.tow`` (M,) GPS seconds of week ``.week``, ``.prns`` (S,), ``obs["C1"]``
        (M, S) with NaN where not observed, ``.approx_position`` from the header.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> obs = read_rinex_obs(datasets.load_geonet_2005().obs["3040"])
    >>> obs.time_tags[13], f"{obs.tow[13]:.3f}", obs["C1"].shape
    ('29.9990000', '518789.999', (120, 12))
    >>> tl = read_rinex_obs(datasets.load_tlse_2022().obs)
    >>> tl.version, tl.obs_types_by_system["C"][:3], [str(s) for s in tl.sats[:2]]
    ('3.05', ('C2I', 'C6I', 'C7I'), ['C05', 'C06'])

    Only what a fix needs (``codes``: the systems and observables to convert; RINEX 3/4):

    >>> part = read_rinex_obs(datasets.load_tlse_2022().obs, codes={"G": "C1C", "C": "C2I"})
    >>> sorted(part.data), sorted(set(part.systems.tolist())), bool(np.array_equal(
    ...     part["C2I"], tl["C2I"][:, np.isin(tl.sats, part.sats)], equal_nan=True))
    (['C1C', 'C2I'], ['C', 'G'], True)
    """
    return _read_obs(path, codes=codes)


def read_rinex_nav(path, *, systems: str | None = None, window=None) -> BroadcastEphemerides:
    """Read a navigation file: broadcast ephemerides and ionosphere coefficients.

    RINEX 2 GPS files with georinex; RINEX 3/4 mixed files (GPS, BeiDou, Galileo
    records; GPSA/GPSB, BDSA/BDSB, GAL coefficients) with the course's own reader,
    times converted to GPS time (BeiDou: BDT + 14 s).

    Parameters
    ----------
    path : path
    systems : str, optional
        Only the records of these systems (``"GEC"``, …); default every one.
    window : (start, end), optional
        Only the records whose ``toe`` (GPS time) is in ``[start, end]``
        (``numpy.datetime64`` or ISO strings); default every record. The others are
        skipped by their epoch line before their numbers are converted (see
        :func:`mcsensors._rinex.read_nav`); the kept ones are exactly those of a full read.

    Returns
    -------
    BroadcastEphemerides
        One entry per ephemeris record (``.prn``, ``.toe``, ``.sqrt_a``, …) and
        the header's ``.alpha``, ``.beta``.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> nav = read_rinex_nav(datasets.load_geonet_2005().nav["0759"])
    >>> len(nav), len(set(nav.prn)), nav.beta.tolist()
    (162, 28, [88060.0, 16380.0, -196600.0, -131100.0])
    >>> mixed = read_rinex_nav(datasets.load_tlse_2022().nav)
    >>> sorted(set(mixed.system.tolist())), mixed.bds_alpha.tolist()
    (['C', 'E', 'G'], [1.4901e-08, 7.4506e-09, -4.1723e-07, 7.1526e-07])
    >>> hour = read_rinex_nav(datasets.load_tlse_2022().nav, systems="GC",
    ...                       window=("2021-12-31T22:00", "2022-01-01T03:00"))
    >>> len(mixed), len(hour), sorted(set(hour.system.tolist())), hour.week == mixed.week
    (7153, 199, ['C', 'G'], True)
    """
    return _read_nav(path, systems=systems, window=window)


def read_sp3(path) -> PreciseOrbits:
    """Read precise orbits and clocks (SP3-c/d, e.g. IGS finals): positions in m, clocks in s, GPS time.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> sp3 = read_sp3(datasets.load_tlse_2022().sp3)
    >>> sp3.positions.shape, round(float(sp3.positions[0, 0, 0]), 3), round(float(sp3.clocks[0, 0]) * 1e6, 6)
    ((96, 32, 3), 13882271.956, 469.12164)
    """
    return _read_sp3(path)


_DUMMY_SAT = np.array([GPS_ORBIT_RADIUS, 0.0, 0.0])
_MAX_DTOE = 7200.0   # s: use an ephemeris at most 2 h from its reference time (as RTKLIB does)


def _sat_ids(prn) -> np.ndarray:
    """Satellite identifiers: integers are GPS PRNs (``3`` -> ``"G03"``), strings are kept (``"C05"``)."""
    a = np.asarray(prn)
    if a.dtype.kind in "iu":
        return np.char.add("G", np.char.zfill(a.astype(str), 2)).astype("<U3")
    if a.dtype.kind in "fc":
        return np.char.add("G", np.char.zfill(a.astype(int).astype(str), 2)).astype("<U3")
    return a.astype("<U3")


def _healthy(nav: BroadcastEphemerides) -> np.ndarray:
    """Healthy records; Galileo: the health bits of the signals the record's message serves."""
    h = np.nan_to_num(nav.health, nan=1.0).astype(int)
    gal = nav.system == "E"
    fnav = (nav.data_source & 2) != 0
    # Galileo health word: E5a (F/NAV) bits 3-5, E1-B bits 0-2, E5b bits 6-8
    gal_ok = np.where(fnav, (h & 0b000111000) == 0, (h & 0b111000111) == 0)
    return np.where(gal, gal_ok, h == 0)


def _select_ephemeris(nav: BroadcastEphemerides, prn, t, allowed=None) -> np.ndarray:
    """Index into ``nav`` of the healthy ephemeris of ``prn`` nearest to ``t`` in toe; −1 if none.

    ``prn``: GPS PRNs (integers) or satellite identifiers (``"C05"``); ``allowed``:
    optional mask of the records that may be used (e.g. Galileo I/NAV only).
    """
    sat = _sat_ids(prn)
    t = np.asarray(t, float)
    shape = np.broadcast_shapes(sat.shape, t.shape)
    sat, t = np.broadcast_to(sat, shape).ravel(), np.broadcast_to(t, shape).ravel()
    out = np.full(sat.size, -1, dtype=int)
    ok = np.isfinite(t)
    healthy = _healthy(nav)
    if allowed is not None:
        healthy = healthy & allowed
    rows = np.flatnonzero(ok)
    # satellites as small integers once, instead of comparing strings per satellite
    names, which = np.unique(sat[rows], return_inverse=True)
    for n_, p in enumerate(names):
        k = np.flatnonzero((nav.sat == p) & healthy)
        if k.size == 0:
            continue
        sel = rows[which == n_]
        dt = np.abs(t[sel, None] - nav.toe[None, k])
        # nearest toe; on a tie the later record, as RTKLIB
        j = dt.shape[1] - 1 - np.argmin(dt[:, ::-1], axis=1)
        good = dt[np.arange(len(sel)), j] <= _MAX_DTOE
        out[sel[good]] = k[j[good]]
    return out.reshape(shape)


#: Earth's gravitational constant (m³/s²) and rotation rate (rad/s) of each system's interface document.
_SYS_GM = {"G": GM, "C": 3.986004418e14, "E": 3.986004418e14}
_SYS_OMEGA = {"G": OMEGA_E, "C": 7.2921150e-5, "E": 7.2921151467e-5}
_BDS_GEO_INCLINATION = np.radians(-5.0)


def is_bds_geo(sat) -> np.ndarray:
    """True for BeiDou geostationary satellites (C01–C05, C59–C63), whose broadcast orbit has its own frame.

    Examples
    --------
    >>> is_bds_geo(["C05", "C06", "G05", "C60"]).tolist()
    [True, False, False, True]
    """
    s = _sat_ids(sat)
    u = np.ascontiguousarray(s).view(np.uint32).reshape(s.shape + (3,))    # the characters' code points
    digits = u[..., 1:] - 48
    if (digits <= 9).all():                 # (unsigned: also catches characters below '0')
        num = digits[..., 0].astype(int) * 10 + digits[..., 1]
    else:                                   # identifiers not of the form 'C05'
        num = np.array([int(x[1:]) for x in np.ravel(s)]).reshape(s.shape)
    return (u[..., 0] == ord("C")) & ((num <= 5) | (num >= 59))


def _kepler(nav: BroadcastEphemerides, idx: np.ndarray, t: np.ndarray, tgd=True):
    """Satellite ECEF position (at ``t``, in the ECEF frame of ``t``) and clock offset.

    IS-GPS-200 for GPS, the BeiDou ICD (BDS-SIS-ICD-B1I-3.0, with the geostationary
    satellites' rotation) and the Galileo OS SIS ICD, each with its own ``μ`` and ``ω_e``.
    ``tgd``: True subtracts the group delay of the system's first single-frequency signal
    (GPS ``T_GD`` for L1, BeiDou ``T_GD1`` for B1I, Galileo ``BGD(E1,E5b)`` of an I/NAV record,
    ``BGD(E1,E5a)`` of an F/NAV record, both for E1), False nothing, an array subtracts that group delay (s) per entry of ``idx``.
    """
    g = lambda a: a[idx]  # noqa: E731
    sys_ = nav.system[idx]
    gm = np.where(sys_ == "G", _SYS_GM["G"], _SYS_GM["C"])
    om_e = np.where(sys_ == "C", _SYS_OMEGA["C"], _SYS_OMEGA["G"])
    f_rel = -2.0 * np.sqrt(gm) / C**2
    sqrt_a, e = g(nav.sqrt_a), g(nav.e)
    a = sqrt_a * sqrt_a
    tk = t - g(nav.toe)
    n = np.sqrt(gm / a**3) + g(nav.dn)
    m = g(nav.m0) + n * tk
    E = m.copy()
    for _ in range(30):
        dE = (m - E + e * np.sin(E)) / (1.0 - e * np.cos(E))
        E += dE
        if np.all(np.abs(dE) < 1e-14):
            break
    sE, cE = np.sin(E), np.cos(E)
    nu = np.arctan2(np.sqrt(1.0 - e * e) * sE, cE - e)
    phi = nu + g(nav.omega)
    s2, c2 = np.sin(2 * phi), np.cos(2 * phi)
    u = phi + g(nav.cus) * s2 + g(nav.cuc) * c2
    r = a * (1.0 - e * cE) + g(nav.crs) * s2 + g(nav.crc) * c2
    i = g(nav.i0) + g(nav.idot) * tk + g(nav.cis) * s2 + g(nav.cic) * c2
    geo = is_bds_geo(nav.sat[idx]) if (sys_ == "C").any() else np.zeros(len(idx), bool)
    # GEO: the ascending node in an inertial-like frame, then R_z(ω_e t_k) R_x(−5°) (BDS ICD 5.2.4.12)
    om = g(nav.omega0) + np.where(geo, g(nav.omega_dot), g(nav.omega_dot) - om_e) * tk - om_e * g(nav.toe_sow)
    xp, yp = r * np.cos(u), r * np.sin(u)
    co, so, ci = np.cos(om), np.sin(om), np.cos(i)
    pos = np.stack([xp * co - yp * ci * so, xp * so + yp * ci * co, yp * np.sin(i)], axis=-1)
    if geo.any():
        pg = pos[geo]
        cf, sf = np.cos(_BDS_GEO_INCLINATION), np.sin(_BDS_GEO_INCLINATION)
        y1 = cf * pg[:, 1] + sf * pg[:, 2]
        z1 = -sf * pg[:, 1] + cf * pg[:, 2]
        th = om_e[geo] * tk[geo]
        ct, st = np.cos(th), np.sin(th)
        pos[geo] = np.stack([ct * pg[:, 0] + st * y1, -st * pg[:, 0] + ct * y1, z1], axis=-1)
    dtc = t - g(nav.toc)
    clk = g(nav.af0) + g(nav.af1) * dtc + g(nav.af2) * dtc * dtc + f_rel * e * sqrt_a * sE
    if isinstance(tgd, (bool, np.bool_)):
        if tgd:
            inav = (sys_ == "E") & ((g(nav.data_source) & 2) == 0)
            clk = clk - np.where(inav, g(nav.tgd2), g(nav.tgd))
    else:
        clk = clk - np.asarray(tgd, float)
    return pos, clk


#: Carrier frequencies (Hz) of the code observables, by system and RINEX 3 band digit.
FREQUENCIES = {"G": {"1": 1575.42e6, "2": 1227.60e6, "5": 1176.45e6},
               "C": {"1": 1575.42e6, "2": 1561.098e6, "5": 1176.45e6, "6": 1268.52e6, "7": 1207.14e6,
                     "8": 1191.795e6},
               "E": {"1": 1575.42e6, "5": 1176.45e6, "6": 1278.75e6, "7": 1207.14e6, "8": 1191.795e6}}
#: Default code observable of each system (RINEX 3): GPS L1 C/A, BeiDou B1I, Galileo E1 (B+C).
DEFAULT_CODES = {"G": "C1C", "C": "C2I", "E": "C1X"}
SYSTEM_NAMES = {"G": "GPS", "C": "BeiDou", "E": "Galileo", "R": "GLONASS", "S": "SBAS", "J": "QZSS",
                "I": "NavIC"}


def _code_model(system: str, code: str):
    """How the broadcast group delay applies to a code: (field, factor, Galileo message) for that code.

    ``field`` is ``"tgd"``, ``"tgd2"`` or None (no broadcast correction for that signal);
    the group delay subtracted from the clock is ``factor × nav.<field>``; the message is
    ``"inav"`` or ``"fnav"`` for Galileo (the clock of each refers to a different pair), else None.
    """
    if len(code) == 2:                      # RINEX 2 names: C1, P1 (L1), P2 (L2)
        return ("tgd", 1.0, None) if code[1] == "1" else ("tgd", (77 / 60) ** 2, None)
    band = code[1]
    if system == "G":
        if band == "1":
            return "tgd", 1.0, None
        if band == "2":
            return "tgd", (77 / 60) ** 2, None
        return None, 0.0, None
    if system == "C":
        if code in ("C2I", "C1I"):          # B1I (C1I in RINEX 3.01, C2I since 3.02)
            return "tgd", 1.0, None
        if code == "C7I":                   # B2I
            return "tgd2", 1.0, None
        return None, 0.0, None              # B3I is the clock's reference; B1C/B2a need CNAV's ISCs
    if system == "E":
        f1 = FREQUENCIES["E"]["1"]
        if band == "1":
            return "tgd2", 1.0, "inav"
        if band == "7":
            return "tgd2", (f1 / FREQUENCIES["E"]["7"]) ** 2, "inav"
        if band == "5":
            return "tgd", (f1 / FREQUENCIES["E"]["5"]) ** 2, "fnav"
        return None, 0.0, "inav"
    return None, 0.0, None


def _allowed_records(nav: BroadcastEphemerides, message) -> np.ndarray | None:
    if message is None:
        return None
    fnav = (nav.data_source & 2) != 0
    gal = nav.system == "E"
    return ~gal | (fnav if message == "fnav" else ~fnav)


def satellite_position_clock(nav: BroadcastEphemerides, prn, t, *, tgd: bool = True, code: str | None = None):
    """Satellite position and clock offset from the broadcast ephemeris at GPS time ``t``.

    Keplerian orbit with the harmonic corrections of the GPS interface
    specification (IS-GPS-200, table 20-IV); the clock offset is
    ``a_f0 + a_f1 (t − t_oc) + a_f2 (t − t_oc)² + Δt_r`` with the relativistic
    term ``Δt_r = F e √A sin E_k``, minus the group delay ``T_GD`` for an L1
    single-frequency user (``tgd=True``).

    BeiDou and Galileo use the same Keplerian model with their own constants
    (``μ``, ``ω_e``) and time: the ephemeris is in BeiDou time (BDT = GPST − 14 s),
    converted by the reader, so ``t`` is always GPS time. BeiDou's
    geostationary satellites (C01–C05, C59–C63) are computed in a frame turned by
    −5° about x and then rotated by the Earth's turn since ``t_oe`` (BDS ICD
    5.2.4.12); ``T_GD1`` is the B1I group delay. Galileo's E1 users take the
    I/NAV message and ``BGD(E1, E5b)``.

    Parameters
    ----------
    nav : BroadcastEphemerides
        From :func:`read_rinex_nav`.
    prn : int, str or array_like
        GPS satellite numbers, or identifiers such as ``"G05"``, ``"C05"``, ``"E11"``.
    t : float or array_like
        GPS time of *transmission* in seconds of week ``nav.week``.
    tgd : bool, default True
        Subtract the group delay of the signal (``code``; default the system's first
        single-frequency signal: GPS L1, BeiDou B1I, Galileo E1).
    code : str, optional
        A RINEX 3 code (``"C1C"``, ``"C2I"``, ``"C7I"``, ``"C5Q"``…) whose group delay to apply.

    Returns
    -------
    pos : ndarray, shape (..., 3)
        ECEF position (m) at ``t`` in the ECEF frame of ``t`` (apply
        :func:`sagnac_rotation` for the frame of reception). NaN where no
        healthy ephemeris is within 2 h of ``t``.
    clock : ndarray, shape (...)
        Satellite clock offset ``δt_s`` (s).

    Examples
    --------
    >>> from mcsensors import datasets
    >>> nav = read_rinex_nav(datasets.load_geonet_2005().nav["0759"])
    >>> pos, clk = satellite_position_clock(nav, 3, 518400.0)
    >>> round(float(np.linalg.norm(pos)) / 1e3, 1), round(float(clk) * 1e6, 3)
    (26701.8, 96.726)

    A BeiDou geostationary satellite stays over the equator at 58.75° E:

    >>> nav3 = read_rinex_nav(datasets.load_tlse_2022().nav)
    >>> llh = ecef_to_geodetic(satellite_position_clock(nav3, "C05", 518400.0)[0])
    >>> np.round(np.degrees(llh[:2]), 1).tolist(), round(float(llh[2]) / 1e3)
    ([2.0, 58.8], 35815)
    """
    sat = _sat_ids(prn)
    t = np.asarray(t, float)
    shape = np.broadcast_shapes(sat.shape, t.shape)
    sat_b = np.broadcast_to(sat, shape)
    idx = np.full(shape, -1, dtype=int)
    gd = np.zeros(shape)
    for sys_ in sorted({x[0] for x in sat_b.ravel()}):
        here = np.char.startswith(sat_b, sys_)
        c = code if code is not None else DEFAULT_CODES.get(sys_, "C1C")
        fld, fac, msg = _code_model(sys_, c)
        k = _select_ephemeris(nav, sat_b, t, _allowed_records(nav, msg))
        idx = np.where(here, k, idx)
        if tgd and fld is not None:
            kk = np.where(here & (k >= 0), k, 0)
            gd = np.where(here, fac * getattr(nav, fld)[kk], gd)
    pos = np.full(shape + (3,), np.nan)
    clk = np.full(shape, np.nan)
    ok = idx >= 0
    if ok.any():
        tt = np.broadcast_to(t, shape)[ok]
        p, c_ = _kepler(nav, idx[ok], tt, gd[ok] if tgd else False)
        pos[ok], clk[ok] = p, c_
    return pos, clk


# ---- broadcast against precise orbits ------------------------------------------------------------

#: SISRE weights (w_R, w_AC²) of the radial and the along/cross-track errors, by system
#: (Montenbruck, Steigenberger, Hauschild 2015, for MEO satellites; BeiDou GEO/IGSO: 0.99, 1/126).
SISRE_WEIGHTS = {"G": (0.98, 1 / 49), "C": (0.98, 1 / 54), "E": (0.98, 1 / 61)}


@dataclass
class OrbitErrors:
    """Broadcast minus precise satellite orbits and clocks, in the satellite's radial / along / cross frame.

    Arrays are ``(M, S)`` for the ``M`` times ``tow`` and the ``S`` satellites ``sats``,
    in metres: ``radial``, ``along``, ``cross`` (broadcast − precise position);
    ``clock`` ``c (δt_brdc − δt_precise)`` shifted in each epoch so that the median over
    satellites of ``w_R ΔR − c Δt`` is zero (what is common to all satellites, IGS time
    against GPS time and the mean phase-centre offset, goes into a user's clock estimate); ``orbit_3d`` the length of the position difference; ``sisre`` the
    signal-in-space range error ``√((w_R ΔR − c Δt)² + w_AC² (ΔA² + ΔC²))``: what a user's
    pseudorange inherits, averaged over the Earth. NaN where either source has nothing.

    Note: broadcast GPS orbits are for the antenna phase centre, IGS orbits for the
    centre of mass (the difference, up to about a metre radially, is not removed:
    no ANTEX file ships with the data); broadcast and IGS clocks both refer to the
    ionosphere-free P1/P2 combination, so no group delay is applied.
    """

    sats: np.ndarray
    week: int
    tow: np.ndarray
    radial: np.ndarray
    along: np.ndarray
    cross: np.ndarray
    clock: np.ndarray
    orbit_3d: np.ndarray
    sisre: np.ndarray

    def table(self) -> str:
        """One line per satellite: RMS of radial, along, cross, 3-D orbit, clock and SISRE (m)."""
        def rms(a):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                return np.sqrt(np.nanmean(a * a, axis=0))

        cols = [rms(self.radial), rms(self.along), rms(self.cross), rms(self.orbit_3d), rms(self.clock),
                rms(self.sisre)]
        out = ["sat   radial  along  cross   3-D  clock  SISRE   (RMS, m)"]
        for j, sat in enumerate(self.sats):
            if np.isfinite(cols[0][j]):
                out.append(f"{sat}  " + "  ".join(f"{c[j]:5.2f}" for c in cols))
        allc = [float(np.sqrt(np.nanmean(a * a))) for a in (self.radial, self.along, self.cross, self.orbit_3d,
                                                            self.clock, self.sisre)]
        out.append("all  " + "  ".join(f"{c:5.2f}" for c in allc))
        return "\n".join(out)


def _lagrange(x: np.ndarray, y: np.ndarray, t: np.ndarray, order: int = 10) -> np.ndarray:
    """Lagrange interpolation of ``y`` (N, ...) sampled at increasing ``x`` (N,) at times ``t``, ``order + 1`` points."""
    t = np.asarray(t, float)
    n = len(x)
    k = min(order + 1, n)
    j0 = np.clip(np.searchsorted(x, t) - k // 2, 0, n - k)
    idx = j0[:, None] + np.arange(k)[None, :]                    # (T, k) the points used for each time
    xs = x[idx]
    diff = t[:, None] - xs                                       # (T, k)
    den = xs[:, :, None] - xs[:, None, :]                        # (T, k, k)
    num = np.broadcast_to(diff[:, None, :], den.shape).copy()
    eye = np.eye(k, dtype=bool)
    num[:, eye] = 1.0
    den[:, eye] = 1.0
    w = np.prod(num / den, axis=2)                               # (T, k) Lagrange basis at t
    out = np.einsum("tk,tk...->t...", w, y[idx])
    out[(t < x[0]) | (t > x[-1])] = np.nan
    return out


def broadcast_orbit_errors(nav, sp3, times=None, *, sats=None) -> OrbitErrors:
    """Compare broadcast-ephemeris orbits and clocks with precise ones (SP3), satellite by satellite.

    Parameters
    ----------
    nav : path or BroadcastEphemerides
    sp3 : path or PreciseOrbits
    times : array_like, optional
        GPS seconds of week ``nav.week`` (default: the SP3 epochs). The precise
        orbit is interpolated (Lagrange, 11 points) and its clock linearly.
    sats : list of str, optional
        Default: every satellite of the SP3 file that the navigation file has.

    Returns
    -------
    OrbitErrors

    Examples
    --------
    >>> from mcsensors import datasets
    >>> tl = datasets.load_tlse_2022()
    >>> err = broadcast_orbit_errors(tl.nav, tl.sp3, 518400.0 + np.arange(0, 3600.0, 300.0))
    >>> err.radial.shape, bool(0.3 < np.sqrt(np.nanmean(err.sisre ** 2)) < 2.0)
    ((12, 32), True)
    """
    nav = _as_nav(nav)
    sp3 = sp3 if isinstance(sp3, PreciseOrbits) else read_sp3(sp3)
    tp = sp3.tow + (sp3.week - nav.week) * SECONDS_PER_WEEK
    t = tp.copy() if times is None else np.atleast_1d(np.asarray(times, float))
    if sats is None:
        sats = [x for x in sp3.sats if x in set(nav.sat.tolist())]
    sats = np.asarray(sats, dtype="<U3")
    col = {x: j for j, x in enumerate(sp3.sats)}
    missing = [x for x in sats if x not in col]
    if missing:
        raise ValueError(f"{Path(sp3.path).name} has no {', '.join(missing)}; it has {', '.join(sp3.sats)}")
    M, S = len(t), len(sats)
    out = {k: np.full((M, S), np.nan) for k in ("radial", "along", "cross", "clock", "orbit_3d")}
    for j, x in enumerate(sats):
        pp = _lagrange(tp, sp3.positions[:, col[x]], t)
        cp = np.interp(t, tp, sp3.clocks[:, col[x]], left=np.nan, right=np.nan)
        idx = _select_ephemeris(nav, [x], t)
        ok = (idx >= 0) & np.isfinite(pp).all(axis=1)
        if not ok.any():
            continue
        k = idx[ok]
        pb, _ = _kepler(nav, k, t[ok], tgd=False)
        p1, _ = _kepler(nav, k, t[ok] + 0.5, tgd=False)
        p0, _ = _kepler(nav, k, t[ok] - 0.5, tgd=False)
        vel = p1 - p0
        dtc = t[ok] - nav.toc[k]
        cb = nav.af0[k] + nav.af1[k] * dtc + nav.af2[k] * dtc * dtc      # no relativity (IGS convention)
        d = pb - pp[ok]
        er = pp[ok] / np.linalg.norm(pp[ok], axis=1, keepdims=True)
        ec = np.cross(pp[ok], vel)
        ec /= np.linalg.norm(ec, axis=1, keepdims=True)
        ea = np.cross(ec, er)
        out["radial"][ok, j] = np.einsum("ij,ij->i", d, er)
        out["along"][ok, j] = np.einsum("ij,ij->i", d, ea)
        out["cross"][ok, j] = np.einsum("ij,ij->i", d, ec)
        out["orbit_3d"][ok, j] = np.linalg.norm(d, axis=1)
        out["clock"][ok, j] = C * (cb - cp[ok])
    wr = np.array([SISRE_WEIGHTS.get(x[0], (0.98, 1 / 49))[0] for x in sats])
    wac = np.array([SISRE_WEIGHTS.get(x[0], (0.98, 1 / 49))[1] for x in sats])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        # the part common to all satellites (reference time scales, the mean radial offset of the
        # phase centres) goes into every user's clock estimate: remove it from the clocks
        out["clock"] += np.nanmedian(wr * out["radial"] - out["clock"], axis=1, keepdims=True)
    sisre = np.sqrt((wr * out["radial"] - out["clock"]) ** 2 + wac * (out["along"] ** 2 + out["cross"] ** 2))
    return OrbitErrors(sats=sats, week=nav.week, tow=t, sisre=sisre, **out)


# ---- atmosphere ---------------------------------------------------------------------------------------

def klobuchar(alpha, beta, lat, lon, azimuth, elevation, tow) -> np.ndarray:
    """Ionospheric delay on L1 (m) of the broadcast Klobuchar model (IS-GPS-200 20.3.3.5.2.5).

    Parameters
    ----------
    alpha, beta : array_like, shape (4,)
        ION ALPHA and ION BETA of the navigation header.
    lat, lon : float or array_like
        Receiver geodetic latitude and longitude (rad).
    azimuth, elevation : array_like
        Of the satellite (rad).
    tow : float or array_like
        GPS seconds of week of reception.

    Returns
    -------
    ndarray
        Delay in metres (``c`` times the model's seconds), always ≥ ``5 ns · c · F``.

    Examples
    --------
    >>> a = [1.118e-08, 1.490e-08, -5.960e-08, -5.960e-08]
    >>> b = [8.806e+04, 1.638e+04, -1.966e+05, -1.311e+05]
    >>> round(float(klobuchar(a, b, np.radians(35.17), np.radians(139.62), 0.0, np.pi / 2, 518400.0)), 3)
    2.707
    """
    alpha = np.asarray(alpha, float)
    beta = np.asarray(beta, float)
    if alpha.shape != (4,) or beta.shape != (4,) or not (np.isfinite(alpha).all() and np.isfinite(beta).all()):
        raise ValueError("klobuchar needs the 4 ION ALPHA and 4 ION BETA coefficients of the navigation "
                         f"header; got {alpha} and {beta}")
    el = np.asarray(elevation, float) / np.pi              # semicircles
    az = np.asarray(azimuth, float)
    phi_u, lam_u = np.asarray(lat, float) / np.pi, np.asarray(lon, float) / np.pi
    psi = 0.0137 / (el + 0.11) - 0.022                      # Earth-centred angle (semicircles)
    phi_i = np.clip(phi_u + psi * np.cos(az), -0.416, 0.416)
    lam_i = lam_u + psi * np.sin(az) / np.cos(phi_i * np.pi)
    phi_m = phi_i + 0.064 * np.cos((lam_i - 1.617) * np.pi)
    t = np.mod(4.32e4 * lam_i + np.asarray(tow, float), 86400.0)
    f = 1.0 + 16.0 * (0.53 - el) ** 3
    amp = np.maximum(np.polyval(alpha[::-1], phi_m), 0.0)
    per = np.maximum(np.polyval(beta[::-1], phi_m), 72000.0)
    x = 2.0 * np.pi * (t - 50400.0) / per
    day = 5e-9 + amp * (1.0 - x * x / 2.0 + x**4 / 24.0)
    return C * f * np.where(np.abs(x) < 1.57, day, 5e-9)


def klobuchar_bds(alpha, beta, lat, lon, azimuth, elevation, tow_bdt) -> np.ndarray:
    """Ionospheric delay on BeiDou B1I (m) of BeiDou's Klobuchar-type model (BDS-SIS-ICD-B1I-3.0 5.2.4.7).

    BeiDou broadcasts its own eight coefficients (BDSA/BDSB in RINEX 3). The model
    differs from GPS's: a thin shell at 375 km over a 6378 km sphere, the pierce
    point's *geographic* latitude (not geomagnetic), ``|φ_M|`` in the polynomials,
    the full cosine, a period between 72 000 s and 172 800 s, and BeiDou time.
    For another BeiDou signal multiply by ``(f_B1I / f)²``.

    Parameters
    ----------
    alpha, beta : array_like, shape (4,)
        BDSA and BDSB of the navigation header.
    lat, lon : float or array_like
        Receiver geodetic latitude and longitude (rad).
    azimuth, elevation : array_like
        Of the satellite (rad).
    tow_bdt : float or array_like
        BeiDou time of reception, seconds of the week (GPS time − 14 s).

    Examples
    --------
    >>> a = [1.4901e-08, 7.4506e-09, -4.1723e-07, 7.1526e-07]
    >>> b = [1.1878e+05, 3.1130e+05, -3.6700e+06, 3.6045e+06]
    >>> round(float(klobuchar_bds(a, b, np.radians(39.9), np.radians(116.4), 0.0, np.pi / 2, 6 * 3600.0)), 3)
    2.647
    """
    alpha = np.asarray(alpha, float)
    beta = np.asarray(beta, float)
    if alpha.shape != (4,) or beta.shape != (4,) or not (np.isfinite(alpha).all() and np.isfinite(beta).all()):
        raise ValueError("klobuchar_bds needs the 4 BDSA and 4 BDSB coefficients of the navigation header; "
                         f"got {alpha} and {beta}")
    el = np.asarray(elevation, float)
    az = np.asarray(azimuth, float)
    lat = np.asarray(lat, float)
    lon = np.asarray(lon, float)
    k = 6378.0 / (6378.0 + 375.0) * np.cos(el)
    psi = np.pi / 2 - el - np.arcsin(k)
    phi_m = np.arcsin(np.clip(np.sin(lat) * np.cos(psi) + np.cos(lat) * np.sin(psi) * np.cos(az), -1, 1))
    lam_m = lon + np.arcsin(np.clip(np.sin(psi) * np.sin(az) / np.cos(phi_m), -1, 1))
    t = np.mod(np.asarray(tow_bdt, float) + lam_m * 43200.0 / np.pi, 86400.0)
    x = np.abs(phi_m / np.pi)
    a2 = np.maximum(np.polyval(alpha[::-1], x), 0.0)
    a4 = np.clip(np.polyval(beta[::-1], x), 72000.0, 172800.0)
    iz = np.where(np.abs(t - 50400.0) < a4 / 4.0, 5e-9 + a2 * np.cos(2 * np.pi * (t - 50400.0) / a4), 5e-9)
    return C * iz / np.sqrt(1.0 - k * k)


def saastamoinen(lat, height, elevation, humidity: float = 0.7) -> np.ndarray:
    """Tropospheric delay (m) of the Saastamoinen model with a standard atmosphere.

    Pressure and temperature from the standard atmosphere at ``height``
    (ellipsoidal, m; 15 °C and 1013.25 hPa at sea level), relative humidity
    ``humidity``; hydrostatic and wet parts mapped by ``1/cos z`` as in RTKLIB.
    Zero for satellites below the horizon or heights outside −100 m … 10 km.

    Examples
    --------
    >>> round(float(saastamoinen(np.radians(35.0), 0.0, np.pi / 2)), 3)
    2.43
    >>> round(float(saastamoinen(np.radians(35.0), 0.0, np.radians(15.0))), 2)
    9.39
    """
    lat = np.asarray(lat, float)
    h = np.asarray(height, float)
    el = np.asarray(elevation, float)
    valid = (h >= -100.0) & (h <= 1e4) & (el > 0)
    hh = np.clip(h, 0.0, 1e4)
    pres = 1013.25 * (1.0 - 2.2557e-5 * hh) ** 5.2568
    temp = 15.0 - 6.5e-3 * hh + 273.16
    e = 6.108 * humidity * np.exp((17.15 * temp - 4684.0) / (temp - 38.45))
    cosz = np.cos(np.pi / 2 - np.where(valid, el, np.pi / 2))
    trph = 0.0022768 * pres / (1.0 - 0.00266 * np.cos(2.0 * lat) - 0.00028 * hh / 1e3) / cosz
    trpw = 0.002277 * (1255.0 / temp + 0.05) * e / cosz
    return np.where(valid, trph + trpw, 0.0)


# ---- real observations: epochs, single-point positioning -----------------------------------------------

@dataclass
class EpochData:
    """Per-epoch inputs of the fix, from a RINEX observation and a navigation file.

    Arrays are ``(M, S)`` for ``M`` epochs and the ``S`` satellites ``prns``; NaN
    where a satellite has no pseudorange or no usable ephemeris.

    Attributes
    ----------
    tow : ndarray, shape (M,)
        Receive time tags (GPS seconds of week ``week``), exact.
    prns : ndarray, shape (S,)
    pseudorange : ndarray
        The raw code pseudoranges (m) of ``code``.
    sat_pos : ndarray, shape (M, S, 3)
        Satellite ECEF positions at transmission time, in the ECEF frame of
        transmission (the fix applies the Earth rotation).
    sat_clock : ndarray
        Satellite clock offsets ``δt_s`` at transmission (s), relativistic term and ``T_GD`` included.
    transmit_time : ndarray
        GPS time of transmission (s of week).
    sats, systems : ndarray of str, shape (S,)
        Satellite identifiers (``"G05"``, ``"C05"``) and their system letters.
    codes : dict
        The code observable used for each system.
    frequencies : ndarray, shape (S,)
        Carrier frequency of each satellite's code observable (Hz).
    """

    station: str
    week: int
    tow: np.ndarray
    prns: np.ndarray
    code: str
    pseudorange: np.ndarray
    sat_pos: np.ndarray
    sat_clock: np.ndarray
    transmit_time: np.ndarray
    reference_position: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    sats: np.ndarray = None
    systems: np.ndarray = None
    codes: dict = None
    frequencies: np.ndarray = None
    bds_alpha: np.ndarray = None
    bds_beta: np.ndarray = None
    ura: np.ndarray = None

    def __post_init__(self):
        if self.sats is None:
            self.sats = _sat_ids(self.prns)
        if self.systems is None:
            self.systems = np.array([x[0] for x in self.sats], dtype="<U1")
        if self.codes is None:
            self.codes = {"G": self.code}
        if self.frequencies is None:
            self.frequencies = np.full(len(self.sats), _L1)


def _as_obs(obs) -> RinexObservations:
    return obs if isinstance(obs, RinexObservations) else read_rinex_obs(obs)


def _as_nav(nav) -> BroadcastEphemerides:
    return nav if isinstance(nav, BroadcastEphemerides) else read_rinex_nav(nav)


def _obs_for(obs, systems, code) -> RinexObservations:
    """The observations of a fix: from a path, only the pseudoranges it uses are converted.

    RINEX 3/4 files are read with ``codes=`` the systems' code observables (the defaults or
    ``code``); the values are those of a full read. Whatever cannot be decided that way
    (unusual arguments, a system or code the file lacks) takes a full read, whose errors say what to do.
    """
    if isinstance(obs, RinexObservations):
        return obs
    sys_ = "G" if systems is None else systems
    if not (isinstance(sys_, str) and sys_ and set(sys_.upper()) <= set("GCE")):
        return read_rinex_obs(obs)
    sys_ = "".join(dict.fromkeys(sys_.upper()))
    if code is None:
        wanted = {c: DEFAULT_CODES[c] for c in sys_}
    elif isinstance(code, str) and len(code) == 3:
        wanted = {c: code for c in sys_}
    elif isinstance(code, dict) and set(code) <= set("GCE") and all(
            isinstance(k, str) and len(k) == 3 for k in code.values()):
        wanted = {c: code.get(c, DEFAULT_CODES[c]) for c in sys_}
    else:                           # (RINEX 2 names such as "C1", or a bad argument)
        return read_rinex_obs(obs)
    try:
        part = _read_obs(obs, codes=wanted)
    except ValueError:
        return read_rinex_obs(obs)
    if part.codes_read is None:     # RINEX 2: read whole anyway
        return part
    if not set(sys_) <= set(part.systems.tolist()) or any(
            k in part.obs_types_by_system.get(c, ()) and k not in part.data for c, k in wanted.items()):
        return read_rinex_obs(obs)
    return part


def _nav_for(nav, obs: RinexObservations, systems: str) -> tuple[BroadcastEphemerides, bool]:
    """The navigation data a fix of ``obs`` can use, and whether only part of the file was read.

    From a path, only the records of ``systems`` whose toe is within ``_MAX_DTOE`` of an
    epoch (and a minute more, against rounding) are read: :func:`_select_ephemeris`
    never takes another, so the fixes are those of a full read. If that leaves nothing
    (a file of another day), the whole file is read, for the error that says so.
    """
    if isinstance(nav, BroadcastEphemerides):
        return nav, False
    t = obs.datetimes
    pad = np.timedelta64(int(_MAX_DTOE) + 60, "s")
    try:
        return _read_nav(nav, systems=systems, window=(t.min() - pad, t.max() + pad)), True
    except ValueError:
        return read_rinex_nav(nav), False


def _fmt_week_tow(week, tow):
    t = np.datetime64("1980-01-06T00:00:00", "s") + np.timedelta64(int(week) * 7, "D") \
        + np.timedelta64(int(round(float(tow))), "s")
    return str(t).replace("T", " ")


def _parse_systems(systems, obs: RinexObservations) -> str:
    if systems is None:
        return "G"
    if not isinstance(systems, str) or not systems:
        raise ValueError(f"systems must be a string of system letters such as 'G', 'GC' or 'GEC', got {systems!r}")
    out = "".join(dict.fromkeys(systems.upper()))
    bad = [c for c in out if c not in "GCE"]
    if bad:
        raise ValueError(f"systems {bad} are not supported: use G (GPS), C (BeiDou) and E (Galileo), "
                         f"e.g. systems='GEC'")
    missing = [c for c in out if c not in set(obs.systems.tolist())]
    if missing:
        have = "".join(sorted(set(obs.systems.tolist()) & set("GCE")))
        raise ValueError(f"{Path(obs.path).name} has no {', '.join(SYSTEM_NAMES[c] for c in missing)} "
                         f"observations; it has systems {have!r}")
    return out


def _resolve_codes(code, systems: str, obs: RinexObservations) -> dict:
    """The code observable of each system: ``code`` None (defaults), a str (every system) or a dict."""
    v2 = str(obs.version).startswith("2")
    if code is None:
        codes = {c: ("C1" if v2 else DEFAULT_CODES[c]) for c in systems}
    elif isinstance(code, str):
        codes = {c: code for c in systems}
    elif isinstance(code, dict):
        bad = set(code) - set("GCE")
        if bad:
            raise ValueError(f"code keys must be system letters G, C, E; got {sorted(bad)}")
        codes = {c: code.get(c, "C1" if v2 else DEFAULT_CODES[c]) for c in systems}
    else:
        raise ValueError(f"code must be None, a code such as 'C1C' or a dict {{'G': 'C1C', 'C': 'C2I'}}, got {code!r}")
    for c, k in codes.items():
        present = obs.obs_types_by_system.get(c, obs.obs_types if v2 else ())
        if k not in present:
            pr = [t for t in present if t[:1] in ("C", "P")]
            raise ValueError(f"{Path(obs.path).name} has no {k!r} pseudoranges for {SYSTEM_NAMES[c]}; its "
                             f"{SYSTEM_NAMES[c]} code observables are {', '.join(pr)}: pass code={{'{c}': '{pr[0] if pr else '...'}'}}")
    return codes


def prepare_epochs(obs, nav, *, code=None, systems: str | None = None) -> EpochData:
    """Satellite positions and clocks at signal transmission for every epoch and satellite.

    The transmission time follows from the pseudorange itself: the satellite's
    clock read ``t_rx − ρ/c`` when the signal left (``t_rx`` the receiver's time
    tag), and GPS time then was that minus ``δt_s``. This needs no receiver
    position and no receiver clock.

    Parameters
    ----------
    obs : path or RinexObservations
    nav : path or BroadcastEphemerides
    code : str or dict, optional
        The pseudorange observable. RINEX 2: ``"C1"`` (default, L1 C/A), ``"P1"``, ``"P2"``.
        RINEX 3: one code for every system, or a dict per system; defaults
        ``{"G": "C1C", "C": "C2I", "E": "C1X"}`` (GPS L1 C/A, BeiDou B1I, Galileo E1).
    systems : str, optional
        Which systems: ``"G"`` (default), ``"C"``, ``"E"``, ``"GC"``, ``"GEC"``, …

    Raises
    ------
    ValueError
        If the navigation file does not cover the observations (different day
        or week), or the observable is missing (the message names those present).

    Examples
    --------
    >>> from mcsensors import datasets
    >>> ds = datasets.load_tlse_2022()
    >>> ep = prepare_epochs(ds.obs, ds.nav, systems="GC")
    >>> ep.codes, ep.pseudorange.shape
    ({'G': 'C1C', 'C': 'C2I'}, (120, 23))
    """
    obs = _as_obs(obs)
    systems = _parse_systems(systems, obs)
    codes = _resolve_codes(code, systems, obs)
    nav_arg = nav
    nav, partial = _nav_for(nav, obs, systems)
    cols = np.flatnonzero(np.isin(obs.systems, list(systems)))
    sats = obs.sats[cols]
    sys_s = obs.systems[cols]
    rho = np.full((len(obs.tow), len(cols)), np.nan)
    freq = np.full(len(cols), np.nan)
    for c in systems:
        here = sys_s == c
        rho[:, here] = obs.data[codes[c]][:, cols[here]]
        k = codes[c]
        freq[here] = _L1 if len(k) == 2 else FREQUENCIES[c].get(k[1], np.nan)
    rho[~((rho > 1.0e7) & (rho < 5.0e7))] = np.nan            # empty or absurd values (GEO: ~4e7 m)
    tow = obs.tow + (obs.week - nav.week) * SECONDS_PER_WEEK  # on the navigation file's clock
    t_rx = np.broadcast_to(tow[:, None], rho.shape)
    t_tx = t_rx - rho / C
    t_sel = np.where(np.isfinite(rho), t_rx, np.nan)
    idx = np.full(rho.shape, -1, dtype=int)
    gd_fac = np.zeros(len(cols))
    gd_fld = np.full(len(cols), "", dtype="<U4")
    for c in systems:
        here = sys_s == c
        fld, fac, msg = _code_model(c, codes[c])
        idx[:, here] = _select_ephemeris(nav, sats[None, here], t_sel[:, here], _allowed_records(nav, msg))
        gd_fac[here] = fac
        gd_fld[here] = fld or ""
    ok = idx >= 0
    if not ok.any():
        if partial:
            nav = read_rinex_nav(nav_arg)          # (the whole file's time span for the message)
        first = _fmt_week_tow(obs.week, obs.tow[0])
        lo, hi = nav.time_span
        raise ValueError(
            f"{Path(nav.path).name} has no ephemeris for the satellites of {Path(obs.path).name} at its epochs "
            f"({first} GPST on): the navigation file covers {_fmt_week_tow(nav.week, lo)} to "
            f"{_fmt_week_tow(nav.week, hi)} GPST. Use the navigation file of the same day.")
    sat_pos = np.full(rho.shape + (3,), np.nan)
    clk = np.full(rho.shape, np.nan)
    ii = idx[ok]
    tt = t_tx[ok]
    col_of = np.broadcast_to(np.arange(len(cols))[None, :], rho.shape)[ok]
    if set(systems) == {"G"} and np.all(gd_fld == "tgd") and np.all(gd_fac == 1.0):
        gd = True                                  # GPS L1: T_GD (the RINEX 2 path, unchanged)
    else:
        tg = np.where(gd_fld[col_of] == "tgd", nav.tgd[ii], 0.0)
        tg2 = np.where(gd_fld[col_of] == "tgd2", nav.tgd2[ii], 0.0)
        gd = gd_fac[col_of] * np.nan_to_num(tg + tg2)
    dts = np.zeros_like(tt)
    for _ in range(2):                      # satellite clock at transmission (as RTKLIB's ephclk)
        _, dts = _kepler(nav, ii, tt - dts, tgd=gd)
    p, c_ = _kepler(nav, ii, tt - dts, tgd=gd)
    sat_pos[ok], clk[ok] = p, c_
    rho[~ok] = np.nan
    ttx = np.where(ok, t_tx - np.where(ok, clk, 0.0), np.nan)
    ura = np.full(rho.shape, np.nan)
    ura[ok] = nav.sv_accuracy[ii]
    code_str = codes[systems[0]] if len(systems) == 1 else " ".join(f"{c}:{k}" for c, k in codes.items())
    return EpochData(station=obs.marker, week=nav.week, tow=tow, prns=obs.prns[cols].copy(), code=code_str,
                     pseudorange=rho, sat_pos=sat_pos, sat_clock=clk, transmit_time=ttx,
                     reference_position=obs.approx_position.copy(), alpha=nav.alpha, beta=nav.beta,
                     sats=sats.copy(), systems=sys_s.copy(), codes=codes, frequencies=freq,
                     bds_alpha=nav.bds_alpha, bds_beta=nav.bds_beta, ura=ura)


@dataclass
class PositionSolutions:
    """Per-epoch fixes of a station (from :func:`single_point_positions` or :func:`dgps_positions`).

    Attributes
    ----------
    times : ndarray, shape (M,)
        Receive time tags, GPS seconds of week ``week``.
    positions : ndarray, shape (M, 3)
        ECEF fixes (m); NaN where fewer than 4 satellites were usable.
    clock_bias : ndarray, shape (M,)
        Receiver clock bias ``b`` (m); for DGPS, relative to the base's clock.
    dop : DOP
        Arrays of shape (M,).
    n_sats : ndarray of int, shape (M,)
        Satellites used.
    residuals, elevation, azimuth : ndarray, shape (M, S)
        Post-fit residuals (m, NaN if unused) and satellite directions (rad).
    used : ndarray of bool, shape (M, S)
    prns : ndarray, shape (S,)
    reference_position : ndarray, shape (3,)
        The header's APPROX POSITION XYZ, for comparison.
    sats, systems : ndarray of str, shape (S,)
        Satellite identifiers and system letters (columns of the (M, S) arrays).
    system_order : str
        The systems solved for; the clock is that of the first.
    isb : ndarray, shape (M, G − 1)
        Inter-system bias of each further system (m): its pseudoranges are longer by
        this than the first system's clock explains. NaN where the system had no satellite.
    raim_excluded : list of list of str
        Per epoch, the satellites that RAIM excluded (``raim=True``).
    """

    station: str
    week: int
    times: np.ndarray
    positions: np.ndarray
    clock_bias: np.ndarray
    dop: DOP
    n_sats: np.ndarray
    residuals: np.ndarray
    elevation: np.ndarray
    azimuth: np.ndarray
    used: np.ndarray
    prns: np.ndarray
    iterations: np.ndarray
    reference_position: np.ndarray
    options: dict = field(default_factory=dict)
    sats: np.ndarray = None
    systems: np.ndarray = None
    system_order: str = "G"
    isb: np.ndarray = None
    raim_excluded: list = None
    chi2: np.ndarray = None

    def __post_init__(self):
        if self.sats is None:
            self.sats = _sat_ids(self.prns)
        if self.systems is None:
            self.systems = np.array([x[0] for x in self.sats], dtype="<U1")
        if self.isb is None:
            self.isb = np.zeros((len(self.times), 0))
        if self.raim_excluded is None:
            self.raim_excluded = [[] for _ in self.times]

    def enu_errors(self, reference=None) -> np.ndarray:
        """Fix minus ``reference`` (default the header position) in local ENU (m), shape (M, 3)."""
        ref = self.reference_position if reference is None else _vec3(reference, "reference")
        return ecef_to_enu(self.positions, ref)

    def errors_3d(self, reference=None) -> np.ndarray:
        """3-D distance of each fix from ``reference`` (default the header position) (m)."""
        return np.linalg.norm(self.enu_errors(reference), axis=1)

    def save(self, path) -> Path:
        """Write the fixes to a NumPy ``.npz`` file (arrays and JSON only, no pickles).

        :func:`load_solutions` reads it back equal to the original: a solution can be stored
        with a data set and analysed without running the solver again.

        Examples
        --------
        >>> import tempfile
        >>> from mcsensors import datasets
        >>> sol = datasets.load_tlse_2022().fixes["G"]
        >>> with tempfile.TemporaryDirectory() as d:
        ...     again = load_solutions(sol.save(Path(d) / "fixes.npz"))
        >>> bool(np.array_equal(again.positions, sol.positions, equal_nan=True)), again.system_order
        (True, 'G')
        """
        arrays = {}
        for name in _SOLUTION_ARRAYS:
            a = getattr(self, name)
            if a is None:
                continue
            a = np.asarray(a)
            if a.dtype.hasobject:
                raise ValueError(f"PositionSolutions.{name} holds Python objects, which .npz stores only as pickles: "
                                 "keep it numeric or strings")
            arrays[name] = a
        meta = {"format": _SOLUTION_FORMAT, "station": self.station, "week": int(self.week),
                "system_order": self.system_order, "options": self.options,
                "raim_excluded": [list(map(str, x)) for x in self.raim_excluded]}
        path = Path(path)
        np.savez_compressed(path, dop=self.dop.as_array(), meta=np.array(json.dumps(meta, default=_jsonable)),
                            **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


_SOLUTION_FORMAT = "mcsensors.gnss.PositionSolutions/1"
_SOLUTION_ARRAYS = ("times", "positions", "clock_bias", "n_sats", "residuals", "elevation", "azimuth", "used",
                    "prns", "iterations", "reference_position", "sats", "systems", "isb", "chi2")


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"cannot store {type(x).__name__} in a solution file")


def load_solutions(path) -> PositionSolutions:
    """Read fixes written by :meth:`PositionSolutions.save`.

    Examples
    --------
    See :meth:`PositionSolutions.save`.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no solution file {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != _SOLUTION_FORMAT:
                raise KeyError("format")
            arrays = {k: z[k] for k in z.files if k in _SOLUTION_ARRAYS}
            dop = DOP(*np.moveaxis(z["dop"], -1, 0))
    except (KeyError, ValueError, OSError) as e:
        raise ValueError(f"{path} is not a file written by PositionSolutions.save ({e}); "
                         "write one with sol.save(path)") from None
    return PositionSolutions(station=meta["station"], week=meta["week"], dop=dop, options=meta["options"],
                             system_order=meta["system_order"], raim_excluded=meta["raim_excluded"], **arrays)


def _system_groups(ep: EpochData, systems: str | None = None):
    """Group index of each satellite (0: the reference system, the first of ``systems``) and the ISB columns."""
    order = systems or "".join(dict.fromkeys(ep.systems.tolist()))
    groups = np.array([order.index(c) for c in ep.systems], dtype=int)
    return order, groups, (_isb_columns(groups, len(groups)) if len(order) > 1 else None)


def _n_unknowns(mask, isb):
    """Unknowns of each epoch's fix: position, clock, and a bias per extra system present."""
    n = np.full(mask.shape[0], 4)
    if isb is not None:
        n = n + ((mask * 1.0) @ isb > 0).sum(axis=1)
    return n


def _solve_epochs(ep: EpochData, rho_corr_fn, *, elevation_mask_deg, weights, sagnac=True, max_iter=15,
                  tol=1e-4, systems=None):
    """The two-stage batch fix shared by SPP and DGPS.

    1. Every satellite, equal weights, from the Earth's centre: a fix good to tens of metres.
    2. At that fix: elevations, the mask, the corrections ``rho_corr_fn(llh, az, el)`` and
       the weights; iterate again, corrections and weights re-evaluated at each step.

    With several systems the unknowns are position, the receiver clock (in the first
    system's time) and one inter-system bias per further system.
    """
    M, S = ep.pseudorange.shape
    order, groups, isb = _system_groups(ep, systems)
    n_x = 4 + (0 if isb is None else isb.shape[1])
    sat = np.where(np.isfinite(ep.sat_pos), ep.sat_pos, _DUMMY_SAT)  # unused rows: any finite far point
    base = ep.pseudorange + C * ep.sat_clock
    valid = np.isfinite(base)
    rho0 = np.where(valid, base, 0.0)
    enough = valid.sum(axis=1) >= _n_unknowns(valid, isb)
    x, its, _ = _gn_batch(sat, rho0, valid * 1.0, np.zeros((M, n_x)), enough, sagnac=sagnac, max_iter=max_iter,
                          tol=1e-3, isb=isb)

    def geometry(x):
        r = np.linalg.norm(sat - x[:, None, :3], axis=-1)
        rot = sagnac_rotation(sat, r / C) if sagnac else sat
        return r, _az_el_batch(x[:, :3], rot)

    r, (az, el, llh) = geometry(x)
    mask = valid & (el >= np.radians(elevation_mask_deg)) & enough[:, None]
    enough = mask.sum(axis=1) >= _n_unknowns(mask, isb)
    mask &= enough[:, None]
    todo = enough.copy()
    for _ in range(max_iter):
        corr, extra_var = rho_corr_fn(llh, az, el, mask)
        rho = np.where(mask, rho0 - corr, 0.0)
        if weights in ("elevation", "ura"):
            var = 1.0 / elevation_weights(el)
            if extra_var is not None:
                var = var + extra_var
            if weights == "ura":
                var = var + np.nan_to_num(ep.ura, nan=10.0) ** 2
            ww = np.where(mask, 1.0 / var, 0.0)
        else:
            ww = mask.astype(float)
        dx, r, v, u = _gn_step(sat, rho, ww, x, r, todo, sagnac, isb)
        x += dx
        its += todo
        todo &= np.linalg.norm(dx, axis=1) >= tol
        _, (az, el, llh) = geometry(x)
        if not todo.any():
            break
    # residuals and unit vectors at the final estimate (corrections as in the last step)
    _, r, v, u = _gn_step(sat, rho, ww, x, r, np.zeros(M, bool), sagnac, isb)
    R = np.moveaxis(enu_matrix(llh[:, 0], llh[:, 1]), -1, 0)
    u_enu = np.einsum("mij,msj->msi", R, u)
    d, _ = _dop_from_unit(u_enu, mask.astype(float), isb)
    pos = np.where(enough[:, None], x[:, :3], np.nan)
    clk = np.where(enough, x[:, 3], np.nan)
    res = np.where(mask, v, np.nan)
    dd = DOP(*(np.where(enough, a, np.nan) for a in (d.gdop, d.pdop, d.hdop, d.vdop, d.tdop)))
    present = (mask * 1.0) @ isb > 0 if isb is not None else np.zeros((M, 0), bool)
    isb_out = np.where(enough[:, None] & present, x[:, 4:], np.nan)
    extra = dict(order=order, isb=isb_out, weights=ww, rho=rho, x=x, sat=sat, isb_cols=isb)
    return pos, clk, dd, mask, res, az, el, its, extra


def _check_weights_mask(weights, elevation_mask_deg):
    if not (weights is None or (isinstance(weights, str) and weights in ("elevation", "ura"))):
        raise ValueError(f"weights must be 'elevation', 'ura' or None, got {weights!r}")
    if not np.isfinite(elevation_mask_deg) or not 0.0 <= elevation_mask_deg < 90.0:
        raise ValueError(f"elevation_mask_deg must be in [0, 90), got {elevation_mask_deg}")


def _iono_delays(ep: EpochData, llh, az, el, tow):
    """Broadcast ionosphere of every satellite (m) on its own signal.

    GPS and Galileo: GPS's Klobuchar (Galileo's NeQuick-G is not implemented; RTKLIB
    2.4.3 does the same), scaled from L1 by ``(f_L1/f)²``; BeiDou: its own Klobuchar-type
    model with BDSA/BDSB for B1I, scaled by ``(f_B1I/f)²`` (GPS's, scaled, if the file has none).
    """
    lat, lon = llh[:, :1], llh[:, 1:2]
    bds = ep.systems == "C"
    out = np.zeros(az.shape)
    others = ~bds
    if others.any():
        di = klobuchar(ep.alpha, ep.beta, lat, lon, az[:, others], el[:, others], tow)
        out[:, others] = di * (_L1 / ep.frequencies[others]) ** 2
    if bds.any():
        fb1 = FREQUENCIES["C"]["2"]
        if ep.bds_alpha is not None and np.isfinite(ep.bds_alpha).all() and np.isfinite(ep.bds_beta).all():
            di = klobuchar_bds(ep.bds_alpha, ep.bds_beta, lat, lon, az[:, bds], el[:, bds], tow + BDT_MINUS_GPST)
            out[:, bds] = di * (fb1 / ep.frequencies[bds]) ** 2
        else:
            di = klobuchar(ep.alpha, ep.beta, lat, lon, az[:, bds], el[:, bds], tow)
            out[:, bds] = di * (_L1 / ep.frequencies[bds]) ** 2
    return out


def single_point_positions(obs_path, nav_path, *, iono: bool = True, tropo: bool = True,
                           elevation_mask_deg: float = 15.0, weights="elevation", code=None,
                           sagnac: bool = True, systems: str | None = None, raim: bool = False,
                           raim_sigma: float = 3.0, alpha: float = 1e-3) -> PositionSolutions:
    """Single-point positioning (SPP) of every epoch of a RINEX observation file, one or several systems.

    Per epoch: satellite positions and clocks at transmission from the broadcast
    ephemeris (:func:`prepare_epochs`), the pseudorange corrected for the
    satellite clock (with relativity and the group delay: ``T_GD``, BeiDou's
    ``T_GD1``, Galileo's ``BGD``), the broadcast ionosphere (GPS Klobuchar; BeiDou's
    own coefficients for BeiDou) and the Saastamoinen troposphere,
    satellites below the elevation mask dropped, and the weighted Gauss–Newton
    fix with the Earth rotation applied in the iteration. All epochs are solved
    together (vectorised), which is what makes it fast.

    With several systems (``systems="GC"``, ``"GEC"``, …) the unknowns are the
    position, one receiver clock (in the first system's time) and one
    inter-system bias per further system: each system's time scale and the
    receiver's hardware delays for its signals differ by tens of nanoseconds.

    Parameters
    ----------
    obs_path : path or RinexObservations
    nav_path : path or BroadcastEphemerides
    iono, tropo : bool, default True
        Apply the broadcast ionosphere / Saastamoinen corrections.
    elevation_mask_deg : float, default 15
    weights : "elevation", "ura" or None
        ``"elevation"``: :func:`elevation_weights` with the residual ionosphere error
        (half the modelled delay) as extra variance when ``iono``; ``"ura"``: the same
        plus the square of each ephemeris' broadcast accuracy (URA / SISA, m): the
        orbit and clock error, which does not shrink at high elevation (RTKLIB weights
        this way); None: equal weights.
    code : str or dict, optional
        Code observable(s), see :func:`prepare_epochs` (RINEX 2 default ``"C1"``; RINEX 3
        ``{"G": "C1C", "C": "C2I", "E": "C1X"}``).
    sagnac : bool, default True
    systems : str, optional
        ``"G"`` (default), ``"C"``, ``"E"``, ``"GC"``, ``"GE"``, ``"GEC"``, …
    raim : bool, default False
        Receiver autonomous integrity monitoring across all systems: where an epoch
        fails the χ² test of the residuals (``σ = raim_sigma`` m, false-alarm
        probability ``alpha``) and has redundancy to spare, the one satellite (of any
        system) whose removal passes the test is excluded (``.raim_excluded``).

    Returns
    -------
    PositionSolutions
        ``.times``, ``.positions`` (M, 3) ECEF, ``.clock_bias``, ``.isb``, ``.dop``, ``.n_sats``, …

    Examples
    --------
    >>> from mcsensors import datasets
    >>> ds = datasets.load_geonet_2005()
    >>> sol = single_point_positions(ds.obs["0759"], ds.nav["0759"])
    >>> sol.positions.shape, int(sol.n_sats[0]), bool(np.median(sol.errors_3d()) < 1.0)
    ((120, 3), 7, True)

    GPS, Galileo and BeiDou together on a RINEX 3 file:

    >>> tl = datasets.load_tlse_2022()
    >>> sol = single_point_positions(tl.obs, tl.nav, systems="GEC")
    >>> sol.system_order, sol.isb.shape, int(np.median(sol.n_sats)), bool(np.median(sol.errors_3d(tl.reference_position)) < 2.0)
    ('GEC', (120, 2), 18, True)
    """
    _check_weights_mask(weights, elevation_mask_deg)
    obs_ = _obs_for(obs_path, systems, code)
    order = _parse_systems(systems, obs_)
    ep = prepare_epochs(obs_, nav_path, code=code, systems=order)
    if iono and not (np.isfinite(ep.alpha).all() and np.isfinite(ep.beta).all()):
        raise ValueError("the navigation file has no ION ALPHA / ION BETA: call with iono=False")
    tow = ep.tow[:, None]

    def corr(llh, az, el, mask):
        c = np.zeros(az.shape)
        var = None
        if iono:
            di = _iono_delays(ep, llh, az, el, tow)
            c = c + di
            var = (0.5 * di) ** 2
        if tropo:
            c = c + saastamoinen(llh[:, :1], llh[:, 2:3], el)
        return c, var

    pos, clk, d, mask, res, az, el, its, ex = _solve_epochs(ep, corr, elevation_mask_deg=elevation_mask_deg,
                                                            weights=weights, sagnac=sagnac, systems=order)
    isb_out = ex["isb"]
    n_unk = _n_unknowns(mask, ex["isb_cols"])
    dof = mask.sum(axis=1) - n_unk
    chi2 = np.where(dof > 0, np.nansum(np.where(mask, res, 0.0) ** 2, axis=1) / raim_sigma**2, np.nan)
    excluded = [[] for _ in ep.tow]
    if raim:
        pos, clk, isb_out, d, mask, res, chi2, excluded = _raim_batch(
            ep, ex, pos, clk, isb_out, d, mask, res, chi2, dof, az, el, raim_sigma, alpha, sagnac)
    return PositionSolutions(station=ep.station, week=ep.week, times=ep.tow, positions=pos, clock_bias=clk,
                             dop=d, n_sats=mask.sum(axis=1), residuals=res, elevation=el, azimuth=az,
                             used=mask, prns=ep.prns, iterations=its, reference_position=ep.reference_position,
                             options=dict(method="spp", iono=iono, tropo=tropo, code=ep.code, codes=ep.codes,
                                          elevation_mask_deg=elevation_mask_deg, weights=weights, systems=order,
                                          raim=raim),
                             sats=ep.sats, systems=ep.systems, system_order=order, isb=isb_out,
                             raim_excluded=excluded, chi2=chi2)


def _raim_batch(ep, ex, pos, clk, isb_out, d, mask, res, chi2, dof, az, el, sigma, alpha, sagnac):
    """Exclude, in each epoch failing the χ² test, the one satellite whose removal passes it (vectorised).

    Every (failing epoch, candidate satellite) pair is one row of a batch solved
    together, with the corrected pseudoranges and weights of the final fix.
    """
    thr = np.array([_chi2_threshold(int(k), alpha) if k > 0 else np.nan for k in dof])
    # one satellite out still leaves at least one degree of freedom
    fail = np.flatnonzero((dof >= 2) & (chi2 > thr))
    excluded = [[] for _ in ep.tow]
    if fail.size == 0:
        return pos, clk, isb_out, d, mask, res, chi2, excluded
    isb = ex["isb_cols"]
    rows_m, rows_s = [], []
    for m in fail:
        for s_ in np.flatnonzero(mask[m]):
            rows_m.append(m)
            rows_s.append(s_)
    rows_m, rows_s = np.array(rows_m), np.array(rows_s)
    w = ex["weights"][rows_m].copy()
    w[np.arange(len(rows_m)), rows_s] = 0.0
    mk = mask[rows_m].copy()
    mk[np.arange(len(rows_m)), rows_s] = False
    sat, rho, x0 = ex["sat"][rows_m], ex["rho"][rows_m], ex["x"][rows_m]
    ok = mk.sum(axis=1) >= _n_unknowns(mk, isb)
    x, _, conv = _gn_batch(sat, rho, w, x0, ok, sagnac=sagnac, max_iter=10, tol=1e-4, isb=isb)
    r = np.linalg.norm(sat - x[:, None, :3], axis=-1)
    _, r, v, u = _gn_step(sat, rho, w, x, r, np.zeros(len(x), bool), sagnac, isb)
    c2 = np.sum(np.where(mk, v, 0.0) ** 2, axis=1) / sigma**2
    dof2 = mk.sum(axis=1) - _n_unknowns(mk, isb)
    thr2 = np.array([_chi2_threshold(int(k), alpha) if k > 0 else np.nan for k in dof2])
    good = ok & conv & (c2 <= thr2)
    pos, clk, isb_out, mask, res, chi2 = pos.copy(), clk.copy(), isb_out.copy(), mask.copy(), res.copy(), chi2.copy()
    dop_arr = np.stack([d.gdop, d.pdop, d.hdop, d.vdop, d.tdop], axis=-1)
    for m in fail:
        cand = np.flatnonzero((rows_m == m) & good)
        if cand.size == 0:
            continue
        best = cand[np.argmin(c2[cand])]
        pos[m], clk[m] = x[best, :3], x[best, 3]
        if isb is not None:
            isb_out[m] = np.where(((mk[best] * 1.0) @ isb) > 0, x[best, 4:], np.nan)
        mask[m] = mk[best]
        res[m] = np.where(mk[best], v[best], np.nan)
        chi2[m] = c2[best]
        excluded[m] = [str(ep.sats[rows_s[best]])]
        llh = ecef_to_geodetic(x[best, :3])
        R = enu_matrix(llh[0], llh[1])
        dd, _ = _dop_from_unit(u[best] @ R.T, mk[best] * 1.0, isb)
        dop_arr[m] = dd.as_array()
    d = DOP(*(dop_arr[:, k] for k in range(5)))
    return pos, clk, isb_out, d, mask, res, chi2, excluded


# ---- DGPS ------------------------------------------------------------------------------------------------

@dataclass
class PseudorangeCorrections:
    """Pseudorange corrections of a base station: ``PRC = ρ_model − ρ_measured`` per epoch and satellite.

    ``prc[m, s]`` (m) is what to *add* to a user's pseudorange (corrected for
    the satellite clock) of satellite ``prns[s]`` at time ``times[m]``. It holds
    everything the base's known position does not explain: the satellite
    orbit and clock errors of the broadcast ephemeris, the ionosphere and the
    troposphere (minus their models, if ``iono``/``tropo``), and ``−b_base``, the
    base receiver's clock bias, common to all satellites of an epoch. ``clock``
    is an estimate of that common part (weighted mean), for plotting ``prc + clock``.
    """

    station: str
    week: int
    times: np.ndarray
    prns: np.ndarray
    prc: np.ndarray
    clock: np.ndarray
    elevation: np.ndarray
    base_position: np.ndarray
    iono: bool
    tropo: bool
    sats: np.ndarray = None


def pseudorange_corrections(base_obs, nav, base_position=None, *, elevation_mask_deg: float = 5.0,
                            iono: bool = False, tropo: bool = True, code: str = "C1") -> PseudorangeCorrections:
    """Per-satellite, per-epoch pseudorange corrections at a base station of known position.

    Parameters
    ----------
    base_obs : path or RinexObservations
    nav : path or BroadcastEphemerides
    base_position : array_like, shape (3,), optional
        The base's known ECEF position (m); default the header's APPROX POSITION XYZ.
    elevation_mask_deg : float
        Corrections below it are NaN.
    iono, tropo : bool
        Remove the Klobuchar / Saastamoinen model from the correction (the user
        then applies the same model at its own position). The default keeps the
        ionosphere in the correction (it is nearly common over a few km) and
        models the troposphere (which depends on height).

    Examples
    --------
    >>> from mcsensors import datasets
    >>> ds = datasets.load_geonet_2005()
    >>> prc = pseudorange_corrections(ds.obs["0759"], ds.nav["0759"])
    >>> prc.prc.shape, bool(np.nanmax(np.abs(prc.prc + prc.clock[:, None])) < 20.0)
    ((120, 11), True)
    """
    ep = prepare_epochs(base_obs, nav, code=code)
    pos = ep.reference_position if base_position is None else _vec3(base_position, "base_position")
    if not np.isfinite(pos).all() or np.linalg.norm(pos) < 6.0e6:
        raise ValueError(f"the base position {pos} is not near the Earth's surface; pass base_position")
    sat = np.where(np.isfinite(ep.sat_pos), ep.sat_pos, _DUMMY_SAT)  # unused rows: any finite far point
    r, rot = _geometric_range(sat, pos, sagnac=True, iters=3)
    az, el = azimuth_elevation(pos, rot.reshape(-1, 3))
    az, el = az.reshape(r.shape), el.reshape(r.shape)
    llh = ecef_to_geodetic(pos)
    model = r.copy()
    if tropo:
        model += saastamoinen(llh[0], llh[2], el)
    if iono:
        model += klobuchar(ep.alpha, ep.beta, llh[0], llh[1], az, el, ep.tow[:, None])
    prc = model - (ep.pseudorange + C * ep.sat_clock)
    prc[el < np.radians(elevation_mask_deg)] = np.nan
    with np.errstate(all="ignore"):
        wgt = np.where(np.isfinite(prc), elevation_weights(el), 0.0)
        clock = -np.nansum(np.nan_to_num(prc) * wgt, axis=1) / wgt.sum(axis=1)
    return PseudorangeCorrections(station=ep.station, week=ep.week, times=ep.tow, prns=ep.prns, prc=prc,
                                  clock=clock, elevation=el, base_position=pos, iono=iono, tropo=tropo,
                                  sats=ep.sats)


def dgps_positions(rover_obs, base_obs, nav, *, base_position=None, elevation_mask_deg: float = 15.0,
                   iono: bool = False, tropo: bool = True, weights="elevation", code: str = "C1",
                   max_time_offset: float = 0.5) -> PositionSolutions:
    """Code DGPS: the rover's fixes with the base station's pseudorange corrections.

    For each rover epoch the base epoch at the same nominal time (within
    ``max_time_offset`` s) is used; each satellite seen by both gets the base's
    correction (:func:`pseudorange_corrections`) added to its pseudorange. What
    the two stations share cancels: the broadcast orbit and clock errors and,
    over a short baseline, nearly all of the ionosphere and troposphere. The
    base's clock bias enters every correction equally and is absorbed by the
    rover's clock estimate (``clock_bias`` is then relative to the base).

    Parameters
    ----------
    rover_obs, base_obs : path or RinexObservations
    nav : path or BroadcastEphemerides
        One navigation file for both (the same broadcast ephemeris must be used at both ends).
    base_position : array_like, shape (3,), optional
        Known base position; default the base header's position.
    elevation_mask_deg, iono, tropo, weights, code
        As in :func:`single_point_positions` and :func:`pseudorange_corrections`.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> ds = datasets.load_geonet_2005()
    >>> sol = dgps_positions(ds.obs["3040"], ds.obs["0759"], ds.nav["0759"])
    >>> bool(np.median(sol.errors_3d()) < 1.0), sol.options["base"]
    (True, '0759')
    """
    _check_weights_mask(weights, elevation_mask_deg)
    nav = _as_nav(nav)
    rover = _as_obs(rover_obs)
    base = _as_obs(base_obs)
    ep = prepare_epochs(rover, nav, code=code)
    prc = pseudorange_corrections(base, nav, base_position, elevation_mask_deg=0.0, iono=iono, tropo=tropo,
                                  code=code)
    dt = np.abs(ep.tow[:, None] - prc.times[None, :])
    j = np.argmin(dt, axis=1)
    has_base = dt[np.arange(len(j)), j] <= max_time_offset
    if not has_base.any():
        raise ValueError(f"no epoch of the base {prc.station} is within {max_time_offset} s of an epoch of the "
                         f"rover {ep.station}: are the two files from the same session?")
    col = {p: k for k, p in enumerate(_sat_ids(prc.prns) if prc.sats is None else prc.sats)}
    prc_r = np.full(ep.pseudorange.shape, np.nan)
    for s, p in enumerate(ep.sats):
        if p in col:
            prc_r[:, s] = np.where(has_base, prc.prc[j, col[p]], np.nan)
    ep.pseudorange = ep.pseudorange + prc_r         # NaN where the base has no correction
    tow = ep.tow[:, None]

    def corr(llh, az, el, mask):
        c = np.zeros(az.shape)
        if tropo:
            c = c + saastamoinen(llh[:, :1], llh[:, 2:3], el)
        if iono:
            c = c + klobuchar(ep.alpha, ep.beta, llh[:, :1], llh[:, 1:2], az, el, tow)
        return c, None

    pos, clk, d, mask, res, az, el, its, _ = _solve_epochs(ep, corr, elevation_mask_deg=elevation_mask_deg,
                                                           weights=weights)
    return PositionSolutions(station=ep.station, week=ep.week, times=ep.tow, positions=pos, clock_bias=clk,
                             dop=d, n_sats=mask.sum(axis=1), residuals=res, elevation=el, azimuth=az,
                             used=mask, prns=ep.prns, iterations=its, reference_position=ep.reference_position,
                             options=dict(method="dgps", base=prc.station, base_position=prc.base_position,
                                          iono=iono, tropo=tropo, code=code,
                                          elevation_mask_deg=elevation_mask_deg, weights=weights))


# ---- the measurement model ----------------------------------------------------------------------------

@dataclass(frozen=True)
class GpsGrade:
    """Parameters of ``ᵉp_GPS = ᵉp + b_p + n_p``, ``ḃ_p = n_{b_p}`` for one kind of receiver.

    ``noise_std``: standard deviation of ``n_p`` per sample, NED (m);
    ``bias_density``: density of the random walk ``n_{b_p}`` (m/√s), NED;
    ``bias0_std``: spread of the initial bias (m), NED; ``rate_hz``: update rate.
    Typical orders of magnitude for illustration, not a datasheet.
    """

    name: str
    noise_std: tuple
    bias_density: tuple
    bias0_std: tuple
    rate_hz: float
    note: str = ""


#: Presets of the measurement model (illustrative values, metres, NED axes).
GRADES = {
    "C/A": GpsGrade("C/A", (0.6, 0.6, 1.2), (0.03, 0.03, 0.06), (1.5, 1.5, 3.0), 5.0,
                    "single-frequency C/A-code receiver with broadcast corrections (consumer modules, 5-10 Hz)"),
    "P": GpsGrade("P", (0.3, 0.3, 0.6), (0.015, 0.015, 0.03), (0.8, 0.8, 1.5), 1.0,
                  "dual-frequency P-code (ionosphere-free) receiver, 1 Hz"),
    "DGPS": GpsGrade("DGPS", (0.3, 0.3, 0.6), (0.005, 0.005, 0.01), (0.3, 0.3, 0.6), 1.0,
                     "code DGPS with a base a few km away, corrections at 1 Hz"),
    "RTK": GpsGrade("RTK", (0.01, 0.01, 0.02), (5e-4, 5e-4, 1e-3), (0.01, 0.01, 0.02), 10.0,
                    "carrier-phase RTK with fixed ambiguities, 10 Hz"),
}


@dataclass
class Measurement:
    """Simulated GPS output ``ᵉp_GPS = ᵉp + b_p + n_p`` at the receiver's update times."""

    t: np.ndarray
    p_gps: np.ndarray
    p_true: np.ndarray
    bias: np.ndarray
    grade: GpsGrade


def measure(t, p, grade="C/A", *, rng: np.random.Generator, bias0=None, rate_hz: float | None = None) -> Measurement:
    """The lecture's GPS measurement model ``ᵉp_GPS = ᵉp + b_p + n_p`` with ``ḃ_p = n_{b_p}``.

    The true trajectory ``p(t)`` (NED, m) is sampled at the receiver's update
    rate (linear interpolation), then a random-walk bias and white noise are
    added with the parameters of ``grade``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times of the true trajectory (s), increasing.
    p : array_like, shape (N, 3)
        True positions ``ᵉp`` (NED, m).
    grade : str or GpsGrade
        ``"C/A"``, ``"P"``, ``"DGPS"``, ``"RTK"`` (see :data:`GRADES`) or your own.
    rng : numpy.random.Generator
    bias0 : array_like, shape (3,), optional
        Initial bias; default drawn with the grade's ``bias0_std``.
    rate_hz : float, optional
        Override the grade's update rate.

    Examples
    --------
    >>> t = np.linspace(0.0, 60.0, 6001)
    >>> p = np.c_[t, 0 * t, -10 + 0 * t]
    >>> m = measure(t, p, "RTK", rng=np.random.default_rng(0))
    >>> len(m.t), bool(np.abs(m.p_gps - m.p_true).max() < 0.2)
    (601, True)
    """
    g = GRADES[grade] if isinstance(grade, str) and grade in GRADES else grade
    if not isinstance(g, GpsGrade):
        raise ValueError(f"grade must be one of {', '.join(GRADES)} or a GpsGrade, got {grade!r}")
    t = np.asarray(t, dtype=float)
    p = np.asarray(p, dtype=float)
    if t.ndim != 1 or p.shape != (len(t), 3):
        raise ValueError(f"t must have shape (N,) and p shape (N, 3); got {t.shape} and {p.shape}")
    if len(t) < 2 or not np.all(np.diff(t) > 0) or not (np.isfinite(t).all() and np.isfinite(p).all()):
        raise ValueError("t must be at least 2 increasing finite times and p finite")
    rate = g.rate_hz if rate_hz is None else float(rate_hz)
    if not rate > 0:
        raise ValueError(f"the update rate must be positive, got {rate}")
    dt = 1.0 / rate
    tg = np.arange(t[0], t[-1] + 1e-9, dt)
    pt = np.column_stack([np.interp(tg, t, p[:, k]) for k in range(3)])
    if bias0 is None:
        if not isinstance(rng, np.random.Generator):
            raise ValueError("rng must be a numpy.random.Generator, e.g. np.random.default_rng(0)")
        bias0 = np.asarray(g.bias0_std) * rng.standard_normal(3)
    from . import noise     # (here: it imports scipy.signal, seconds that positioning does not need)

    bias = noise.random_walk(len(tg), np.asarray(g.bias_density), dt, rng=rng, x0=bias0)
    # white_noise takes a density: per-sample std = density / sqrt(dt)
    n_p = noise.white_noise(len(tg), np.asarray(g.noise_std) * np.sqrt(dt), dt, rng=rng)
    return Measurement(t=tg, p_gps=pt + bias + n_p, p_true=pt, bias=bias, grade=g)


# ---- command line ----------------------------------------------------------------------------------------

def _format_positions(sol: PositionSolutions, header: str) -> str:
    """Fixes as text, one line per epoch with a fix, in the layout of RTKLIB's ``xyz`` output (GPST)."""
    t = np.datetime64("1980-01-06T00:00:00", "ns") + np.timedelta64(int(sol.week) * 7, "D") \
        + np.round(sol.times * 1e9).astype("int64").astype("timedelta64[ns]")
    stamps = np.datetime_as_string(t, unit="ms")
    ok = np.isfinite(sol.positions[:, 0])
    lines = [f"% {header}",
             f"% {'GPST':<23s} {'x-ecef(m)':>14s} {'y-ecef(m)':>14s} {'z-ecef(m)':>14s} {'ns':>3s} {'pdop':>6s}"]
    for m in np.flatnonzero(ok):
        x, y, z = sol.positions[m]
        lines.append(f"{stamps[m].replace('-', '/').replace('T', ' ')} {x:14.4f} {y:14.4f} {z:14.4f} "
                     f"{int(sol.n_sats[m]):3d} {sol.dop.pdop[m]:6.2f}")
    return "\n".join(lines) + "\n"


_USAGE = """usage: python -m mcsensors.gnss spp OBS NAV [--systems G] [--weights elevation|ura|none] [--mask 15]
                                  [--no-iono] [--no-tropo] [--raim] [-o FILE]

Single-point positioning of RINEX files (mcsensors.gnss.single_point_positions): one line per epoch
with a fix (GPST, ECEF x y z in m, satellites used, PDOP), on standard output or in FILE.

  OBS               RINEX observation file (2.1x, 3.0x, 4.0x; plain, gzip, zip, Hatanaka)
  NAV               RINEX navigation file of the same day
  --systems G       systems to use: G, C, E, GC, GEC, ... (default G)
  --weights W       elevation (default), ura (also the broadcast accuracy, as RTKLIB), none
  --mask DEG        elevation mask in degrees (default 15)
  --no-iono         no broadcast ionosphere correction
  --no-tropo        no Saastamoinen troposphere correction
  --raim            exclude one faulty satellite per epoch (chi-square test)
  -o, --output FILE write the fixes to FILE
"""


def _spp_arguments(argv: list) -> dict:
    """The options of ``spp`` (a small parser: argparse alone takes longer to import and set up than a fix)."""
    opts = dict(systems="G", weights="elevation", mask=15.0, iono=True, tropo=True, raim=False, output=None)
    files = []
    flags = {"--no-iono": ("iono", False), "--no-tropo": ("tropo", False), "--raim": ("raim", True)}
    valued = {"--systems": "systems", "--weights": "weights", "--mask": "mask", "-o": "output", "--output": "output"}
    k = 0
    while k < len(argv):
        a = argv[k]
        name, eq, value = a.partition("=") if a.startswith("--") else (a, "", "")
        if name in flags and not eq:
            opts[flags[name][0]] = flags[name][1]
        elif name in valued:
            if not eq:
                if k + 1 >= len(argv):
                    raise ValueError(f"{name} needs a value")
                k += 1
                value = argv[k]
            opts[valued[name]] = value
        elif a.startswith("-") and a != "-":
            raise ValueError(f"unknown option {a}")
        else:
            files.append(a)
        k += 1
    if len(files) != 2:
        raise ValueError(f"spp takes an observation file and a navigation file, got {len(files)} file names")
    if opts["weights"] not in ("elevation", "ura", "none"):
        raise ValueError(f"--weights must be elevation, ura or none, got {opts['weights']!r}")
    try:
        opts["mask"] = float(opts["mask"])
    except ValueError:
        raise ValueError(f"--mask must be a number of degrees, got {opts['mask']!r}") from None
    opts["obs"], opts["nav"] = files
    return opts


def _main(argv=None) -> int:
    """``python -m mcsensors.gnss spp OBS NAV [--systems GEC] …``: the fixes of a RINEX file, as a program.

    The whole-process counterpart of RTKLIB's ``rnx2rtkp`` (``benchmarks/bench_gnss.py`` times
    the two on the same files): reads the files, runs :func:`single_point_positions` and
    writes one line per epoch (standard output, or ``-o FILE``). Returns the exit status:
    0, or 2 with the message on standard error when the arguments or the input are refused.
    """
    import sys

    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help") or "-h" in argv[1:] or "--help" in argv[1:]:
        sys.stdout.write(_USAGE)
        return 0 if argv else 2
    try:
        if argv[0] != "spp":
            raise ValueError(f"unknown command {argv[0]!r}: the command is spp")
        a = _spp_arguments(argv[1:])
        weights = None if a["weights"] == "none" else a["weights"]
        sol = single_point_positions(a["obs"], a["nav"], systems=a["systems"], weights=weights,
                                     elevation_mask_deg=a["mask"], iono=a["iono"], tropo=a["tropo"], raim=a["raim"])
    except (ValueError, FileNotFoundError) as e:
        sys.stderr.write(f"python -m mcsensors.gnss spp: {e}\n(python -m mcsensors.gnss --help for the options)\n")
        return 2
    header = (f"mcsensors.gnss spp {Path(a['obs']).name} {Path(a['nav']).name}: station {sol.station}, "
              f"systems {sol.system_order}, weights {a['weights']}, mask {a['mask']:g} deg, "
              f"iono {a['iono']}, tropo {a['tropo']}, raim {a['raim']}")
    text = _format_positions(sol, header)
    if a["output"]:
        Path(a["output"]).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
