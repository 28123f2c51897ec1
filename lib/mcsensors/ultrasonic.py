r"""Ultrasonic range finder: time of flight, speed of sound, height model, beam-cone simulator.

Principle (lecture section 4, 超声波测距模块). A transducer sends a short burst
above 20 kHz and listens for its echo; with the speed of sound ``v`` and the
round-trip time ``Δt`` the distance is

.. math:: d = v\,\Delta t / 2 .

The speed of sound in air depends on the temperature, ``v ≈ 331.3 √(1 + T/273.15)`` m/s
(``T`` in °C), about 0.17 % per kelvin, so a sensor that assumes a fixed ``v``
makes a relative range error of the same size.

Measurement model. Mounted under the vehicle and pointing along the body ``z``
axis (FRD, down), the sensor reads the slant range to a flat ground

.. math:: d_{SONAR} = -\frac{p_{z_e}}{\cos\theta\cos\phi} + n_{d_{SONAR}},

with pitch ``θ``, roll ``φ`` and the NED position ``p_z`` (height is ``−p_z``),
and ``n`` white noise. ``cos θ cos φ`` is the cosine of the angle between the
body ``z`` axis and the vertical (the *tilt*). Flight stacks stop using a
downward range finder beyond about 45° of tilt (PX4 EKF2:
``range_cos_max_tilt = 0.7071``): :data:`MAX_TILT`.

The model assumes a narrow beam. A real sonar has a beam *cone* (half-angle
``β`` of 10–30°): on a flat floor the first echo comes from the nearest point
inside the cone, so for tilts below ``β`` it reads the perpendicular height,
not the slant range; beyond that the echo may be reflected away and lost.
:func:`simulate_sonar` models both, together with soft surfaces, the minimum
and maximum range and stray echoes, and :func:`valid_readings` and
:func:`recover_height` clean such a log.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import optimize, validation
from ._compat import keyword_only, renamed
from .results import FitResult, free_covariance

__all__ = [
    "SPEED_OF_SOUND_0C", "MAX_TILT", "SURFACES", "VALID", "NO_ECHO", "TOO_CLOSE", "SPIKE",
    "speed_of_sound", "distance_from_echo", "echo_time", "temperature_error",
    "tilt_angle", "range_from_height", "height_from_range", "tilt_error",
    "simulate_sonar", "SonarLog", "valid_readings", "recover_height", "HeightEstimate",
    "simulate_trajectory", "Trajectory",
    "temperature_of_speed", "RangeCalibration", "fit_range", "blind_zone",
]

#: Speed of sound in dry air at 0 °C (m/s).
SPEED_OF_SOUND_0C = 331.3
_KELVIN = 273.15
#: Largest tilt (rad) at which a downward range finder is used: 45°, as in PX4 EKF2.
MAX_TILT = np.pi / 4

#: Status codes of :class:`SonarLog` samples.
VALID, NO_ECHO, TOO_CLOSE, SPIKE = 0, 1, 2, 3

#: Acoustic properties of a few surfaces: ``(reflectivity, roughness in rad)``. Reflectivity scales
#: the echo strength (1 for a hard floor); roughness is the width of the scattering lobe: a smooth
#: surface reflects like a mirror (small), a rough one scatters in all directions (large).
SURFACES = {
    "concrete": (1.0, np.deg2rad(8.0)),
    "water": (1.0, np.deg2rad(3.0)),
    "grass": (0.35, np.deg2rad(30.0)),
    "carpet": (0.15, np.deg2rad(25.0)),
    "foam": (0.04, np.deg2rad(30.0)),
}


# ---- input checks -------------------------------------------------------------------------

def _values(x, name, *, allow_nan=False):
    """``x`` as a float array of any shape, finite unless ``allow_nan`` (then only inf is refused).

    The physics here works element by element, so grids pass as well as series;
    the checks and their wording are :func:`mcsensors.validation.series`'s.
    """
    try:
        grid = np.ndim(x) > 1
    except ValueError:          # ragged: let series say that these are not numbers
        grid = False
    if grid:
        return validation.series(np.ravel(x), name, allow_nan=allow_nan, min_len=0).reshape(np.shape(x))
    return validation.series(x, name, allow_nan=allow_nan, min_len=0, scalar=True)


def _tilt_cos(theta, phi, max_tilt, what="the range finder"):
    """``cos θ cos φ``, checked against ``max_tilt``."""
    theta = _values(theta, "theta (pitch, rad)")
    phi = _values(phi, "phi (roll, rad)")
    validation.same_length(theta=theta, phi=phi)
    c = np.cos(theta) * np.cos(phi)
    if not 0 < max_tilt < np.pi / 2:
        raise ValueError(f"max_tilt must lie in (0, π/2) rad, got {max_tilt}")
    over = c < np.cos(max_tilt) - 1e-12
    if over.any():
        i = np.flatnonzero(np.ravel(over))[0]
        worst = np.degrees(np.arccos(np.clip(np.min(c), -1, 1)))
        raise ValueError(
            f"tilt beyond the valid limit of {np.degrees(max_tilt):.0f}° (first at index {i}, worst "
            f"{worst:.1f}°): {what} does not see the ground below there; drop those samples "
            "(valid_readings does) or raise max_tilt if you know the geometry allows it")
    return c


# ---- time of flight -------------------------------------------------------------------------

def speed_of_sound(temp_c=20.0):
    """Speed of sound ``v`` in dry air (m/s) at ``temp_c`` (°C): ``v = 331.3 √(1 + T/273.15)``.

    Examples
    --------
    >>> round(float(speed_of_sound(0.0)), 1), round(float(speed_of_sound(20.0)), 1)
    (331.3, 343.2)
    """
    t = _values(temp_c, "temp_c (°C)")
    if (t <= -_KELVIN).any():
        raise ValueError(f"temp_c must be above absolute zero (-273.15 °C), got {np.min(t)}")
    return SPEED_OF_SOUND_0C * np.sqrt(1.0 + t / _KELVIN)


def distance_from_echo(echo_time, temp_c=20.0, *, speed=None):
    """Distance ``d = v Δt / 2`` (m) from the round-trip echo time ``Δt`` (s).

    Parameters
    ----------
    echo_time : float or array_like
        ``Δt``, from the end of the burst to the echo (s); must be positive.
    temp_c : float or array_like, default 20
        Air temperature (°C) that sets ``v`` through :func:`speed_of_sound`.
    speed : float, optional
        Use this ``v`` (m/s) instead of the temperature.

    Raises
    ------
    ValueError
        A zero, negative or non-finite echo time (no echo was timed), or a
        non-positive speed.

    Examples
    --------
    >>> round(float(distance_from_echo(5.83e-3, temp_c=20.0)), 3)   # about 1 m
    1.0
    >>> distance_from_echo([2e-3, 4e-3], speed=340.0)
    array([0.34, 0.68])
    """
    dt = _values(echo_time, "echo_time (s)")
    if (dt <= 0).any():
        i = np.flatnonzero(np.ravel(dt <= 0))[0]
        raise ValueError(f"echo_time must be positive (got {np.ravel(dt)[i]} at index {i}): a zero or "
                         "negative time means no echo was timed; drop those readings")
    if speed is None:
        v = speed_of_sound(temp_c)
    else:
        v = _values(speed, "speed (m/s)")
        if (v <= 0).any():
            raise ValueError(f"speed must be positive, got {speed}")
    validation.same_length(echo_time=dt, speed=v)
    return v * dt / 2.0


def echo_time(distance, temp_c=20.0):
    """Round-trip echo time ``Δt = 2 d / v`` (s) for a target at ``distance`` (m).

    Examples
    --------
    >>> round(float(echo_time(1.0, 20.0)) * 1e3, 3)   # ms
    5.827
    """
    d = _values(distance, "distance (m)")
    if (d < 0).any():
        raise ValueError("distance must not be negative")
    return 2.0 * d / speed_of_sound(temp_c)


@keyword_only(2)
def temperature_error(distance, temp_c, *, assumed_temp_c=20.0):
    """Range error (m) of a sensor that assumes ``assumed_temp_c`` when the air is at ``temp_c``.

    The echo takes ``Δt = 2d / v(T)``; the sensor reports ``v(T_assumed) Δt / 2``,
    so the error is ``d (v(T_assumed) / v(T) − 1)``: positive (too long) in air
    colder than assumed.

    Examples
    --------
    >>> round(float(temperature_error(3.0, temp_c=0.0, assumed_temp_c=20.0)), 3)
    0.108
    """
    d = _values(distance, "distance (m)")
    return d * (speed_of_sound(assumed_temp_c) / speed_of_sound(temp_c) - 1.0)


# ---- height model -----------------------------------------------------------------------------

def tilt_angle(theta, phi):
    """Angle (rad) between the body ``z`` axis and the vertical: ``arccos(cos θ cos φ)``.

    Examples
    --------
    >>> round(float(np.degrees(tilt_angle(np.deg2rad(30), 0.0))), 6)
    30.0
    """
    theta = _values(theta, "theta (pitch, rad)")
    phi = _values(phi, "phi (roll, rad)")
    validation.same_length(theta=theta, phi=phi)
    return np.arccos(np.clip(np.cos(theta) * np.cos(phi), -1.0, 1.0))


def range_from_height(p_z, theta, phi, *, max_tilt=MAX_TILT):
    """The lecture's noise-free model ``d_SONAR = −p_z / (cos θ cos φ)`` (m).

    Parameters
    ----------
    p_z : float or array_like
        Down position in NED (m); above the ground ``p_z < 0`` (height ``−p_z``).
    theta, phi : float or array_like
        Pitch ``θ`` and roll ``φ`` (rad).
    max_tilt : float, default π/4

    Examples
    --------
    >>> round(float(range_from_height(-2.0, np.deg2rad(10), np.deg2rad(10))), 4)
    2.0622
    """
    pz = _values(p_z, "p_z (m)")
    if (pz > 0).any():
        raise ValueError("p_z must be ≤ 0 (NED: the vehicle is above the ground at p_z < 0); "
                         "pass −height, not height")
    validation.same_length(p_z=pz, theta=theta, phi=phi)
    return -pz / _tilt_cos(theta, phi, max_tilt)


def height_from_range(d_sonar, theta, phi, *, max_tilt=MAX_TILT):
    """Invert the model: height ``−p_z = d_SONAR cos θ cos φ`` (m).

    Parameters
    ----------
    d_sonar : float or array_like
        Measured range ``d_SONAR`` (m); NaN marks a missing reading and stays NaN.
    theta, phi : float or array_like
        Pitch ``θ`` and roll ``φ`` (rad), one per reading or scalars.
    max_tilt : float, default π/4
        Tilts beyond this raise: the formula is used only where the sensor sees the ground.

    Raises
    ------
    ValueError
        Negative ranges, mismatched lengths, or a tilt beyond ``max_tilt``.

    Examples
    --------
    >>> round(float(height_from_range(2.0622, np.deg2rad(10), np.deg2rad(10))), 3)
    2.0
    >>> height_from_range(1.0, np.deg2rad(50), 0.0)
    Traceback (most recent call last):
    ...
    ValueError: tilt beyond the valid limit of 45° (first at index 0, worst 50.0°): ...
    """
    d = _values(d_sonar, "d_sonar (m)", allow_nan=True)
    if (d < 0).any():
        raise ValueError("d_sonar must not be negative (a range is a distance)")
    validation.same_length(d_sonar=d, theta=theta, phi=phi)
    return d * _tilt_cos(theta, phi, max_tilt)


def tilt_error(height, theta, phi):
    """Error (m) of taking the range itself as the height: ``d − h = h (1/(cos θ cos φ) − 1)``.

    Examples
    --------
    >>> round(float(tilt_error(2.0, np.deg2rad(10), 0.0)), 4)   # 3 cm at 2 m and 10°
    0.0309
    """
    h = _values(height, "height (m)")
    c = _tilt_cos(theta, phi, np.pi / 2 - 1e-9)
    return h * (1.0 / c - 1.0)


# ---- a flight to measure --------------------------------------------------------------------

@dataclass
class Trajectory:
    """A smooth random flight: time ``t`` (s), height ``−p_z`` (m), pitch ``theta`` and roll ``phi`` (rad)."""

    t: np.ndarray
    height: np.ndarray
    theta: np.ndarray
    phi: np.ndarray


def simulate_trajectory(duration: float = 30.0, rate: float = 20.0, *, height=(0.5, 2.5),
                        max_tilt_deg: float = 25.0, rng: np.random.Generator) -> Trajectory:
    """A low, manoeuvring flight for range-finder experiments (a sum of random sinusoids).

    The height moves within ``height`` (m); pitch and roll each stay within
    ``max_tilt_deg`` (°), with periods of 2–8 s.

    Examples
    --------
    >>> tr = simulate_trajectory(10.0, 50.0, rng=np.random.default_rng(0))
    >>> tr.t.shape, bool(tr.height.min() >= 0.5), bool(np.degrees(abs(tr.theta)).max() <= 25)
    ((500,), True, True)
    """
    validation.generator(rng)
    if duration <= 0 or rate <= 0:
        raise ValueError("duration and rate must be positive")
    lo, hi = map(float, height)
    if not 0 < lo < hi:
        raise ValueError("height must be (low, high) with 0 < low < high (m)")
    t = np.arange(int(round(duration * rate))) / rate

    def wave(periods):
        f = 1.0 / rng.uniform(*periods, 3)
        a = rng.uniform(0.5, 1.0, 3)
        x = sum(ai * np.sin(2 * np.pi * fi * t + rng.uniform(0, 2 * np.pi)) for ai, fi in zip(a, f))
        return x / a.sum()

    h = lo + (hi - lo) * (0.5 + 0.5 * wave((6.0, 20.0)))
    tilt = np.deg2rad(max_tilt_deg)
    return Trajectory(t=t, height=h, theta=tilt * wave((2.0, 8.0)), phi=tilt * wave((2.0, 8.0)))


# ---- beam-cone simulator --------------------------------------------------------------------

@dataclass
class SonarLog:
    """A simulated range-finder log.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time (s).
    d : ndarray, shape (N,)
        What the sensor reports, ``d_SONAR`` (m). A lost echo reads ``no_echo_value``
        (by default the maximum range, as many modules report a time-out), a
        target closer than the minimum range reads the minimum range.
    status : ndarray of int, shape (N,)
        :data:`VALID`, :data:`NO_ECHO`, :data:`TOO_CLOSE` or :data:`SPIKE` (a stray echo).
    height : ndarray, shape (N,)
        True height ``−p_z`` (m).
    tilt : ndarray, shape (N,)
        True tilt of the sensor axis from the vertical (rad).
    """

    t: np.ndarray
    d: np.ndarray
    status: np.ndarray
    height: np.ndarray
    tilt: np.ndarray


def simulate_sonar(t, height, theta, phi, *, surface="concrete", beam_half_angle=np.deg2rad(15.0),
                   min_range=0.2, max_range=5.0, noise_std=0.005, spike_prob=0.0, temp_c=20.0,
                   assumed_temp_c=None, no_echo_value=None, rng: np.random.Generator) -> SonarLog:
    """Simulate a downward sonar over flat ground, with a beam cone and echo losses.

    Geometry: the sensor axis is the body ``z`` axis, tilted by ``α = arccos(cos θ cos φ)``
    from the vertical. The beam is a cone of half-angle ``β``; the first echo comes
    from the ray closest to the surface normal, at ``γ = max(α − β, 0)`` from it,
    and travels ``r = h / cos γ``. With ``β = 0`` this is the lecture's model
    ``r = h / (cos θ cos φ)``; with a wide cone and ``α ≤ β`` the sensor reads ``h``.

    Echo strength: relative to a hard level floor at the maximum range it is
    ``reflectivity · exp(−(γ / roughness)²) · (max_range / r)²``; below 1 the echo
    is lost. Soft surfaces (low reflectivity) shorten the usable range; smooth ones
    (low roughness) mirror the burst away once ``γ`` grows.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times (s).
    height : array_like, shape (N,) or float
        True height ``−p_z`` above the ground (m), positive.
    theta, phi : array_like, shape (N,) or float
        Pitch ``θ`` and roll ``φ`` (rad).
    surface : str or (float, float)
        A key of :data:`SURFACES` or ``(reflectivity, roughness_rad)``.
    beam_half_angle : float
        ``β`` (rad); 0 gives the narrow-beam model of the lecture.
    min_range, max_range : float
        Blanking distance and largest range (m) on a hard, level floor.
    noise_std : float
        White range noise ``n_{d_SONAR}`` (m).
    spike_prob : float
        Probability per sample of a stray echo (crosstalk, propeller, an earlier
        ping) that reads a random range between ``min_range`` and ``max_range``.
    temp_c, assumed_temp_c : float
        Air temperature and the temperature the sensor assumes for ``v``
        (default: the same, no error).
    no_echo_value : float, optional
        Reading on a lost echo (default ``max_range``).
    rng : numpy.random.Generator

    Returns
    -------
    SonarLog

    Examples
    --------
    >>> t = np.arange(5) * 0.05
    >>> log = simulate_sonar(t, 1.5, 0.0, np.deg2rad([0, 10, 20, 30, 40]), noise_std=0.0,
    ...                      rng=np.random.default_rng(0))
    >>> np.round(log.d, 3), log.status    # smooth concrete mirrors the burst away beyond ~25°
    (array([1.5  , 1.5  , 1.506, 5.   , 5.   ]), array([0, 0, 0, 1, 1]))
    """
    validation.generator(rng)
    t = _values(t, "t (s)")
    if t.ndim != 1 or len(t) == 0:
        raise ValueError(f"t must be a non-empty 1-D array of times, got shape {t.shape}")
    n = len(t)
    h = _values(height, "height (m)")
    theta = _values(theta, "theta (rad)")
    phi = _values(phi, "phi (rad)")
    for name, a in (("height", h), ("theta", theta), ("phi", phi)):
        if a.ndim > 1 or (a.ndim == 1 and len(a) != n):
            raise ValueError(f"{name} must be a scalar or have one value per time stamp "
                             f"({n}), got shape {a.shape}")
    if (h <= 0).any():
        raise ValueError("height must be positive (the sensor is above the ground)")
    if not 0 <= min_range < max_range:
        raise ValueError(f"need 0 ≤ min_range < max_range, got {min_range}, {max_range}")
    if not 0 <= beam_half_angle < np.pi / 2:
        raise ValueError("beam_half_angle must lie in [0, π/2) rad")
    if not 0 <= spike_prob <= 1:
        raise ValueError("spike_prob must be a probability in [0, 1]")
    if isinstance(surface, str):
        if surface not in SURFACES:
            raise ValueError(f"unknown surface {surface!r}; choose one of {sorted(SURFACES)} "
                             "or pass (reflectivity, roughness_rad)")
        refl, rough = SURFACES[surface]
    else:
        refl, rough = map(float, surface)
    if not (refl > 0 and rough > 0):
        raise ValueError("reflectivity and roughness must be positive")
    h, theta, phi = (np.broadcast_to(a, (n,)).astype(float) for a in (h, theta, phi))
    alpha = np.arccos(np.clip(np.cos(theta) * np.cos(phi), -1.0, 1.0))
    gamma = np.maximum(alpha - beam_half_angle, 0.0)
    with np.errstate(divide="ignore"):
        r = np.where(gamma < np.pi / 2, h / np.cos(np.minimum(gamma, np.pi / 2 - 1e-9)), np.inf)
        strength = refl * np.exp(-(gamma / rough) ** 2) * (max_range / r) ** 2
    heard = (strength >= 1.0) & (alpha < np.pi / 2)
    scale = 1.0 if assumed_temp_c is None else float(speed_of_sound(assumed_temp_c) / speed_of_sound(temp_c))
    d = r * scale + noise_std * rng.standard_normal(n)
    status = np.full(n, VALID)
    close = heard & (d < min_range)
    status[close] = TOO_CLOSE
    d[close] = min_range
    status[~heard] = NO_ECHO
    d[~heard] = max_range if no_echo_value is None else no_echo_value
    spikes = rng.random(n) < spike_prob
    status[spikes] = SPIKE
    d[spikes] = rng.uniform(min_range, max_range, spikes.sum())
    return SonarLog(t=t, d=d, status=status, height=h, tilt=alpha)


# ---- cleaning a log -------------------------------------------------------------------------------

def _rolling_nanmedian(x, window, min_support=0.0):
    """Median of the finite values in a centred window; NaN where they make up less than
    ``min_support`` of the window (counting only samples that exist at the ends)."""
    half = window // 2
    padded = np.pad(x, half, constant_values=np.nan)
    win = np.lib.stride_tricks.sliding_window_view(padded, window)
    exists = np.lib.stride_tricks.sliding_window_view(np.pad(np.ones(len(x)), half), window).sum(axis=1)
    finite = np.isfinite(win).sum(axis=1)
    out = np.full(len(x), np.nan)
    ok = (finite > 0) & (finite >= min_support * exists)
    out[ok] = np.nanmedian(win[ok], axis=1)
    return out


@renamed(window="window_samples")
def valid_readings(d, *, min_range, max_range, theta=None, phi=None, max_tilt=MAX_TILT,
                   max_jump=None, window_samples=9, min_support=0.5) -> np.ndarray:
    """Mask of the range readings that can be trusted.

    A reading is kept when it is finite and strictly inside ``(min_range, max_range)``
    (sensors report their limits on a lost or too-close echo), when the tilt is at
    most ``max_tilt`` (if ``theta``, ``phi`` are given), and, if ``max_jump`` is given,
    when it lies within ``max_jump`` of the median of the in-range readings in a
    window of ``window_samples`` samples around it, and in-range readings make up at least
    ``min_support`` of that window (this rejects spikes, also stray echoes in the
    middle of a dropout, which are a minority there).

    Parameters
    ----------
    d : array_like, shape (N,)
        Reported ranges ``d_SONAR`` (m).
    min_range, max_range : float
    theta, phi : array_like, shape (N,), optional
    max_tilt : float
    max_jump : float, optional
        Largest believable departure (m) from the local median.
    window_samples : int
        Odd number of samples for the median (the old keyword ``window`` is deprecated).
    min_support : float
        Fraction of the window (of the samples that exist, at the ends of the log)
        that must be in range for the median check; 0.5 asks for a majority.

    Returns
    -------
    ndarray of bool, shape (N,)

    Examples
    --------
    >>> d = np.array([1.0, 1.01, 5.0, 1.02, 0.2, 3.1, 1.03, 1.02])
    >>> valid_readings(d, min_range=0.2, max_range=5.0, max_jump=0.3).astype(int)
    array([1, 1, 0, 1, 0, 0, 1, 1])
    """
    d = _values(d, "d (m)", allow_nan=True)
    if d.ndim != 1:
        raise ValueError(f"d must be 1-D, got shape {d.shape}")
    if len(d) == 0:
        raise ValueError("d is empty: there are no readings to check")
    if not min_range < max_range:
        raise ValueError("min_range must be smaller than max_range")
    ok = np.isfinite(d) & (d > min_range) & (d < max_range)
    if (theta is None) != (phi is None):
        raise ValueError("give both theta and phi, or neither")
    if theta is not None:
        if np.shape(theta) not in ((), d.shape) or np.shape(phi) not in ((), d.shape):
            raise ValueError(f"theta and phi must have one value per reading ({len(d)}), got "
                             f"{np.shape(theta)} and {np.shape(phi)}")
        ok &= tilt_angle(theta, phi) <= max_tilt + 1e-12
    if max_jump is not None:
        if window_samples < 3 or window_samples % 2 == 0:
            raise ValueError("window_samples must be an odd number of at least 3 samples")
        if not 0 <= min_support <= 1:
            raise ValueError("min_support is a fraction of the window, between 0 and 1")
        med = _rolling_nanmedian(np.where(ok, d, np.nan), window_samples, min_support)
        ok &= np.abs(d - med) <= max_jump  # NaN median (too little support) fails
    return ok


@dataclass
class HeightEstimate:
    """Height recovered from a range log: ``height`` (m) on every sample, ``valid`` the readings used."""

    t: np.ndarray
    height: np.ndarray
    valid: np.ndarray


@renamed(window="window_samples")
def recover_height(t, d, theta, phi, *, min_range, max_range, max_tilt=MAX_TILT, max_jump=0.3,
                   window_samples=9, min_support=0.5) -> HeightEstimate:
    """Height ``−p_z`` from a tilted, gappy range log.

    Keeps the readings :func:`valid_readings` trusts, corrects each for tilt with
    ``−p_z = d cos θ cos φ``, and fills the gaps by linear interpolation in time
    (holding the first and last values at the ends).

    Raises
    ------
    ValueError
        Mismatched lengths, times not increasing, or no valid reading at all.

    Examples
    --------
    >>> t = np.arange(6) * 0.1
    >>> d = np.array([2.0, 2.0, 5.0, 2.0, 2.0, 2.0])
    >>> recover_height(t, d, np.deg2rad(10.0), 0.0, min_range=0.2, max_range=5.0).height.round(3)
    array([1.97, 1.97, 1.97, 1.97, 1.97, 1.97])
    """
    t = _values(t, "t (s)")
    d = _values(d, "d (m)", allow_nan=True)
    if t.ndim != 1 or t.shape != d.shape:
        raise ValueError(f"t and d must be 1-D arrays of the same length, got {t.shape} and {d.shape}")
    if len(t) > 1 and not (np.diff(t) > 0).all():
        raise ValueError("t must increase strictly")
    theta = np.broadcast_to(_values(theta, "theta (rad)"), t.shape) if np.ndim(theta) == 0 else theta
    phi = np.broadcast_to(_values(phi, "phi (rad)"), t.shape) if np.ndim(phi) == 0 else phi
    ok = valid_readings(d, min_range=min_range, max_range=max_range, theta=theta, phi=phi,
                        max_tilt=max_tilt, max_jump=max_jump, window_samples=window_samples,
                        min_support=min_support)
    if not ok.any():
        raise ValueError("no valid reading in the log (all lost, out of range or too tilted)")
    h_ok = height_from_range(d[ok], np.asarray(theta)[ok], np.asarray(phi)[ok], max_tilt=max_tilt)
    return HeightEstimate(t=t, height=np.interp(t, t[ok], h_ok), valid=ok)


# ---- bench calibration against a tape measure -----------------------------------------------------

def temperature_of_speed(speed):
    """The air temperature (°C) at which :func:`speed_of_sound` equals ``speed`` (m/s).

    Useful to read a fixed speed that firmware assumes as a temperature.

    Examples
    --------
    >>> round(float(temperature_of_speed(340.0)), 1), round(float(temperature_of_speed(2e-2 / 58e-6)), 1)
    (14.5, 22.8)
    """
    v = _values(speed, "speed (m/s)")
    if (v <= 0).any():
        raise ValueError(f"speed must be positive (m/s), got {speed}")
    return _KELVIN * ((v / SPEED_OF_SOUND_0C) ** 2 - 1.0)


@dataclass(repr=False)
class RangeCalibration(FitResult):
    """A range finder's ``reading = scale · truth + offset`` (m), fitted robustly.

    A :class:`~mcsensors.results.FitResult` with ``params = (scale, offset)``; ``std``
    and ``covariance`` are those of the final least-squares line (on the inliers),
    ``converged`` says whether the robust start fit converged.

    Attributes
    ----------
    scale, offset : float
        The fitted line (``offset`` in m, added by the sensor).
    used : ndarray of bool
        The rows that entered the fit (outside the blind zone, finite).
    inliers : ndarray of bool
        Used rows whose residual is within ``threshold`` of the line.
    residuals : ndarray
        ``reading − (scale · truth + offset)`` for every row (m); ``rms`` is over
        all of them, outliers and blind zone included.
    sigma : float
        Robust standard deviation of the residuals of the inliers (1.4826 × MAD, m).
    threshold : float
        The outlier threshold (m).

    Examples
    --------
    >>> cal = RangeCalibration(params=np.array([1.01, 0.02]), threshold=0.005)
    >>> float(cal.correct(1.03)), RangeCalibration.from_dict(cal.to_dict()).scale
    (1.0, 1.01)
    """

    used: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    inliers: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    sigma: float = float("nan")
    threshold: float = float("nan")
    names: tuple = field(default=("scale", "offset"), kw_only=True)

    # the line and its outlier threshold define it; sigma, like the residuals, is a diagnostic of the fit
    _saved: ClassVar[tuple] = ("threshold",)
    _rms_unit: ClassVar[str] = "m"

    @property
    def scale(self) -> float:
        """Readings per metre of true distance."""
        return float(self.params[0])

    @property
    def offset(self) -> float:
        """What the sensor adds (m)."""
        return float(self.params[1])

    @property
    def outliers(self) -> np.ndarray:
        """Used rows that are not inliers."""
        return self.used & ~self.inliers

    def correct(self, reading) -> np.ndarray:
        """Distance (m) from a reading: ``(reading − offset) / scale``."""
        return (_values(reading, "reading (m)") - self.offset) / self.scale


def _mad_sigma(r):
    return 1.4826 * float(np.median(np.abs(r - np.median(r))))


def fit_range(reading, truth, *, min_range: float = 0.05, loss: str = "soft_l1", f_scale: float = 0.01,
              k: float = 3.0, min_threshold: float = 0.005) -> RangeCalibration:
    """Fit ``reading = scale · truth + offset`` against a ground truth, robust to outliers.

    Rows with ``truth < min_range`` (the blind zone) are left out. The line is fitted with
    :func:`scipy.optimize.least_squares` and a robust ``loss`` (``"soft_l1"``, ``"huber"``,
    ``"cauchy"``, or ``"linear"`` for ordinary least squares), started from the ordinary fit;
    a row is an outlier when its residual exceeds ``max(k · σ, min_threshold)``, with ``σ``
    the robust (MAD) spread of the residuals. The line is then refitted by ordinary least
    squares on the inliers, so outliers have no weight at all.

    Parameters
    ----------
    reading, truth : array_like, shape (N,)
        Sensor readings and true distances (m).
    min_range : float
        Lower end of the usable range (m): the sensor's blind zone lies below it.
    loss, f_scale : str, float
        The robust loss and its scale (m): residuals much larger than ``f_scale`` count
        little (``soft_l1``) or almost nothing (``cauchy``).
    k, min_threshold : float
        The outlier threshold ``max(k σ, min_threshold)`` (m).

    Returns
    -------
    RangeCalibration

    Raises
    ------
    ValueError
        Lengths differ, NaN, negative truth, fewer than three usable rows, or all truths equal.

    Examples
    --------
    >>> truth = np.linspace(0.1, 3.0, 12)
    >>> reading = 1.01 * truth + 0.02
    >>> reading[4] -= 0.15                           # an off-axis echo
    >>> cal = fit_range(reading, truth)
    >>> round(cal.scale, 4), round(cal.offset, 4), np.flatnonzero(cal.outliers).tolist()
    (1.01, 0.02, [4])
    """
    r = _values(reading, "reading (m)")
    d = _values(truth, "truth (m)")
    if r.ndim != 1 or r.shape != d.shape:
        raise ValueError(f"reading and truth must be 1-D and of the same length, got {r.shape} and {d.shape}")
    if (d < 0).any():
        raise ValueError("truth must not be negative (distances in metres)")
    if loss not in ("linear", "soft_l1", "huber", "cauchy", "arctan"):
        raise ValueError(f"unknown loss {loss!r}: use 'soft_l1', 'huber', 'cauchy', 'arctan' or 'linear'")
    if not (f_scale > 0 and k > 0 and min_threshold >= 0):
        raise ValueError("f_scale and k must be positive and min_threshold not negative")
    used = d >= min_range
    if used.sum() < 3:
        raise ValueError(f"only {int(used.sum())} rows at or beyond min_range={min_range} m: a line needs at "
                         "least three (measure more distances or lower min_range)")
    du, ru = d[used], r[used]
    if np.ptp(du) <= 0:
        raise ValueError("all usable truths are equal: the scale is not observable; measure several distances")
    A = np.c_[du, np.ones_like(du)]
    p0 = np.linalg.lstsq(A, ru, rcond=None)[0]
    converged, message, nfev = True, "", 0
    if loss != "linear":
        # scipy's default trf (the robust losses need it) with a numerical Jacobian, as always
        sol = optimize.solve(lambda p: A @ p - ru, None, p0, solver="minpack", what="the robust range fit",
                             minpack=dict(method="trf", loss=loss, f_scale=f_scale))
        p0, converged, nfev = sol.x, sol.converged, sol.nfev
        message = "" if converged else f"the robust start fit did not converge ({sol.message})"
    res = r - (p0[0] * d + p0[1])
    sigma = _mad_sigma(res[used])
    thr = max(k * sigma, min_threshold)
    inl = used & (np.abs(res) <= thr)
    refit = loss != "linear" and inl.sum() >= 3
    line = inl if refit else used                                  # the rows of the final line
    if refit:
        p = np.linalg.lstsq(np.c_[d[inl], np.ones(inl.sum())], r[inl], rcond=None)[0]
    else:
        p = p0
    res = r - (p[0] * d + p[1])
    sigma = _mad_sigma(res[inl]) if inl.any() else float("nan")
    A_line = np.c_[d[line], np.ones(line.sum())]
    std, cov = free_covariance(A_line.T @ A_line, res[line], np.ones(2, bool), int(line.sum()))
    return RangeCalibration(params=np.array([float(p[0]), float(p[1])]), std=std, covariance=cov,
                            residuals=res, converged=converged, message=message, iterations=nfev,
                            used=used, inliers=inl, sigma=sigma, threshold=thr)


def blind_zone(reading, truth, *, rel_tol: float = 0.5) -> tuple[float, float]:
    """The blind zone of a range finder from a bench test: ``(distance, reading)`` (m).

    Close to the transducer the echo arrives while it still rings, and the readings stop
    following the distance. A row is *blind* when its reading is off by more than
    ``rel_tol`` of the true distance. Any reading up to the largest blind reading is
    ambiguous (it may come from any distance in the zone), so the zone extends to the largest
    true distance whose reading is that small. Returns that distance and that reading
    (``(0, 0)`` when no row is blind).

    Examples
    --------
    >>> truth = np.array([0.003, 0.006, 0.013, 0.025, 0.051, 0.076, 0.102, 0.2])
    >>> reading = np.array([0.058, 0.024, 0.057, 0.024, 0.054, 0.079, 0.106, 0.201])
    >>> blind_zone(reading, truth)
    (0.051, 0.058)
    """
    r = _values(reading, "reading (m)")
    d = _values(truth, "truth (m)")
    if r.ndim != 1 or r.shape != d.shape or len(d) == 0:
        raise ValueError(f"reading and truth must be 1-D and of the same length, got {r.shape} and {d.shape}")
    if not rel_tol > 0:
        raise ValueError(f"rel_tol must be positive, got {rel_tol}")
    blind = np.abs(r - d) > rel_tol * d
    if not blind.any():
        return 0.0, 0.0
    r_amb = float(r[blind].max())
    return float(d[r <= r_amb].max()), r_amb

