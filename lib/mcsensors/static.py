"""Static-interval detection for multi-position calibration (Tedaldi, Pretto, Menegatti 2014).

The multi-position calibration of the lecture needs *still* readings in many
orientations. Tedaldi, Pretto and Menegatti ("A robust and easy to implement
method for IMU calibration without external equipments", ICRA 2014; reference
implementation imu_tk) find them automatically in one continuous recording:

1. The record starts with a still period of ``T_init`` seconds. The norm of the
   vector of per-axis variances over that period is the base threshold
   ``ζ_init``.
2. For every sample the per-axis variances over a centred window of ``t_w``
   seconds are computed, and the norm of that vector is compared with
   ``k ζ_init``: below it the sample is *static*.
3. Contiguous static runs are the static intervals; short ones are dropped.
4. This is repeated for several multipliers ``k`` (imu_tk: 2, 3, …, 10). Each
   ``k`` that gives enough intervals is used to calibrate the accelerometer,
   and the ``k`` whose calibration fits best is kept.

:func:`sliding_variance_norm` is step 2 (computed once, with running sums);
:func:`static_intervals` does the rest and returns a :class:`StaticIntervals`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import accelerometer, validation
from ._compat import deprecated_alias, keyword_only
from .constants import G
from .results import ShortRepr
from .triaxial import TriaxialCalibration, check_samples, param_names

__all__ = ["StaticIntervals", "sliding_variance_norm", "static_intervals", "initial_count"]

def check_times(t, n: int, what: str = "samples", *, regular: bool = True, min_samples: int = 2) -> np.ndarray:
    """The time-stamp check, :func:`mcsensors.validation.times`, with ``what`` positional as before.

    Examples
    --------
    >>> check_times([0.0, 0.01, 0.02], 3).tolist()
    [0.0, 0.01, 0.02]
    """
    return validation.times(t, n, what=what, regular=regular, min_samples=min_samples)


@keyword_only(1)
def sliding_variance_norm(samples, *, window_samples: int, ddof: int = 1) -> np.ndarray:
    """Norm of the per-axis variances over a centred sliding window.

    For sample ``i`` this is ``‖(var x, var y, var z)‖`` over the ``window_samples``
    samples ``i − h … i + h`` (``h = window_samples // 2``), the statistic imu_tk's
    ``staticIntervalsDetector`` thresholds. All windows are computed in one
    pass from cumulative sums of ``x`` and ``x²`` (``O(N)``, no loop over
    samples); the data are first centred on their per-axis median so that the
    difference ``Σx² − (Σx)²/n`` does not lose precision on raw ADC counts.

    Parameters
    ----------
    samples : array_like, shape (N, 3)
        Readings, one per row.
    window_samples : int
        Window length in samples; odd, at least 3 and at most ``N``. (The old
        positional ``sliding_variance_norm(samples, window)`` still works, with a warning.)
    ddof : int, default 1
        Delta degrees of freedom of the variance (1, the unbiased estimate,
        as imu_tk's ``dataVariance``).

    Returns
    -------
    ndarray, shape (N,)
        The norm for every sample. The first and last ``h`` samples, whose
        centred window would run past the record, are ``NaN`` (imu_tk does not
        evaluate them either); ``NaN < threshold`` is false, so they are never
        static.

    Raises
    ------
    ValueError
        Bad shape, NaN/inf, or a window that is even, shorter than 3 or longer
        than the record.

    Examples
    --------
    >>> x = np.zeros((7, 3)); x[3, 0] = 3.0
    >>> sliding_variance_norm(x, window_samples=3)
    array([nan,  0.,  3.,  3.,  3.,  0., nan])
    """
    x = check_samples(samples)
    n = len(x)
    w = _check_window(window_samples, n)
    if not (isinstance(ddof, (int, np.integer)) and 0 <= ddof < w):
        raise ValueError(f"ddof must be an integer between 0 and window_samples - 1 = {w - 1}, got {ddof!r}")
    h = w // 2
    x = x - np.median(x, axis=0)
    c1 = np.zeros((n + 1, 3))
    c2 = np.zeros((n + 1, 3))
    np.cumsum(x, axis=0, out=c1[1:])
    np.cumsum(x * x, axis=0, out=c2[1:])
    s1 = c1[w:] - c1[:-w]                      # window j covers samples j … j + w − 1
    s2 = c2[w:] - c2[:-w]
    var = np.clip((s2 - s1 * s1 / w) / (w - ddof), 0.0, None)
    out = np.full(n, np.nan)
    out[h:n - h] = np.linalg.norm(var, axis=1)
    return out


def _check_window(window_samples, n: int) -> int:
    if not isinstance(window_samples, (int, np.integer)) or isinstance(window_samples, bool):
        raise ValueError(f"window_samples must be an odd integer number of samples, got {window_samples!r}")
    w = int(window_samples)
    if w < 3 or w % 2 == 0:
        raise ValueError(
            f"window_samples must be odd and at least 3 samples (a centred window has a middle sample), got {w}"
        )
    if w > n:
        raise ValueError(f"window_samples ({w}) is longer than the record ({n} samples): use a shorter window")
    return w


def initial_count(t: np.ndarray, t_init: float) -> int:
    """Samples in the initial still period: up to and including the one nearest ``t[0] + t_init``.

    imu_tk's rule (``DataInterval::initialInterval``), used for the detector's
    base threshold and for the gyroscope bias, so that both reproduce imu_tk
    sample for sample. ``t`` must be increasing (see :func:`mcsensors.validation.times`).

    Examples
    --------
    >>> initial_count(np.arange(10) * 0.1, 0.5)     # samples 0 … 5
    6
    """
    target = t[0] + t_init
    i1 = int(np.searchsorted(t, target, side="left"))
    if i1 >= len(t):
        return len(t)
    i0 = max(i1 - 1, 0)
    end = i0 if target - t[i0] < t[i1] - target else i1
    return end + 1


def _runs(mask: np.ndarray) -> np.ndarray:
    """``[start, stop)`` of every run of ``True`` in ``mask``, shape ``(M, 2)``."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return np.column_stack([np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)])


@dataclass(repr=False)
class StaticIntervals(ShortRepr):
    """Static intervals found in a recording, and the calibration that chose them.

    Attributes
    ----------
    bounds : ndarray of int, shape (M, 2)
        ``[start, stop)`` sample indices of every interval, in time order. Every
        sample in an interval is the centre of a window whose variance norm is
        below ``threshold``, so the still segment itself extends up to
        ``window_samples // 2`` samples further on each side.
    means : ndarray, shape (M, 3)
        Mean reading over each whole interval (raw units).
    k : float
        The chosen threshold multiplier.
    threshold : float
        ``k * base_threshold``, in squared raw units.
    base_threshold : float
        ``ζ_init``: norm of the per-axis variances over the initial still period.
    window_samples : int
        Window length in samples (``window`` is its deprecated spelling: the
        argument ``window`` of :func:`static_intervals` is in seconds).
    samples_per_interval : int
        Feature samples taken from the start of each interval (see :meth:`samples`).
    calibration : TriaxialCalibration
        Calibration on the feature samples of the chosen ``k``.
    costs : dict
        ``k →`` mean squared residual ``cost_after / len(residuals)`` of that
        ``k``'s calibration (squared calibrated units), or ``None`` if ``k``
        was rejected.
    counts : dict
        ``k →`` number of intervals that ``k`` gave.
    rejected : dict
        ``k →`` why that ``k`` was rejected.
    variance_norm : ndarray, shape (N,)
        Output of :func:`sliding_variance_norm`, for plotting.
    """

    bounds: np.ndarray
    means: np.ndarray
    k: float
    threshold: float
    base_threshold: float
    window_samples: int
    samples_per_interval: int
    calibration: TriaxialCalibration
    costs: dict
    counts: dict
    rejected: dict = field(default_factory=dict)
    variance_norm: np.ndarray = field(default=None, repr=False)

    window = deprecated_alias("window", "window_samples")

    def __len__(self) -> int:
        return len(self.bounds)

    def samples(self, acc) -> np.ndarray:
        """The feature samples: the first ``samples_per_interval`` of every interval.

        Parameters
        ----------
        acc : array_like, shape (N, 3)
            The recording the intervals were found in.

        Returns
        -------
        ndarray, shape (M * samples_per_interval, 3)
            Interval after interval, as imu_tk's ``extractIntervalsSamples``.
        """
        x = check_samples(acc, "acc")
        if len(self.bounds) and self.bounds[-1, 1] > len(x):
            raise ValueError(
                f"acc has {len(x)} rows but the intervals reach row {self.bounds[-1, 1]}: "
                "pass the recording the intervals were detected in"
            )
        n = self.samples_per_interval
        idx = (self.bounds[:, :1] + np.arange(n)).ravel()
        return x[idx]


def static_intervals(t, acc, *, t_init: float = 50.0, window: float = 1.01, k=range(2, 11),
                     min_intervals: int = 12, min_duration: float | None = None,
                     samples_per_interval: int = 100, g: float = G, model: str = "diagonal",
                     x0=None, calibrate=None) -> StaticIntervals:
    """Find the static intervals of a multi-position recording and calibrate on them.

    Tedaldi et al.'s detector, after imu_tk's ``MultiPosCalibration::calibrateAcc``:
    threshold the sliding variance norm at ``k ζ_init`` for each ``k``, keep the
    intervals, calibrate on them, and choose the ``k`` with the best fit.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time stamps (s), strictly increasing and evenly spaced.
    acc : array_like, shape (N, 3)
        Accelerometer readings, one per row, in any raw unit (m/s², ADC counts…).
    t_init : float, default 50.0
        Length (s) of the still period at the start of the record, which sets
        ``ζ_init`` (imu_tk's demo: 50 s).
    window : float, default 1.01
        Length (s) of the sliding variance window, converted to samples with the
        median sampling interval, rounded, and made odd by adding one if even
        (1.01 s gives imu_tk's 101 samples at 100 Hz).
    k : iterable of float, default range(2, 11)
        Threshold multipliers to try.
    min_intervals : int, default 12
        Fewest intervals for which a ``k`` is tried (imu_tk's ``min_num_intervals_``).
    min_duration : float, optional
        Shortest interval kept (s); default: the window length. Intervals must
        also have at least ``samples_per_interval`` samples.
    samples_per_interval : int, default 100
        Feature samples per interval: the calibration uses the *first*
        ``samples_per_interval`` samples of each interval, as imu_tk does
        (``acc_use_means = false``), so that every pose weighs the same.
    g : float, default 9.8
        Local gravity (the lecture's :data:`mcsensors.constants.G`), in the unit the
        calibrated output should have. imu_tk's Xsens demo uses 9.81744
        (``mcsensors.gyroscope.IMU_TK_XSENS``); the default was that value before.
    model : {"diagonal", "triangular", "lecture"}, default "diagonal"
        The default: the six parameters a norm cost determines without assumptions.
    x0 : array_like, optional
        Start for the calibration, forwarded to ``calibrate``. Default: the
        calibration's own closed-form start, which works for m/s² and for raw
        counts far from zero alike.
    calibrate : callable, optional
        ``calibrate(samples, g=g, model=model, x0=x0)`` returning a
        :class:`~mcsensors.triaxial.TriaxialCalibration`; default
        :func:`mcsensors.accelerometer.calibrate`.

    Returns
    -------
    StaticIntervals

    Raises
    ------
    ValueError
        Wrong shapes or NaN/inf; time stamps not strictly increasing or
        irregular (an interval off the median by more than 50 %); ``t_init``
        longer than the record or holding fewer samples than the window; a
        perfectly constant initial period; no ``k`` giving ``min_intervals``
        intervals (or none whose calibration succeeded).

    Notes
    -----
    *Choosing k.* imu_tk keeps the ``k`` with the lowest final Ceres cost
    ``½ Σ r²``. That sum grows with the number of residuals, that is with the
    number of intervals kept, so it prefers whichever ``k`` keeps the fewest
    intervals rather than the one that fits best. Here the cost of a ``k`` is
    the mean squared residual ``cost_after / len(residuals)``: the fit error
    per reading, comparable whatever the number of intervals. On the imu_tk
    Xsens recording the two rules differ: the sum picks ``k = 5`` (38
    intervals), the mean ``k = 2`` (42 intervals, four poses split in two by a
    short disturbance), with mean squared residuals about 7 % apart.

    *The variance* is computed once by :func:`sliding_variance_norm` and
    thresholded for every ``k``.

    *Split poses.* A short disturbance in the middle of a pose (a tap) splits
    it into two intervals with the same orientation. With a strict ``k`` this
    happens more often; it does no harm to the calibration, where that pose
    simply counts twice.

    Examples
    --------
    Twelve poses of 3 s joined by 1 s rotations, after a 10 s still start:

    >>> rng = np.random.default_rng(0)
    >>> fs, truth = 100, [1.02, 0.98, 1.01, 0.1, -0.2, 0.05]
    >>> poses = accelerometer.simulate_static_poses(truth, n_poses=12, samples_per_pose=1,
    ...                                             noise_std=0.0, rng=rng)
    >>> pieces = [np.repeat(poses[:1], 10 * fs, axis=0)]
    >>> for a, b in zip(poses[:-1], poses[1:]):
    ...     pieces.append(np.linspace(a, b, fs))                 # rotation
    ...     pieces.append(np.repeat(b[None], 3 * fs, axis=0))    # still
    >>> acc = np.concatenate(pieces) + 0.01 * rng.standard_normal((len(np.concatenate(pieces)), 3))
    >>> t = np.arange(len(acc)) / fs
    >>> found = static_intervals(t, acc, t_init=10.0, g=9.8, min_intervals=10)
    >>> len(found), np.round(found.calibration.params, 2)
    (12, array([ 1.02,  0.98,  1.01,  0.1 , -0.2 ,  0.05]))
    """
    # --- inputs ---------------------------------------------------------------
    x = check_samples(acc, "acc")
    tt = validation.times(t, len(x), what="acc", min_samples=3)
    names = param_names(model)
    g = validation.positive(g, "g")
    if not (isinstance(samples_per_interval, (int, np.integer)) and samples_per_interval >= 1):
        raise ValueError(f"samples_per_interval must be a positive integer, got {samples_per_interval!r}")
    if not (isinstance(min_intervals, (int, np.integer)) and min_intervals >= 1):
        raise ValueError(f"min_intervals must be a positive integer, got {min_intervals!r}")
    ks = list(k)
    if not ks or not all(np.isscalar(v) and np.isfinite(v) and v > 0 for v in ks):
        raise ValueError(f"k must be a non-empty sequence of positive multipliers, got {ks!r}")

    w = validation.window_samples(window, tt)
    dt_med = float(np.median(np.diff(tt)))

    if not np.isfinite(t_init) or t_init <= 0:
        raise ValueError(f"t_init must be a positive duration in seconds, got {t_init!r}")
    duration = tt[-1] - tt[0]
    if t_init >= duration:
        raise ValueError(
            f"t_init = {t_init} s is not shorter than the record ({duration:.4g} s): "
            "the initial still period must be followed by the poses; pass the still time at the start"
        )
    n_init = initial_count(tt, t_init)
    init = slice(0, n_init)
    if n_init < w:
        raise ValueError(
            f"the initial still period t_init = {t_init} s holds {n_init} sample(s), fewer than the "
            f"window ({w} samples): use a longer t_init (the record should start still for tens of seconds)"
        )
    zeta = float(np.linalg.norm(np.var(x[init], axis=0, ddof=1)))
    if np.all(np.ptp(x[init], axis=0) == 0):
        raise ValueError(
            "the readings are exactly constant during the initial still period, so the base "
            "threshold is zero: real sensor data always carry some noise (add noise to simulated data)"
        )

    if min_duration is None:
        min_len = w
    else:
        if not np.isfinite(min_duration) or min_duration < 0:
            raise ValueError(f"min_duration must be a duration in seconds >= 0, got {min_duration!r}")
        min_len = int(np.ceil(min_duration / dt_med - 1e-9))
    min_len = max(min_len, int(samples_per_interval), 1)

    fit = accelerometer.calibrate if calibrate is None else calibrate
    if not callable(fit):
        raise ValueError(f"calibrate must be a function like mcsensors.accelerometer.calibrate, got {fit!r}")
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (len(names),):
            raise ValueError(f"x0 must have {len(names)} entries {names} for model {model!r}, got shape {x0.shape}")

    # --- detection, once per k on the same variance ------------------------------
    vnorm = sliding_variance_norm(x, window_samples=w)
    costs, counts, rejected, found = {}, {}, {}, {}
    n = int(samples_per_interval)
    for kk in ks:
        static = np.less(vnorm, kk * zeta, where=~np.isnan(vnorm), out=np.zeros(len(x), bool))
        b = _runs(static)
        b = b[(b[:, 1] - b[:, 0]) >= min_len]
        counts[kk] = len(b)
        costs[kk] = None
        if len(b) < min_intervals:
            rejected[kk] = f"{len(b)} interval(s), fewer than min_intervals = {min_intervals}"
            continue
        means = np.array([x[s:e].mean(axis=0) for s, e in b])
        feats = x[(b[:, :1] + np.arange(n)).ravel()]
        try:
            cal = fit(feats, g=g, model=model, x0=x0)
        except ValueError as err:
            rejected[kk] = f"calibration failed: {err}"
            continue
        costs[kk] = float(cal.cost_after) / len(cal.residuals)
        found[kk] = (b, means, cal)

    if not found:
        best = max(ks, key=lambda v: counts[v])
        if counts[best] < min_intervals:
            raise ValueError(
                f"no threshold multiplier gave the {min_intervals} static intervals needed: the best, "
                f"k = {best}, found {counts[best]} (each at least {min_len} samples = "
                f"{min_len * dt_med:.3g} s long). Record longer, with more poses each held still for "
                f"several seconds, or try a shorter window (now {w} samples) or fewer samples_per_interval"
            )
        by_reason: dict = {}
        for v, r in rejected.items():
            by_reason.setdefault(r, []).append(str(v))
        why = "; ".join(f"k = {', '.join(v)}: {r}" for r, v in by_reason.items())
        raise ValueError(f"no threshold multiplier gave a calibration: {why}")

    kbest = min(found, key=lambda v: costs[v])
    b, means, cal = found[kbest]
    return StaticIntervals(
        bounds=b.astype(np.int64), means=means, k=kbest, threshold=float(kbest * zeta),
        base_threshold=zeta, window_samples=w, samples_per_interval=n, calibration=cal,
        costs=costs, counts=counts, rejected=rejected, variance_norm=vnorm,
    )
