"""The pseudorange model, simulated constellations and the GPS measurement model
``ᵉp_GPS = ᵉp + b_p + n_p`` (lecture section 7).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import validation
from .._compat import keyword_only
from ..results import ShortRepr
from ._constants import C, GPS_ORBIT_RADIUS, OMEGA_E
from .coordinates import _enu_matrix_of, azimuth_elevation, geodetic_to_ecef  # noqa: F401 (also the examples)


def _rows3(x, name: str, min_rows: int = 1) -> np.ndarray:
    """Satellite positions ``(N, 3)``, finite, or a ``ValueError`` in the words of a fix.

    Not :func:`mcsensors.validation.samples`: its message speaks of calibration samples, and
    these rows are ECEF positions in metres (the message says so).
    """
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3) (one ECEF position per row, metres), got {a.shape}")
    if len(a) < min_rows:
        raise ValueError(f"{name} needs at least {min_rows} rows, got {len(a)}")
    if not np.isfinite(a).all():
        bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
        raise ValueError(f"{name} contains NaN or inf in rows {bad.tolist()}")
    return a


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


@keyword_only(2)
def pseudorange(sat_pos, receiver_pos, *, clock_bias: float = 0.0, sat_clock=0.0, iono=0.0, tropo=0.0,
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
    rx = validation.vector(receiver_pos, "receiver_pos", what="one ECEF position")
    r, _ = _geometric_range(sat, rx, sagnac)
    return r + clock_bias - C * np.asarray(sat_clock, float) + np.asarray(iono, float) + np.asarray(tropo, float)


# ---- simulated constellations -------------------------------------------------------------------

@keyword_only(3)
def satellites_from_sky(receiver_pos, azimuth, elevation, *, radius: float = GPS_ORBIT_RADIUS) -> np.ndarray:
    """ECEF positions of satellites on a sphere of ``radius`` seen at ``azimuth``, ``elevation`` (rad).

    Examples
    --------
    >>> rx = geodetic_to_ecef([0.0, 0.0, 0.0])
    >>> np.round(satellites_from_sky(rx, [0.0], [np.pi / 2]) / 1e3, 1)
    array([[26559.7,     0. ,     0. ]])
    """
    rx = validation.vector(receiver_pos, "receiver_pos", what="one ECEF position")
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
    validation.generator(rng)
    if n_sats < 1:
        raise ValueError(f"n_sats must be at least 1, got {n_sats}")
    if not 0.0 <= elevation_mask_deg < 90.0:
        raise ValueError(f"elevation_mask_deg must be in [0, 90), got {elevation_mask_deg}")
    s0 = np.sin(np.radians(elevation_mask_deg))
    el = np.arcsin(rng.uniform(s0, 1.0, n_sats))
    az = rng.uniform(0.0, 2 * np.pi, n_sats)
    return satellites_from_sky(receiver_pos, az, el, radius=radius)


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
class Measurement(ShortRepr):
    """Simulated GPS output ``ᵉp_GPS = ᵉp + b_p + n_p`` at the receiver's update times."""

    t: np.ndarray
    p_gps: np.ndarray
    p_true: np.ndarray
    bias: np.ndarray
    grade: GpsGrade


@keyword_only(2)
def measure(t, p, *, grade="C/A", rng: np.random.Generator, bias0=None, rate_hz: float | None = None) -> Measurement:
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
    >>> m = measure(t, p, grade="RTK", rng=np.random.default_rng(0))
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
        validation.generator(rng)
        bias0 = np.asarray(g.bias0_std) * rng.standard_normal(3)
    from .. import noise    # (here: it imports scipy.signal, seconds that positioning does not need)

    bias = noise.random_walk(len(tg), np.asarray(g.bias_density), dt, rng=rng, x0=bias0)
    # white_noise takes a density: per-sample std = density / sqrt(dt)
    n_p = noise.white_noise(len(tg), np.asarray(g.noise_std) * np.sqrt(dt), dt, rng=rng)
    return Measurement(t=tg, p_gps=pt + bias + n_p, p_true=pt, bias=bias, grade=g)
