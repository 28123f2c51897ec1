"""The flight stacks' parameter names, in one place (issue 20).

Every exporter (``to_px4``, ``to_ardupilot`` of each sensor) takes its keys from
these tables, so the same key means the same thing in every module and no
exporter invents one. The names are the tools' own: PX4's parameter reference
(``CAL_ACC0_XOFF``, ``CAL_MAG0_XODIAG``, ...) and ArduPilot's (``INS_ACCOFFS_X``,
``INS_GYR2OFFS_X``, ``COMPASS_OFS2_X``, ...).

Both flight stacks correct an accelerometer as ``(raw − offset) ⊙ scale``; the
lecture has ``K (raw + b')``, so ``offset = −b'`` (:func:`offsets_scales`).
ArduPilot's compass adds its offset, ``M (raw + COMPASS_OFS)``.

imu_tk saves a calibrated triad (``CalibratedTriad_::save``) as a text file:
:func:`write_imu_tk` and :func:`read_imu_tk` write and read that layout.

Examples
--------
>>> px4_names("accel", 1)["OFF"]
['CAL_ACC1_XOFF', 'CAL_ACC1_YOFF', 'CAL_ACC1_ZOFF']
>>> ardupilot_names("gyro", 2)["OFFS"]
['INS_GYR3OFFS_X', 'INS_GYR3OFFS_Y', 'INS_GYR3OFFS_Z']
"""

from __future__ import annotations

import numpy as np

__all__ = ["SENSORS", "px4_names", "ardupilot_names", "offsets_scales", "write_imu_tk", "read_imu_tk"]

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


# ---- imu_tk files ------------------------------------------------------------------------

_IMU_TK_KINDS = ("acc", "gyro")


def _imu_tk_dict(cal) -> dict:
    """imu_tk's ``CalibratedTriad`` keys of a calibration (or of such a dict, as given)."""
    if isinstance(cal, dict):
        return cal
    from .triaxial import TriaxialCalibration   # deferred: the sensor modules import this one
    if isinstance(cal, TriaxialCalibration):
        from .accelerometer import to_imu_tk
    else:
        from .gyroscope import to_imu_tk
    return to_imu_tk(cal)


def write_imu_tk(cal, path) -> None:
    """Save a calibration as imu_tk does (``CalibratedTriad_::save``), for imu_tk to load.

    The file holds the misalignment matrix ``T`` (3 rows), a blank line, the scale
    matrix ``K = diag(scale)``, a blank line, and the bias ``b`` (imu_tk's, ``= −b'``)
    as 3 rows; numbers whitespace-separated. imu_tk corrects ``T K (raw − b)``.

    Parameters
    ----------
    cal : TriaxialCalibration, GyroCalibration or dict
        An accelerometer or gyroscope calibration, or the dict of their ``to_imu_tk``
        (keys ``mis_yz … mis_yx``, ``scale``, ``bias``).
    path : str or Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from mcsensors import accelerometer
    >>> cal = accelerometer.from_imu_tk(mis_yz=0.01, mis_zy=-0.02, mis_zx=0.005, mis_xz=0.0, mis_xy=0.0,
    ...                                 mis_yx=0.0, scale=[1.01, 1.0, 0.99], bias=[0.1, -0.2, 0.3])
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "test_imu_acc.calib"
    >>> write_imu_tk(cal, path)
    >>> back = read_imu_tk(path, kind="acc")
    >>> back.model, np.allclose(back.params, cal.params)
    ('triangular', True)
    """
    d = _imu_tk_dict(cal)
    T = np.array([[1.0, -d["mis_yz"], d["mis_zy"]],
                  [d["mis_xz"], 1.0, -d["mis_zx"]],
                  [-d["mis_xy"], d["mis_yx"], 1.0]])
    K = np.diag(np.broadcast_to(np.asarray(d["scale"], float), (3,)))
    b = np.broadcast_to(np.asarray(d["bias"], float), (3,))
    # Eigen's stream layout (rows of right-aligned columns), at full precision so a round trip is exact.
    rows = lambda m: "\n".join(" ".join(f"{v:24.17g}" for v in row) for row in m)  # noqa: E731
    text = rows(T) + "\n\n" + rows(K) + "\n\n" + rows(b[:, None]) + "\n\n"
    with open(path, "w") as f:
        f.write(text)


def read_imu_tk(path, *, kind: str = "acc", **options):
    """Load a calibration that imu_tk saved (``CalibratedTriad_::load``).

    Reads 21 numbers in row-major order, as imu_tk does: ``T`` (9), ``K`` (9), ``b`` (3).

    Parameters
    ----------
    path : str or Path
    kind : {"acc", "gyro"}
        Which calibration to build: an accelerometer
        :class:`~mcsensors.triaxial.TriaxialCalibration` (``options`` go to
        :func:`mcsensors.accelerometer.from_imu_tk`, e.g. ``target_norm``) or a
        :class:`~mcsensors.gyroscope.GyroCalibration`.

    Raises
    ------
    ValueError
        If the file does not hold 21 numbers, or ``T`` has no unit diagonal or ``K`` is not diagonal.
    """
    from . import validation

    validation.choice(kind, _IMU_TK_KINDS, "kind")
    p = validation.file(path, "an imu_tk calibration file")
    try:
        v = np.array(p.read_text().split(), dtype=float)
    except ValueError:
        raise ValueError(f"{p} is not an imu_tk calibration file: it holds something other than numbers") from None
    if v.size != 21:
        raise ValueError(f"{p} holds {v.size} numbers, but an imu_tk calibration has 21 "
                         "(the 3×3 misalignment, the 3×3 scale matrix and the 3 biases)")
    T, K, b = v[:9].reshape(3, 3), v[9:18].reshape(3, 3), v[18:]
    if not np.allclose(np.diag(T), 1.0) or not np.allclose(K, np.diag(np.diag(K))):
        raise ValueError(f"{p}: the misalignment matrix must have a unit diagonal and the scale matrix "
                         "must be diagonal, as imu_tk writes them")
    d = {"mis_yz": -T[0, 1], "mis_zy": T[0, 2], "mis_zx": -T[1, 2],
         "mis_xz": T[1, 0], "mis_xy": -T[2, 0], "mis_yx": T[2, 1], "scale": np.diag(K).copy(), "bias": b}
    if kind == "acc":
        from .accelerometer import from_imu_tk
    else:
        from .gyroscope import from_imu_tk
    return from_imu_tk(**d, **options)
