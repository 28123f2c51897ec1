"""A gyroscope calibration in the tools' own parameters: imu_tk, PX4 and ArduPilot.

* imu_tk's ``CalibratedTriad`` corrects ``ω = T K (ω' − b)`` with
  ``T = [[1, −mis_yz, mis_zy], [mis_xz, 1, −mis_zx], [−mis_xy, mis_yx, 1]]``, so
  ``b = −b'_g`` (:func:`to_imu_tk`, :func:`from_imu_tk`).
* PX4 (``CAL_GYROn_{X,Y,Z}OFF``) and ArduPilot (``INS_GYROFFS_*``, ``INS_GYR2OFFS_*``,
  ``INS_GYR3OFFS_*``) store offsets only, in rad/s, and correct ``raw − OFF``. So a
  calibration exports only when ``T_g = I`` and ``K_g = I`` (``model="diagonal"``,
  raw readings in rad/s), with ``OFF = −b'_g``. A :class:`~mcsensors.gyroscope.StartupBias`
  exports its ``bias`` as is: a flight stack's offset is the reading at rest.

The parameter names come from :mod:`mcsensors.export`.
"""

from __future__ import annotations

import numpy as np

from .._compat import keyword_only
from ..export import ardupilot_names, px4_names
from .calibration import GyroCalibration
from .model import param_names
from .startup import StartupBias

__all__ = ["to_imu_tk", "from_imu_tk", "to_px4", "from_px4", "to_ardupilot", "from_ardupilot"]


def to_imu_tk(cal: GyroCalibration) -> dict:
    """imu_tk's ``CalibratedTriad``: ``ω = T K (ω' − b)``, the six ``mis_*`` angles, scales and ``b = −b'_g``.

    Examples
    --------
    >>> p = [0.01, -0.02, 0.015, 0.005, -0.01, 0.02, 1e-3, 2e-3, 1e-3, 5.0, -3.0, 1.0]
    >>> d = to_imu_tk(from_imu_tk(**to_imu_tk(_calibration_from_params(p))))
    >>> d["mis_yz"], d["bias"].tolist()
    (0.01, [-5.0, 3.0, -1.0])
    """
    T = cal.T
    return {"mis_yz": float(-T[0, 1]), "mis_zy": float(T[0, 2]), "mis_zx": float(-T[1, 2]),
            "mis_xz": float(T[1, 0]), "mis_xy": float(-T[2, 0]), "mis_yx": float(T[2, 1]),
            "scale": np.diag(cal.K).copy(), "bias": -cal.b}


def _calibration_from_params(params, model="full"):
    names = param_names(model)
    n = len(names)
    return GyroCalibration(model=model, params=np.asarray(params, float), names=names,
                           std=np.full(n, np.inf), covariance=np.full((n, n), np.nan))


@keyword_only(0)
def from_imu_tk(*, mis_yz, mis_zy, mis_zx, mis_xz, mis_xy, mis_yx, scale, bias) -> GyroCalibration:
    """Build a calibration from imu_tk's gyroscope parameters (inverse of :func:`to_imu_tk`): ``from_imu_tk(**d)``."""
    scale = np.broadcast_to(np.asarray(scale, float), (3,))
    bias = np.broadcast_to(np.asarray(bias, float), (3,))
    return _calibration_from_params(np.r_[mis_yz, mis_zy, mis_zx, mis_xz, mis_xy, mis_yx, scale, -bias])


def _offsets(cal, who: str) -> np.ndarray:
    """The flight stack's gyro offsets (rad/s, corrected as ``raw − OFF``) of a calibration or start-up bias."""
    if isinstance(cal, StartupBias):
        return np.asarray(cal.bias, dtype=float)
    if not isinstance(cal, GyroCalibration):
        raise TypeError(f"{who} export takes a GyroCalibration or a StartupBias, got {type(cal).__name__}")
    T, K = cal.T, cal.K
    if not np.allclose(T, np.eye(3), rtol=0, atol=1e-12) or not np.allclose(K, np.eye(3), rtol=0, atol=1e-6):
        raise ValueError(
            f"{who} stores gyro offsets only (corrected raw − OFF, rad/s), but this calibration has "
            f"misalignment or scales (model {cal.model!r}, scales {np.round(np.diag(K), 8).tolist()}): "
            "calibrate with model='diagonal' and raw in rad/s, or export the start-up bias instead")
    return -np.asarray(cal.b, dtype=float)


def _from_offsets(off) -> GyroCalibration:
    """The diagonal calibration with unit scales that subtracts ``off`` (rad/s)."""
    return _calibration_from_params(np.r_[1.0, 1.0, 1.0, -np.asarray(off, dtype=float)], model="diagonal")


@keyword_only(1)
def to_px4(cal, *, instance: int = 0) -> dict:
    """PX4's ``CAL_GYROn_{X,Y,Z}OFF`` (rad/s; PX4 corrects ``raw − OFF``).

    ``cal`` is a :class:`GyroCalibration` of raw readings in rad/s with
    ``T_g = K_g = I`` (``model="diagonal"``; ``OFF = −b'_g``), or a
    :class:`~mcsensors.gyroscope.StartupBias` (``OFF = bias``). Anything with
    misalignment or scales raises ``ValueError``: current PX4 has no gyro scales.

    Examples
    --------
    >>> cal = _from_offsets([0.01, -0.02, 0.005])
    >>> to_px4(cal, instance=1)
    {'CAL_GYRO1_XOFF': 0.01, 'CAL_GYRO1_YOFF': -0.02, 'CAL_GYRO1_ZOFF': 0.005}
    >>> from_px4(to_px4(cal)).b.tolist()
    [-0.01, 0.02, -0.005]
    """
    off = _offsets(cal, "PX4")
    return dict(zip(px4_names("gyro", instance)["OFF"], map(float, off)))


@keyword_only(1)
def from_px4(params, *, instance: int = 0) -> GyroCalibration:
    """A diagonal, unit-scale :class:`GyroCalibration` from PX4's ``CAL_GYROn_*OFF`` (``b'_g = −OFF``)."""
    return _from_offsets([float(params[k]) for k in px4_names("gyro", instance)["OFF"]])


@keyword_only(1)
def to_ardupilot(cal, *, instance: int = 0) -> dict:
    """ArduPilot's ``INS_GYROFFS_*`` (``INS_GYR2OFFS_*``, ``INS_GYR3OFFS_*`` for instances 1, 2; rad/s, ``raw − OFFS``).

    Same rules as :func:`to_px4`.

    Examples
    --------
    >>> to_ardupilot(_from_offsets([0.01, -0.02, 0.005]), instance=1)
    {'INS_GYR2OFFS_X': 0.01, 'INS_GYR2OFFS_Y': -0.02, 'INS_GYR2OFFS_Z': 0.005}
    """
    off = _offsets(cal, "ArduPilot")
    return dict(zip(ardupilot_names("gyro", instance)["OFFS"], map(float, off)))


@keyword_only(1)
def from_ardupilot(params, *, instance: int = 0) -> GyroCalibration:
    """A diagonal, unit-scale :class:`GyroCalibration` from ArduPilot's ``INS_GYR[n]OFFS_*`` (``b'_g = −OFFS``)."""
    return _from_offsets([float(params[k]) for k in ardupilot_names("gyro", instance)["OFFS"]])
