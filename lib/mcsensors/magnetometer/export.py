"""A magnetometer calibration as the flight stacks store it: PX4's ``CAL_MAGn_*`` and ArduPilot's ``COMPASS_*``.

Both correct a reading with an offset and a symmetric matrix with the same layout,
``S = [[X, XY, XZ], [XY, Y, YZ], [XZ, YZ, Z]]`` (diagonal ``{X,Y,Z}SCALE`` / ``DIA_{X,Y,Z}``,
off-diagonal ``{X,Y,Z}ODIAG`` / ``ODI_{X,Y,Z}`` = ``S01, S02, S12``), in the sensor's unit, so
``S`` is the calibration's :attr:`~mcsensors.magnetometer.MagCalibration.soft_iron`. They differ in
the offset's sign and unit:

* PX4: ``S (raw − OFF)``, gauss: ``OFF`` is the ellipsoid's ``center`` (``−b'_c``);
* ArduPilot: ``M (raw + OFS)``, milligauss: ``OFS`` is the lecture's ``b'_c``.

The parameter names come from :mod:`mcsensors.export`.
"""

from __future__ import annotations

import numpy as np

from .. import validation
from .._compat import keyword_only
from ..export import ardupilot_names, px4_names
from .fit import MagCalibration, _calibration
from .model import _old_options, ellipsoid_params

__all__ = ["to_px4", "from_px4", "to_ardupilot", "from_ardupilot"]


def _symmetric(cal, who):
    """Diagonal and ``(S01, S02, S12)`` of ``cal.soft_iron``, which must be symmetric."""
    A = cal.soft_iron
    if not np.allclose(A, A.T, atol=1e-9 * np.abs(A).max()):
        raise ValueError(f"{who} stores a symmetric correction matrix, but model {cal.model!r} gave a "
                         "non-symmetric T_c K_c: calibrate with model='ellipsoid' (or 'diagonal') for it")
    return np.diag(A), (A[0, 1], A[0, 2], A[1, 2])


def _parameters(names, values) -> dict:
    return {n: float(v) for n, v in zip(names, values)}


def _from_matrix(d, o, b, target_norm, what) -> MagCalibration:
    """The ``"ellipsoid"`` calibration ``T K = S`` (diagonal ``d``, off-diagonal ``o``), ``b'`` = ``b``."""
    M = np.array([[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]])
    if not np.all(np.linalg.eigvalsh(M) > 0):
        raise ValueError(f"{what} do not form a positive definite matrix: {M.tolist()}")
    target = validation.positive(target_norm, "target_norm")
    # S keeps the sensor's unit: T K = S, and radius = target_norm makes soft_iron = S (the exporters' inverse).
    return _calibration("ellipsoid", ellipsoid_params(M, b), target_norm=target, radius=target)


def _read(params, names, default=None, missing="") -> np.ndarray:
    """The values of ``names`` (``default`` where absent; required if ``None``: ``missing`` says why)."""
    try:
        return np.array([float(params[n] if default is None else params.get(n, default)) for n in names])
    except KeyError as e:
        raise ValueError(missing.format(e.args[0])) from None


def to_px4(cal: MagCalibration, *, instance: int = 0) -> dict:
    """PX4's ``CAL_MAGn_{X,Y,Z}OFF``, ``CAL_MAGn_{X,Y,Z}SCALE``, ``CAL_MAGn_{X,Y,Z}ODIAG`` for a calibration.

    PX4 corrects a reading (gauss) as ``S (m' − OFF)`` with the symmetric
    ``S = [[XSCALE, XODIAG, YODIAG], [XODIAG, YSCALE, ZODIAG], [YODIAG, ZODIAG, ZSCALE]]``:
    the lecture's ``T_c K_c (m'_m + b'_c)`` with ``OFF = −b'_c`` (the ellipsoid's
    ``center``) and ``S`` = :attr:`MagCalibration.soft_iron`. The raw readings must have been
    **in gauss**, PX4's unit (a fit of raw counts gives offsets in counts). Only a symmetric
    ``T_c K_c`` fits (models ``"ellipsoid"``, ``"sphere"``, ``"diagonal"``).

    Parameters
    ----------
    cal : MagCalibration
    instance : {0, 1, 2, 3}
        PX4's magnetometer instance ``n``.

    Raises
    ------
    ValueError
        A non-symmetric correction (model ``"lecture"``), or an instance PX4 does not have.

    Examples
    --------
    >>> from mcsensors.magnetometer import calibrate, field_directions, simulate_raw
    >>> rng = np.random.default_rng(1)
    >>> raw = simulate_raw(field_directions(400, rng=rng), field=0.5, hard_iron=[0.12, -0.05, 0.2],
    ...                    noise_std=5e-4, rng=rng)                                 # gauss
    >>> p = to_px4(calibrate(raw, model="ellipsoid"))
    >>> [round(p[f"CAL_MAG0_{ax}OFF"], 2) for ax in "XYZ"], round(p["CAL_MAG0_XSCALE"], 2)
    ([0.12, -0.05, 0.2], 1.0)
    """
    names = px4_names("mag", instance)
    diag, off = _symmetric(cal, "PX4")
    return {**_parameters(names["OFF"], cal.center), **_parameters(names["SCALE"], diag),
            **_parameters(names["ODIAG"], off)}


def from_px4(params: dict, *, instance: int = 0, target_norm: float = 1.0) -> MagCalibration:
    """The lecture's ``T_c K_c``, ``b'_c`` from PX4's magnetometer parameters (inverse of :func:`to_px4`).

    Parameters
    ----------
    params : dict
        PX4 parameters (for instance those of a ULog); ``CAL_MAGn_{X,Y,Z}OFF`` are required,
        ``SCALE`` defaults to 1 and ``ODIAG`` to 0 (PX4's defaults).
    instance : {0, 1, 2, 3}
    target_norm : float
        The norm PX4's corrected field has (the local field in gauss). It sets
        ``target_norm`` and ``radius`` only (both equal to it, so that ``soft_iron`` is ``S``
        again); ``apply`` gives gauss either way.

    Returns
    -------
    MagCalibration
        Model ``"ellipsoid"``, ``T_c K_c = S``, ``b'_c = −OFF``.

    Examples
    --------
    >>> cal = from_px4({"CAL_MAG0_XOFF": 0.12, "CAL_MAG0_YOFF": -0.05, "CAL_MAG0_ZOFF": 0.2})
    >>> cal.center.tolist(), cal.apply([[0.62, -0.05, 0.2]]).round(6).tolist()
    ([0.12, -0.05, 0.2], [[0.5, 0.0, 0.0]])
    """
    names = px4_names("mag", instance)
    off = _read(params, names["OFF"], missing="PX4 parameter {} is missing (is magnetometer %d calibrated?)" % instance)
    d = _read(params, names["SCALE"], 1.0)
    o = _read(params, names["ODIAG"], 0.0)
    return _from_matrix(d, o, -off, target_norm, f"CAL_MAG{instance}_*SCALE/*ODIAG")


@keyword_only(1)
def to_ardupilot(cal: MagCalibration, *, instance: int = 0) -> dict:
    """ArduPilot's ``COMPASS_OFS*``, ``COMPASS_DIA*``, ``COMPASS_ODI*`` for a calibration.

    ArduPilot corrects a reading (milligauss) as ``M (m' + ofs)`` with the symmetric
    ``M = [[DIA_X, ODI_X, ODI_Y], [ODI_X, DIA_Y, ODI_Z], [ODI_Y, ODI_Z, DIA_Z]]``: the lecture's
    ``T_c K_c (m'_m + b'_c)`` with **the same sign** of the offset, ``ofs = b'_c`` (unlike its
    accelerometer, which subtracts). ``M`` keeps the sensor's unit, so it is the calibration's
    :attr:`MagCalibration.soft_iron` (``T_c K_c`` rescaled by ``radius / target_norm``). Only a
    symmetric ``T_c K_c`` fits (models ``"ellipsoid"``, ``"sphere"``, ``"diagonal"``).

    Parameters
    ----------
    cal : MagCalibration
    instance : {0, 1, 2}
        The compass: ``COMPASS_OFS_X``, ``COMPASS_OFS2_X``, ``COMPASS_OFS3_X``.

    Examples
    --------
    >>> from mcsensors.magnetometer import calibrate, field_directions, simulate_raw
    >>> rng = np.random.default_rng(1)
    >>> raw = simulate_raw(field_directions(400, rng=rng), field=500.0, hard_iron=[-97, 118, 213],
    ...                    noise_std=0.5, rng=rng)
    >>> p = to_ardupilot(calibrate(raw, model="ellipsoid"))
    >>> [round(p[f"COMPASS_OFS_{ax}"]) for ax in "XYZ"]
    [97, -118, -213]
    """
    names = ardupilot_names("mag", instance)
    diag, off = _symmetric(cal, "ArduPilot")
    return {**_parameters(names["OFS"], cal.b), **_parameters(names["DIA"], diag),
            **_parameters(names["ODI"], off)}


@_old_options("instance", "target_norm")
def from_ardupilot(params: dict, *, instance: int = 0, target_norm: float = 1.0) -> MagCalibration:
    """The lecture's ``T_c K_c``, ``b'_c`` from ArduPilot's compass parameters (inverse of :func:`to_ardupilot`).

    Parameters
    ----------
    params : dict
        ArduPilot parameters (for instance ``read_dataflash(...).params``); ``COMPASS_OFS*`` are
        required, ``COMPASS_DIA*`` / ``COMPASS_ODI*`` default to the identity (older firmware,
        or ``DIA`` all zero, which ArduPilot also reads as the identity).
    instance : {0, 1, 2}
    target_norm : float
        The norm ArduPilot's corrected field has (the local field in milligauss, e.g. the mean
        norm of the log's ``MAG`` readings). It sets ``target_norm`` and ``radius`` only (both
        equal to it, so that ``soft_iron`` is ``M`` again); ``apply`` gives milligauss either way.
        (``field_norm=`` is its deprecated spelling.)

    Returns
    -------
    MagCalibration
        Model ``"ellipsoid"``, ``T_c K_c = M``, ``b'_c = COMPASS_OFS``.

    Examples
    --------
    >>> p = {"COMPASS_OFS_X": -97.8, "COMPASS_OFS_Y": 118.1, "COMPASS_OFS_Z": 213.2}
    >>> cal = from_ardupilot(p)
    >>> cal.b.tolist(), cal.apply([[100.0, 0.0, 0.0]]).round(1).tolist()
    ([-97.8, 118.1, 213.2], [[2.2, 118.1, 213.2]])
    """
    names = ardupilot_names("mag", instance)
    b = _read(params, names["OFS"], missing="ArduPilot parameter {} is missing (is compass %d configured?)" % instance)
    d = _read(params, names["DIA"], 1.0)
    o = _read(params, names["ODI"], 0.0)
    if np.all(d == 0):
        d = np.ones(3)
    return _from_matrix(d, o, b, target_norm, f"COMPASS_DIA/ODI of instance {instance}")
