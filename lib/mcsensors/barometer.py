r"""Barometer: the standard atmosphere, error sources, the measurement model and its bias.

Principle (lecture section 5, 气压计). The air pressure falls with height; a
barometer measures it and turns it into an altitude with the International
Standard Atmosphere (ISA). In the troposphere (up to 11 km) the temperature
falls linearly, ``T(h) = T_0 − L h``, and hydrostatic balance gives

.. math:: p = p_0 \left(1 - \frac{L h}{T_0}\right)^{g_0 / (R L)}, \qquad
          h = \frac{T_0}{L}\left(1 - \left(\frac{p}{p_0}\right)^{R L / g_0}\right)

with ``p_0 = 101 325 Pa``, ``T_0 = 288.15 K``, ``L = 0.0065 K/m``,
``g_0 = 9.806 65 m/s²``, ``R = 287.053 J/(kg K)``. Near the ground one hectopascal is
about 8.3 m.

Because the real atmosphere is not the standard one (the sea-level pressure
changes with the weather, the air column is warmer or colder) and the sensor
feels the airflow around the vehicle, the altitude is only approximate. The
lecture's measurement model is

.. math:: d_{BARO} = -p_{z_e} + b_{d_{BARO}} + n_{d_{BARO}}, \qquad
          \dot b_{d_{BARO}} = n_{b_{d_{BARO}}}

with white noise ``n`` and a bias ``b`` that random-walks; it is estimated in
flight against another height source (GPS, a range finder):
:func:`fit_offset_drift` (batch) and :func:`estimate_bias` (online, a
one-state Kalman filter).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import noise, validation
from ._compat import deprecated_alias, keyword_only, warn_deprecated
from .constants import G0
from .results import FitResult
from .ultrasonic import _values

__all__ = [
    "P0", "T0", "LAPSE", "G0", "R_AIR", "H_TROPOPAUSE",
    "altitude_from_pressure", "pressure_from_altitude", "isa_temperature", "air_density",
    "pressure_sensitivity", "weather_height_error", "temperature_height_error",
    "wind_height_error", "measure", "BaroMeasurement", "fit_offset_drift", "OffsetDrift",
    "estimate_bias", "BiasEstimate",
]

#: ISA sea-level pressure (Pa), temperature (K), lapse rate (K/m).
P0, T0, LAPSE = 101325.0, 288.15, 0.0065
#: The specific gas constant of dry air (J/(kg K)); ``G0`` is standard gravity (m/s², :mod:`mcsensors.constants`).
R_AIR = 287.05287
#: Top of the troposphere (m), where the linear temperature law ends.
H_TROPOPAUSE = 11000.0
_EXP = G0 / (R_AIR * LAPSE)  # 5.2559


def _renamed_t0(new: str, meaning: str):
    """Decorator: accept the old keyword ``t0`` as ``new``, with a warning that says what ``t0`` meant here.

    ``t0`` was a temperature (K) in the ISA functions and a time (s) in the offset fit;
    each now has its own name (``temp0_k``, ``t_ref``).
    """

    def decorate(func):
        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            if "t0" in kwargs:
                if new in kwargs:
                    raise TypeError(f"{func.__name__}() got both t0= (deprecated) and {new}=: pass only {new}=")
                warn_deprecated(f"{func.__name__}(t0=) ({meaning})", f"{func.__name__}({new}=)")
                kwargs[new] = kwargs.pop("t0")
            return func(*args, **kwargs)

        return wrapper

    return decorate


def _check_reference(p0, temp0_k):
    if not (np.all(np.asarray(p0) > 0) and np.all(np.asarray(temp0_k) > 0)):
        raise ValueError("the reference pressure p0 (Pa) and temperature temp0_k (K) must be positive; "
                         "temp0_k is in kelvin (288.15 K = 15 °C)")


@_renamed_t0("temp0_k", "the sea-level temperature in K")
@keyword_only(1)
def pressure_from_altitude(h, *, p0=P0, temp0_k=T0):
    """ISA pressure (Pa) at altitude ``h`` (m) above the level where the pressure is ``p0``.

    Examples
    --------
    >>> round(float(pressure_from_altitude(0.0)), 1), round(float(pressure_from_altitude(1000.0)), 1)
    (101325.0, 89874.6)
    """
    h = _values(h, "h (m)")
    _check_reference(p0, temp0_k)
    if (h > H_TROPOPAUSE).any() or (1 - LAPSE * h / temp0_k <= 0).any():
        raise ValueError(f"h must be below the tropopause ({H_TROPOPAUSE:.0f} m); the linear "
                         "temperature law does not hold above it")
    return p0 * (1.0 - LAPSE * h / temp0_k) ** _EXP


@_renamed_t0("temp0_k", "the sea-level temperature in K")
@keyword_only(1)
def altitude_from_pressure(p, *, p0=P0, temp0_k=T0):
    """ISA altitude ``h`` (m) from a static pressure ``p`` (Pa): the barometer's height.

    Parameters
    ----------
    p : float or array_like
        Static pressure (Pa). Mind the unit: 1 hPa = 1 mbar = 100 Pa.
    p0 : float, default 101325
        Pressure at the zero of the altitude (Pa): the standard sea level, the
        day's QNH, or the pressure at take-off for a height above the ground.
    temp0_k : float, default 288.15
        Temperature at that level (K).

    Raises
    ------
    ValueError
        A non-positive pressure, or one so low that the altitude lies above the troposphere.

    Examples
    --------
    >>> round(float(altitude_from_pressure(89874.6)), 1)
    1000.0
    >>> round(float(altitude_from_pressure(101225.0)), 2)   # 1 hPa below sea level pressure
    8.33
    """
    p = _values(p, "p (Pa)")
    _check_reference(p0, temp0_k)
    if (p <= 0).any():
        raise ValueError("pressure must be positive (in Pa; 1 hPa = 100 Pa)")
    p_top = p0 * (1.0 - LAPSE * H_TROPOPAUSE / temp0_k) ** _EXP
    if (p < p_top).any():
        raise ValueError(f"pressure below {p_top:.0f} Pa is above the troposphere (11 km), where this "
                         "formula does not hold; is the unit Pa (not hPa or kPa)?")
    return temp0_k / LAPSE * (1.0 - (p / p0) ** (1.0 / _EXP))


@_renamed_t0("temp0_k", "the sea-level temperature in K")
@keyword_only(1)
def isa_temperature(h, *, temp0_k=T0):
    """ISA temperature (K) at altitude ``h`` (m): ``T_0 − L h``, with ``T_0`` = ``temp0_k``.

    Examples
    --------
    >>> round(float(isa_temperature(1000.0)), 2)
    281.65
    """
    return temp0_k - LAPSE * _values(h, "h (m)")


def air_density(p, temp_k):
    """Density of dry air (kg/m³), ``ρ = p / (R T)``.

    Examples
    --------
    >>> round(float(air_density(P0, T0)), 3)
    1.225
    """
    return _values(p, "p (Pa)") / (R_AIR * _values(temp_k, "temp_k (K)"))


@_renamed_t0("temp0_k", "the sea-level temperature in K")
@keyword_only(1)
def pressure_sensitivity(p, *, p0=P0, temp0_k=T0):
    """``dh/dp`` (m/Pa) of :func:`altitude_from_pressure` at ``p``: ``−R T(h) / (g_0 p)``.

    Examples
    --------
    >>> round(float(pressure_sensitivity(P0)) * 100, 3)   # metres per hectopascal at sea level
    -8.324
    """
    h = altitude_from_pressure(p, p0=p0, temp0_k=temp0_k)
    return -R_AIR * isa_temperature(h, temp0_k=temp0_k) / (G0 * _values(p, "p (Pa)"))


@_renamed_t0("temp0_k", "the sea-level temperature in K")
@keyword_only(1)
def weather_height_error(delta_p, *, h=0.0, p0=P0, temp0_k=T0):
    """How far the barometric height moves (m) when the weather changes the pressure by ``delta_p``.

    A vehicle holding its true altitude ``h`` sees the pressure change from
    ``p(h)`` to ``p(h) + delta_p`` (a front passing, the daily cycle); with the
    reference ``p0`` left as it was, the altitude it computes changes by
    ``altitude_from_pressure(p + Δp) − h``: falling pressure reads *higher*.

    Parameters
    ----------
    delta_p : float or array_like
        Pressure change (Pa).
    h : float
        True altitude (m) above the reference level.
    p0, temp0_k : float
        Pressure (Pa) and temperature (K) of the reference level, as in :func:`altitude_from_pressure`.

    Examples
    --------
    >>> round(float(weather_height_error(-300.0)), 1)    # -3 hPa at sea level: +25 m
    25.0
    """
    dp = _values(delta_p, "delta_p (Pa)")
    p = pressure_from_altitude(h, p0=p0, temp0_k=temp0_k)
    return altitude_from_pressure(p + dp, p0=p0, temp0_k=temp0_k) - np.asarray(h, float)


@_renamed_t0("temp0_k", "the sea-level temperature in K")
def temperature_height_error(height, temp_c, *, ground_altitude=0.0, temp0_k=T0):
    """Error (m) of an ISA height above the ground when the air is warmer or colder than standard.

    Between two levels the hypsometric equation gives ``Δh = (R T̄ / g) ln(p_1/p_2)``
    with the mean temperature ``T̄`` of the column: in warm air the pressure falls
    more slowly with height. The barometer converts the pressure difference with
    the *standard* temperature, so in warmer air it reads about
    ``height · T_ISA / T_actual``: its error (reading minus truth, what this
    returns) is about ``height · (T_ISA / T_actual − 1)``, negative (too low) on
    a warm day and positive on a cold one. Computed exactly for a column with
    the standard lapse rate starting at ``temp_c`` on the ground.

    Parameters
    ----------
    height : float or array_like
        True height above the ground (m).
    temp_c : float
        Actual air temperature at the ground (°C).
    ground_altitude : float
        ISA altitude of the ground (m), which sets the standard temperature there.
    temp0_k : float
        Sea-level temperature (K) of the standard atmosphere the barometer assumes.

    Examples
    --------
    >>> round(float(temperature_height_error(100.0, 35.0)), 2)   # hot day: reads 6.5 m low
    -6.49
    """
    height = _values(height, "height (m)")
    t_ground_isa = isa_temperature(ground_altitude, temp0_k=temp0_k)
    t_ground = float(temp_c) + 273.15
    if t_ground <= 0:
        raise ValueError("temp_c must be above absolute zero")
    if (height < 0).any():
        raise ValueError("height must not be negative (it is measured up from the ground)")
    p_true = pressure_from_altitude(height, p0=P0, temp0_k=t_ground)       # any ground pressure will do
    return altitude_from_pressure(p_true, p0=P0, temp0_k=t_ground_isa) - height


@keyword_only(2)
def wind_height_error(airspeed, cp, *, rho=1.225):
    """Height error (m) caused by airflow over the static port: ``−cp v² / (2 g_0)``.

    The pressure the sensor feels differs from the static pressure by a fraction
    ``cp`` of the dynamic pressure ``½ ρ v²`` (PX4 calls it the static pressure
    position error coefficient, ``EKF2_PCOEF_*``); a negative ``cp`` (suction)
    reads too high. Propeller downwash acts in the same way.

    Parameters
    ----------
    airspeed : float or array_like
        Speed of the air relative to the vehicle (m/s).
    cp : float
        Pressure coefficient of the port, ``Δp / (½ ρ v²)`` (typically −0.5 … 0.5).
    rho : float
        Air density (kg/m³); the result does not depend on it.

    Examples
    --------
    >>> round(float(wind_height_error(10.0, cp=-0.3)), 2)
    1.53
    """
    v = _values(airspeed, "airspeed (m/s)")
    dp = cp * 0.5 * rho * v ** 2
    return -dp / (rho * G0)


# ---- measurement model -----------------------------------------------------------------------

@dataclass
class BaroMeasurement:
    """Simulated ``d_BARO`` (m) and the bias ``b_{d_BARO}`` (m) behind it, shape ``(N,)``."""

    d_baro: np.ndarray
    bias: np.ndarray


def measure(p_z, dt: float, *, noise_std: float = 0.12, bias_density: float = 0.01, bias0: float = 0.0,
            rng: np.random.Generator) -> BaroMeasurement:
    """The lecture's model ``d_BARO = −p_z + b_{d_BARO} + n_{d_BARO}`` with ``ḃ = n_b``.

    Parameters
    ----------
    p_z : array_like, shape (N,)
        True down position in NED (m): the height is ``−p_z``.
    dt : float
        Sample interval (s).
    noise_std : float
        Standard deviation of the white noise ``n_{d_BARO}`` per sample (m);
        0.12 m is what a still MS5611 shows at 80 Hz.
    bias_density : float
        Density of the bias random walk (m/√s).
    bias0 : float
        Initial bias (m): the offset of the absolute altitude.

    Examples
    --------
    >>> m = measure(np.full(1000, -10.0), 0.02, bias0=5.0, rng=np.random.default_rng(0))
    >>> bool(abs(np.mean(m.d_baro - m.bias) - 10.0) < 0.02), m.d_baro.shape
    (True, (1000,))
    """
    pz = _values(p_z, "p_z (m)")
    if pz.ndim != 1:
        raise ValueError(f"p_z must be 1-D, got shape {pz.shape}")
    b = noise.random_walk(len(pz), bias_density, dt, rng=rng, x0=bias0, axes=1)[:, 0]
    return BaroMeasurement(d_baro=-pz + b + noise_std * rng.standard_normal(len(pz)), bias=b)


@dataclass(repr=False)
class OffsetDrift(FitResult):
    """Least-squares fit ``d_BARO − h_ref = b_0 + ḃ (t − t_ref)``.

    A :class:`~mcsensors.results.FitResult` with ``params = (offset, drift)``.

    Attributes
    ----------
    offset : float
        ``b_0`` (m) at ``t_ref``: the measurement-model offset, added by the sensor.
    drift : float
        ``ḃ`` (m/s).
    t_ref : float
        Time origin (s) of the line, at which ``offset`` is given.
    std : ndarray, shape (2,)
        1σ uncertainties of offset and drift, from the residual scatter (an
        optimistic bound when the residuals are correlated in time); ``covariance``
        is their 2 × 2 covariance.
    residuals : ndarray, shape (N,)
        What is left: ``d_BARO − h_ref − b_0 − ḃ (t − t_ref)`` (m), NaN where
        there is no reference.
    rms : float
        RMS of the residuals of the samples with a reference (m).

    Examples
    --------
    >>> fit = OffsetDrift(params=np.array([2.0, 0.01]), t_ref=10.0)
    >>> float(fit.bias(110.0)), OffsetDrift.from_dict(fit.to_dict()).t_ref
    (3.0, 10.0)
    """

    t_ref: float = 0.0
    names: tuple = field(default=("offset", "drift"), kw_only=True)

    _saved: ClassVar[tuple] = ("t_ref",)
    _rms_unit: ClassVar[str] = "m"

    t0 = deprecated_alias("t0", "t_ref", doc="Deprecated: the time origin (s), now ``t_ref``.")

    @property
    def offset(self) -> float:
        """``b_0`` (m) at ``t_ref``."""
        return float(self.params[0])

    @property
    def drift(self) -> float:
        """``ḃ`` (m/s)."""
        return float(self.params[1])

    def bias(self, t):
        """The fitted bias ``b_0 + ḃ (t − t_ref)`` at times ``t``."""
        return self.offset + self.drift * (np.asarray(t, float) - self.t_ref)


def _check_series(t, d_baro, h_ref):
    """``t`` (s), ``d_baro`` and ``h_ref`` (m) as float arrays of one length (NaN: no value there)."""
    t = validation.times(t, what="the series", regular=False, min_samples=0)
    out = []
    for name, a in (("d_baro", d_baro), ("h_ref", h_ref)):
        a = validation.series(a, name, allow_nan=True, min_len=0)
        if a.shape != t.shape:
            raise ValueError(f"{name} has shape {a.shape} but t has {t.shape}: pass one value per "
                             "time stamp (interpolate the reference onto the barometer's times first)")
        out.append(a)
    return t, out


@_renamed_t0("t_ref", "the time origin in s")
def fit_offset_drift(t, d_baro, h_ref, *, t_ref=None) -> OffsetDrift:
    """Offset and drift of the barometer against a reference height (batch least squares).

    Parameters
    ----------
    t : array_like, shape (N,)
        Time (s).
    d_baro : array_like, shape (N,)
        Barometric altitude ``d_BARO`` (m).
    h_ref : array_like, shape (N,)
        Reference height ``−p_z`` (m) at the same times (GPS altitude, a range
        finder corrected for tilt); NaN where the reference is missing.
    t_ref : float, optional
        Time origin (s) at which the offset is given (default ``t[0]``).

    Returns
    -------
    OffsetDrift

    Raises
    ------
    ValueError
        Mismatched lengths, NaN in ``d_baro``, or fewer than 3 samples with a reference.

    Examples
    --------
    >>> t = np.linspace(0, 100, 201)
    >>> fit = fit_offset_drift(t, 2.0 + 0.01 * t + 50.0, np.full_like(t, 50.0))
    >>> round(fit.offset, 6), round(fit.drift, 6)
    (2.0, 0.01)
    """
    t, (d, h) = _check_series(t, d_baro, h_ref)
    if not np.isfinite(d).all():
        raise ValueError("d_baro contains NaN or inf: drop those samples first")
    ok = np.isfinite(h)
    if ok.sum() < 3:
        raise ValueError(f"only {ok.sum()} samples have a reference height; need at least 3")
    t_ref = float(t[0]) if t_ref is None else float(t_ref)
    A = np.c_[np.ones(ok.sum()), t[ok] - t_ref]
    y = d[ok] - h[ok]
    if np.ptp(t[ok]) == 0:
        raise ValueError("the reference samples all share one time: the drift is not observable")
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = max(len(y) - 2, 1)
    cov = np.linalg.inv(A.T @ A) * (res @ res) / dof
    full = np.full(len(t), np.nan)
    full[ok] = res
    return OffsetDrift(params=np.array([float(coef[0]), float(coef[1])]), t_ref=t_ref,
                       std=np.sqrt(np.diag(cov)), covariance=cov, residuals=full)


@dataclass
class BiasEstimate:
    """Online bias estimate: ``bias`` and its 1σ ``std`` (m) after each sample, and the corrected height."""

    t: np.ndarray
    bias: np.ndarray
    std: np.ndarray
    height: np.ndarray


def estimate_bias(t, d_baro, h_ref, *, noise_std: float, bias_density: float, ref_std: float = 0.0,
                  bias0: float | None = None, bias0_std: float = 1e3) -> BiasEstimate:
    """Estimate ``b_{d_BARO}`` online with a one-state Kalman filter (causal: sample k uses data up to k).

    State ``b`` with ``ḃ = n_b``: the prediction adds ``bias_density² Δt`` to the
    variance; a sample with a reference height gives the measurement
    ``z = d_BARO − h_ref = b + n`` of variance ``noise_std² + ref_std²``.
    Where ``h_ref`` is NaN (no reference) the filter only predicts: the estimate
    holds and its uncertainty grows.

    Parameters
    ----------
    t, d_baro, h_ref : array_like, shape (N,)
        Time (s), barometric altitude (m), reference height ``−p_z`` (m, NaN when missing).
    noise_std : float
        White noise of ``d_BARO`` per sample (m).
    bias_density : float
        Random-walk density of the bias (m/√s).
    ref_std : float
        Noise of the reference height per sample (m).
    bias0, bias0_std : float
        Prior on the bias (default: the first measurement decides).

    Returns
    -------
    BiasEstimate
        ``height = d_BARO − b̂`` is the bias-corrected barometric height.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> t = np.arange(2000) * 0.05
    >>> m = measure(np.full(2000, -20.0), 0.05, bias0=3.0, rng=rng)
    >>> est = estimate_bias(t, m.d_baro, np.full(2000, 20.0), noise_std=0.12, bias_density=0.01)
    >>> bool(abs(est.bias[-1] - m.bias[-1]) < 3 * est.std[-1])
    True
    """
    t, (d, h) = _check_series(t, d_baro, h_ref)
    if len(t) == 0:
        raise ValueError("the series is empty")
    if not np.isfinite(d).all():
        raise ValueError("d_baro contains NaN or inf: drop those samples first")
    if noise_std <= 0 and ref_std <= 0:
        raise ValueError("noise_std (or ref_std) must be positive")
    if bias_density < 0:
        raise ValueError("bias_density must not be negative")
    r = noise_std ** 2 + ref_std ** 2
    q = bias_density ** 2
    b = 0.0 if bias0 is None else float(bias0)
    P = bias0_std ** 2 if bias0 is not None else 1e12
    bias = np.empty(len(t))
    var = np.empty(len(t))
    t_prev = t[0]
    for k in range(len(t)):
        P += q * (t[k] - t_prev)
        t_prev = t[k]
        if np.isfinite(h[k]):
            K = P / (P + r)
            b += K * (d[k] - h[k] - b)
            P *= 1.0 - K
        bias[k] = b
        var[k] = P
    return BiasEstimate(t=t, bias=bias, std=np.sqrt(var), height=d - bias)
