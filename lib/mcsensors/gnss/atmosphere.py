"""The broadcast ionosphere (Klobuchar, BeiDou's Klobuchar-type model) and the Saastamoinen troposphere.
"""

from __future__ import annotations

import numpy as np

from .._compat import keyword_only
from ._constants import C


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


@keyword_only(3)
def saastamoinen(lat, height, elevation, *, humidity: float = 0.7) -> np.ndarray:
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
