"""The flight stacks' parameter names, in one place (issue 20, API-PLAN §5).

Every exporter (``to_px4``, ``to_ardupilot`` of each sensor) takes its keys from
these tables, so the same key means the same thing in every module and no
exporter invents one. The names are the tools' own: PX4's parameter reference
(``CAL_ACC0_XOFF``, ``CAL_MAG0_XODIAG``, ...) and ArduPilot's (``INS_ACCOFFS_X``,
``INS_GYR2OFFS_X``, ``COMPASS_OFS2_X``, ...).

Both flight stacks correct an accelerometer as ``(raw − offset) ⊙ scale``; the
lecture has ``K (raw + b')``, so ``offset = −b'`` (:func:`offsets_scales`).
ArduPilot's compass adds its offset, ``M (raw + COMPASS_OFS)``.

Examples
--------
>>> px4_names("accel", 1)["OFF"]
['CAL_ACC1_XOFF', 'CAL_ACC1_YOFF', 'CAL_ACC1_ZOFF']
>>> ardupilot_names("gyro", 2)["OFFS"]
['INS_GYR3OFFS_X', 'INS_GYR3OFFS_Y', 'INS_GYR3OFFS_Z']
"""

from __future__ import annotations

import numpy as np

__all__ = ["SENSORS", "px4_names", "ardupilot_names", "offsets_scales"]

#: Sensor kinds of the exporters.
SENSORS = ("accel", "gyro", "mag")

_AXES = "XYZ"
# PX4: CAL_<ACC|GYRO|MAG><n>_<axis><what>; gyros have offsets only in current PX4.
_PX4 = {"accel": ("ACC", ("OFF", "SCALE")), "gyro": ("GYRO", ("OFF",)), "mag": ("MAG", ("OFF", "SCALE"))}
_PX4_ODIAG = ("XODIAG", "YODIAG", "ZODIAG")   # mag: the off-diagonal terms S01, S02, S12
# ArduPilot: the first instance has no number, the others "2" and "3", placed per sensor.
_AP_INSTANCE = {0: "", 1: "2", 2: "3"}
_AP_WORD = {"accel": "accelerometer", "gyro": "gyroscope", "mag": "compass"}


def _sensor(sensor):
    if sensor not in SENSORS:
        raise ValueError(f"sensor must be 'accel', 'gyro' or 'mag', got {sensor!r}")
    return sensor


def _instance(instance, limit, who):
    if not isinstance(instance, (int, np.integer)) or isinstance(instance, bool) or not 0 <= instance < limit:
        listed = ", ".join(map(str, range(limit - 1))) + f" and {limit - 1}"
        raise ValueError(f"{who} instances {listed}, got {instance!r}")
    return int(instance)


def px4_names(sensor: str, instance: int = 0) -> dict:
    """PX4's calibration parameter names of ``sensor`` instance ``instance``, X, Y, Z per entry.

    Returns ``{"OFF": [...], "SCALE": [...]}`` (accelerometer, magnetometer) or
    ``{"OFF": [...]}`` (gyroscope); the magnetometer also has ``"ODIAG"``,
    ``[CAL_MAGn_XODIAG, CAL_MAGn_YODIAG, CAL_MAGn_ZODIAG]`` (the matrix entries
    ``S01, S02, S12``).

    Examples
    --------
    >>> px4_names("mag")["ODIAG"]
    ['CAL_MAG0_XODIAG', 'CAL_MAG0_YODIAG', 'CAL_MAG0_ZODIAG']
    """
    word, kinds = _PX4[_sensor(sensor)]
    i = _instance(instance, 4, f"PX4 has {_AP_WORD[sensor]}")
    out = {what: [f"CAL_{word}{i}_{ax}{what}" for ax in _AXES] for what in kinds}
    if sensor == "mag":
        out["ODIAG"] = [f"CAL_{word}{i}_{o}" for o in _PX4_ODIAG]
    return out


def ardupilot_names(sensor: str, instance: int = 0) -> dict:
    """ArduPilot's calibration parameter names of ``sensor`` instance ``instance`` (0, 1, 2), X, Y, Z per entry.

    Accelerometer ``{"OFFS": INS_ACC[n]OFFS_*, "SCAL": INS_ACC[n]SCAL_*}``, gyroscope
    ``{"OFFS": INS_GYR[n]OFFS_*}`` (``INS_GYROFFS_*`` for the first), compass
    ``{"OFS": COMPASS_OFS[n]_*, "DIA": COMPASS_DIA[n]_*, "ODI": COMPASS_ODI[n]_*}``.

    Examples
    --------
    >>> ardupilot_names("accel", 1)["SCAL"]
    ['INS_ACC2SCAL_X', 'INS_ACC2SCAL_Y', 'INS_ACC2SCAL_Z']
    >>> ardupilot_names("mag", 2)["OFS"]
    ['COMPASS_OFS3_X', 'COMPASS_OFS3_Y', 'COMPASS_OFS3_Z']
    """
    _sensor(sensor)
    n = _AP_INSTANCE[_instance(instance, 3, f"ArduPilot has {_AP_WORD[sensor]}")]
    if sensor == "accel":
        return {"OFFS": [f"INS_ACC{n}OFFS_{ax}" for ax in _AXES], "SCAL": [f"INS_ACC{n}SCAL_{ax}" for ax in _AXES]}
    if sensor == "gyro":
        word = "GYR" + n if n else "GYR"   # INS_GYROFFS_X, INS_GYR2OFFS_X, INS_GYR3OFFS_X
        return {"OFFS": [f"INS_{word}OFFS_{ax}" for ax in _AXES]}
    return {k: [f"COMPASS_{k}{n}_{ax}" for ax in _AXES] for k in ("OFS", "DIA", "ODI")}


def offsets_scales(T, K, b, who: str):
    """Flight-stack ``(offset, scale)`` of a calibration ``x = T K (raw + b')``: ``(−b', diag K)``.

    Both PX4 and ArduPilot correct as ``(raw − offset) ⊙ scale`` and store no
    misalignment, so ``T`` must be the identity.

    Examples
    --------
    >>> off, scl = offsets_scales(np.eye(3), np.diag([1.01, 1.0, 0.99]), [0.1, -0.2, 0.3], "PX4")
    >>> off.tolist(), scl.tolist()
    ([-0.1, 0.2, -0.3], [1.01, 1.0, 0.99])
    """
    if not np.allclose(T, np.eye(3), atol=1e-12):
        raise ValueError(f"{who} stores offsets and scales only, but this calibration has misalignment "
                         "(T ≠ I): calibrate with model='diagonal' for it")
    return -np.asarray(b, dtype=float), np.diag(K)
