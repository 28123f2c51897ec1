"""Reading RINEX observation and navigation files and SP3 precise orbits (the parser is
:mod:`mcsensors.gnss._rinex`).
"""

from __future__ import annotations

import numpy as np  # noqa: F401 (the examples)

from .._compat import renamed
from ._rinex import BroadcastEphemerides, PreciseOrbits, RinexObservations
from ._rinex import read_nav as _read_nav, read_obs as _read_obs, read_sp3 as _read_sp3


# ---- broadcast ephemeris ---------------------------------------------------------------------------

def read_rinex_obs(path, *, codes=None) -> RinexObservations:
    """Read a RINEX observation file (2.10/2.11 GPS; 3.0x/4.0x every system), keeping the time tags exact.

    Plain, gzip, zip or Hatanaka-compressed. RINEX 3 data are keyed by the
    three-character codes (``obs["C2I"]``) with NaN for satellites of systems
    that do not have them; ``.sats`` (``"C05"``, ``"G01"``…) names the columns.

    georinex 1.16.2 truncates some RINEX-2 time tags by a millisecond
    (``29.9990000`` s read as 29.998 s), which moves the fix by about 0.7 m; this
    reader (:func:`mcsensors.gnss._rinex.read_obs`) keeps them to the nanosecond.

    Returns
    -------
    RinexObservations
        ``.tow`` (M,) GPS seconds of week ``.week``, ``.prns`` (S,), ``obs["C1"]``
        (M, S) with NaN where not observed, ``.approx_position`` from the header.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> obs = read_rinex_obs(datasets.load_geonet_2005().obs["3040"])
    >>> obs.time_tags[13], f"{obs.tow[13]:.3f}", obs["C1"].shape
    ('29.9990000', '518789.999', (120, 12))
    >>> tl = read_rinex_obs(datasets.load_tlse_2022().obs)
    >>> tl.version, tl.obs_types_by_system["C"][:3], [str(s) for s in tl.sats[:2]]
    ('3.05', ('C2I', 'C6I', 'C7I'), ['C05', 'C06'])

    Only what a fix needs (``codes``: the systems and observables to convert; RINEX 3/4):

    >>> part = read_rinex_obs(datasets.load_tlse_2022().obs, codes={"G": "C1C", "C": "C2I"})
    >>> sorted(part.data), sorted(set(part.systems.tolist())), bool(np.array_equal(
    ...     part["C2I"], tl["C2I"][:, np.isin(tl.sats, part.sats)], equal_nan=True))
    (['C1C', 'C2I'], ['C', 'G'], True)
    """
    return _read_obs(path, codes=codes)


@renamed(window="span")
def read_rinex_nav(path, *, systems: str | None = None, span=None) -> BroadcastEphemerides:
    """Read a navigation file: broadcast ephemerides and ionosphere coefficients.

    RINEX 2 GPS files with georinex; RINEX 3/4 mixed files (GPS, BeiDou, Galileo
    records; GPSA/GPSB, BDSA/BDSB, GAL coefficients) with the course's own reader,
    times converted to GPS time (BeiDou: BDT + 14 s).

    Parameters
    ----------
    path : path
    systems : str, optional
        Only the records of these systems (``"GEC"``, …); default every one.
    span : (start, end), optional
        Only the records whose ``toe`` (GPS time) is in ``[start, end]``
        (``numpy.datetime64`` or ISO strings); default every record. The others are
        skipped by their epoch line before their numbers are converted (see
        :func:`mcsensors.gnss._rinex.read_nav`); the kept ones are exactly those of a full read.
        (``window=`` is the deprecated spelling.)

    Returns
    -------
    BroadcastEphemerides
        One entry per ephemeris record (``.prn``, ``.toe``, ``.sqrt_a``, …) and
        the header's ``.alpha``, ``.beta``.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> nav = read_rinex_nav(datasets.load_geonet_2005().nav["0759"])
    >>> len(nav), len(set(nav.prn)), nav.beta.tolist()
    (162, 28, [88060.0, 16380.0, -196600.0, -131100.0])
    >>> mixed = read_rinex_nav(datasets.load_tlse_2022().nav)
    >>> sorted(set(mixed.system.tolist())), mixed.bds_alpha.tolist()
    (['C', 'E', 'G'], [1.4901e-08, 7.4506e-09, -4.1723e-07, 7.1526e-07])
    >>> hour = read_rinex_nav(datasets.load_tlse_2022().nav, systems="GC",
    ...                       span=("2021-12-31T22:00", "2022-01-01T03:00"))
    >>> len(mixed), len(hour), sorted(set(hour.system.tolist())), hour.week == mixed.week
    (7153, 199, ['C', 'G'], True)
    """
    return _read_nav(path, systems=systems, span=span)


def read_sp3(path) -> PreciseOrbits:
    """Read precise orbits and clocks (SP3-c/d, e.g. IGS finals): positions in m, clocks in s, GPS time.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> sp3 = read_sp3(datasets.load_tlse_2022().sp3)
    >>> sp3.positions.shape, round(float(sp3.positions[0, 0, 0]), 3), round(float(sp3.clocks[0, 0]) * 1e6, 6)
    ((96, 32, 3), 13882271.956, 469.12164)
    """
    return _read_sp3(path)


def _as_obs(obs) -> RinexObservations:
    return obs if isinstance(obs, RinexObservations) else read_rinex_obs(obs)


def _as_nav(nav) -> BroadcastEphemerides:
    return nav if isinstance(nav, BroadcastEphemerides) else read_rinex_nav(nav)
