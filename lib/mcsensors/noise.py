"""Sensor noise: white noise, bias instability and random walk from noise densities, and the Allan deviation.

The lecture's measurement models all read *measured = true + bias + white
noise*, with a bias that follows a Gaussian random walk ``ḃ = n_b``. In
discrete time with step ``Δt``:

* white noise of density ``N`` (unit/√Hz) has standard deviation ``N / √Δt``;
* a random walk of density ``K`` (unit·√Hz, i.e. unit/s/√Hz for a rate) grows
  by ``K √Δt`` standard deviations per step;
* *bias instability* ``B`` (unit) is flicker noise, two-sided power spectral
  density ``B² / (2π f)``; :func:`flicker_noise` draws it by shaping white
  noise in the frequency domain.

The Allan deviation tells these apart on a still recording (IEEE Std 952):

=================  ===========  =====================================  ================
term               slope        ``σ(τ)``                               read off at
=================  ===========  =====================================  ================
white noise ``N``  −½           ``N / √τ``                             ``τ = 1 s``
bias instab. ``B`` 0            ``√(2 ln 2 / π) B ≈ 0.664 B``          the flat floor
random walk ``K``  +½           ``K √(τ / 3)``                         ``τ = 3 s``
=================  ===========  =====================================  ================

For a gyroscope ``N`` is the *angle random walk* (rad/s/√Hz = rad/√s) and
``K`` the *rate random walk*; for an accelerometer ``N`` is the *velocity
random walk*. Nothing here is specific to inertial sensors: a barometer's
pressure or a range finder's distance at rest is read the same way.

:func:`allan_deviation` computes the overlapping estimator with confidence
bounds from its equivalent degrees of freedom (chi-squared, as in NIST SP 1065);
:func:`identify_noise` reads ``N``, ``B`` and ``K`` either by a least-squares fit
of the whole curve (default) or from the slopes, as the standard describes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import nnls
from scipy.signal import lfilter
from scipy.stats import chi2

from . import validation
from ._compat import keyword_only
from .results import FitResult, ShortRepr

__all__ = ["white_noise", "random_walk", "flicker_noise", "gauss_markov", "simulate",
           "allan_deviation", "AllanDeviation", "identify_noise", "NoiseFit"]


# The checks every generator makes, with the names of its arguments in the messages.
_check_rng = validation.generator


def _check_dt(dt):
    validation.positive(dt, "the sample interval dt")


def _check_n(n):
    validation.count(n, "the number of samples n")


def white_noise(n: int, density, dt: float, *, rng: np.random.Generator, axes: int = 3) -> np.ndarray:
    """``n`` samples of white Gaussian noise of ``density`` per axis, shape ``(n, axes)``.

    Examples
    --------
    >>> w = white_noise(100_000, 0.01, 0.01, rng=np.random.default_rng(0))
    >>> round(float(w.std()), 2)     # 0.01 / sqrt(0.01)
    0.1
    """
    _check_rng(rng)
    _check_dt(dt)
    return np.asarray(density, float) / np.sqrt(dt) * rng.standard_normal((n, axes))


def random_walk(n: int, density, dt: float, *, rng: np.random.Generator, x0=0.0, axes: int = 3) -> np.ndarray:
    """A Gaussian random walk ``ḃ = n_b`` sampled ``n`` times, starting at ``x0``.

    Examples
    --------
    >>> b = random_walk(4, 0.0, 0.1, rng=np.random.default_rng(0), x0=[1.0, 2.0, 3.0])
    >>> b[-1].tolist()
    [1.0, 2.0, 3.0]
    """
    _check_rng(rng)
    _check_dt(dt)
    steps = np.asarray(density, float) * np.sqrt(dt) * rng.standard_normal((n, axes))
    steps[0] = 0.0
    return np.asarray(x0, float) + np.cumsum(steps, axis=0)


_random_walk = random_walk  # simulate() has an argument of that name


def flicker_noise(n: int, bias_instability, dt: float, *, rng: np.random.Generator,
                  axes: int = 3) -> np.ndarray:
    """Flicker (1/f) noise whose Allan deviation has the floor ``0.664 B``, shape ``(n, axes)``.

    White Gaussian noise is shaped in the frequency domain to the two-sided
    power spectral density ``B² / (2π f)`` of IEEE Std 952's bias-instability
    term (zero mean; the record is one period of the synthesis, so the floor
    holds for ``τ`` up to about a tenth of the record).

    Parameters
    ----------
    n : int
    bias_instability : float or array_like, shape (axes,)
        ``B`` per axis, in the unit of the signal.
    dt : float
        Sample interval (s).
    rng : numpy.random.Generator
    axes : int

    Examples
    --------
    >>> x = flicker_noise(2 ** 18, 1e-3, 0.01, rng=np.random.default_rng(0), axes=1)[:, 0]
    >>> ad = allan_deviation(x, 0.01, taus=[0.1, 1.0, 10.0])
    >>> np.round(ad.adev / 1e-3, 2)       # flat at sqrt(2 ln 2 / pi) = 0.664, within its scatter
    array([0.66, 0.67, 0.7 ])
    """
    _check_rng(rng)
    _check_dt(dt)
    _check_n(n)
    B = np.broadcast_to(np.asarray(bias_instability, float), (axes,))
    W = np.fft.rfft(rng.standard_normal((n, axes)), axis=0)
    f = np.fft.rfftfreq(n, dt)
    # Unit white noise has one-sided PSD 2 dt; the target one-sided PSD is B² / (π f).
    gain = np.zeros_like(f)
    gain[1:] = np.sqrt(1.0 / (2 * np.pi * f[1:] * dt))
    return np.fft.irfft(W * gain[:, None], n=n, axis=0) * B


def gauss_markov(n: int, sigma, tau: float, dt: float, *, rng: np.random.Generator, axes: int = 3,
                 x0=None) -> np.ndarray:
    """A first-order Gauss–Markov process ``ḃ = −b/τ + w`` with stationary standard deviation ``sigma``.

    Often used for a correlated bias; its Allan deviation peaks at about
    ``0.62 σ`` near ``τ ≈ 1.9 τ_c``. Exact discretisation
    ``b_{k+1} = e^{−Δt/τ} b_k + σ √(1 − e^{−2Δt/τ}) w_k``.

    Examples
    --------
    >>> b = gauss_markov(200_000, 0.5, 1.0, 0.01, rng=np.random.default_rng(0), axes=1)
    >>> round(float(b.std()), 1)
    0.5
    """
    _check_rng(rng)
    _check_dt(dt)
    _check_n(n)
    if not np.isfinite(tau) or tau <= 0:
        raise ValueError(f"the correlation time tau must be positive, got {tau}")
    sigma = np.broadcast_to(np.asarray(sigma, float), (axes,))
    a = np.exp(-dt / tau)
    w = rng.standard_normal((n, axes)) * np.sqrt(1 - a * a)
    start = rng.standard_normal(axes) if x0 is None else np.asarray(x0, float) / np.where(sigma > 0, sigma, 1)
    w[0] = start
    return lfilter([1.0], [1.0, -a], w, axis=0) * sigma


def simulate(n: int, dt: float, *, white=0.0, bias_instability=0.0, random_walk=0.0,
             rng: np.random.Generator, axes: int = 3) -> np.ndarray:
    """The sum of white noise ``N``, flicker noise ``B`` and a random walk ``K`` (the three IEEE 952 terms).

    Examples
    --------
    >>> x = simulate(10, 0.01, white=0.1, rng=np.random.default_rng(0))
    >>> x.shape
    (10, 3)
    """
    out = white_noise(n, white, dt, rng=rng, axes=axes)
    if np.any(np.asarray(bias_instability) != 0):
        out += flicker_noise(n, bias_instability, dt, rng=rng, axes=axes)
    if np.any(np.asarray(random_walk) != 0):
        out += _random_walk(n, random_walk, dt, rng=rng, axes=axes)
    return out


# ---- Allan deviation ----------------------------------------------------------------------

#: Slopes of ``log σ`` against ``log τ`` of the noise types, and their names.
_SLOPES = {"quantization": -1.0, "white": -0.5, "flicker": 0.0, "random_walk": 0.5}


def _edf(kind: str, N: int, m: np.ndarray) -> np.ndarray:
    """Equivalent degrees of freedom of the overlapping Allan variance (NIST SP 1065, sec. 5.3).

    ``N`` is the number of *phase* points (``n + 1`` for ``n`` rate samples), ``m``
    the averaging factor. White noise on a rate is "white FM" in that
    terminology, flicker on a rate "flicker FM", a random walk "random-walk FM",
    and quantization of the angle "white PM".
    """
    m = np.asarray(m, float)
    if kind == "quantization":
        e = (N + 1) * (N - 2 * m) / (2 * (N - m))
    elif kind == "white":
        e = (3 * (N - 1) / (2 * m) - 2 * (N - 2) / N) * 4 * m ** 2 / (4 * m ** 2 + 5)
    elif kind == "flicker":
        e = np.where(m == 1, 2 * (N - 2) ** 2 / (2.3 * N - 4.9), 5 * N ** 2 / (4 * m * (N + 3 * m)))
    elif kind == "random_walk":
        e = (N - 2) / m * ((N - 1) ** 2 - 3 * m * (N - 1) + 4 * m ** 2) / (N - 3) ** 2
    else:  # pragma: no cover - guarded by the caller
        raise ValueError(kind)
    return np.maximum(e, 1.0)


@dataclass
class AllanDeviation(ShortRepr):
    """Overlapping Allan deviation of a still recording.

    Attributes
    ----------
    taus : ndarray, shape (M,)
        Averaging times (s).
    adev : ndarray, shape (M,) or (M, axes)
        Allan deviation, in the unit of the signal.
    lower, upper : ndarray, like ``adev``
        Confidence bounds (``confidence``, 68.3 % by default) from the
        chi-squared distribution with ``edf`` degrees of freedom.
    edf : ndarray, like ``adev``
        Equivalent degrees of freedom of each estimate.
    noise_type : ndarray of str, like ``adev``
        The noise type assumed for ``edf`` at each point (``"white"``,
        ``"flicker"``, ``"random_walk"`` or ``"quantization"``).
    confidence : float
    n : int
        Number of samples used.
    """

    taus: np.ndarray
    adev: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    edf: np.ndarray = field(default=None, repr=False)
    noise_type: np.ndarray = field(default=None, repr=False)
    confidence: float = 0.683
    n: int = 0

    def identify(self, axis: int | None = None, **kwargs) -> "NoiseFit":
        """:func:`identify_noise` on one axis (``axis`` may be omitted for 1-D data), weighted by ``edf``."""
        adev, edf = self.adev, self.edf
        if adev.ndim == 2:
            if axis is None:
                raise ValueError(f"this Allan deviation has {adev.shape[1]} axes: pass axis=0, 1, …")
            adev, edf = adev[:, axis], edf[:, axis]
        return identify_noise(self.taus, adev, edf=edf, **kwargs)


def _local_slope(taus, adev):
    lt = np.log(taus)
    la = np.log(np.maximum(adev, np.finfo(float).tiny))
    if len(taus) < 3:
        return np.full(adev.shape, -0.5)
    s = np.gradient(la, lt, axis=0)
    # A three-point running mean: the estimate's own scatter should not flip the type.
    k = np.ones(3) / 3
    pad = np.concatenate([s[:1], s, s[-1:]], axis=0)
    return np.apply_along_axis(lambda v: np.convolve(v, k, mode="valid"), 0, pad)


@keyword_only(2)
def allan_deviation(x, dt: float, *, taus=None, n_taus: int = 60, confidence: float = 0.683,
                    noise_type: str = "auto") -> AllanDeviation:
    """Overlapping Allan deviation of ``x`` sampled every ``dt`` seconds, with confidence bounds.

    ``σ²(τ) = ⟨(θ_{k+2m} − 2θ_{k+m} + θ_k)²⟩ / (2τ²)`` with ``τ = m Δt`` and
    ``θ`` the running integral of ``x`` (the angle for a rate), averaged over
    every start ``k`` (fully overlapping).

    Parameters
    ----------
    x : array_like, shape (N,) or (N, axes)
        A still recording (rate, acceleration, pressure, range, …).
    dt : float
        Sample interval (s).
    taus : array_like, optional
        Averaging times; default: ``n_taus`` log-spaced cluster sizes up to ``N/9``.
    n_taus : int
    confidence : float, default 0.683
        Probability of the band ``[lower, upper]`` (0.683: "1σ").
    noise_type : {"auto", "white", "flicker", "random_walk", "quantization"}
        The noise type that sets the equivalent degrees of freedom. ``"auto"``
        takes it at each ``τ`` from the local slope of the estimate itself.

    Returns
    -------
    AllanDeviation

    Raises
    ------
    ValueError
        Wrong shape, NaN/inf, non-positive ``dt``, fewer than 10 samples, no
        usable ``τ``, an unknown ``noise_type`` or a confidence outside (0, 1).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> ad = allan_deviation(white_noise(200_000, 0.01, 0.01, rng=rng, axes=1)[:, 0], 0.01)
    >>> i = np.argmin(abs(ad.taus - 1.0))
    >>> bool(abs(ad.adev[i] / 0.01 - 1) < 0.05)   # white noise: σ(1 s) equals the density
    True
    >>> bool(ad.lower[i] < ad.adev[i] < ad.upper[i]), str(ad.noise_type[i])
    (True, 'white')
    """
    x = np.asarray(x, dtype=float)
    if x.ndim not in (1, 2):
        raise ValueError(f"x must have shape (N,) or (N, axes), got {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("x contains NaN or inf: cut the recording to a clean stretch first")
    _check_dt(dt)
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie between 0 and 1, got {confidence}")
    if noise_type != "auto" and noise_type not in _SLOPES:
        raise ValueError(f"unknown noise_type {noise_type!r}: use 'auto' or one of {', '.join(_SLOPES)}")
    n = len(x)
    if n < 10:
        raise ValueError(f"the recording has {n} samples; an Allan deviation needs at least 10")
    if taus is None:
        m = np.unique(np.logspace(0, np.log10(max((n - 1) // 9, 1)), n_taus).astype(int))
    else:
        m = np.unique(np.round(np.asarray(taus, float) / dt).astype(int))
        m = m[(m >= 1) & (m <= (n - 1) // 2)]
        if not len(m):
            raise ValueError(f"no requested tau between {dt} s and {(n - 1) // 2 * dt} s")
    # Running integral, centred first so that the differences keep their precision; one
    # contiguous row per axis, so every difference below runs over contiguous memory.
    xc = (x - x.mean(axis=0)).reshape(n, -1).T
    theta = np.zeros((xc.shape[0], n + 1))
    np.cumsum(xc, axis=1, out=theta[:, 1:])
    avar = np.empty((len(m), xc.shape[0]))
    buf = np.empty(n + 1)
    for a, th in enumerate(theta):
        for i, mi in enumerate(m):
            k = n + 1 - 2 * mi
            d = buf[:k]
            np.subtract(th[2 * mi:], th[mi:-mi], out=d)
            d -= th[mi:-mi]
            d += th[:k]
            avar[i, a] = (d @ d) / k / (2 * mi * mi)
    avar = avar.reshape((len(m),) + x.shape[1:])
    adev = np.sqrt(avar)
    taus_out = m * dt
    mm = m.reshape((-1,) + (1,) * (adev.ndim - 1)) * np.ones_like(adev)
    if noise_type == "auto":
        slope = _local_slope(taus_out, adev)
        names = np.array(list(_SLOPES))
        centres = np.array(list(_SLOPES.values()))
        kind = names[np.argmin(np.abs(slope[..., None] - centres), axis=-1)]
    else:
        kind = np.full(adev.shape, noise_type)
    edf = np.empty_like(adev)
    for name in _SLOPES:
        sel = kind == name
        if sel.any():
            edf[sel] = _edf(name, n + 1, mm[sel])
    alpha = 1 - confidence
    lo = adev * np.sqrt(edf / chi2.ppf(1 - alpha / 2, edf))
    hi = adev * np.sqrt(edf / chi2.ppf(alpha / 2, edf))
    return AllanDeviation(taus=taus_out, adev=adev, lower=lo, upper=hi, edf=edf, noise_type=kind,
                          confidence=float(confidence), n=n)


@dataclass(repr=False)
class NoiseFit(FitResult):
    """Noise parameters read from an Allan deviation (IEEE Std 952 terms).

    ``white`` is the white-noise density ``N`` (unit/√Hz: angle or velocity
    random walk), ``bias_instability`` ``B`` (unit), ``random_walk`` the rate
    random walk ``K`` (unit·√Hz, i.e. unit/s per √s). With ``method="slopes"``
    a term whose slope never shows in the curve is ``nan``. ``tau_floor`` is
    the averaging time at the minimum of the curve (s).

    A :class:`~mcsensors.results.FitResult` with ``params = (white,
    bias_instability, random_walk)``; ``std`` is NaN (neither reading gives
    one), and ``residuals`` (from :func:`identify_noise`) are the relative
    errors ``model(τ)/σ(τ) − 1`` of the curve at the ``τ`` it was read from.
    """

    white: float = float("nan")
    bias_instability: float = float("nan")
    random_walk: float = float("nan")
    method: str = "fit"
    tau_floor: float = float("nan")

    _saved = ("method", "tau_floor")

    def __post_init__(self):
        terms = (self.white, self.bias_instability, self.random_walk)
        if np.size(self.params) == 3 and np.isnan(terms).all():     # rebuilt from params (from_dict)
            self.white, self.bias_instability, self.random_walk = map(float, self.params)
        self.params = np.array([self.white, self.bias_instability, self.random_walk], dtype=float)
        self.names = ("white", "bias_instability", "random_walk")
        if np.shape(self.std) != (3,):
            self.std = np.full(3, np.nan)
        if np.shape(self.covariance) != (3, 3):
            self.covariance = np.full((3, 3), np.nan)

    def model(self, taus):
        """The fitted Allan deviation at ``taus``."""
        taus = np.asarray(taus, float)
        terms = np.nan_to_num([self.white, self.bias_instability, self.random_walk])
        return np.sqrt(terms[0] ** 2 / taus + _B_FACTOR * terms[1] ** 2 + terms[2] ** 2 * taus / 3)


_B_FACTOR = 2 * np.log(2) / np.pi  # the flat floor is about 0.664 B


def identify_noise(taus, adev, *, method: str = "fit", edf=None, slope_tol: float = 0.15) -> NoiseFit:
    """Read ``N``, ``B`` and ``K`` off one axis of an Allan deviation.

    Parameters
    ----------
    taus, adev : array_like, shape (M,)
        Averaging times (s) and Allan deviation of one axis.
    method : {"fit", "slopes"}
        ``"fit"`` (default): non-negative least squares of
        ``σ²(τ) = N²/τ + (2 ln 2/π) B² + K² τ/3`` in relative error, so every
        decade of ``τ`` counts alike (weighted by ``edf`` when given), using the
        whole curve. Without ``edf`` every point weighs the same (as in earlier
        versions); with ``edf`` each is weighted by ``√edf``, which trusts the
        long-τ points, built from few clusters, less and recovers ``B`` and
        ``K`` much better (:meth:`AllanDeviation.identify` does this).
        ``"slopes"``: the reading of IEEE Std 952: ``N`` from the
        part of slope −½ extended to ``τ = 1 s``, ``B`` from the minimum divided
        by 0.664, ``K`` from the part of slope +½ extended to ``τ = 3 s``.
    edf : array_like, shape (M,), optional
        Equivalent degrees of freedom (from :func:`allan_deviation`) to weight the fit.
    slope_tol : float
        For ``"slopes"``: how far the local slope may be from −½ or +½.

    Returns
    -------
    NoiseFit

    Examples
    --------
    >>> t = np.logspace(-2, 3, 50)
    >>> fit = identify_noise(t, np.sqrt(0.01 ** 2 / t + 0.001 ** 2 * t / 3))
    >>> round(fit.white, 6), round(fit.random_walk, 6)
    (0.01, 0.001)
    >>> s = identify_noise(t, np.sqrt(0.01 ** 2 / t + 0.001 ** 2 * t / 3), method="slopes")
    >>> round(s.white, 4), round(s.random_walk, 4)
    (0.01, 0.001)
    """
    taus = np.asarray(taus, float)
    adev = np.asarray(adev, float)
    if taus.shape != adev.shape or adev.ndim != 1:
        raise ValueError("taus and adev must be 1-D arrays of the same length (fit one axis at a time)")
    if len(taus) < 3:
        raise ValueError(f"{len(taus)} point(s) of the Allan deviation; at least 3 are needed")
    if not (np.isfinite(taus).all() and np.isfinite(adev).all()) or (taus <= 0).any() or (adev <= 0).any():
        raise ValueError("taus and adev must be finite and positive")
    tau_floor = float(taus[np.argmin(adev)])
    if method == "fit":
        # Each point's relative error is about 1/√(2 edf): weight by √edf when it is known.
        w = np.ones_like(taus) if edf is None else np.sqrt(np.asarray(edf, float))
        if w.shape != taus.shape:
            raise ValueError("edf must have the same shape as taus")
        A = np.c_[1 / taus, np.full_like(taus, _B_FACTOR), taus / 3] / adev[:, None] ** 2
        coef, _ = nnls(A * w[:, None], w)
        fit = NoiseFit(*map(float, np.sqrt(coef)), method="fit", tau_floor=tau_floor)
        fit.residuals = fit.model(taus) / adev - 1
        return fit
    if method != "slopes":
        raise ValueError(f"unknown method {method!r}: use 'fit' or 'slopes'")
    slope = _local_slope(taus, adev)
    white_part = np.abs(slope + 0.5) < slope_tol
    walk_part = np.abs(slope - 0.5) < slope_tol
    N = float(np.median(adev[white_part] * np.sqrt(taus[white_part]))) if white_part.any() else np.nan
    K = float(np.median(adev[walk_part] * np.sqrt(3 / taus[walk_part]))) if walk_part.any() else np.nan
    i = int(np.argmin(adev))
    has_floor = 0 < i < len(adev) - 1 or abs(slope[i]) < slope_tol
    B = float(adev[i] / np.sqrt(_B_FACTOR)) if has_floor else np.nan
    fit = NoiseFit(N, B, K, method="slopes", tau_floor=tau_floor)
    fit.residuals = fit.model(taus) / adev - 1
    return fit
