"""Satellite orbits and clocks from the broadcast ephemeris (GPS, BeiDou, Galileo), and the
broadcast orbits compared with precise ones (SISRE).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._compat import keyword_only
from ..results import ShortRepr
from ._constants import C, GM, GPS_ORBIT_RADIUS, OMEGA_E
from ._rinex import SECONDS_PER_WEEK, BroadcastEphemerides, PreciseOrbits
from .coordinates import ecef_to_geodetic  # noqa: F401 (also the examples)
from .rinex import _as_nav, read_rinex_nav, read_sp3  # noqa: F401 (also the examples)


_DUMMY_SAT = np.array([GPS_ORBIT_RADIUS, 0.0, 0.0])
_MAX_DTOE = 7200.0   # s: use an ephemeris at most 2 h from its reference time (as RTKLIB does)


def _sat_ids(prn) -> np.ndarray:
    """Satellite identifiers: integers are GPS PRNs (``3`` -> ``"G03"``), strings are kept (``"C05"``)."""
    a = np.asarray(prn)
    if a.dtype.kind in "iu":
        return np.char.add("G", np.char.zfill(a.astype(str), 2)).astype("<U3")
    if a.dtype.kind in "fc":
        return np.char.add("G", np.char.zfill(a.astype(int).astype(str), 2)).astype("<U3")
    return a.astype("<U3")


def _healthy(nav: BroadcastEphemerides) -> np.ndarray:
    """Healthy records; Galileo: the health bits of the signals the record's message serves."""
    h = np.nan_to_num(nav.health, nan=1.0).astype(int)
    gal = nav.system == "E"
    fnav = (nav.data_source & 2) != 0
    # Galileo health word: E5a (F/NAV) bits 3-5, E1-B bits 0-2, E5b bits 6-8
    gal_ok = np.where(fnav, (h & 0b000111000) == 0, (h & 0b111000111) == 0)
    return np.where(gal, gal_ok, h == 0)


def _select_ephemeris(nav: BroadcastEphemerides, prn, t, allowed=None) -> np.ndarray:
    """Index into ``nav`` of the healthy ephemeris of ``prn`` nearest to ``t`` in toe; −1 if none.

    ``prn``: GPS PRNs (integers) or satellite identifiers (``"C05"``); ``allowed``:
    optional mask of the records that may be used (e.g. Galileo I/NAV only).
    """
    sat = _sat_ids(prn)
    t = np.asarray(t, float)
    shape = np.broadcast_shapes(sat.shape, t.shape)
    sat, t = np.broadcast_to(sat, shape).ravel(), np.broadcast_to(t, shape).ravel()
    out = np.full(sat.size, -1, dtype=int)
    ok = np.isfinite(t)
    healthy = _healthy(nav)
    if allowed is not None:
        healthy = healthy & allowed
    rows = np.flatnonzero(ok)
    # satellites as small integers once, instead of comparing strings per satellite
    names, which = np.unique(sat[rows], return_inverse=True)
    for n_, p in enumerate(names):
        k = np.flatnonzero((nav.sat == p) & healthy)
        if k.size == 0:
            continue
        sel = rows[which == n_]
        dt = np.abs(t[sel, None] - nav.toe[None, k])
        # nearest toe; on a tie the later record, as RTKLIB
        j = dt.shape[1] - 1 - np.argmin(dt[:, ::-1], axis=1)
        good = dt[np.arange(len(sel)), j] <= _MAX_DTOE
        out[sel[good]] = k[j[good]]
    return out.reshape(shape)


#: Earth's gravitational constant (m³/s²) and rotation rate (rad/s) of each system's interface document.
_SYS_GM = {"G": GM, "C": 3.986004418e14, "E": 3.986004418e14}
_SYS_OMEGA = {"G": OMEGA_E, "C": 7.2921150e-5, "E": 7.2921151467e-5}
_BDS_GEO_INCLINATION = np.radians(-5.0)


def is_bds_geo(sat) -> np.ndarray:
    """True for BeiDou geostationary satellites (C01–C05, C59–C63), whose broadcast orbit has its own frame.

    Examples
    --------
    >>> is_bds_geo(["C05", "C06", "G05", "C60"]).tolist()
    [True, False, False, True]
    """
    s = _sat_ids(sat)
    u = np.ascontiguousarray(s).view(np.uint32).reshape(s.shape + (3,))    # the characters' code points
    digits = u[..., 1:] - 48
    if (digits <= 9).all():                 # (unsigned: also catches characters below '0')
        num = digits[..., 0].astype(int) * 10 + digits[..., 1]
    else:                                   # identifiers not of the form 'C05'
        num = np.array([int(x[1:]) for x in np.ravel(s)]).reshape(s.shape)
    return (u[..., 0] == ord("C")) & ((num <= 5) | (num >= 59))


def _kepler(nav: BroadcastEphemerides, idx: np.ndarray, t: np.ndarray, tgd=True):
    """Satellite ECEF position (at ``t``, in the ECEF frame of ``t``) and clock offset.

    IS-GPS-200 for GPS, the BeiDou ICD (BDS-SIS-ICD-B1I-3.0, with the geostationary
    satellites' rotation) and the Galileo OS SIS ICD, each with its own ``μ`` and ``ω_e``.
    ``tgd``: True subtracts the group delay of the system's first single-frequency signal
    (GPS ``T_GD`` for L1, BeiDou ``T_GD1`` for B1I, Galileo ``BGD(E1,E5b)`` of an I/NAV record,
    ``BGD(E1,E5a)`` of an F/NAV record, both for E1), False nothing, an array subtracts that group delay (s) per entry of ``idx``.
    """
    g = lambda a: a[idx]  # noqa: E731
    sys_ = nav.system[idx]
    gm = np.where(sys_ == "G", _SYS_GM["G"], _SYS_GM["C"])
    om_e = np.where(sys_ == "C", _SYS_OMEGA["C"], _SYS_OMEGA["G"])
    f_rel = -2.0 * np.sqrt(gm) / C**2
    sqrt_a, e = g(nav.sqrt_a), g(nav.e)
    a = sqrt_a * sqrt_a
    tk = t - g(nav.toe)
    n = np.sqrt(gm / a**3) + g(nav.dn)
    m = g(nav.m0) + n * tk
    E = m.copy()
    for _ in range(30):
        dE = (m - E + e * np.sin(E)) / (1.0 - e * np.cos(E))
        E += dE
        if np.all(np.abs(dE) < 1e-14):
            break
    sE, cE = np.sin(E), np.cos(E)
    nu = np.arctan2(np.sqrt(1.0 - e * e) * sE, cE - e)
    phi = nu + g(nav.omega)
    s2, c2 = np.sin(2 * phi), np.cos(2 * phi)
    u = phi + g(nav.cus) * s2 + g(nav.cuc) * c2
    r = a * (1.0 - e * cE) + g(nav.crs) * s2 + g(nav.crc) * c2
    i = g(nav.i0) + g(nav.idot) * tk + g(nav.cis) * s2 + g(nav.cic) * c2
    geo = is_bds_geo(nav.sat[idx]) if (sys_ == "C").any() else np.zeros(len(idx), bool)
    # GEO: the ascending node in an inertial-like frame, then R_z(ω_e t_k) R_x(−5°) (BDS ICD 5.2.4.12)
    om = g(nav.omega0) + np.where(geo, g(nav.omega_dot), g(nav.omega_dot) - om_e) * tk - om_e * g(nav.toe_sow)
    xp, yp = r * np.cos(u), r * np.sin(u)
    co, so, ci = np.cos(om), np.sin(om), np.cos(i)
    pos = np.stack([xp * co - yp * ci * so, xp * so + yp * ci * co, yp * np.sin(i)], axis=-1)
    if geo.any():
        pg = pos[geo]
        cf, sf = np.cos(_BDS_GEO_INCLINATION), np.sin(_BDS_GEO_INCLINATION)
        y1 = cf * pg[:, 1] + sf * pg[:, 2]
        z1 = -sf * pg[:, 1] + cf * pg[:, 2]
        th = om_e[geo] * tk[geo]
        ct, st = np.cos(th), np.sin(th)
        pos[geo] = np.stack([ct * pg[:, 0] + st * y1, -st * pg[:, 0] + ct * y1, z1], axis=-1)
    dtc = t - g(nav.toc)
    clk = g(nav.af0) + g(nav.af1) * dtc + g(nav.af2) * dtc * dtc + f_rel * e * sqrt_a * sE
    if isinstance(tgd, (bool, np.bool_)):
        if tgd:
            inav = (sys_ == "E") & ((g(nav.data_source) & 2) == 0)
            clk = clk - np.where(inav, g(nav.tgd2), g(nav.tgd))
    else:
        clk = clk - np.asarray(tgd, float)
    return pos, clk


#: Carrier frequencies (Hz) of the code observables, by system and RINEX 3 band digit.
FREQUENCIES = {"G": {"1": 1575.42e6, "2": 1227.60e6, "5": 1176.45e6},
               "C": {"1": 1575.42e6, "2": 1561.098e6, "5": 1176.45e6, "6": 1268.52e6, "7": 1207.14e6,
                     "8": 1191.795e6},
               "E": {"1": 1575.42e6, "5": 1176.45e6, "6": 1278.75e6, "7": 1207.14e6, "8": 1191.795e6}}
#: Default code observable of each system (RINEX 3): GPS L1 C/A, BeiDou B1I, Galileo E1 (B+C).
DEFAULT_CODES = {"G": "C1C", "C": "C2I", "E": "C1X"}
SYSTEM_NAMES = {"G": "GPS", "C": "BeiDou", "E": "Galileo", "R": "GLONASS", "S": "SBAS", "J": "QZSS",
                "I": "NavIC"}


def _code_model(system: str, code: str):
    """How the broadcast group delay applies to a code: (field, factor, Galileo message) for that code.

    ``field`` is ``"tgd"``, ``"tgd2"`` or None (no broadcast correction for that signal);
    the group delay subtracted from the clock is ``factor × nav.<field>``; the message is
    ``"inav"`` or ``"fnav"`` for Galileo (the clock of each refers to a different pair), else None.
    """
    if len(code) == 2:                      # RINEX 2 names: C1, P1 (L1), P2 (L2)
        return ("tgd", 1.0, None) if code[1] == "1" else ("tgd", (77 / 60) ** 2, None)
    band = code[1]
    if system == "G":
        if band == "1":
            return "tgd", 1.0, None
        if band == "2":
            return "tgd", (77 / 60) ** 2, None
        return None, 0.0, None
    if system == "C":
        if code in ("C2I", "C1I"):          # B1I (C1I in RINEX 3.01, C2I since 3.02)
            return "tgd", 1.0, None
        if code == "C7I":                   # B2I
            return "tgd2", 1.0, None
        return None, 0.0, None              # B3I is the clock's reference; B1C/B2a need CNAV's ISCs
    if system == "E":
        f1 = FREQUENCIES["E"]["1"]
        if band == "1":
            return "tgd2", 1.0, "inav"
        if band == "7":
            return "tgd2", (f1 / FREQUENCIES["E"]["7"]) ** 2, "inav"
        if band == "5":
            return "tgd", (f1 / FREQUENCIES["E"]["5"]) ** 2, "fnav"
        return None, 0.0, "inav"
    return None, 0.0, None


def _allowed_records(nav: BroadcastEphemerides, message) -> np.ndarray | None:
    if message is None:
        return None
    fnav = (nav.data_source & 2) != 0
    gal = nav.system == "E"
    return ~gal | (fnav if message == "fnav" else ~fnav)


def satellite_position_clock(nav: BroadcastEphemerides, prn, t, *, tgd: bool = True, code: str | None = None):
    """Satellite position and clock offset from the broadcast ephemeris at GPS time ``t``.

    Keplerian orbit with the harmonic corrections of the GPS interface
    specification (IS-GPS-200, table 20-IV); the clock offset is
    ``a_f0 + a_f1 (t − t_oc) + a_f2 (t − t_oc)² + Δt_r`` with the relativistic
    term ``Δt_r = F e √A sin E_k``, minus the group delay ``T_GD`` for an L1
    single-frequency user (``tgd=True``).

    BeiDou and Galileo use the same Keplerian model with their own constants
    (``μ``, ``ω_e``) and time: the ephemeris is in BeiDou time (BDT = GPST − 14 s),
    converted by the reader, so ``t`` is always GPS time. BeiDou's
    geostationary satellites (C01–C05, C59–C63) are computed in a frame turned by
    −5° about x and then rotated by the Earth's turn since ``t_oe`` (BDS ICD
    5.2.4.12); ``T_GD1`` is the B1I group delay. Galileo's E1 users take the
    I/NAV message and ``BGD(E1, E5b)``.

    Parameters
    ----------
    nav : BroadcastEphemerides
        From :func:`read_rinex_nav`.
    prn : int, str or array_like
        GPS satellite numbers, or identifiers such as ``"G05"``, ``"C05"``, ``"E11"``.
    t : float or array_like
        GPS time of *transmission* in seconds of week ``nav.week``.
    tgd : bool, default True
        Subtract the group delay of the signal (``code``; default the system's first
        single-frequency signal: GPS L1, BeiDou B1I, Galileo E1).
    code : str, optional
        A RINEX 3 code (``"C1C"``, ``"C2I"``, ``"C7I"``, ``"C5Q"``…) whose group delay to apply.

    Returns
    -------
    pos : ndarray, shape (..., 3)
        ECEF position (m) at ``t`` in the ECEF frame of ``t`` (apply
        :func:`sagnac_rotation` for the frame of reception). NaN where no
        healthy ephemeris is within 2 h of ``t``.
    clock : ndarray, shape (...)
        Satellite clock offset ``δt_s`` (s).

    Examples
    --------
    >>> from mcsensors import datasets
    >>> nav = read_rinex_nav(datasets.load_geonet_2005().nav["0759"])
    >>> pos, clk = satellite_position_clock(nav, 3, 518400.0)
    >>> round(float(np.linalg.norm(pos)) / 1e3, 1), round(float(clk) * 1e6, 3)
    (26701.8, 96.726)

    A BeiDou geostationary satellite stays over the equator at 58.75° E:

    >>> nav3 = read_rinex_nav(datasets.load_tlse_2022().nav)
    >>> llh = ecef_to_geodetic(satellite_position_clock(nav3, "C05", 518400.0)[0])
    >>> np.round(np.degrees(llh[:2]), 1).tolist(), round(float(llh[2]) / 1e3)
    ([2.0, 58.8], 35815)
    """
    sat = _sat_ids(prn)
    t = np.asarray(t, float)
    shape = np.broadcast_shapes(sat.shape, t.shape)
    sat_b = np.broadcast_to(sat, shape)
    idx = np.full(shape, -1, dtype=int)
    gd = np.zeros(shape)
    for sys_ in sorted({x[0] for x in sat_b.ravel()}):
        here = np.char.startswith(sat_b, sys_)
        c = code if code is not None else DEFAULT_CODES.get(sys_, "C1C")
        fld, fac, msg = _code_model(sys_, c)
        k = _select_ephemeris(nav, sat_b, t, _allowed_records(nav, msg))
        idx = np.where(here, k, idx)
        if tgd and fld is not None:
            kk = np.where(here & (k >= 0), k, 0)
            gd = np.where(here, fac * getattr(nav, fld)[kk], gd)
    pos = np.full(shape + (3,), np.nan)
    clk = np.full(shape, np.nan)
    ok = idx >= 0
    if ok.any():
        tt = np.broadcast_to(t, shape)[ok]
        p, c_ = _kepler(nav, idx[ok], tt, gd[ok] if tgd else False)
        pos[ok], clk[ok] = p, c_
    return pos, clk


# ---- broadcast against precise orbits ------------------------------------------------------------

#: SISRE weights (w_R, w_AC²) of the radial and the along/cross-track errors, by system
#: (Montenbruck, Steigenberger, Hauschild 2015, for MEO satellites; BeiDou GEO/IGSO: 0.99, 1/126).
SISRE_WEIGHTS = {"G": (0.98, 1 / 49), "C": (0.98, 1 / 54), "E": (0.98, 1 / 61)}


@dataclass
class OrbitErrors(ShortRepr):
    """Broadcast minus precise satellite orbits and clocks, in the satellite's radial / along / cross frame.

    Arrays are ``(M, S)`` for the ``M`` times ``tow`` and the ``S`` satellites ``sats``,
    in metres: ``radial``, ``along``, ``cross`` (broadcast − precise position);
    ``clock`` ``c (δt_brdc − δt_precise)`` shifted in each epoch so that the median over
    satellites of ``w_R ΔR − c Δt`` is zero (what is common to all satellites, IGS time
    against GPS time and the mean phase-centre offset, goes into a user's clock estimate); ``orbit_3d`` the length of the position difference; ``sisre`` the
    signal-in-space range error ``√((w_R ΔR − c Δt)² + w_AC² (ΔA² + ΔC²))``: what a user's
    pseudorange inherits, averaged over the Earth. NaN where either source has nothing.

    Note: broadcast GPS orbits are for the antenna phase centre, IGS orbits for the
    centre of mass (the difference, up to about a metre radially, is not removed:
    no ANTEX file ships with the data); broadcast and IGS clocks both refer to the
    ionosphere-free P1/P2 combination, so no group delay is applied.
    """

    sats: np.ndarray
    week: int
    tow: np.ndarray
    radial: np.ndarray
    along: np.ndarray
    cross: np.ndarray
    clock: np.ndarray
    orbit_3d: np.ndarray
    sisre: np.ndarray

    def table(self) -> str:
        """One line per satellite: RMS of radial, along, cross, 3-D orbit, clock and SISRE (m)."""
        def rms(a):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                return np.sqrt(np.nanmean(a * a, axis=0))

        cols = [rms(self.radial), rms(self.along), rms(self.cross), rms(self.orbit_3d), rms(self.clock),
                rms(self.sisre)]
        out = ["sat   radial  along  cross   3-D  clock  SISRE   (RMS, m)"]
        for j, sat in enumerate(self.sats):
            if np.isfinite(cols[0][j]):
                out.append(f"{sat}  " + "  ".join(f"{c[j]:5.2f}" for c in cols))
        allc = [float(np.sqrt(np.nanmean(a * a))) for a in (self.radial, self.along, self.cross, self.orbit_3d,
                                                            self.clock, self.sisre)]
        out.append("all  " + "  ".join(f"{c:5.2f}" for c in allc))
        return "\n".join(out)


def _lagrange(x: np.ndarray, y: np.ndarray, t: np.ndarray, order: int = 10) -> np.ndarray:
    """Lagrange interpolation of ``y`` (N, ...) sampled at increasing ``x`` (N,) at times ``t``, ``order + 1`` points."""
    t = np.asarray(t, float)
    n = len(x)
    k = min(order + 1, n)
    j0 = np.clip(np.searchsorted(x, t) - k // 2, 0, n - k)
    idx = j0[:, None] + np.arange(k)[None, :]                    # (T, k) the points used for each time
    xs = x[idx]
    diff = t[:, None] - xs                                       # (T, k)
    den = xs[:, :, None] - xs[:, None, :]                        # (T, k, k)
    num = np.broadcast_to(diff[:, None, :], den.shape).copy()
    eye = np.eye(k, dtype=bool)
    num[:, eye] = 1.0
    den[:, eye] = 1.0
    w = np.prod(num / den, axis=2)                               # (T, k) Lagrange basis at t
    out = np.einsum("tk,tk...->t...", w, y[idx])
    out[(t < x[0]) | (t > x[-1])] = np.nan
    return out


@keyword_only(2)
def broadcast_orbit_errors(nav, sp3, *, times=None, sats=None) -> OrbitErrors:
    """Compare broadcast-ephemeris orbits and clocks with precise ones (SP3), satellite by satellite.

    Parameters
    ----------
    nav : path or BroadcastEphemerides
    sp3 : path or PreciseOrbits
    times : array_like, optional
        GPS seconds of week ``nav.week`` (default: the SP3 epochs). The precise
        orbit is interpolated (Lagrange, 11 points) and its clock linearly.
    sats : list of str, optional
        Default: every satellite of the SP3 file that the navigation file has.

    Returns
    -------
    OrbitErrors

    Examples
    --------
    >>> from mcsensors import datasets
    >>> tl = datasets.load_tlse_2022()
    >>> err = broadcast_orbit_errors(tl.nav, tl.sp3, times=518400.0 + np.arange(0, 3600.0, 300.0))
    >>> err.radial.shape, bool(0.3 < np.sqrt(np.nanmean(err.sisre ** 2)) < 2.0)
    ((12, 32), True)
    """
    nav = _as_nav(nav)
    sp3 = sp3 if isinstance(sp3, PreciseOrbits) else read_sp3(sp3)
    tp = sp3.tow + (sp3.week - nav.week) * SECONDS_PER_WEEK
    t = tp.copy() if times is None else np.atleast_1d(np.asarray(times, float))
    if sats is None:
        sats = [x for x in sp3.sats if x in set(nav.sat.tolist())]
    sats = np.asarray(sats, dtype="<U3")
    col = {x: j for j, x in enumerate(sp3.sats)}
    missing = [x for x in sats if x not in col]
    if missing:
        raise ValueError(f"{Path(sp3.path).name} has no {', '.join(missing)}; it has {', '.join(sp3.sats)}")
    M, S = len(t), len(sats)
    out = {k: np.full((M, S), np.nan) for k in ("radial", "along", "cross", "clock", "orbit_3d")}
    for j, x in enumerate(sats):
        pp = _lagrange(tp, sp3.positions[:, col[x]], t)
        cp = np.interp(t, tp, sp3.clocks[:, col[x]], left=np.nan, right=np.nan)
        idx = _select_ephemeris(nav, [x], t)
        ok = (idx >= 0) & np.isfinite(pp).all(axis=1)
        if not ok.any():
            continue
        k = idx[ok]
        pb, _ = _kepler(nav, k, t[ok], tgd=False)
        p1, _ = _kepler(nav, k, t[ok] + 0.5, tgd=False)
        p0, _ = _kepler(nav, k, t[ok] - 0.5, tgd=False)
        vel = p1 - p0
        dtc = t[ok] - nav.toc[k]
        cb = nav.af0[k] + nav.af1[k] * dtc + nav.af2[k] * dtc * dtc      # no relativity (IGS convention)
        d = pb - pp[ok]
        er = pp[ok] / np.linalg.norm(pp[ok], axis=1, keepdims=True)
        ec = np.cross(pp[ok], vel)
        ec /= np.linalg.norm(ec, axis=1, keepdims=True)
        ea = np.cross(ec, er)
        out["radial"][ok, j] = np.einsum("ij,ij->i", d, er)
        out["along"][ok, j] = np.einsum("ij,ij->i", d, ea)
        out["cross"][ok, j] = np.einsum("ij,ij->i", d, ec)
        out["orbit_3d"][ok, j] = np.linalg.norm(d, axis=1)
        out["clock"][ok, j] = C * (cb - cp[ok])
    wr = np.array([SISRE_WEIGHTS.get(x[0], (0.98, 1 / 49))[0] for x in sats])
    wac = np.array([SISRE_WEIGHTS.get(x[0], (0.98, 1 / 49))[1] for x in sats])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        # the part common to all satellites (reference time scales, the mean radial offset of the
        # phase centres) goes into every user's clock estimate: remove it from the clocks
        out["clock"] += np.nanmedian(wr * out["radial"] - out["clock"], axis=1, keepdims=True)
    sisre = np.sqrt((wr * out["radial"] - out["clock"]) ** 2 + wac * (out["along"] ** 2 + out["cross"] ** 2))
    return OrbitErrors(sats=sats, week=nav.week, tow=t, sisre=sisre, **out)
