r"""Temperature: thermal bias and scale models, their calibration from a warm-up, and an IMU heater (section 9).

The calibrations of sections 1–3 hold at the temperature at which they were
made. A MEMS sensor's bias (and, less, its scale factor) moves with the
temperature of the die, which rises by tens of kelvin after power-on as the
processor, the regulators and the sensor itself warm the board. Two remedies
are used on flight controllers, and this module simulates and computes both:

* **thermal calibration** (PX4 ``TC_*``, ArduPilot ``INS_TCALn_*``): record the
  sensor at rest while the board warms from cold, fit the bias as a polynomial
  in ``ΔT = T − T_ref``,

  .. math:: \mathbf b(T) = \sum_{k=0}^{p} \mathbf c_k\,\Delta T^k, \qquad
            \mathbf s(T) = \sum_{k=0}^{q} \mathbf d_k\,\Delta T^k,

  and compensate every later reading with the temperature measured next to the
  sensor, ``x = (y − b(T)) ⊘ (1 + s(T))``. The measurement model behind it is
  ``y = (1 + s(T)) ⊙ x + b(T) + n`` (``⊙``, ``⊘``: per axis). Outside the range of
  temperatures seen during calibration the polynomial is not trusted: like
  PX4, compensation **clamps** the temperature to ``[T_min, T_max]``;
* **a heater** (the "large resistor" on the DJI Phantom 3's main board, PX4's
  ``SENS_IMU_TEMP``, ArduPilot's ``BRD_HEAT_TARG``): a PI controller holds the
  IMU at a set point above any temperature the board reaches by itself, so the
  sensor is always used at the temperature at which it was calibrated. The app's
  "IMU warming up" is the wait until the set point is reached.

:func:`simulate_warmup` produces an IMU at rest on a board with a lumped
thermal model (heat capacity ``C``, conductance ``G`` to the ambient air):

.. math:: C\,\dot T = P_\mathrm{self} + P_\mathrm{heater} - G\,(T - T_\mathrm{amb}),

integrated exactly for a piecewise-constant power, with the heater power
``P_heater = sat(k_p e + k_i ∫e)``, ``e = T_set − T_measured``. The accelerometer
and gyroscope readings carry temperature-dependent bias and scale, so that a
calibration made at 25 °C can be seen to fail at 45 °C, and the heater to keep
the sensor where it was calibrated.

Units: SI everywhere except temperatures, which are in °C with names ending in
``_c`` (``temp_c``, ``t_ref_c``); heater power in W, heat capacity in J/K,
conductance in W/K. Samples are rows ``(N, 3)``, time in seconds ``(N,)``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from . import noise, validation
from ._compat import keyword_only, renamed, warn_deprecated
from .accelerometer import specific_force
from .constants import G
from .results import FitResult, ShortRepr, free_covariance
from .validation import PLAUSIBLE_C, temperatures_c as _check_temp

__all__ = [
    "TemperatureRangeWarning", "ThermalModel", "fit", "check_temperature", "compensate",
    "distinct_temperatures", "typical_acc_model", "typical_gyro_model",
    "Board", "Heater", "ThermalSession", "simulate_warmup",
    "warmed_up", "window_mean", "residual_bias", "to_px4", "from_px4",
]

class TemperatureRangeWarning(UserWarning):
    """A temperature lies outside the range the thermal model was fitted on (it was clamped)."""


def _poly(coeffs, dT):
    """``Σ_k c_k ΔT^k`` for coefficient rows ``c_k`` (shape ``(p + 1, 3)``) and ``ΔT`` (N,), by Horner."""
    out = np.zeros((len(dT), coeffs.shape[1]))
    for c in coeffs[::-1]:
        out = out * dT[:, None] + c
    return out


@dataclass(repr=False)
class ThermalModel(FitResult):
    """Temperature-dependent bias and scale ``y = (1 + s(T)) ⊙ x + b(T)``, polynomials in ``ΔT = T − T_ref``.

    A :class:`~mcsensors.results.FitResult`: ``params`` are the coefficients in the
    order of ``names`` (``b0_x, b0_y, b0_z, b1_x, …`` for row ``k`` of ``bias_coeffs``,
    then ``s0_x, …`` for ``scale_coeffs``), with ``std``/``covariance`` from the linear
    least squares of :func:`fit` (``inf``/NaN for a model built by hand); ``rms`` is
    ``sqrt(mean_k ‖r_k‖²)`` over the samples and ``rms_per_axis`` the RMS of each axis
    (``rms`` was that per-axis vector until this release). ``bias`` is the additive
    measurement bias (reading = truth + bias): :meth:`compensate` subtracts it.

    Attributes
    ----------
    bias_coeffs : ndarray, shape (p + 1, 3)
        Row ``k`` multiplies ``ΔT^k`` (unit of the samples per K^k); ``p`` is the order.
    t_ref_c : float
        Reference temperature ``T_ref`` (°C).
    temp_min_c, temp_max_c : float
        Range the model is valid on (the calibration range); compensation clamps to it.
    scale_coeffs : ndarray, shape (q + 1, 3), optional
        Relative scale error ``s(T)`` (dimensionless per K^k); ``None``: no scale term.
    residuals : ndarray, shape (N, 3), optional
        Fit residuals (from :func:`fit`; keyword only).
    n_temperatures : int
        Distinct temperatures the fit saw (at least ``min_step_c`` apart).

    Examples
    --------
    >>> m = ThermalModel(np.array([[0.1, 0.0, 0.0], [0.01, 0.0, 0.0]]), t_ref_c=25.0,
    ...                  temp_min_c=10.0, temp_max_c=50.0)
    >>> m.bias([25.0, 35.0])[:, 0].round(6).tolist()
    [0.1, 0.2]
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore", TemperatureRangeWarning)
    ...     m.bias([70.0])[0, 0].round(6)          # clamped at T_max = 50 °C
    np.float64(0.35)
    """

    bias_coeffs: np.ndarray
    t_ref_c: float
    temp_min_c: float
    temp_max_c: float
    scale_coeffs: np.ndarray | None = None
    residuals: np.ndarray | None = field(default=None, kw_only=True)
    n_temperatures: int = 0

    _saved = ("bias_coeffs", "t_ref_c", "temp_min_c", "temp_max_c", "scale_coeffs", "n_temperatures")

    def __post_init__(self):
        self.bias_coeffs = np.atleast_2d(np.asarray(self.bias_coeffs, dtype=float))
        if self.bias_coeffs.ndim != 2 or self.bias_coeffs.shape[1] != 3:
            raise ValueError(f"bias_coeffs must have shape (order + 1, 3), got {self.bias_coeffs.shape}")
        if self.scale_coeffs is not None:
            self.scale_coeffs = np.atleast_2d(np.asarray(self.scale_coeffs, dtype=float))
            if self.scale_coeffs.shape[1] != 3:
                raise ValueError(f"scale_coeffs must have shape (order + 1, 3), got {self.scale_coeffs.shape}")
        if not self.temp_min_c <= self.temp_max_c:
            raise ValueError(f"temp_min_c ({self.temp_min_c}) must not exceed temp_max_c ({self.temp_max_c})")
        # params and names always follow the coefficients (the model is defined by those).
        coeffs = [("b", self.bias_coeffs)] + ([] if self.scale_coeffs is None else [("s", self.scale_coeffs)])
        self.names = tuple(f"{w}{k}_{ax}" for w, c in coeffs for k in range(len(c)) for ax in "xyz")
        self.params = np.concatenate([c.ravel() for _, c in coeffs])
        n = len(self.names)
        if np.shape(self.std) != (n,):
            self.std = np.full(n, np.inf)
        if np.shape(self.covariance) != (n, n):
            self.covariance = np.full((n, n), np.nan)

    @property
    def order(self) -> int:
        """Order ``p`` of the bias polynomial."""
        return len(self.bias_coeffs) - 1

    @property
    def rms_per_axis(self) -> np.ndarray:
        """RMS of the fit residuals per axis (NaN without residuals); ``rms`` until this release."""
        if self.residuals is None or np.size(self.residuals) == 0:
            return np.full(3, np.nan)
        return np.sqrt(np.mean(self.residuals ** 2, axis=0))

    def in_range(self, temp_c) -> np.ndarray:
        """Boolean mask: which temperatures lie inside ``[temp_min_c, temp_max_c]``."""
        T = _check_temp(temp_c)
        return (T >= self.temp_min_c) & (T <= self.temp_max_c)

    def _dT(self, temp_c, clamp, warn):
        T = _check_temp(temp_c)
        if clamp:
            out = ~self.in_range(T)
            if warn and out.any():
                warnings.warn(
                    f"{out.sum()} of {len(T)} temperature(s) lie outside the calibrated range "
                    f"{self.temp_min_c:.1f} … {self.temp_max_c:.1f} °C (seen {T.min():.1f} … {T.max():.1f} °C); "
                    "they were clamped to its ends instead of extrapolating the polynomial. "
                    "Recalibrate over a wider range if the sensor really works there "
                    "(thermal.check_temperature raises instead).",
                    TemperatureRangeWarning, stacklevel=3)
            T = np.clip(T, self.temp_min_c, self.temp_max_c)
        return T - self.t_ref_c

    def bias(self, temp_c, *, clamp: bool = True, warn: bool = True) -> np.ndarray:
        """``b(T)``, shape ``(N, 3)``; temperatures outside the range are clamped (and warned about)."""
        return _poly(self.bias_coeffs, self._dT(temp_c, clamp, warn))

    def scale(self, temp_c, *, clamp: bool = True, warn: bool = True) -> np.ndarray:
        """``1 + s(T)``, shape ``(N, 3)`` (ones without a scale term)."""
        dT = self._dT(temp_c, clamp, warn)
        if self.scale_coeffs is None:
            return np.ones((len(dT), 3))
        return 1.0 + _poly(self.scale_coeffs, dT)

    def predict(self, true, temp_c, *, clamp: bool = False) -> np.ndarray:
        """The forward model ``(1 + s(T)) ⊙ x + b(T)`` for true values ``x`` (N, 3) (no clamping by default)."""
        x = validation.samples(true, "true values")
        T = _check_temp(temp_c, n=len(x))
        return self.scale(T, clamp=clamp) * x + self.bias(T, clamp=clamp)

    def compensate(self, samples, temp_c, *, warn: bool = True) -> np.ndarray:
        """Correct readings: ``(y − b(T_c)) ⊘ (1 + s(T_c))`` with ``T_c`` clamped to the calibrated range.

        Warns with :class:`TemperatureRangeWarning` when some temperature was
        clamped (``warn=False`` to silence; :func:`check_temperature` to refuse).
        """
        y = validation.samples(samples, "samples")
        T = _check_temp(temp_c, n=len(y))
        dT = self._dT(T, True, warn)
        scale = 1.0 if self.scale_coeffs is None else 1.0 + _poly(self.scale_coeffs, dT)
        return (y - _poly(self.bias_coeffs, dT)) / scale

    @classmethod
    def from_dict(cls, d: dict) -> "ThermalModel":
        """Inverse of :meth:`to_dict` (without residuals); also reads the dicts saved before issue 20.

        Examples
        --------
        >>> m = ThermalModel(np.array([[0.1, 0.0, 0.0], [0.01, 0.0, 0.0]]), 25.0, 10.0, 50.0)
        >>> ThermalModel.from_dict(m.to_dict()).bias([35.0])[0].round(6).tolist()
        [0.2, 0.0, 0.0]
        """
        if isinstance(d, dict) and "params" not in d and "bias_coeffs" in d:
            d = {**d, "params": {}}       # the old layout: the coefficients alone define the model
        m = super().from_dict(d)
        m.residuals = None
        return m


def compensate(model: ThermalModel, samples, temp_c, *, warn: bool = True) -> np.ndarray:
    """Function form of :meth:`ThermalModel.compensate`."""
    return model.compensate(samples, temp_c, warn=warn)


def check_temperature(temp_c, model: ThermalModel, *, margin_c: float = 0.0) -> np.ndarray:
    """Refuse temperatures outside the model's calibrated range (widened by ``margin_c``).

    Use it where clamping is not good enough, e.g. before trusting a
    compensated reading for a pre-flight check.

    Returns
    -------
    ndarray
        The temperatures, as a float array, when all are inside.

    Raises
    ------
    ValueError
        Saying how many are outside, by how much, and what to do.

    Examples
    --------
    >>> m = ThermalModel(np.zeros((2, 3)), 25.0, 10.0, 50.0)
    >>> check_temperature([12.0, 49.0], m).tolist()
    [12.0, 49.0]
    >>> check_temperature([55.0], m)
    Traceback (most recent call last):
    ...
    ValueError: 1 of 1 temperature(s) lie outside the calibrated range 10.0 … 50.0 °C (seen 55.0 … 55.0 °C, up to 5.0 K beyond it): recalibrate over a range that covers them, or let the heater hold the sensor inside it
    """
    T = _check_temp(temp_c)
    if margin_c < 0:
        raise ValueError(f"margin_c must be non-negative, got {margin_c}")
    lo, hi = model.temp_min_c - margin_c, model.temp_max_c + margin_c
    out = (T < lo) | (T > hi)
    if out.any():
        beyond = float(max(lo - T.min(), T.max() - hi, 0.0))
        raise ValueError(
            f"{out.sum()} of {len(T)} temperature(s) lie outside the calibrated range "
            f"{model.temp_min_c:.1f} … {model.temp_max_c:.1f} °C (seen {T.min():.1f} … {T.max():.1f} °C, "
            f"up to {beyond:.1f} K beyond it): recalibrate over a range that covers them, "
            "or let the heater hold the sensor inside it")
    return T


@keyword_only(1)
def distinct_temperatures(temp_c, *, min_step_c: float = 0.5) -> int:
    """How many distinct temperatures a recording holds, at least ``min_step_c`` apart.

    A sensor held at one temperature reports many slightly different values
    (noise, quantisation); they count as one point. Counted greedily over the
    sorted values: a value starts a new point when it lies ``min_step_c`` or
    more above the first value of the current one.

    Examples
    --------
    >>> distinct_temperatures([25.0, 25.01, 24.98, 30.2, 35.4])
    3
    """
    T = _check_temp(temp_c)
    if not min_step_c > 0:
        raise ValueError(f"min_step_c must be positive, got {min_step_c}")
    u = np.unique(T)
    count, i = 0, 0
    while i < len(u):                      # jump from each point's first value to the next point
        count += 1
        i = int(np.searchsorted(u, u[i] + min_step_c, side="left"))
    return count


@keyword_only(2)
def fit(temp_c, samples, *, order: int = 3, t_ref_c: float | None = None, reference=None,
        scale_order: int | None = None, min_step_c: float = 0.5) -> ThermalModel:
    """Fit a thermal bias (and optionally scale) model from a recording at known input, by linear least squares.

    Model: ``y_i = (1 + s_i(T)) x_i + b_i(T) + n_i`` on each axis ``i``, with ``b``
    and ``s`` polynomials in ``ΔT = T − T_ref``. Without ``reference`` the true
    input is taken as zero, so ``y = b(T)`` (a gyroscope at rest; for an
    accelerometer at rest pass the known specific force, or accept that the
    constant term then holds gravity too: only its change with temperature
    matters for compensation). The fit is made in ``ΔT`` scaled to ``[−1, 1]``
    for conditioning and converted back.

    Parameters
    ----------
    temp_c : array_like, shape (N,)
        Sensor temperature of every sample (°C).
    samples : array_like, shape (N, 3)
        Readings ``y``.
    order : int, default 3
        Order ``p`` of the bias polynomial (PX4 and ArduPilot use 3).
    t_ref_c : float, optional
        Reference temperature; default the middle of the recorded range.
    reference : array_like, shape (N, 3) or (3,), optional
        True input ``x`` for every sample (e.g. the specific force of each pose).
    scale_order : int, optional
        Order ``q`` of the scale polynomial; ``None`` (default): no scale term.
        Needs ``reference`` varying on every axis (several orientations at each
        temperature), or a scale error cannot be told from a bias.
    min_step_c : float, default 0.5
        Temperatures closer than this count as one point (see :func:`distinct_temperatures`).

    Returns
    -------
    ThermalModel
        Valid on the recorded range ``[min T, max T]``, with residuals, and the
        1σ ``std`` and ``covariance`` of the coefficients (``σ̂² (DᵀD)⁻¹`` per axis,
        ``σ̂²`` the residual variance of that axis; the axes are fitted independently,
        so coefficients of different axes are uncorrelated).

    Raises
    ------
    ValueError
        Wrong shapes, NaN, implausible temperatures (e.g. kelvin), a negative
        order, fewer distinct temperatures than ``order + 1``, or a scale term
        that the reference cannot separate from the bias.

    Examples
    --------
    >>> T = np.linspace(20.0, 50.0, 301)
    >>> truth = ThermalModel(np.array([[0.01, -0.02, 0.0], [1e-3, 0.0, 2e-4], [0.0, 1e-5, 0.0]]),
    ...                      t_ref_c=25.0, temp_min_c=20.0, temp_max_c=50.0)
    >>> m = fit(T, truth.bias(T), order=2, t_ref_c=25.0)
    >>> np.allclose(m.bias_coeffs, truth.bias_coeffs), (m.temp_min_c, m.temp_max_c)
    (True, (20.0, 50.0))
    """
    y = validation.samples(samples, "samples")
    T = _check_temp(temp_c, n=len(y))
    if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or order < 0:
        raise ValueError(f"order must be a non-negative integer, got {order!r}")
    if scale_order is not None and (not isinstance(scale_order, (int, np.integer)) or scale_order < 0):
        raise ValueError(f"scale_order must be None or a non-negative integer, got {scale_order!r}")
    n_t = distinct_temperatures(T, min_step_c=min_step_c)
    need = order + 1 if scale_order is None else max(order, scale_order) + 1
    if n_t < need:
        raise ValueError(
            f"a polynomial of order {max(order, scale_order or 0)} needs at least {need} distinct temperatures, "
            f"but the recording has {n_t} (at least {min_step_c} °C apart; it spans {T.min():.2f} … {T.max():.2f} °C): "
            "record a longer warm-up from a colder start, or lower the order")
    if reference is None:
        if scale_order is not None:
            raise ValueError("a scale term needs the true input: pass reference= (the known specific force "
                             "or rate of every sample)")
        x = np.zeros_like(y)
    else:
        x = np.asarray(reference, dtype=float)
        x = np.broadcast_to(x, y.shape) if x.shape == (3,) else validation.samples(x, "reference")
        if x.shape != y.shape:
            raise ValueError(f"reference must have shape (3,) or {y.shape}, got {x.shape}")
    tmin, tmax = float(T.min()), float(T.max())
    t_ref = 0.5 * (tmin + tmax) if t_ref_c is None else float(t_ref_c)
    _check_temp(t_ref, "t_ref_c")
    # Scaled variable u = (T − T_ref)/h; coefficient of ΔT^k is a_k / h^k.
    h = max(abs(tmax - t_ref), abs(tmin - t_ref), 1e-9)
    u = (T - t_ref) / h
    V = np.vander(u, order + 1, increasing=True)
    bias = np.zeros((order + 1, 3))
    scale = None if scale_order is None else np.zeros((scale_order + 1, 3))
    resid = np.zeros_like(y)
    nb = 3 * (order + 1)
    n_par = nb + (0 if scale is None else 3 * (scale_order + 1))
    std = np.full(n_par, np.inf)
    cov = np.zeros((n_par, n_par))
    for i in range(3):
        if scale_order is None:
            D = V
        else:
            Vs = np.vander(u, scale_order + 1, increasing=True) * x[:, i:i + 1]
            D = np.c_[V, Vs]
        target = y[:, i] - x[:, i]
        sv = np.linalg.svd(D / np.maximum(np.linalg.norm(D, axis=0), 1e-300), compute_uv=False)
        if sv[-1] < 1e-8 * sv[0]:
            axis = "xyz"[i]
            if scale_order is not None:
                raise ValueError(
                    f"on axis {axis} the reference does not change enough with respect to temperature to tell "
                    "a scale error from a bias: record the warm-up in several orientations (each axis up and "
                    "down), or fit the bias only (scale_order=None)")
            raise ValueError(f"the temperatures do not determine a polynomial of order {order} on axis {axis}: "
                             "record a wider temperature range or lower the order")
        coef, *_ = np.linalg.lstsq(D, target, rcond=None)
        r_i = target - D @ coef
        resid[:, i] = r_i
        powers = h ** np.arange(order + 1)
        bias[:, i] = coef[:order + 1] / powers
        if scale is not None:
            scale[:, i] = coef[order + 1:] / h ** np.arange(scale_order + 1)
        # Uncertainty in the scaled variable u, carried to ΔT by the same division by h^k.
        std_u, cov_u = free_covariance(D.T @ D, r_i, np.ones(D.shape[1], bool), len(y))
        back = 1.0 / np.r_[powers, [] if scale is None else h ** np.arange(scale_order + 1)]
        # Parameter j of this axis sits at row k of its block: index 3 k + i (then the scale block).
        idx = np.r_[3 * np.arange(order + 1) + i, [] if scale is None else nb + 3 * np.arange(scale_order + 1) + i]
        idx = idx.astype(int)
        std[idx] = std_u * back
        cov[np.ix_(idx, idx)] = cov_u * np.outer(back, back)
    return ThermalModel(bias_coeffs=bias, t_ref_c=t_ref, temp_min_c=tmin, temp_max_c=tmax,
                        scale_coeffs=scale, residuals=resid, n_temperatures=n_t, std=std, covariance=cov)


def typical_acc_model() -> ThermalModel:
    """A plausible MEMS accelerometer thermal bias (m/s²) for simulations, valid −40 … 85 °C, ``T_ref`` 25 °C.

    Offset temperature coefficients of 0.6–1.0 mg/K (consumer MEMS data sheets
    quote ±0.5 … ±1.5 mg/K), with some curvature; a 1 %·(1e-4/K) scale drift.
    """
    return ThermalModel(
        bias_coeffs=np.array([[0.05, -0.08, 0.12],
                              [8.0e-3, -6.0e-3, 1.0e-2],
                              [-1.0e-4, 8.0e-5, 1.5e-4],
                              [1.0e-6, -5.0e-7, -1.0e-6]]),
        t_ref_c=25.0, temp_min_c=-40.0, temp_max_c=85.0,
        scale_coeffs=np.array([[0.0, 0.0, 0.0], [1.0e-4, -8.0e-5, 1.2e-4]]))


def typical_gyro_model() -> ThermalModel:
    """A plausible MEMS gyroscope thermal bias (rad/s) for simulations, valid −40 … 85 °C, ``T_ref`` 25 °C.

    Offset temperature coefficients of about 0.015–0.023 °/s/K (data sheets of
    consumer MEMS gyros quote up to ±0.05 °/s/K), with some curvature.
    """
    return ThermalModel(
        bias_coeffs=np.array([[4.0e-3, -3.0e-3, 2.0e-3],
                              [3.0e-4, -2.5e-4, 4.0e-4],
                              [-4.0e-6, 3.0e-6, 5.0e-6],
                              [5.0e-8, 0.0, -6.0e-8]]),
        t_ref_c=25.0, temp_min_c=-40.0, temp_max_c=85.0)


# ---- the board and its heater -------------------------------------------------------------

@dataclass
class Board:
    """Lumped thermal model of the IMU on its board: ``C Ṫ = P_self + P_heater − G (T − T_amb)``.

    Defaults: ``C`` = 15 J/K and ``G`` = 0.1 W/K (time constant ``C/G`` = 150 s),
    ``P_self`` = 2 W (processor, regulators, sensors), so the IMU settles 20 K
    above the ambient air in still air.
    """

    heat_capacity: float = 15.0
    conductance: float = 0.1
    self_heating: float = 2.0

    def __post_init__(self):
        if not (self.heat_capacity > 0 and self.conductance > 0 and self.self_heating >= 0):
            raise ValueError("heat_capacity and conductance must be positive and self_heating non-negative")

    @property
    def time_constant(self) -> float:
        """``C / G`` (s)."""
        return self.heat_capacity / self.conductance


@dataclass
class Heater:
    """PI temperature controller driving a resistor: ``P = sat(k_p e + k_i ∫e, 0, P_max)``, ``e = T_set − T``.

    The integrator stops while the output saturates (conditional integration,
    so it does not wind up during the warm-up). Defaults: set point 50 °C,
    ``k_p`` = 5 W/K, ``k_i`` = 0.1 W/(K s), ``P_max`` = 4 W. With the default
    :class:`Board` the closed loop ``C s² + (G + k_p) s + k_i`` has its slow pole
    at about 50 s.
    """

    setpoint_c: float = 50.0
    kp: float = 5.0
    ki: float = 0.1
    max_power: float = 4.0

    def __post_init__(self):
        _check_temp(self.setpoint_c, "setpoint_c")
        if not (self.kp >= 0 and self.ki >= 0 and self.max_power > 0):
            raise ValueError("kp and ki must be non-negative and max_power positive")


@dataclass
class ThermalSession(ShortRepr):
    """A simulated IMU recording with its temperatures.

    ``t`` (s), ``temp_c`` the temperature the IMU's sensor reports (°C, with
    noise), ``temp_true_c`` the die temperature, ``ambient_c`` the air,
    ``heater_w`` the heater power (W, zeros without heater), ``acc`` (m/s²) and
    ``gyro`` (rad/s) readings, the true ``f`` and ``omega``, and the true
    thermal errors ``acc_bias``, ``gyro_bias`` (``reading − true − noise``).
    """

    t: np.ndarray
    temp_c: np.ndarray
    temp_true_c: np.ndarray
    ambient_c: np.ndarray
    heater_w: np.ndarray
    acc: np.ndarray
    gyro: np.ndarray
    f: np.ndarray
    omega: np.ndarray
    acc_bias: np.ndarray
    gyro_bias: np.ndarray
    acc_model: ThermalModel = field(repr=False)
    gyro_model: ThermalModel = field(repr=False)
    setpoint_c: float | None = None

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else float("nan")


def _per_sample(v, n, name):
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        return np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must be a number or an array of shape ({n},), one value per sample; got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or inf")
    return a


def simulate_warmup(duration: float = 900.0, *, rate: float = 50.0, ambient_c=25.0, board: Board | None = None,
                    heater: Heater | None = None, conductance=None, temp0_c: float | None = None,
                    acc_model: ThermalModel | None = None, gyro_model: ThermalModel | None = None,
                    R=None, omega=None, g: float = G, acc_noise_density: float = 1.5e-3,
                    gyro_noise_density: float = 1.7e-4, temp_noise_c: float = 0.02,
                    rng: np.random.Generator) -> ThermalSession:
    """An IMU at rest on a board that warms up after power-on, with or without a heater.

    Parameters
    ----------
    duration : float
        Length of the recording (s).
    rate : float
        Sample rate (Hz) of the IMU and of the temperature loop.
    ambient_c : float or array_like, shape (N,)
        Air temperature around the board (°C); an array to let it change (take-off).
    board : Board, optional
        Heat capacity, conductance and self-heating (default :class:`Board`).
    heater : Heater, optional
        A PI-controlled heater; ``None``: no heater.
    conductance : float or array_like, shape (N,), optional
        Override of ``board.conductance`` (W/K), e.g. larger in flight (airflow).
    temp0_c : float, optional
        Temperature at power-on; default the first ambient temperature.
    acc_model, gyro_model : ThermalModel, optional
        True thermal errors (default :func:`typical_acc_model`, :func:`typical_gyro_model`).
    R : array_like, shape (3, 3) or (N, 3, 3), optional
        Body-to-earth attitude (default level).
    omega : array_like, shape (3,) or (N, 3), optional
        True body rate (rad/s), default zero (at rest; consistent with ``R`` is up to you).
    g : float
    acc_noise_density, gyro_noise_density : float
        White-noise densities (m/s²/√Hz, rad/s/√Hz).
    temp_noise_c : float
        Standard deviation of the temperature reading (°C).
    rng : numpy.random.Generator

    Returns
    -------
    ThermalSession

    Examples
    --------
    >>> s = simulate_warmup(600.0, rng=np.random.default_rng(0))
    >>> round(float(s.temp_true_c[0]), 1), round(float(s.temp_true_c[-1]), 1)   # 25 °C → towards 45 °C
    (25.0, 44.6)
    >>> h = simulate_warmup(600.0, heater=Heater(50.0), rng=np.random.default_rng(0))
    >>> bool(abs(h.temp_true_c[-1] - 50.0) < 0.2)
    True
    """
    validation.generator(rng)
    if not (np.isfinite(duration) and duration > 0 and np.isfinite(rate) and rate > 0):
        raise ValueError(f"duration and rate must be positive, got {duration} s and {rate} Hz")
    n = int(round(duration * rate))
    if n < 2:
        raise ValueError("the recording must hold at least two samples: raise duration or rate")
    dt = 1.0 / rate
    board = Board() if board is None else board
    amb = _per_sample(ambient_c, n, "ambient_c")
    _check_temp(amb, "ambient_c")
    G_ = _per_sample(board.conductance if conductance is None else conductance, n, "conductance")
    if np.any(G_ <= 0):
        raise ValueError("conductance must be positive")
    T0 = float(amb[0]) if temp0_c is None else float(_check_temp(temp0_c, "temp0_c")[0])
    acc_model = typical_acc_model() if acc_model is None else acc_model
    gyro_model = typical_gyro_model() if gyro_model is None else gyro_model

    # Temperature loop: exact step of the first-order system for a power held over dt.
    temp = np.empty(n)
    meas = np.empty(n)
    power = np.zeros(n)
    tn = temp_noise_c * rng.standard_normal(n)
    decay = np.exp(-dt * G_ / board.heat_capacity)
    T = T0
    integ = 0.0
    for k in range(n):
        temp[k] = T
        meas[k] = T + tn[k]
        P_h = 0.0
        if heater is not None:
            e = heater.setpoint_c - meas[k]
            u = heater.kp * e + heater.ki * integ
            P_h = min(max(u, 0.0), heater.max_power)
            if (0.0 < u < heater.max_power) or (u >= heater.max_power and e < 0) or (u <= 0 and e > 0):
                integ += e * dt
        power[k] = P_h
        T_inf = amb[k] + (board.self_heating + P_h) / G_[k]
        T = T_inf + (T - T_inf) * decay[k]
    _check_temp(temp, "simulated temperature")

    Rm = np.eye(3) if R is None else np.asarray(R, dtype=float)
    f = specific_force(Rm, g=g)
    f = np.broadcast_to(f, (n, 3)).copy()
    w = np.zeros((n, 3)) if omega is None else np.broadcast_to(np.asarray(omega, float), (n, 3)).copy()
    acc_err = acc_model.predict(f, temp) - f
    gyro_err = gyro_model.predict(w, temp) - w
    acc = f + acc_err + noise.white_noise(n, acc_noise_density, dt, rng=rng)
    gyro = w + gyro_err + noise.white_noise(n, gyro_noise_density, dt, rng=rng)
    return ThermalSession(t=np.arange(n) * dt, temp_c=meas, temp_true_c=temp, ambient_c=amb, heater_w=power,
                          acc=acc, gyro=gyro, f=f, omega=w, acc_bias=acc_err, gyro_bias=gyro_err,
                          acc_model=acc_model, gyro_model=gyro_model,
                          setpoint_c=None if heater is None else float(heater.setpoint_c))


# ---- what the homework computes -----------------------------------------------------------

def warmed_up(t, temp_c, setpoint_c: float, *, tol_c: float = 0.5, hold: float = 10.0) -> float:
    """When the "IMU warming up" message goes away: the first time the temperature has stayed within ``tol_c`` of the set point for ``hold`` seconds.

    Returns the time ``t_k`` (s) of the first sample such that every sample in
    ``[t_k − hold, t_k]`` lies within ``setpoint_c ± tol_c`` (and the record
    covers that whole window).

    Raises
    ------
    ValueError
        If that never happens in the recording (the heater is too weak for the
        ambient, or the set point lies below what the board reaches by itself).

    Examples
    --------
    >>> t = np.arange(0.0, 100.0, 1.0)
    >>> T = np.minimum(25.0 + t, 50.0)            # reaches 49.5 °C at t = 24.5 s
    >>> warmed_up(t, T, 50.0, tol_c=0.5, hold=10.0)
    35.0
    """
    t = validation.times(t, regular=False, min_samples=1)
    T = _check_temp(temp_c, n=len(t))
    if not (tol_c > 0 and hold >= 0):
        raise ValueError("tol_c must be positive and hold non-negative")
    ok = np.abs(T - setpoint_c) <= tol_c
    # Start of the current in-band run at every sample.
    idx = np.arange(len(t))
    run_start = np.maximum.accumulate(np.where(~ok, idx + 1, 0))
    good = ok & (run_start < len(t))
    start_t = t[np.minimum(run_start, len(t) - 1)]
    cand = np.flatnonzero(good & (t - start_t >= hold - 1e-9) & (t - t[0] >= hold - 1e-9))
    if len(cand) == 0:
        raise ValueError(
            f"the temperature never stays within {setpoint_c} ± {tol_c} °C for {hold} s "
            f"(it spans {T.min():.1f} … {T.max():.1f} °C): the heater cannot reach or hold its set point here")
    return float(t[cand[0]])


@renamed(window="span")
def window_mean(t, samples, span) -> np.ndarray:
    """Mean of the samples with ``span[0] ≤ t < span[1]`` (a span of time, s), shape ``(3,)``.

    ``window=`` is the old keyword of ``span``.

    Examples
    --------
    >>> window_mean([0.0, 1.0, 2.0, 3.0], np.arange(12.0).reshape(4, 3), (1.0, 3.0)).tolist()
    [4.5, 5.5, 6.5]
    """
    x = validation.samples(samples, "samples")
    t = validation.times(t, len(x), regular=False, min_samples=1)
    # The messages still say "window" (the homework's word for it).
    return x[validation.span(span, t, name="window")].mean(axis=0)


@renamed(cal_window="cal_span", use_window="use_span")
def residual_bias(t, samples, cal_span, use_span) -> np.ndarray:
    """Bias left when a constant bias is calibrated in one span of time and removed in another (still sensor).

    ``mean(y | use_span) − mean(y | cal_span)``: what remains in the
    corrected reading during ``use_span`` if the bias is taken as the mean
    over ``cal_span`` (the power-on gyro calibration, or an accelerometer
    calibration made at another temperature), for a sensor whose true input
    is the same in both. Spans are ``(t_start, t_stop)`` in seconds;
    ``cal_window=``/``use_window=`` are the old keywords.

    Examples
    --------
    >>> s = simulate_warmup(900.0, rng=np.random.default_rng(1))
    >>> r = residual_bias(s.t, s.gyro, (0.0, 10.0), (840.0, 900.0))   # calibrated at 25 °C, used at ~45 °C
    >>> np.round(np.rad2deg(r), 2)                                      # °/s
    array([ 0.26, -0.2 ,  0.53])
    """
    return window_mean(t, samples, use_span) - window_mean(t, samples, cal_span)


# ---- PX4 parameters ------------------------------------------------------------------------

_PX4_TYPE = {"accel": "A", "gyro": "G"}


def _px4_prefix(sensor, instance, who):
    """``TC_<A|G><instance>``; ``sensor`` is required (it was positional with the default ``'gyro'``)."""
    if sensor is None:
        warn_deprecated(f"{who}(...) without sensor= (it meant sensor='gyro')", f"{who}(..., sensor='gyro')",
                        stacklevel=5)   # the caller of to_px4, past keyword_only's wrapper
        sensor = "gyro"
    validation.choice(sensor, _PX4_TYPE, "sensor")
    return sensor, f"TC_{_PX4_TYPE[sensor]}{instance}"


@keyword_only(1)
def to_px4(model: ThermalModel, *, sensor: str | None = None, instance: int = 0) -> dict:
    """PX4 thermal-compensation parameters ``TC_<A|G><i>_X<k>_<axis>``, ``_TREF``, ``_TMIN``, ``_TMAX``.

    ``sensor`` (``'accel'`` or ``'gyro'``) is required. PX4 computes ``offset = Σ_k X_k ΔT^k`` with ``ΔT = T − TREF`` (``T``
    clamped to ``[TMIN, TMAX]``) and corrects ``(raw − offset) · SCL``: the same
    model with a bias polynomial of order ≤ 3 and a constant scale (``TC_A<i>_SCL_<axis>``
    for the accelerometer only, ``1 / (1 + s₀)``).

    Raises
    ------
    ValueError
        For an order above 3, a temperature-dependent scale, or a scale on the gyro.

    Examples
    --------
    >>> p = to_px4(fit(np.linspace(20, 60, 50), np.zeros((50, 3)), order=3), sensor="gyro")
    >>> sorted(k for k in p if not k.startswith("TC_G0_X"))
    ['TC_G0_TMAX', 'TC_G0_TMIN', 'TC_G0_TREF']
    """
    sensor, p = _px4_prefix(sensor, instance, "to_px4")
    if model.order > 3:
        raise ValueError(f"PX4 stores offset polynomials up to order 3; this model has order {model.order}")
    sc = model.scale_coeffs
    if sc is not None and (len(sc) > 1 and np.any(sc[1:] != 0)):
        raise ValueError("PX4 assumes scale factors independent of temperature: fit with scale_order=0 or None")
    if sc is not None and sensor == "gyro" and np.any(sc != 0):
        raise ValueError("PX4's gyro thermal compensation has no scale factor")
    c = np.zeros((4, 3))
    c[:model.order + 1] = model.bias_coeffs
    out = {f"{p}_X{k}_{i}": float(c[k, i]) for k in range(4) for i in range(3)}
    if sensor == "accel":
        s0 = np.zeros(3) if sc is None else sc[0]
        out.update({f"{p}_SCL_{i}": float(1.0 / (1.0 + s0[i])) for i in range(3)})
    out.update({f"{p}_TREF": float(model.t_ref_c), f"{p}_TMIN": float(model.temp_min_c),
                f"{p}_TMAX": float(model.temp_max_c)})
    return out


@keyword_only(1)
def from_px4(params: dict, *, sensor: str | None = None, instance: int = 0) -> ThermalModel:
    """Inverse of :func:`to_px4` (order-3 bias, constant scale for the accelerometer); ``sensor`` is required."""
    sensor, p = _px4_prefix(sensor, instance, "from_px4")
    try:
        c = np.array([[params[f"{p}_X{k}_{i}"] for i in range(3)] for k in range(4)], float)
        tref, tmin, tmax = (float(params[f"{p}_{n}"]) for n in ("TREF", "TMIN", "TMAX"))
        scale = None
        if sensor == "accel":
            scl = np.array([params[f"{p}_SCL_{i}"] for i in range(3)], float)
            scale = None if np.allclose(scl, 1.0) else (1.0 / scl - 1.0)[None, :]
    except KeyError as e:
        raise ValueError(f"PX4 parameter {e.args[0]} is missing") from None
    return ThermalModel(c, tref, tmin, tmax, scale_coeffs=scale)
