"""The Earth's field: a dipole-like direction for simulations and the World Magnetic Model."""

from __future__ import annotations

import datetime
import functools
import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["EARTH_FIELD_UT", "EARTH_FIELD_GA", "earth_field", "HorizontalFieldWarning", "GeomagneticField",
           "geomagnetic_field"]

#: The Earth's field strength at the surface, about 22 to 67 µT (0.22 to 0.67 gauss) anywhere on Earth.
EARTH_FIELD_UT = (22.0, 67.0)
EARTH_FIELD_GA = (0.22, 0.67)


def earth_field(strength: float = 1.0, inclination: float = 0.0, declination: float = 0.0) -> np.ndarray:
    """The Earth's field in NED: ``F [cos I cos D, cos I sin D, sin I]``.

    ``inclination`` ``I`` (rad) is positive when the field points down (northern
    hemisphere), ``declination`` ``D`` (rad) from true north to magnetic north,
    positive east.

    Examples
    --------
    >>> np.round(earth_field(1.0, np.deg2rad(60.0), 0.0), 3)   # Beijing-like dip, no declination
    array([0.5  , 0.   , 0.866])
    """
    return strength * np.array([np.cos(inclination) * np.cos(declination),
                                np.cos(inclination) * np.sin(declination), np.sin(inclination)])


class HorizontalFieldWarning(UserWarning):
    """The horizontal field is weak (near a magnetic pole): a compass heading is unreliable there."""


@dataclass(frozen=True)
class GeomagneticField:
    """The Earth's main field at one place and time, from the World Magnetic Model.

    Attributes
    ----------
    vector : ndarray, shape (3,)
        ``ᵉm`` in NED (T): north ``X``, east ``Y``, down ``Z``.
    declination : float
        ``D`` (rad), from true north to magnetic north, positive east.
    inclination : float
        ``I`` (rad), positive when the field points down.
    intensity : float
        ``F = ‖ᵉm‖`` (T).
    horizontal : float
        ``H = F cos I`` (T): what a level compass senses.
    declination_uncertainty : float
        One standard error of ``D`` (rad) from the model's published error
        model; it grows as ``H`` shrinks.
    model : str
        The model and its epoch, e.g. ``"WMM-2025"``.
    year : float
        The decimal year the field was computed for.
    """

    vector: np.ndarray
    declination: float
    inclination: float
    intensity: float
    horizontal: float
    declination_uncertainty: float
    model: str
    year: float


#: The World Magnetic Model's horizontal-field limits (T): below ``H_BLACKOUT`` a compass is
#: unusable, below ``H_CAUTION`` its heading is degraded.
H_BLACKOUT, H_CAUTION = 2000e-9, 6000e-9
_WMM_YEARS = (2015.0, 2030.0)


def _decimal_year(date) -> float:
    """A decimal year from a float, a ``datetime``/``date``, a ``numpy.datetime64`` or an ISO string."""
    if isinstance(date, (int, float, np.integer, np.floating)) and not isinstance(date, bool):
        return float(date)
    if isinstance(date, str):
        try:
            date = datetime.datetime.fromisoformat(date)
        except ValueError:
            raise ValueError(f"date {date!r} is not an ISO date such as '2026-10-01'") from None
    if isinstance(date, np.datetime64):
        date = date.astype("datetime64[us]").item()
    if isinstance(date, datetime.date) and not isinstance(date, datetime.datetime):
        date = datetime.datetime(date.year, date.month, date.day)
    if not isinstance(date, datetime.datetime):
        raise TypeError("date must be a decimal year, a datetime.date/datetime, a numpy.datetime64 "
                        f"or an ISO string, got {type(date).__name__}")
    date = date.replace(tzinfo=None)
    start = datetime.datetime(date.year, 1, 1)
    length = datetime.datetime(date.year + 1, 1, 1) - start
    return date.year + (date - start) / length


@functools.lru_cache(maxsize=None)
def _world_magnetic_model(year: int):
    """The WMM whose five-year span holds ``year``, its coefficients loaded once (a map needs thousands of points)."""
    from pygeomag import GeoMag   # imported here: only geomagnetic_field needs it

    return GeoMag(base_year=year)


def geomagnetic_field(lat: float, lon: float, height: float = 0.0, *, date) -> GeomagneticField:
    """The Earth's main field ``ᵉm`` at a place and date: declination, inclination, intensity.

    Evaluates the World Magnetic Model (NOAA/NCEI and BGS; WMM-2015 to WMM-2025,
    2015.0 to 2030.0) through :mod:`pygeomag`. The model describes the field of
    the Earth's core only: local anomalies (iron in the ground, buildings, the
    vehicle itself) are not in it, so a calibrated compass can still disagree
    with it by a degree or more.

    Parameters
    ----------
    lat, lon : float
        Geodetic latitude and longitude (rad), WGS-84, as :func:`mcsensors.gnss.ecef_to_geodetic`
        returns them.
    height : float
        Height above the WGS-84 ellipsoid (m), −1 km to 850 km.
    date : float, str, datetime.date, datetime.datetime or numpy.datetime64
        When: a decimal year (``2026.75``) or a date (``"2026-10-01"``). Required,
        because the field drifts (in Beijing ``D`` moves about 0.07°, 4′, a year) and a
        fixed date keeps a notebook's numbers reproducible.

    Returns
    -------
    GeomagneticField
        ``vector`` feeds :func:`measure`; ``declination`` feeds :func:`heading`.

    Raises
    ------
    ValueError
        For a latitude or longitude out of range (a common cause: degrees where
        radians are expected), a height out of the model's range, or a date the
        shipped models do not cover.

    Warns
    -----
    HorizontalFieldWarning
        Where the horizontal field is below 6000 nT (the model's caution zone,
        near the magnetic poles): there a compass heading is unreliable.

    Examples
    --------
    NOAA's published WMM-2025 test point (2025.0, 80° N, 0° E, sea level):

    >>> g = geomagnetic_field(np.deg2rad(80.0), 0.0, 0.0, date=2025.0)
    >>> np.round(g.vector * 1e9, 1)                     # nT
    array([ 6521.6,   145.9, 54791.5])
    >>> round(float(np.rad2deg(g.declination)), 2), round(float(np.rad2deg(g.inclination)), 2)
    (1.28, 83.21)

    Beihang University on 1 October 2026:

    >>> g = geomagnetic_field(np.deg2rad(39.98), np.deg2rad(116.35), 50.0, date="2026-10-01")
    >>> round(float(np.rad2deg(g.declination)), 1), round(g.intensity * 1e6, 1), g.model
    (-7.6, 55.0, 'WMM-2025')
    """
    values = {"lat": lat, "lon": lon, "height": height}
    for name, v in values.items():
        if np.ndim(v) != 0:
            raise ValueError(f"{name} must be one number (one place at a time), got shape {np.shape(v)}")
        if not np.isfinite(float(v)):
            raise ValueError(f"{name} is {v}: it must be finite")
    lat, lon, height = float(lat), float(lon), float(height)
    if abs(lat) > np.pi / 2:
        raise ValueError(f"latitude {lat} is outside ±π/2: latitude is in radians "
                         f"(did you pass degrees? use np.deg2rad({lat}))")
    if abs(lon) > 2 * np.pi:
        raise ValueError(f"longitude {lon} is outside ±2π: longitude is in radians "
                         f"(did you pass degrees? use np.deg2rad({lon}))")
    if not -1e3 <= height <= 850e3:
        raise ValueError(f"height {height} m is outside the model's range, −1 km to 850 km above the ellipsoid")
    year = _decimal_year(date)
    if not _WMM_YEARS[0] <= year < _WMM_YEARS[1]:
        raise ValueError(f"date {year:.2f} is outside the World Magnetic Models shipped with pygeomag "
                         f"({_WMM_YEARS[0]:.0f}.0 to {_WMM_YEARS[1]:.0f}.0); for other dates use the IGRF")
    wmm = _world_magnetic_model(int(year))
    lon_deg = (np.rad2deg(lon) + 180.0) % 360.0 - 180.0
    r = wmm.calculate(glat=np.rad2deg(lat), glon=lon_deg, alt=height / 1e3, time=year)
    h = r.h * 1e-9
    if h < H_CAUTION:
        zone, limit = ("blackout", H_BLACKOUT) if h < H_BLACKOUT else ("caution", H_CAUTION)
        warnings.warn(f"the horizontal field here is {r.h:.0f} nT, in the model's {zone} zone "
                      f"(below {limit * 1e9:.0f} nT): a compass heading is unreliable this close "
                      "to a magnetic pole",
                      HorizontalFieldWarning, stacklevel=2)
    return GeomagneticField(
        vector=np.array([r.x, r.y, r.z]) * 1e-9,
        declination=float(np.deg2rad(r.d)),
        inclination=float(np.deg2rad(r.i)),
        intensity=r.f * 1e-9,
        horizontal=h,
        declination_uncertainty=float(np.deg2rad(r.calculate_uncertainty().d)),
        model=wmm.model,
        year=year,
    )
