"""imu_tk's own output on its Xsens demo, the reference the pipeline is checked against.

The numbers live in ``data/imu/imu_tk_xsens/imu_tk_reference.json``; its provenance
(imu_tk version, compiler, Ceres, date, layout) is in that folder's ``SOURCE.md``.
"""

from __future__ import annotations

import json

from .. import datasets

__all__ = ["imu_tk_xsens_output"]


def imu_tk_xsens_output() -> dict:
    """What imu_tk prints for its demo ``test_imu_calib`` on ``data/imu/imu_tk_xsens``.

    ``{"acc": {mis_*, scale, bias}, "gyro": {mis_*, scale, bias}, "k", "intervals",
    "acc_cost": {k: ½ Σ r²}, "gyro_cost", "run": {"seconds", "peak_rss_mb"}}``, with
    ``scale``/``bias``/``seconds`` as tuples and the ``acc_cost`` keys as ``int``
    (see ``SOURCE.md`` for the units and signs).

    Examples
    --------
    >>> ref = imu_tk_xsens_output()
    >>> ref["k"], ref["intervals"], len(ref["gyro"]["scale"])
    (6, 38, 3)
    """
    with open(datasets.path("imu", "imu_tk_xsens", "imu_tk_reference.json"), encoding="utf-8") as f:
        d = json.load(f)
    for triad in ("acc", "gyro"):
        d[triad] = {k: tuple(v) if isinstance(v, list) else v for k, v in d[triad].items()}
    d["acc_cost"] = {int(k): v for k, v in d["acc_cost"].items()}
    d["run"]["seconds"] = tuple(d["run"]["seconds"])
    return d


def _old_layout() -> dict:
    """The deprecated constant ``IMU_TK_XSENS_OUTPUT``: ``seconds`` and ``peak_rss_mb`` at the top level."""
    d = imu_tk_xsens_output()
    run = d.pop("run")
    return {**d, **run}
