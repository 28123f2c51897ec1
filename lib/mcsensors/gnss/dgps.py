"""Differential GPS: a base station's pseudorange corrections applied to a rover.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import validation
from ..results import ShortRepr
from ._constants import C
from .coordinates import azimuth_elevation, ecef_to_geodetic
from .measurement import _geometric_range
from .fix import elevation_weights
from .ephemeris import _DUMMY_SAT, _sat_ids
from .atmosphere import klobuchar, saastamoinen
from .rinex import _as_nav, _as_obs
from .spp import _check_weights_mask, PositionSolutions, prepare_epochs, _solve_epochs


# ---- DGPS ------------------------------------------------------------------------------------------------

@dataclass
class PseudorangeCorrections(ShortRepr):
    """Pseudorange corrections of a base station: ``PRC = ρ_model − ρ_measured`` per epoch and satellite.

    ``prc[m, s]`` (m) is what to *add* to a user's pseudorange (corrected for
    the satellite clock) of satellite ``prns[s]`` at time ``times[m]``. It holds
    everything the base's known position does not explain: the satellite
    orbit and clock errors of the broadcast ephemeris, the ionosphere and the
    troposphere (minus their models, if ``iono``/``tropo``), and ``−b_base``, the
    base receiver's clock bias, common to all satellites of an epoch. ``clock``
    is an estimate of that common part (weighted mean), for plotting ``prc + clock``.
    """

    station: str
    week: int
    times: np.ndarray
    prns: np.ndarray
    prc: np.ndarray
    clock: np.ndarray
    elevation: np.ndarray
    base_position: np.ndarray
    iono: bool
    tropo: bool
    sats: np.ndarray = None


def pseudorange_corrections(base_obs, nav, base_position=None, *, elevation_mask_deg: float = 5.0,
                            iono: bool = False, tropo: bool = True, code: str = "C1") -> PseudorangeCorrections:
    """Per-satellite, per-epoch pseudorange corrections at a base station of known position.

    Parameters
    ----------
    base_obs : path or RinexObservations
    nav : path or BroadcastEphemerides
    base_position : array_like, shape (3,), optional
        The base's known ECEF position (m); default the header's APPROX POSITION XYZ.
    elevation_mask_deg : float
        Corrections below it are NaN.
    iono, tropo : bool
        Remove the Klobuchar / Saastamoinen model from the correction (the user
        then applies the same model at its own position). The default keeps the
        ionosphere in the correction (it is nearly common over a few km) and
        models the troposphere (which depends on height).

    Examples
    --------
    >>> from mcsensors import datasets
    >>> ds = datasets.load_geonet_2005()
    >>> prc = pseudorange_corrections(ds.obs["0759"], ds.nav["0759"])
    >>> prc.prc.shape, bool(np.nanmax(np.abs(prc.prc + prc.clock[:, None])) < 20.0)
    ((120, 11), True)
    """
    ep = prepare_epochs(base_obs, nav, code=code)
    pos = (ep.reference_position if base_position is None
           else validation.vector(base_position, "base_position", what="one ECEF position"))
    if not np.isfinite(pos).all() or np.linalg.norm(pos) < 6.0e6:
        raise ValueError(f"the base position {pos} is not near the Earth's surface; pass base_position")
    sat = np.where(np.isfinite(ep.sat_pos), ep.sat_pos, _DUMMY_SAT)  # unused rows: any finite far point
    r, rot = _geometric_range(sat, pos, sagnac=True, iters=3)
    az, el = azimuth_elevation(pos, rot.reshape(-1, 3))
    az, el = az.reshape(r.shape), el.reshape(r.shape)
    llh = ecef_to_geodetic(pos)
    model = r.copy()
    if tropo:
        model += saastamoinen(llh[0], llh[2], el)
    if iono:
        model += klobuchar(ep.alpha, ep.beta, llh[0], llh[1], az, el, ep.tow[:, None])
    prc = model - (ep.pseudorange + C * ep.sat_clock)
    prc[el < np.radians(elevation_mask_deg)] = np.nan
    with np.errstate(all="ignore"):
        wgt = np.where(np.isfinite(prc), elevation_weights(el), 0.0)
        clock = -np.nansum(np.nan_to_num(prc) * wgt, axis=1) / wgt.sum(axis=1)
    return PseudorangeCorrections(station=ep.station, week=ep.week, times=ep.tow, prns=ep.prns, prc=prc,
                                  clock=clock, elevation=el, base_position=pos, iono=iono, tropo=tropo,
                                  sats=ep.sats)


def dgps_positions(rover_obs, base_obs, nav, *, base_position=None, elevation_mask_deg: float = 15.0,
                   iono: bool = False, tropo: bool = True, weights="elevation", code: str = "C1",
                   max_time_offset: float = 0.5) -> PositionSolutions:
    """Code DGPS: the rover's fixes with the base station's pseudorange corrections.

    For each rover epoch the base epoch at the same nominal time (within
    ``max_time_offset`` s) is used; each satellite seen by both gets the base's
    correction (:func:`pseudorange_corrections`) added to its pseudorange. What
    the two stations share cancels: the broadcast orbit and clock errors and,
    over a short baseline, nearly all of the ionosphere and troposphere. The
    base's clock bias enters every correction equally and is absorbed by the
    rover's clock estimate (``clock_bias`` is then relative to the base).

    Parameters
    ----------
    rover_obs, base_obs : path or RinexObservations
    nav : path or BroadcastEphemerides
        One navigation file for both (the same broadcast ephemeris must be used at both ends).
    base_position : array_like, shape (3,), optional
        Known base position; default the base header's position.
    elevation_mask_deg, iono, tropo, weights, code
        As in :func:`single_point_positions` and :func:`pseudorange_corrections`.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> ds = datasets.load_geonet_2005()
    >>> sol = dgps_positions(ds.obs["3040"], ds.obs["0759"], ds.nav["0759"])
    >>> bool(np.median(sol.errors_3d()) < 1.0), sol.options["base"]
    (True, '0759')
    """
    _check_weights_mask(weights, elevation_mask_deg)
    nav = _as_nav(nav)
    rover = _as_obs(rover_obs)
    base = _as_obs(base_obs)
    ep = prepare_epochs(rover, nav, code=code)
    prc = pseudorange_corrections(base, nav, base_position, elevation_mask_deg=0.0, iono=iono, tropo=tropo,
                                  code=code)
    dt = np.abs(ep.tow[:, None] - prc.times[None, :])
    j = np.argmin(dt, axis=1)
    has_base = dt[np.arange(len(j)), j] <= max_time_offset
    if not has_base.any():
        raise ValueError(f"no epoch of the base {prc.station} is within {max_time_offset} s of an epoch of the "
                         f"rover {ep.station}: are the two files from the same session?")
    col = {p: k for k, p in enumerate(_sat_ids(prc.prns) if prc.sats is None else prc.sats)}
    prc_r = np.full(ep.pseudorange.shape, np.nan)
    for s, p in enumerate(ep.sats):
        if p in col:
            prc_r[:, s] = np.where(has_base, prc.prc[j, col[p]], np.nan)
    ep.pseudorange = ep.pseudorange + prc_r         # NaN where the base has no correction
    tow = ep.tow[:, None]

    def corr(llh, az, el, mask):
        c = np.zeros(az.shape)
        if tropo:
            c = c + saastamoinen(llh[:, :1], llh[:, 2:3], el)
        if iono:
            c = c + klobuchar(ep.alpha, ep.beta, llh[:, :1], llh[:, 1:2], az, el, tow)
        return c, None

    pos, clk, d, mask, res, az, el, its, ex = _solve_epochs(ep, corr, elevation_mask_deg=elevation_mask_deg,
                                                           weights=weights)
    return PositionSolutions(station=ep.station, week=ep.week, times=ep.tow, positions=pos, clock_bias=clk,
                             dop=d, n_sats=mask.sum(axis=1), residuals=res, elevation=el, azimuth=az,
                             used=mask, prns=ep.prns, iterations=its, reference_position=ep.reference_position,
                             options=dict(method="dgps", base=prc.station, base_position=prc.base_position,
                                          iono=iono, tropo=tropo, code=code,
                                          elevation_mask_deg=elevation_mask_deg, weights=weights),
                             converged=ex["converged"])
