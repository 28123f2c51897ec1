"""Tedaldi et al.'s whole pipeline (imu_tk's ``calibrateAccGyro``): static intervals, accelerometer, gyroscope."""

from __future__ import annotations

from dataclasses import dataclass, field

from .. import static, validation
from .._compat import keyword_only
from ..constants import G
from ..results import ShortRepr
from ..triaxial import TriaxialCalibration
from .calibration import GyroCalibration, calibrate

__all__ = ["IMU_TK_XSENS", "ImuCalibration", "calibrate_imu"]

#: What imu_tk's demo (``test_imu_calib``) uses for its Xsens recording: pass
#: ``**IMU_TK_XSENS`` to :func:`calibrate_imu`.
IMU_TK_XSENS = {"g": 9.81744, "t_init": 50.0, "window": 1.01, "k": range(2, 11), "min_intervals": 12,
                "samples_per_interval": 100, "gyro_scale0": 1.0 / 6258.0, "acc_model": "triangular",
                "gyro_model": "full", "refine_bias": False, "k_rule": "sum"}


@dataclass(repr=False)
class ImuCalibration(ShortRepr):
    """Accelerometer and gyroscope calibrations from one recording, and the intervals used.

    ``to_dict``/``from_dict`` save and load the two calibrations and ``k_rule``
    (``intervals`` and ``sum_costs`` are diagnostics of the run and are not saved).
    """

    acc: TriaxialCalibration
    gyro: GyroCalibration
    intervals: static.StaticIntervals | None = None
    k_rule: str = "mean"
    #: ``k →`` sum of squared accelerometer residuals (imu_tk's criterion, times 2).
    sum_costs: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        """Both fits converged."""
        return bool(self.acc.converged) and bool(self.gyro.converged)

    def apply(self, acc_raw, gyro_raw):
        """Calibrated specific force (m/s²) and rate (rad/s)."""
        return self.acc.apply(acc_raw), self.gyro.apply(gyro_raw)

    def to_dict(self) -> dict:
        """``{"type", "version", "acc": acc.to_dict(), "gyro": gyro.to_dict(), "k_rule"}``, JSON-safe."""
        return {"type": "ImuCalibration", "version": 1, "acc": self.acc.to_dict(), "gyro": self.gyro.to_dict(),
                "k_rule": self.k_rule}

    @classmethod
    def from_dict(cls, d: dict) -> "ImuCalibration":
        """Rebuild from :meth:`to_dict` output (without the intervals of the run)."""
        if not isinstance(d, dict) or "acc" not in d or "gyro" not in d:
            raise ValueError("ImuCalibration.from_dict needs a dict with 'acc' and 'gyro' entries, as to_dict() writes it")
        return cls(acc=TriaxialCalibration.from_dict(d["acc"]), gyro=GyroCalibration.from_dict(d["gyro"]),
                   k_rule=d.get("k_rule", "mean"))


@keyword_only(3)
def calibrate_imu(t, acc_raw, gyro_raw, *, g: float = G, t_init: float = 50.0, window: float = 1.01,
                  k=range(2, 11), min_intervals: int = 12, samples_per_interval: int = 100,
                  acc_model: str = "triangular", gyro_model: str = "full", gyro_scale0: float = 1.0,
                  gyro_bias=None, refine_bias: bool = False, k_rule: str = "mean",
                  gravity_samples: int | None = None) -> ImuCalibration:
    """Tedaldi et al.'s whole pipeline: static intervals, accelerometer fit, gyroscope fit.

    1. :func:`mcsensors.static.static_intervals` with the detector window
       ``window`` (s), base threshold from the first ``t_init`` seconds,
       multipliers ``k`` (kept if they give ``min_intervals`` intervals), and
       the first ``samples_per_interval`` samples of every interval in the
       accelerometer cost ``Σ(‖h_a‖ − g)²`` (model ``acc_model``).
    2. The ``k`` whose accelerometer fit is best is kept: by the mean squared
       residual (``k_rule="mean"``, this library's default, see
       :func:`~mcsensors.static.static_intervals`) or by the sum of squared
       residuals, imu_tk's final Ceres cost (``k_rule="sum"``).
    3. :func:`calibrate` on the calibrated accelerometer, bias from the mean
       over ``t_init``, gravity directions from the means of whole intervals,
       RK4 between consecutive intervals.

    ``calibrate_imu(t, acc, gyro, **IMU_TK_XSENS)`` is imu_tk's demo on its
    Xsens recording; it reproduces imu_tk's own output
    (:func:`mcsensors.gyroscope.reference.imu_tk_xsens_output`) to 10⁻⁷.

    Parameters
    ----------
    t : array_like, shape (N,)
    acc_raw, gyro_raw : array_like, shape (N, 3)
        Raw readings on the same time stamps (any units, e.g. ADC counts).
    g : float, default :data:`mcsensors.G` (9.8, the lecture's)
        Local gravity (m/s²). (Until this release the default was 9.81;
        ``**IMU_TK_XSENS`` passes imu_tk's 9.81744.)
    t_init : float, default 50.0
        The still period at the start (s).
    window : float, default 1.01
        Detector window (s): 101 samples at 100 Hz, as imu_tk.
    k : iterable, default range(2, 11)
    min_intervals : int, default 12
    samples_per_interval : int, default 100
    acc_model : {"triangular", "diagonal", "lecture"}, default "triangular"
    gyro_model : {"full", "lecture", "diagonal"}, default "full"
    gyro_scale0 : float, default 1.0
        Start gyro scale (rad/s per raw unit).
    gyro_bias : array_like, shape (3,), optional
        ``b'_g``; default from the mean over ``t_init``.
    refine_bias : bool, default False
    k_rule : {"mean", "sum"}, default "mean"
    gravity_samples : int, optional
        Samples per interval for the gravity direction of the gyroscope stage;
        default the whole interval (imu_tk).

    Returns
    -------
    ImuCalibration
        ``.acc``, ``.gyro``, ``.intervals`` (and ``.apply``).

    Examples
    --------
    >>> import numpy as np
    >>> from mcsensors.gyroscope import simulate_session
    >>> s = simulate_session(n_poses=14, rng=np.random.default_rng(3))
    >>> res = calibrate_imu(s.t, s.acc_raw, s.gyro_raw, g=9.8, t_init=20.0)
    >>> len(res.intervals) >= 12, bool(res.gyro.rms < 0.1 * res.gyro.rms_before)
    (True, True)
    """
    if k_rule not in ("mean", "sum"):
        raise ValueError(f"unknown k_rule {k_rule!r}: 'mean' (mean squared residual) or 'sum' (imu_tk)")
    acc = validation.samples(acc_raw, "acc_raw")
    gyr = validation.samples(gyro_raw, "gyro_raw")
    if len(acc) != len(gyr):
        raise ValueError(f"acc_raw has {len(acc)} rows but gyro_raw has {len(gyr)}: they must share time stamps")
    validation.times(t, len(acc), what="acc_raw")
    ks = list(k)
    found = static.static_intervals(t, acc, t_init=t_init, window=window, k=ks, min_intervals=min_intervals,
                                    samples_per_interval=samples_per_interval, g=g, model=acc_model)
    # imu_tk keeps the lowest final Ceres cost ½ Σ r², a sum over all feature samples.
    sums = {kk: c * found.counts[kk] * samples_per_interval for kk, c in found.costs.items() if c is not None}
    if k_rule == "sum":
        k_sum = min(sums, key=sums.get)
        if k_sum != found.k:
            costs, counts, rejected = found.costs, found.counts, found.rejected
            found = static.static_intervals(t, acc, t_init=t_init, window=window, k=[k_sum],
                                            min_intervals=min_intervals,
                                            samples_per_interval=samples_per_interval, g=g, model=acc_model)
            found.costs, found.counts, found.rejected = costs, counts, rejected   # the record of every k
    acc_cal = found.calibration
    gyro_cal = calibrate(t, gyr, acc_cal.apply(acc), found, model=gyro_model, scale0=gyro_scale0,
                         bias=gyro_bias, t_init=t_init, refine_bias=refine_bias, gravity_samples=gravity_samples)
    return ImuCalibration(acc=acc_cal, gyro=gyro_cal, intervals=found, k_rule=k_rule, sum_costs=sums)

