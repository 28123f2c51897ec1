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

from dataclasses import dataclass

import numpy as np

from . import noise

__all__ = [
    "P0", "T0", "LAPSE", "G0", "R_AIR", "H_TROPOPAUSE",
    "altitude_from_pressure", "pressure_from_altitude", "isa_temperature", "air_density",
    "pressure_sensitivity", "weather_height_error", "temperature_height_error",
    "wind_height_error", "measure", "BaroMeasurement", "fit_offset_drift", "OffsetDrift",
    "estimate_bias", "BiasEstimate",
]

#: ISA sea-level pressure (Pa), temperature (K), lapse rate (K/m).
P0, T0, LAPSE = 101325.0, 288.15, 0.0065
#: Standard gravity (m/s²) and the specific gas constant of dry air (J/(kg K)).
G0, R_AIR = 9.80665, 287.05287
#: Top of the troposphere (m), where the linear temperature law ends.
H_TROPOPAUSE = 11000.0
_EXP = G0 / (R_AIR * LAPSE)  # 5.2559


def _array(x, name):
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers, got {type(x).__name__}") from None
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or inf")
    return a


def _check_reference(p0, t0):
    if not (np.all(np.asarray(p0) > 0) and np.all(np.asarray(t0) > 0)):
        raise ValueError("the reference pressure p0 (Pa) and temperature t0 (K) must be positive; "
                         "t0 is in kelvin (288.15 K = 15 °C)")


def pressure_from_altitude(h, p0=P0, t0=T0):
    """ISA pressure (Pa) at altitude ``h`` (m) above the level where the pressure is ``p0``.

    Examples
    --------
    >>> round(float(pressure_from_altitude(0.0)), 1), round(float(pressure_from_altitude(1000.0)), 1)
    (101325.0, 89874.6)
    """
    h = _array(h, "h (m)")
    _check_reference(p0, t0)
    if (h > H_TROPOPAUSE).any() or (1 - LAPSE * h / t0 <= 0).any():
        raise ValueError(f"h must be below the tropopause ({H_TROPOPAUSE:.0f} m); the linear "
                         "temperature law does not hold above it")
    return p0 * (1.0 - LAPSE * h / t0) ** _EXP


def altitude_from_pressure(p, p0=P0, t0=T0):
    """ISA altitude ``h`` (m) from a static pressure ``p`` (Pa): the barometer's height.

    Parameters
    ----------
    p : float or array_like
        Static pressure (Pa). Mind the unit: 1 hPa = 1 mbar = 100 Pa.
    p0 : float, default 101325
        Pressure at the zero of the altitude (Pa): the standard sea level, the
        day's QNH, or the pressure at take-off for a height above the ground.
    t0 : float, default 288.15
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
    p = _array(p, "p (Pa)")
    _check_reference(p0, t0)
    if (p <= 0).any():
        raise ValueError("pressure must be positive (in Pa; 1 hPa = 100 Pa)")
    p_top = p0 * (1.0 - LAPSE * H_TROPOPAUSE / t0) ** _EXP
    if (p < p_top).any():
        raise ValueError(f"pressure below {p_top:.0f} Pa is above the troposphere (11 km), where this "
                         "formula does not hold; is the unit Pa (not hPa or kPa)?")
    return t0 / LAPSE * (1.0 - (p / p0) ** (1.0 / _EXP))


def isa_temperature(h, t0=T0):
    """ISA temperature (K) at altitude ``h`` (m): ``T_0 − L h``.

    Examples
    --------
    >>> round(float(isa_temperature(1000.0)), 2)
    281.65
    """
    return t0 - LAPSE * _array(h, "h (m)")


def air_density(p, temp_k):
    """Density of dry air (kg/m³), ``ρ = p / (R T)``.

    Examples
    --------
    >>> round(float(air_density(P0, T0)), 3)
    1.225
    """
    return _array(p, "p (Pa)") / (R_AIR * _array(temp_k, "temp_k (K)"))


def pressure_sensitivity(p, p0=P0, t0=T0):
    """``dh/dp`` (m/Pa) of :func:`altitude_from_pressure` at ``p``: ``−R T(h) / (g_0 p)``.

    Examples
    --------
    >>> round(float(pressure_sensitivity(P0)) * 100, 3)   # metres per hectopascal at sea level
    -8.324
    """
    h = altitude_from_pressure(p, p0, t0)
    return -R_AIR * isa_temperature(h, t0) / (G0 * _array(p, "p (Pa)"))


def weather_height_error(delta_p, h=0.0, p0=P0, t0=T0):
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

    Examples
    --------
    >>> round(float(weather_height_error(-300.0)), 1)    # -3 hPa at sea level: +25 m
    25.0
    """
    dp = _array(delta_p, "delta_p (Pa)")
    p = pressure_from_altitude(h, p0, t0)
    return altitude_from_pressure(p + dp, p0, t0) - np.asarray(h, float)


def temperature_height_error(height, temp_c, *, ground_altitude=0.0, t0=T0):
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

    Examples
    --------
    >>> round(float(temperature_height_error(100.0, 35.0)), 2)   # hot day: reads 6.5 m low
    -6.49
    """
    height = _array(height, "height (m)")
    t_ground_isa = isa_temperature(ground_altitude, t0)
    t_ground = float(temp_c) + 273.15
    if t_ground <= 0:
        raise ValueError("temp_c must be above absolute zero")
    if (height < 0).any():
        raise ValueError("height must not be negative (it is measured up from the ground)")
    p_true = pressure_from_altitude(height, P0, t_ground)       # any ground pressure will do
    return altitude_from_pressure(p_true, P0, t_ground_isa) - height


def wind_height_error(airspeed, cp, rho=1.225):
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
    v = _array(airspeed, "airspeed (m/s)")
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
    pz = _array(p_z, "p_z (m)")
    if pz.ndim != 1:
        raise ValueError(f"p_z must be 1-D, got shape {pz.shape}")
    b = noise.random_walk(len(pz), bias_density, dt, rng=rng, x0=bias0, axes=1)[:, 0]
    return BaroMeasurement(d_baro=-pz + b + noise_std * rng.standard_normal(len(pz)), bias=b)


@dataclass
class OffsetDrift:
    """Least-squares fit ``d_BARO − h_ref = b_0 + ḃ (t − t_0)``.

    Attributes
    ----------
    offset : float
        ``b_0`` (m) at ``t0``.
    drift : float
        ``ḃ`` (m/s).
    t0 : float
    std : ndarray, shape (2,)
        1σ uncertainties of offset and drift, from the residual scatter (an
        optimistic bound when the residuals are correlated in time).
    residuals : ndarray, shape (N,)
        What is left: ``d_BARO − h_ref − b_0 − ḃ (t − t_0)`` (m).
    rms : float
    """

    offset: float
    drift: float
    t0: float
    std: np.ndarray
    residuals: np.ndarray
    rms: float

    def bias(self, t):
        """The fitted bias ``b_0 + ḃ (t − t_0)`` at times ``t``."""
        return self.offset + self.drift * (np.asarray(t, float) - self.t0)


def _check_series(t, **arrays):
    t = _array(t, "t (s)")
    if t.ndim != 1:
        raise ValueError(f"t must be 1-D, got shape {t.shape}")
    out = []
    for name, a in arrays.items():
        try:
            a = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be numbers") from None
        if a.shape != t.shape:
            raise ValueError(f"{name} has shape {a.shape} but t has {t.shape}: pass one value per "
                             "time stamp (interpolate the reference onto the barometer's times first)")
        out.append(a)
    if len(t) > 1 and not (np.diff(t) > 0).all():
        raise ValueError("t must increase strictly")
    return t, out


def fit_offset_drift(t, d_baro, h_ref, *, t0=None) -> OffsetDrift:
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
    t0 : float, optional
        Time at which the offset is given (default ``t[0]``).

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
    t, (d, h) = _check_series(t, d_baro=d_baro, h_ref=h_ref)
    if not np.isfinite(d).all():
        raise ValueError("d_baro contains NaN or inf: drop those samples first")
    ok = np.isfinite(h)
    if ok.sum() < 3:
        raise ValueError(f"only {ok.sum()} samples have a reference height; need at least 3")
    t0 = float(t[0]) if t0 is None else float(t0)
    A = np.c_[np.ones(ok.sum()), t[ok] - t0]
    y = d[ok] - h[ok]
    if np.ptp(t[ok]) == 0:
        raise ValueError("the reference samples all share one time: the drift is not observable")
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = max(len(y) - 2, 1)
    cov = np.linalg.inv(A.T @ A) * (res @ res) / dof
    full = np.full(len(t), np.nan)
    full[ok] = res
    return OffsetDrift(offset=float(coef[0]), drift=float(coef[1]), t0=t0, std=np.sqrt(np.diag(cov)),
                       residuals=full, rms=float(np.sqrt(np.mean(res ** 2))))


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
    t, (d, h) = _check_series(t, d_baro=d_baro, h_ref=h_ref)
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
