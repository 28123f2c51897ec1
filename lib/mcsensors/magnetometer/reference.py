"""What other tools computed on the course's recordings: reference outputs kept as data files.

Each loader reads a file of ``data/`` whose provenance (tool, version, compiler, how it was
called) is written in the folder's ``SOURCE.md``.
"""

from __future__ import annotations

import json

from .. import datasets

__all__ = ["px4_lm_fit"]


def px4_lm_fit() -> dict:
    """PX4's own magnetometer fit (``lm_fit.cpp``) of the QMC5883L recording, raw counts.

    See ``data/mag/qmc5883l_full_sphere/SOURCE.md``: PX4 would reject the recording
    (``accepted_by_px4`` is False), but its ellipsoid stage, run on anyway, lands on
    the same minimum as :func:`mcsensors.magnetometer.calibrate` with ``model="ellipsoid"``.

    Returns
    -------
    dict
        ``commit`` (PX4-Autopilot), ``sphere_radius`` and ``sphere_offset`` (its sphere stage),
        ``accepted_by_px4``, the ellipsoid's ``offset`` (counts), ``diag`` and ``offdiag``
        (``S = [[d0, o0, o1], [o0, d1, o2], [o1, o2, d2]]``, corrected field ``S (m − offset)``),
        and ``run`` (``seconds``, compiler, precision).

    Examples
    --------
    >>> ref = px4_lm_fit()
    >>> ref["commit"][:8], ref["accepted_by_px4"], [round(v) for v in ref["offset"]]
    ('25ed6b67', False, [6195, 252, 3476])
    """
    with open(datasets.path("mag", "qmc5883l_full_sphere", "px4_lm_fit.json"), encoding="utf-8") as f:
        return json.load(f)


def _px4_lm_fit_constant() -> dict:
    """The old ``PX4_LM_FIT_QMC5883L``: the same numbers, tuples, and ``seconds`` at the top level."""
    d = px4_lm_fit()
    out = {"commit": d["commit"], "sphere_radius": d["sphere_radius"],
           "sphere_offset": tuple(d["sphere_offset"]), "accepted_by_px4": d["accepted_by_px4"]}
    out.update({k: tuple(d[k]) for k in ("offset", "diag", "offdiag")})
    out["seconds"] = d["run"]["seconds"]
    return out
