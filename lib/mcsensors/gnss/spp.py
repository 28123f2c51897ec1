"""Single-point positioning of real RINEX data: the epochs' inputs, the batch fix of every epoch,
RAIM, and the solutions (saved and loaded).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import validation
from ..results import ShortRepr
from ._constants import C, _L1
from ._rinex import BDT_MINUS_GPST, SECONDS_PER_WEEK, BroadcastEphemerides, RinexObservations
from ._rinex import read_nav as _read_nav, read_obs as _read_obs
from .coordinates import _az_el_batch, ecef_to_enu, ecef_to_geodetic, enu_matrix
from .measurement import sagnac_rotation
from .fix import _chi2_threshold, DOP, _dop_from_unit, elevation_weights, _gn_batch, _gn_step, _isb_columns
from .rinex import _as_obs, read_rinex_nav, read_rinex_obs
from .ephemeris import (
    _allowed_records,
    _code_model,
    DEFAULT_CODES,
    _DUMMY_SAT,
    FREQUENCIES,
    _kepler,
    _MAX_DTOE,
    _sat_ids,
    _select_ephemeris,
    SYSTEM_NAMES,
)
from .atmosphere import klobuchar, klobuchar_bds, saastamoinen


# ---- real observations: epochs, single-point positioning -----------------------------------------------

@dataclass
class EpochData(ShortRepr):
    """Per-epoch inputs of the fix, from a RINEX observation and a navigation file.

    Arrays are ``(M, S)`` for ``M`` epochs and the ``S`` satellites ``prns``; NaN
    where a satellite has no pseudorange or no usable ephemeris.

    Attributes
    ----------
    tow : ndarray, shape (M,)
        Receive time tags (GPS seconds of week ``week``), exact.
    prns : ndarray, shape (S,)
    pseudorange : ndarray
        The raw code pseudoranges (m) of ``code``.
    sat_pos : ndarray, shape (M, S, 3)
        Satellite ECEF positions at transmission time, in the ECEF frame of
        transmission (the fix applies the Earth rotation).
    sat_clock : ndarray
        Satellite clock offsets ``δt_s`` at transmission (s), relativistic term and ``T_GD`` included.
    transmit_time : ndarray
        GPS time of transmission (s of week).
    sats, systems : ndarray of str, shape (S,)
        Satellite identifiers (``"G05"``, ``"C05"``) and their system letters.
    codes : dict
        The code observable used for each system.
    frequencies : ndarray, shape (S,)
        Carrier frequency of each satellite's code observable (Hz).
    """

    station: str
    week: int
    tow: np.ndarray
    prns: np.ndarray
    code: str
    pseudorange: np.ndarray
    sat_pos: np.ndarray
    sat_clock: np.ndarray
    transmit_time: np.ndarray
    reference_position: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    sats: np.ndarray = None
    systems: np.ndarray = None
    codes: dict = None
    frequencies: np.ndarray = None
    bds_alpha: np.ndarray = None
    bds_beta: np.ndarray = None
    ura: np.ndarray = None

    def __post_init__(self):
        if self.sats is None:
            self.sats = _sat_ids(self.prns)
        if self.systems is None:
            self.systems = np.array([x[0] for x in self.sats], dtype="<U1")
        if self.codes is None:
            self.codes = {"G": self.code}
        if self.frequencies is None:
            self.frequencies = np.full(len(self.sats), _L1)


def _obs_for(obs, systems, code) -> RinexObservations:
    """The observations of a fix: from a path, only the pseudoranges it uses are converted.

    RINEX 3/4 files are read with ``codes=`` the systems' code observables (the defaults or
    ``code``); the values are those of a full read. Whatever cannot be decided that way
    (unusual arguments, a system or code the file lacks) takes a full read, whose errors say what to do.
    """
    if isinstance(obs, RinexObservations):
        return obs
    sys_ = "G" if systems is None else systems
    if not (isinstance(sys_, str) and sys_ and set(sys_.upper()) <= set("GCE")):
        return read_rinex_obs(obs)
    sys_ = "".join(dict.fromkeys(sys_.upper()))
    if code is None:
        wanted = {c: DEFAULT_CODES[c] for c in sys_}
    elif isinstance(code, str) and len(code) == 3:
        wanted = {c: code for c in sys_}
    elif isinstance(code, dict) and set(code) <= set("GCE") and all(
            isinstance(k, str) and len(k) == 3 for k in code.values()):
        wanted = {c: code.get(c, DEFAULT_CODES[c]) for c in sys_}
    else:                           # (RINEX 2 names such as "C1", or a bad argument)
        return read_rinex_obs(obs)
    try:
        part = _read_obs(obs, codes=wanted)
    except ValueError:
        return read_rinex_obs(obs)
    if part.codes_read is None:     # RINEX 2: read whole anyway
        return part
    if not set(sys_) <= set(part.systems.tolist()) or any(
            k in part.obs_types_by_system.get(c, ()) and k not in part.data for c, k in wanted.items()):
        return read_rinex_obs(obs)
    return part


def _nav_for(nav, obs: RinexObservations, systems: str) -> tuple[BroadcastEphemerides, bool]:
    """The navigation data a fix of ``obs`` can use, and whether only part of the file was read.

    From a path, only the records of ``systems`` whose toe is within ``_MAX_DTOE`` of an
    epoch (and a minute more, against rounding) are read: :func:`_select_ephemeris`
    never takes another, so the fixes are those of a full read. If that leaves nothing
    (a file of another day), the whole file is read, for the error that says so.
    """
    if isinstance(nav, BroadcastEphemerides):
        return nav, False
    t = obs.datetimes
    pad = np.timedelta64(int(_MAX_DTOE) + 60, "s")
    try:
        return _read_nav(nav, systems=systems, span=(t.min() - pad, t.max() + pad)), True
    except ValueError:
        return read_rinex_nav(nav), False


def _fmt_week_tow(week, tow):
    t = np.datetime64("1980-01-06T00:00:00", "s") + np.timedelta64(int(week) * 7, "D") \
        + np.timedelta64(int(round(float(tow))), "s")
    return str(t).replace("T", " ")


def _parse_systems(systems, obs: RinexObservations) -> str:
    if systems is None:
        return "G"
    if not isinstance(systems, str) or not systems:
        raise ValueError(f"systems must be a string of system letters such as 'G', 'GC' or 'GEC', got {systems!r}")
    out = "".join(dict.fromkeys(systems.upper()))
    bad = [c for c in out if c not in "GCE"]
    if bad:
        raise ValueError(f"systems {bad} are not supported: use G (GPS), C (BeiDou) and E (Galileo), "
                         f"e.g. systems='GEC'")
    missing = [c for c in out if c not in set(obs.systems.tolist())]
    if missing:
        have = "".join(sorted(set(obs.systems.tolist()) & set("GCE")))
        raise ValueError(f"{Path(obs.path).name} has no {', '.join(SYSTEM_NAMES[c] for c in missing)} "
                         f"observations; it has systems {have!r}")
    return out


def _resolve_codes(code, systems: str, obs: RinexObservations) -> dict:
    """The code observable of each system: ``code`` None (defaults), a str (every system) or a dict."""
    v2 = str(obs.version).startswith("2")
    if code is None:
        codes = {c: ("C1" if v2 else DEFAULT_CODES[c]) for c in systems}
    elif isinstance(code, str):
        codes = {c: code for c in systems}
    elif isinstance(code, dict):
        bad = set(code) - set("GCE")
        if bad:
            raise ValueError(f"code keys must be system letters G, C, E; got {sorted(bad)}")
        codes = {c: code.get(c, "C1" if v2 else DEFAULT_CODES[c]) for c in systems}
    else:
        raise ValueError(f"code must be None, a code such as 'C1C' or a dict {{'G': 'C1C', 'C': 'C2I'}}, got {code!r}")
    for c, k in codes.items():
        present = obs.obs_types_by_system.get(c, obs.obs_types if v2 else ())
        if k not in present:
            pr = [t for t in present if t[:1] in ("C", "P")]
            raise ValueError(f"{Path(obs.path).name} has no {k!r} pseudoranges for {SYSTEM_NAMES[c]}; its "
                             f"{SYSTEM_NAMES[c]} code observables are {', '.join(pr)}: pass code={{'{c}': '{pr[0] if pr else '...'}'}}")
    return codes


def prepare_epochs(obs, nav, *, code=None, systems: str | None = None) -> EpochData:
    """Satellite positions and clocks at signal transmission for every epoch and satellite.

    The transmission time follows from the pseudorange itself: the satellite's
    clock read ``t_rx − ρ/c`` when the signal left (``t_rx`` the receiver's time
    tag), and GPS time then was that minus ``δt_s``. This needs no receiver
    position and no receiver clock.

    Parameters
    ----------
    obs : path or RinexObservations
    nav : path or BroadcastEphemerides
    code : str or dict, optional
        The pseudorange observable. RINEX 2: ``"C1"`` (default, L1 C/A), ``"P1"``, ``"P2"``.
        RINEX 3: one code for every system, or a dict per system; defaults
        ``{"G": "C1C", "C": "C2I", "E": "C1X"}`` (GPS L1 C/A, BeiDou B1I, Galileo E1).
    systems : str, optional
        Which systems: ``"G"`` (default), ``"C"``, ``"E"``, ``"GC"``, ``"GEC"``, …

    Raises
    ------
    ValueError
        If the navigation file does not cover the observations (different day
        or week), or the observable is missing (the message names those present).

    Examples
    --------
    >>> from mcsensors import datasets
    >>> ds = datasets.load_tlse_2022()
    >>> ep = prepare_epochs(ds.obs, ds.nav, systems="GC")
    >>> ep.codes, ep.pseudorange.shape
    ({'G': 'C1C', 'C': 'C2I'}, (120, 23))
    """
    obs = _as_obs(obs)
    systems = _parse_systems(systems, obs)
    codes = _resolve_codes(code, systems, obs)
    nav_arg = nav
    nav, partial = _nav_for(nav, obs, systems)
    cols = np.flatnonzero(np.isin(obs.systems, list(systems)))
    sats = obs.sats[cols]
    sys_s = obs.systems[cols]
    rho = np.full((len(obs.tow), len(cols)), np.nan)
    freq = np.full(len(cols), np.nan)
    for c in systems:
        here = sys_s == c
        rho[:, here] = obs.data[codes[c]][:, cols[here]]
        k = codes[c]
        freq[here] = _L1 if len(k) == 2 else FREQUENCIES[c].get(k[1], np.nan)
    rho[~((rho > 1.0e7) & (rho < 5.0e7))] = np.nan            # empty or absurd values (GEO: ~4e7 m)
    tow = obs.tow + (obs.week - nav.week) * SECONDS_PER_WEEK  # on the navigation file's clock
    t_rx = np.broadcast_to(tow[:, None], rho.shape)
    t_tx = t_rx - rho / C
    t_sel = np.where(np.isfinite(rho), t_rx, np.nan)
    idx = np.full(rho.shape, -1, dtype=int)
    gd_fac = np.zeros(len(cols))
    gd_fld = np.full(len(cols), "", dtype="<U4")
    for c in systems:
        here = sys_s == c
        fld, fac, msg = _code_model(c, codes[c])
        idx[:, here] = _select_ephemeris(nav, sats[None, here], t_sel[:, here], _allowed_records(nav, msg))
        gd_fac[here] = fac
        gd_fld[here] = fld or ""
    ok = idx >= 0
    if not ok.any():
        if partial:
            nav = read_rinex_nav(nav_arg)          # (the whole file's time span for the message)
        first = _fmt_week_tow(obs.week, obs.tow[0])
        lo, hi = nav.time_span
        raise ValueError(
            f"{Path(nav.path).name} has no ephemeris for the satellites of {Path(obs.path).name} at its epochs "
            f"({first} GPST on): the navigation file covers {_fmt_week_tow(nav.week, lo)} to "
            f"{_fmt_week_tow(nav.week, hi)} GPST. Use the navigation file of the same day.")
    sat_pos = np.full(rho.shape + (3,), np.nan)
    clk = np.full(rho.shape, np.nan)
    ii = idx[ok]
    tt = t_tx[ok]
    col_of = np.broadcast_to(np.arange(len(cols))[None, :], rho.shape)[ok]
    if set(systems) == {"G"} and np.all(gd_fld == "tgd") and np.all(gd_fac == 1.0):
        gd = True                                  # GPS L1: T_GD (the RINEX 2 path, unchanged)
    else:
        tg = np.where(gd_fld[col_of] == "tgd", nav.tgd[ii], 0.0)
        tg2 = np.where(gd_fld[col_of] == "tgd2", nav.tgd2[ii], 0.0)
        gd = gd_fac[col_of] * np.nan_to_num(tg + tg2)
    dts = np.zeros_like(tt)
    for _ in range(2):                      # satellite clock at transmission (as RTKLIB's ephclk)
        _, dts = _kepler(nav, ii, tt - dts, tgd=gd)
    p, c_ = _kepler(nav, ii, tt - dts, tgd=gd)
    sat_pos[ok], clk[ok] = p, c_
    rho[~ok] = np.nan
    ttx = np.where(ok, t_tx - np.where(ok, clk, 0.0), np.nan)
    ura = np.full(rho.shape, np.nan)
    ura[ok] = nav.sv_accuracy[ii]
    code_str = codes[systems[0]] if len(systems) == 1 else " ".join(f"{c}:{k}" for c, k in codes.items())
    return EpochData(station=obs.marker, week=nav.week, tow=tow, prns=obs.prns[cols].copy(), code=code_str,
                     pseudorange=rho, sat_pos=sat_pos, sat_clock=clk, transmit_time=ttx,
                     reference_position=obs.approx_position.copy(), alpha=nav.alpha, beta=nav.beta,
                     sats=sats.copy(), systems=sys_s.copy(), codes=codes, frequencies=freq,
                     bds_alpha=nav.bds_alpha, bds_beta=nav.bds_beta, ura=ura)


@dataclass
class PositionSolutions(ShortRepr):
    """Per-epoch fixes of a station (from :func:`single_point_positions` or :func:`dgps_positions`).

    Attributes
    ----------
    times : ndarray, shape (M,)
        Receive time tags, GPS seconds of week ``week``.
    positions : ndarray, shape (M, 3)
        ECEF fixes (m); NaN where fewer than 4 satellites were usable.
    clock_bias : ndarray, shape (M,)
        Receiver clock bias ``b`` (m); for DGPS, relative to the base's clock.
    dop : DOP
        Arrays of shape (M,).
    n_sats : ndarray of int, shape (M,)
        Satellites used.
    residuals, elevation, azimuth : ndarray, shape (M, S)
        Post-fit residuals (m, NaN if unused) and satellite directions (rad).
    used : ndarray of bool, shape (M, S)
    prns : ndarray, shape (S,)
    reference_position : ndarray, shape (3,)
        The header's APPROX POSITION XYZ, for comparison.
    sats, systems : ndarray of str, shape (S,)
        Satellite identifiers and system letters (columns of the (M, S) arrays).
    system_order : str
        The systems solved for; the clock is that of the first.
    isb : ndarray, shape (M, G − 1)
        Inter-system bias of each further system (m): its pseudoranges are longer by
        this than the first system's clock explains. NaN where the system had no satellite.
    raim_excluded : list of list of str
        Per epoch, the satellites that RAIM excluded (``raim=True``).
    chi2 : ndarray, shape (M,)
        The χ² statistic of each fix's residuals (SPP; NaN without redundancy).
    converged : ndarray of bool, shape (M,)
        True where the epoch has a fix that converged; False where it has none: too few
        satellites, or Gauss–Newton did not converge (those are NaN, and the solver warned).
    """

    station: str
    week: int
    times: np.ndarray
    positions: np.ndarray
    clock_bias: np.ndarray
    dop: DOP
    n_sats: np.ndarray
    residuals: np.ndarray
    elevation: np.ndarray
    azimuth: np.ndarray
    used: np.ndarray
    prns: np.ndarray
    iterations: np.ndarray
    reference_position: np.ndarray
    options: dict = field(default_factory=dict)
    sats: np.ndarray = None
    systems: np.ndarray = None
    system_order: str = "G"
    isb: np.ndarray = None
    raim_excluded: list = None
    chi2: np.ndarray = None
    converged: np.ndarray = None

    def __post_init__(self):
        if self.sats is None:
            self.sats = _sat_ids(self.prns)
        if self.systems is None:
            self.systems = np.array([x[0] for x in self.sats], dtype="<U1")
        if self.isb is None:
            self.isb = np.zeros((len(self.times), 0))
        if self.raim_excluded is None:
            self.raim_excluded = [[] for _ in self.times]
        if self.converged is None:      # (files saved before it was stored: every fix there converged)
            self.converged = np.isfinite(self.positions).all(axis=1)
        self.converged = np.asarray(self.converged, dtype=bool)

    def enu_errors(self, reference=None) -> np.ndarray:
        """Fix minus ``reference`` (default the header position) in local ENU (m), shape (M, 3)."""
        ref = (self.reference_position if reference is None
               else validation.vector(reference, "reference", what="one ECEF position"))
        return ecef_to_enu(self.positions, ref)

    def errors_3d(self, reference=None) -> np.ndarray:
        """3-D distance of each fix from ``reference`` (default the header position) (m)."""
        return np.linalg.norm(self.enu_errors(reference), axis=1)

    def save(self, path) -> Path:
        """Write the fixes to a NumPy ``.npz`` file (arrays and JSON only, no pickles).

        :func:`load_solutions` reads it back equal to the original: a solution can be stored
        with a data set and analysed without running the solver again.

        Examples
        --------
        >>> import tempfile
        >>> from mcsensors import datasets
        >>> sol = datasets.load_tlse_2022().fixes["G"]
        >>> with tempfile.TemporaryDirectory() as d:
        ...     again = load_solutions(sol.save(Path(d) / "fixes.npz"))
        >>> bool(np.array_equal(again.positions, sol.positions, equal_nan=True)), again.system_order
        (True, 'G')
        """
        import json     # (here, as in load_solutions: positioning itself, and the program, never need it)

        arrays = {}
        for name in _SOLUTION_ARRAYS:
            a = getattr(self, name)
            if a is None:
                continue
            a = np.asarray(a)
            if a.dtype.hasobject:
                raise ValueError(f"PositionSolutions.{name} holds Python objects, which .npz stores only as pickles: "
                                 "keep it numeric or strings")
            arrays[name] = a
        meta = {"format": _SOLUTION_FORMAT, "station": self.station, "week": int(self.week),
                "system_order": self.system_order, "options": self.options,
                "raim_excluded": [list(map(str, x)) for x in self.raim_excluded]}
        path = Path(path)
        np.savez_compressed(path, dop=self.dop.as_array(), meta=np.array(json.dumps(meta, default=_jsonable)),
                            **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


_SOLUTION_FORMAT = "mcsensors.gnss.PositionSolutions/1"
_SOLUTION_ARRAYS = ("times", "positions", "clock_bias", "n_sats", "residuals", "elevation", "azimuth", "used",
                    "prns", "iterations", "reference_position", "sats", "systems", "isb", "chi2",
                    "converged")


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"cannot store {type(x).__name__} in a solution file")


def load_solutions(path) -> PositionSolutions:
    """Read fixes written by :meth:`PositionSolutions.save`.

    Examples
    --------
    See :meth:`PositionSolutions.save`.
    """
    import json

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no solution file {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != _SOLUTION_FORMAT:
                raise KeyError("format")
            arrays = {k: z[k] for k in z.files if k in _SOLUTION_ARRAYS}
            dop = DOP(*np.moveaxis(z["dop"], -1, 0))
    except (KeyError, ValueError, OSError) as e:
        raise ValueError(f"{path} is not a file written by PositionSolutions.save ({e}); "
                         "write one with sol.save(path)") from None
    return PositionSolutions(station=meta["station"], week=meta["week"], dop=dop, options=meta["options"],
                             system_order=meta["system_order"], raim_excluded=meta["raim_excluded"], **arrays)


def _system_groups(ep: EpochData, systems: str | None = None):
    """Group index of each satellite (0: the reference system, the first of ``systems``) and the ISB columns."""
    order = systems or "".join(dict.fromkeys(ep.systems.tolist()))
    groups = np.array([order.index(c) for c in ep.systems], dtype=int)
    return order, groups, (_isb_columns(groups, len(groups)) if len(order) > 1 else None)


def _n_unknowns(mask, isb):
    """Unknowns of each epoch's fix: position, clock, and a bias per extra system present."""
    n = np.full(mask.shape[0], 4)
    if isb is not None:
        n = n + ((mask * 1.0) @ isb > 0).sum(axis=1)
    return n


def _solve_epochs(ep: EpochData, rho_corr_fn, *, elevation_mask_deg, weights, sagnac=True, max_iter=15,
                  tol=1e-4, systems=None):
    """The two-stage batch fix shared by SPP and DGPS.

    1. Every satellite, equal weights, from the Earth's centre: a fix good to tens of metres.
    2. At that fix: elevations, the mask, the corrections ``rho_corr_fn(llh, az, el)`` and
       the weights; iterate again, corrections and weights re-evaluated at each step.

    With several systems the unknowns are position, the receiver clock (in the first
    system's time) and one inter-system bias per further system. An epoch whose second
    stage has not converged after ``max_iter`` steps gets no fix (NaN, like an epoch with
    too few satellites), with one :class:`mcsensors.optimize.ConvergenceWarning` that
    counts them; ``extra["converged"]`` (M,) is True where a fix converged.
    """
    M, S = ep.pseudorange.shape
    order, groups, isb = _system_groups(ep, systems)
    n_x = 4 + (0 if isb is None else isb.shape[1])
    sat = np.where(np.isfinite(ep.sat_pos), ep.sat_pos, _DUMMY_SAT)  # unused rows: any finite far point
    base = ep.pseudorange + C * ep.sat_clock
    valid = np.isfinite(base)
    rho0 = np.where(valid, base, 0.0)
    enough = valid.sum(axis=1) >= _n_unknowns(valid, isb)
    x, its, _ = _gn_batch(sat, rho0, valid * 1.0, np.zeros((M, n_x)), enough, sagnac=sagnac, max_iter=max_iter,
                          tol=1e-3, isb=isb)

    def geometry(x):
        r = np.linalg.norm(sat - x[:, None, :3], axis=-1)
        rot = sagnac_rotation(sat, r / C) if sagnac else sat
        return r, _az_el_batch(x[:, :3], rot)

    r, (az, el, llh) = geometry(x)
    mask = valid & (el >= np.radians(elevation_mask_deg)) & enough[:, None]
    enough = mask.sum(axis=1) >= _n_unknowns(mask, isb)
    mask &= enough[:, None]
    todo = enough.copy()
    for _ in range(max_iter):
        corr, extra_var = rho_corr_fn(llh, az, el, mask)
        rho = np.where(mask, rho0 - corr, 0.0)
        if weights in ("elevation", "ura"):
            var = 1.0 / elevation_weights(el)
            if extra_var is not None:
                var = var + extra_var
            if weights == "ura":
                var = var + np.nan_to_num(ep.ura, nan=10.0) ** 2
            ww = np.where(mask, 1.0 / var, 0.0)
        else:
            ww = mask.astype(float)
        dx, r, v, u = _gn_step(sat, rho, ww, x, r, todo, sagnac, isb)
        x += dx
        its += todo
        todo &= np.linalg.norm(dx, axis=1) >= tol
        _, (az, el, llh) = geometry(x)
        if not todo.any():
            break
    # residuals and unit vectors at the final estimate (corrections as in the last step)
    _, r, v, u = _gn_step(sat, rho, ww, x, r, np.zeros(M, bool), sagnac, isb)
    R = np.moveaxis(enu_matrix(llh[:, 0], llh[:, 1]), -1, 0)
    u_enu = np.einsum("mij,msj->msi", R, u)
    d, _ = _dop_from_unit(u_enu, mask.astype(float), isb)
    # an epoch still stepping after max_iter (or gone non-finite) has no fix, rather than a wrong one
    converged = enough & ~todo & np.isfinite(x).all(axis=1)
    failed = enough & ~converged
    if failed.any():
        from ..optimize import ConvergenceWarning      # (here: a program that converges never imports it)

        warnings.warn(f"{int(failed.sum())} of {M} epochs did not converge in {max_iter} Gauss-Newton iterations "
                      f"(last step above {tol} m): their fixes are NaN (see .converged); check the observations "
                      "and the navigation file of those epochs", ConvergenceWarning, stacklevel=3)
        enough = converged
        mask = mask & enough[:, None]
    pos = np.where(enough[:, None], x[:, :3], np.nan)
    clk = np.where(enough, x[:, 3], np.nan)
    res = np.where(mask, v, np.nan)
    dd = DOP(*(np.where(enough, a, np.nan) for a in (d.gdop, d.pdop, d.hdop, d.vdop, d.tdop)))
    present = (mask * 1.0) @ isb > 0 if isb is not None else np.zeros((M, 0), bool)
    isb_out = np.where(enough[:, None] & present, x[:, 4:], np.nan)
    extra = dict(order=order, isb=isb_out, weights=ww, rho=rho, x=x, sat=sat, isb_cols=isb, converged=converged)
    return pos, clk, dd, mask, res, az, el, its, extra


def _check_weights_mask(weights, elevation_mask_deg):
    if not (weights is None or (isinstance(weights, str) and weights in ("elevation", "ura"))):
        raise ValueError(f"weights must be 'elevation', 'ura' or None, got {weights!r}")
    if not np.isfinite(elevation_mask_deg) or not 0.0 <= elevation_mask_deg < 90.0:
        raise ValueError(f"elevation_mask_deg must be in [0, 90), got {elevation_mask_deg}")


def _iono_delays(ep: EpochData, llh, az, el, tow):
    """Broadcast ionosphere of every satellite (m) on its own signal.

    GPS and Galileo: GPS's Klobuchar (Galileo's NeQuick-G is not implemented; RTKLIB
    2.4.3 does the same), scaled from L1 by ``(f_L1/f)²``; BeiDou: its own Klobuchar-type
    model with BDSA/BDSB for B1I, scaled by ``(f_B1I/f)²`` (GPS's, scaled, if the file has none).
    """
    lat, lon = llh[:, :1], llh[:, 1:2]
    bds = ep.systems == "C"
    out = np.zeros(az.shape)
    others = ~bds
    if others.any():
        di = klobuchar(ep.alpha, ep.beta, lat, lon, az[:, others], el[:, others], tow)
        out[:, others] = di * (_L1 / ep.frequencies[others]) ** 2
    if bds.any():
        fb1 = FREQUENCIES["C"]["2"]
        if ep.bds_alpha is not None and np.isfinite(ep.bds_alpha).all() and np.isfinite(ep.bds_beta).all():
            di = klobuchar_bds(ep.bds_alpha, ep.bds_beta, lat, lon, az[:, bds], el[:, bds], tow + BDT_MINUS_GPST)
            out[:, bds] = di * (fb1 / ep.frequencies[bds]) ** 2
        else:
            di = klobuchar(ep.alpha, ep.beta, lat, lon, az[:, bds], el[:, bds], tow)
            out[:, bds] = di * (_L1 / ep.frequencies[bds]) ** 2
    return out


def single_point_positions(obs_path, nav_path, *, iono: bool = True, tropo: bool = True,
                           elevation_mask_deg: float = 15.0, weights="elevation", code=None,
                           sagnac: bool = True, systems: str | None = None, raim: bool = False,
                           raim_sigma: float = 3.0, alpha: float = 1e-3) -> PositionSolutions:
    """Single-point positioning (SPP) of every epoch of a RINEX observation file, one or several systems.

    Per epoch: satellite positions and clocks at transmission from the broadcast
    ephemeris (:func:`prepare_epochs`), the pseudorange corrected for the
    satellite clock (with relativity and the group delay: ``T_GD``, BeiDou's
    ``T_GD1``, Galileo's ``BGD``), the broadcast ionosphere (GPS Klobuchar; BeiDou's
    own coefficients for BeiDou) and the Saastamoinen troposphere,
    satellites below the elevation mask dropped, and the weighted Gauss–Newton
    fix with the Earth rotation applied in the iteration. All epochs are solved
    together (vectorised), which is what makes it fast.

    With several systems (``systems="GC"``, ``"GEC"``, …) the unknowns are the
    position, one receiver clock (in the first system's time) and one
    inter-system bias per further system: each system's time scale and the
    receiver's hardware delays for its signals differ by tens of nanoseconds.

    Parameters
    ----------
    obs_path : path or RinexObservations
    nav_path : path or BroadcastEphemerides
    iono, tropo : bool, default True
        Apply the broadcast ionosphere / Saastamoinen corrections.
    elevation_mask_deg : float, default 15
    weights : "elevation", "ura" or None
        ``"elevation"``: :func:`elevation_weights` with the residual ionosphere error
        (half the modelled delay) as extra variance when ``iono``; ``"ura"``: the same
        plus the square of each ephemeris' broadcast accuracy (URA / SISA, m): the
        orbit and clock error, which does not shrink at high elevation (RTKLIB weights
        this way); None: equal weights.
    code : str or dict, optional
        Code observable(s), see :func:`prepare_epochs` (RINEX 2 default ``"C1"``; RINEX 3
        ``{"G": "C1C", "C": "C2I", "E": "C1X"}``).
    sagnac : bool, default True
    systems : str, optional
        ``"G"`` (default), ``"C"``, ``"E"``, ``"GC"``, ``"GE"``, ``"GEC"``, …
    raim : bool, default False
        Receiver autonomous integrity monitoring across all systems: where an epoch
        fails the χ² test of the residuals (``σ = raim_sigma`` m, false-alarm
        probability ``alpha``) and has redundancy to spare, the one satellite (of any
        system) whose removal passes the test is excluded (``.raim_excluded``).

    Returns
    -------
    PositionSolutions
        ``.times``, ``.positions`` (M, 3) ECEF, ``.clock_bias``, ``.isb``, ``.dop``, ``.n_sats``, …

    Examples
    --------
    >>> from mcsensors import datasets
    >>> ds = datasets.load_geonet_2005()
    >>> sol = single_point_positions(ds.obs["0759"], ds.nav["0759"])
    >>> sol.positions.shape, int(sol.n_sats[0]), bool(np.median(sol.errors_3d()) < 1.0)
    ((120, 3), 7, True)

    GPS, Galileo and BeiDou together on a RINEX 3 file:

    >>> tl = datasets.load_tlse_2022()
    >>> sol = single_point_positions(tl.obs, tl.nav, systems="GEC")
    >>> sol.system_order, sol.isb.shape, int(np.median(sol.n_sats)), bool(np.median(sol.errors_3d(tl.reference_position)) < 2.0)
    ('GEC', (120, 2), 18, True)
    """
    _check_weights_mask(weights, elevation_mask_deg)
    obs_ = _obs_for(obs_path, systems, code)
    order = _parse_systems(systems, obs_)
    ep = prepare_epochs(obs_, nav_path, code=code, systems=order)
    if iono and not (np.isfinite(ep.alpha).all() and np.isfinite(ep.beta).all()):
        raise ValueError("the navigation file has no ION ALPHA / ION BETA: call with iono=False")
    tow = ep.tow[:, None]

    def corr(llh, az, el, mask):
        c = np.zeros(az.shape)
        var = None
        if iono:
            di = _iono_delays(ep, llh, az, el, tow)
            c = c + di
            var = (0.5 * di) ** 2
        if tropo:
            c = c + saastamoinen(llh[:, :1], llh[:, 2:3], el)
        return c, var

    pos, clk, d, mask, res, az, el, its, ex = _solve_epochs(ep, corr, elevation_mask_deg=elevation_mask_deg,
                                                            weights=weights, sagnac=sagnac, systems=order)
    isb_out = ex["isb"]
    n_unk = _n_unknowns(mask, ex["isb_cols"])
    dof = mask.sum(axis=1) - n_unk
    chi2 = np.where(dof > 0, np.nansum(np.where(mask, res, 0.0) ** 2, axis=1) / raim_sigma**2, np.nan)
    excluded = [[] for _ in ep.tow]
    if raim:
        pos, clk, isb_out, d, mask, res, chi2, excluded = _raim_batch(
            ep, ex, pos, clk, isb_out, d, mask, res, chi2, dof, az, el, raim_sigma, alpha, sagnac)
    return PositionSolutions(station=ep.station, week=ep.week, times=ep.tow, positions=pos, clock_bias=clk,
                             dop=d, n_sats=mask.sum(axis=1), residuals=res, elevation=el, azimuth=az,
                             used=mask, prns=ep.prns, iterations=its, reference_position=ep.reference_position,
                             options=dict(method="spp", iono=iono, tropo=tropo, code=ep.code, codes=ep.codes,
                                          elevation_mask_deg=elevation_mask_deg, weights=weights, systems=order,
                                          raim=raim),
                             sats=ep.sats, systems=ep.systems, system_order=order, isb=isb_out,
                             raim_excluded=excluded, chi2=chi2, converged=ex["converged"])


def _raim_batch(ep, ex, pos, clk, isb_out, d, mask, res, chi2, dof, az, el, sigma, alpha, sagnac):
    """Exclude, in each epoch failing the χ² test, the one satellite whose removal passes it (vectorised).

    Every (failing epoch, candidate satellite) pair is one row of a batch solved
    together, with the corrected pseudoranges and weights of the final fix.
    """
    thr = np.array([_chi2_threshold(int(k), alpha) if k > 0 else np.nan for k in dof])
    # one satellite out still leaves at least one degree of freedom
    fail = np.flatnonzero((dof >= 2) & (chi2 > thr))
    excluded = [[] for _ in ep.tow]
    if fail.size == 0:
        return pos, clk, isb_out, d, mask, res, chi2, excluded
    isb = ex["isb_cols"]
    rows_m, rows_s = [], []
    for m in fail:
        for s_ in np.flatnonzero(mask[m]):
            rows_m.append(m)
            rows_s.append(s_)
    rows_m, rows_s = np.array(rows_m), np.array(rows_s)
    w = ex["weights"][rows_m].copy()
    w[np.arange(len(rows_m)), rows_s] = 0.0
    mk = mask[rows_m].copy()
    mk[np.arange(len(rows_m)), rows_s] = False
    sat, rho, x0 = ex["sat"][rows_m], ex["rho"][rows_m], ex["x"][rows_m]
    ok = mk.sum(axis=1) >= _n_unknowns(mk, isb)
    x, _, conv = _gn_batch(sat, rho, w, x0, ok, sagnac=sagnac, max_iter=10, tol=1e-4, isb=isb)
    r = np.linalg.norm(sat - x[:, None, :3], axis=-1)
    _, r, v, u = _gn_step(sat, rho, w, x, r, np.zeros(len(x), bool), sagnac, isb)
    c2 = np.sum(np.where(mk, v, 0.0) ** 2, axis=1) / sigma**2
    dof2 = mk.sum(axis=1) - _n_unknowns(mk, isb)
    thr2 = np.array([_chi2_threshold(int(k), alpha) if k > 0 else np.nan for k in dof2])
    good = ok & conv & (c2 <= thr2)
    pos, clk, isb_out, mask, res, chi2 = pos.copy(), clk.copy(), isb_out.copy(), mask.copy(), res.copy(), chi2.copy()
    dop_arr = np.stack([d.gdop, d.pdop, d.hdop, d.vdop, d.tdop], axis=-1)
    for m in fail:
        cand = np.flatnonzero((rows_m == m) & good)
        if cand.size == 0:
            continue
        best = cand[np.argmin(c2[cand])]
        pos[m], clk[m] = x[best, :3], x[best, 3]
        if isb is not None:
            isb_out[m] = np.where(((mk[best] * 1.0) @ isb) > 0, x[best, 4:], np.nan)
        mask[m] = mk[best]
        res[m] = np.where(mk[best], v[best], np.nan)
        chi2[m] = c2[best]
        excluded[m] = [str(ep.sats[rows_s[best]])]
        llh = ecef_to_geodetic(x[best, :3])
        R = enu_matrix(llh[0], llh[1])
        dd, _ = _dop_from_unit(u[best] @ R.T, mk[best] * 1.0, isb)
        dop_arr[m] = dd.as_array()
    d = DOP(*(dop_arr[:, k] for k in range(5)))
    return pos, clk, isb_out, d, mask, res, chi2, excluded
