"""The least-squares fix: Gauss–Newton for position and clock, DOP, the χ² test and RAIM.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field

import numpy as np

from .. import validation
from .._compat import keyword_only, warn_deprecated
from ..results import FitResult, ShortRepr
from ._constants import C, OMEGA_E
from .coordinates import _enu_matrix_of, azimuth_elevation, ecef_to_enu
from .measurement import _rows3, sagnac_rotation
# for the examples
from .coordinates import geodetic_to_ecef  # noqa: F401, E402
from .measurement import pseudorange, random_constellation, satellites_from_sky  # noqa: F401, E402


class PoorGeometryWarning(UserWarning):
    """The satellites are badly spread: the fix is valid but its error is amplified (large DOP)."""


# ---- DOP and the least-squares fix ----------------------------------------------------------

@dataclass
class DOP(ShortRepr):
    """Dilution of precision: how the geometry amplifies pseudorange errors into the fix.

    With ``H = [−u_k^T, 1]`` (unit line-of-sight vectors ``u_k`` in local ENU)
    and ``Q = (H^T H)^{-1}``: ``GDOP = √tr Q``, ``PDOP = √(Q_EE+Q_NN+Q_UU)``,
    ``HDOP = √(Q_EE+Q_NN)``, ``VDOP = √Q_UU``, ``TDOP = √Q_bb``. A pseudorange
    error of standard deviation σ gives a 3-D position error of about
    ``PDOP · σ``. Fields are floats for one fix, arrays for many.
    """

    gdop: float
    pdop: float
    hdop: float
    vdop: float
    tdop: float

    def as_array(self) -> np.ndarray:
        """``[GDOP, PDOP, HDOP, VDOP, TDOP]`` (last axis)."""
        return np.stack(np.broadcast_arrays(self.gdop, self.pdop, self.hdop, self.vdop, self.tdop), axis=-1)

    def __str__(self) -> str:
        a = self.as_array()
        if a.ndim > 1:
            return f"DOP of {len(a)} fixes (GDOP {np.nanmin(a[:, 0]):.2f} to {np.nanmax(a[:, 0]):.2f})"
        return "GDOP {:.2f}  PDOP {:.2f}  HDOP {:.2f}  VDOP {:.2f}  TDOP {:.2f}".format(*a)


def _dop_from_unit(u_enu: np.ndarray, w=None, isb=None) -> tuple[DOP, np.ndarray]:
    """DOP from ENU unit vectors ``(..., N, 3)`` (rows with w == 0 ignored); also cond(H^T H).

    ``isb`` (N, G − 1): indicator columns of inter-system biases, estimated with the fix;
    a system absent from a fix gets a unit constraint (it does not change the DOP).
    The DOP of a multi-system fix is that of position and the reference system's clock
    with the biases estimated too (GDOP² = PDOP² + TDOP²).
    """
    H = np.concatenate([-u_enu, np.ones(u_enu.shape[:-1] + (1,))], axis=-1)
    n_b = 0 if isb is None else isb.shape[1]
    if n_b:
        H = np.concatenate([H, np.broadcast_to(isb, u_enu.shape[:-1] + (n_b,))], axis=-1)
    Hw = H if w is None else H * (w > 0)[..., None]
    N = np.einsum("...ki,...kj->...ij", Hw, Hw)
    if n_b:
        wpos = np.ones(u_enu.shape[:-1]) if w is None else (w > 0) * 1.0
        seen = np.einsum("...k,kj->...j", wpos, isb) > 0
        for j in range(n_b):
            N[..., 4 + j, 4 + j] += np.where(seen[..., j], 0.0, 1.0)
    cond = np.linalg.cond(N)
    with np.errstate(all="ignore"):
        ok = np.isfinite(cond) & (cond < 1e12)
        Nsafe = np.where(ok[..., None, None], N, np.eye(N.shape[-1]))
        Q = np.linalg.inv(Nsafe)
        d = np.where(ok[..., None], np.einsum("...ii->...i", Q)[..., :4], np.inf)
        d = np.maximum(d, 0.0)
        vals = [np.sqrt(d.sum(-1)), np.sqrt(d[..., :3].sum(-1)), np.sqrt(d[..., :2].sum(-1)),
                np.sqrt(d[..., 2]), np.sqrt(d[..., 3])]
        if d.ndim == 1:
            vals = [float(v) for v in vals]
        dop = DOP(*vals)
    return dop, cond


def dop(sat_pos, receiver_pos) -> DOP:
    """GDOP, PDOP, HDOP, VDOP and TDOP of satellites seen from a receiver.

    Parameters
    ----------
    sat_pos : array_like, shape (N, 3)
        Satellite ECEF positions (m), ``N ≥ 4``.
    receiver_pos : array_like, shape (3,)
        Receiver ECEF position (m), near the surface (sets the local up).

    Returns
    -------
    DOP
        Infinite values if the geometry cannot give a fix (e.g. all satellites
        at one elevation: their directions lie on a cone).

    Examples
    --------
    One satellite overhead and three at the horizon, 120° apart:

    >>> rx = geodetic_to_ecef([0.5, 2.0, 0.0])
    >>> sats = satellites_from_sky(rx, np.radians([0, 0, 120, 240]), np.radians([90, 0, 0, 0]))
    >>> print(dop(sats, rx))
    GDOP 1.73  PDOP 1.63  HDOP 1.15  VDOP 1.15  TDOP 0.58
    """
    sat = _rows3(sat_pos, "sat_pos")
    rx = validation.vector(receiver_pos, "receiver_pos", what="one ECEF position")
    if len(sat) < 4:
        raise ValueError(f"DOP needs at least 4 satellites (3 position unknowns and the clock), got {len(sat)}")
    d = ecef_to_enu(sat, rx)
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    return _dop_from_unit(u)[0]


@dataclass(repr=False)
class PositionFix(FitResult):
    """Result of :func:`solve_position`: a :class:`mcsensors.results.FitResult`.

    Attributes
    ----------
    params, names : ndarray, tuple
        ``[x, y, z, clock_bias]`` and, with several systems, one ``isb_<letter>`` per further
        system (m), named ``("x", "y", "z", "clock_bias", "isb_C", …)``.
    std : ndarray
        Their 1σ, the square roots of the diagonal of ``covariance`` (m).
    position : ndarray, shape (3,)
        Receiver ECEF position ``p_r`` (m).
    clock_bias : float
        Receiver clock bias ``b = c δt_r`` (m); divide by ``C`` for seconds.
    dop : DOP
        Of the satellites used, at ``position``.
    residuals : ndarray, shape (N,)
        ``ρ_k − (‖R_z p_{s,k} − p_r‖ + b)`` at the solution (m); NaN for an excluded satellite.
        ``rms`` is that of the satellites used.
    iterations : int
        Gauss–Newton steps taken.
    converged : bool
        Always True: :func:`solve_position` raises when Gauss–Newton does not converge.
    checks : dict
        ``{"chi2": bool}``: True if the residuals are consistent with the assumed noise
        (``chi2 <= chi2_threshold``, or no redundancy to test). ``passed`` is False, and
        ``message`` says why, when it fails.
    used : ndarray of bool, shape (N,)
        Satellites in the fix (all unless RAIM excluded one).
    excluded : list of int
        Indices excluded by RAIM.
    chi2, chi2_threshold : float
        Test statistic ``Σ w_k v_k²`` and its threshold at false-alarm probability
        ``alpha`` for ``N − 4`` degrees of freedom (NaN when ``N = 4``: no redundancy).
    covariance : ndarray, shape (4, 4) or (4 + G − 1, 4 + G − 1)
        ``(H^T W H)^{-1}`` of ``[x, y, z, b]`` (m²) (and the inter-system biases), with ``W``
        the weights (``1/σ²``).
    isb : dict
        With ``systems``: the inter-system bias of each further system (m), ``{"C": 12.3}``.
    """

    position: np.ndarray | None = None
    clock_bias: float = float("nan")
    dop: DOP | None = None
    used: np.ndarray | None = None
    excluded: list = field(default_factory=list)
    chi2: float = float("nan")
    chi2_threshold: float = float("nan")
    isb: dict = field(default_factory=dict)

    _saved = ("used", "excluded", "checks")
    _rms_unit = "m"

    def __post_init__(self):
        if self.position is None and len(self.params) >= 4:       # rebuilt from params (from_dict)
            p = np.asarray(self.params, dtype=float)
            self.position, self.clock_bias = p[:3].copy(), float(p[3])
            self.isb = {n.removeprefix("isb_"): float(v) for n, v in zip(self.names[4:], p[4:])}
        elif len(self.params) == 0 and self.position is not None:
            self.params = np.array([*self.position, self.clock_bias, *self.isb.values()], dtype=float)
            self.names = ("x", "y", "z", "clock_bias") + tuple(f"isb_{s}" for s in self.isb)
        if self.used is not None:
            self.used = np.asarray(self.used, dtype=bool)
        cov = np.asarray(self.covariance, dtype=float)
        if len(self.std) == 0 and cov.shape == (len(self.params),) * 2:
            self.std = np.sqrt(np.clip(np.diag(cov), 0.0, None))

    @property
    def chi2_ok(self) -> bool:
        """Deprecated spelling of ``checks["chi2"]``."""
        warn_deprecated("PositionFix.chi2_ok", "PositionFix.checks['chi2'] (or .passed)")
        return bool(self.checks.get("chi2", True))


@keyword_only(1)
def elevation_weights(elevation, *, a: float = 0.3, b: float = 0.3, iono=None, iono_fraction: float = 0.5):
    """Weights ``1/σ²`` of pseudoranges that grow noisier towards the horizon.

    ``σ² = a² + b²/sin²(el) + (iono_fraction · I)²``: receiver noise and
    multipath (``a``, ``b`` in m) plus, optionally, what a broadcast ionosphere
    model leaves (``I`` the modelled delay, m; Klobuchar removes about half).

    Examples
    --------
    >>> np.round(elevation_weights(np.radians([90.0, 30.0, 10.0])), 2)
    array([5.56, 2.22, 0.33])
    """
    s = np.sin(np.clip(np.asarray(elevation, float), np.radians(1.0), None))
    var = a * a + (b / s) ** 2
    if iono is not None:
        var = var + (iono_fraction * np.asarray(iono, float)) ** 2
    return 1.0 / var


def _isb_columns(groups, n_sats: int) -> np.ndarray:
    """(S, G−1) indicator columns of the inter-system biases: 1 where satellite s is of system g ≥ 1."""
    if groups is None:
        return np.zeros((n_sats, 0))
    g = np.asarray(groups)
    n = int(g.max()) + 1 if g.size else 1
    return (g[:, None] == np.arange(1, n)[None, :]).astype(float)


def _gn_step(sat, rho, w, x, r_prev, active, sagnac=True, isb=None):
    """One Gauss–Newton step for ``M`` epochs at once.

    ``sat`` (M, S, 3) satellites at transmission, ``rho`` (M, S) corrected pseudoranges
    (finite everywhere), ``w`` (M, S) weights with 0 for unused rows, ``x`` (M, 4 + G − 1)
    (position, receiver clock, then one inter-system bias per extra system), ``r_prev``
    (M, S) the ranges of the previous step (for the flight time of the Earth-rotation
    correction), ``active`` (M,) epochs to solve (others: step 0), ``isb`` (S, G − 1) the
    indicator columns of :func:`_isb_columns` (None: GPS only). An extra system with no
    satellite in an epoch gets the constraint "its bias stays 0" so the step is defined.
    Returns the step, ranges, residuals before the step and unit vectors.
    """
    p = x[:, None, :3]
    if sagnac:
        th = (OMEGA_E / C) * r_prev
        c, s_ = np.cos(th), np.sin(th)
        sx, sy = sat[..., 0], sat[..., 1]
        d = np.stack([c * sx + s_ * sy, c * sy - s_ * sx, sat[..., 2]], axis=-1) - p
    else:
        d = sat - p
    r = np.sqrt(np.einsum("msi,msi->ms", d, d))
    u = d / r[..., None]
    n_x = x.shape[1]
    if isb is None or isb.shape[1] == 0:
        v = rho - r - x[:, 3:4]
        H = np.concatenate([-u, np.ones(r.shape + (1,))], axis=-1)
    else:
        v = rho - r - x[:, 3:4] - x[:, 4:] @ isb.T
        H = np.concatenate([-u, np.ones(r.shape + (1,)), np.broadcast_to(isb, r.shape + (isb.shape[1],))], axis=-1)
    HwT = np.swapaxes(H * w[..., None], 1, 2)                     # (M, n_x, S)
    N = HwT @ H
    g = HwT @ v[..., None]
    if n_x > 4:
        seen = (w > 0) @ isb > 0                                   # (M, G-1): system present in the epoch
        for j in range(n_x - 4):
            miss = ~seen[:, j]
            N[miss, 4 + j, 4 + j] += 1.0
            g[miss, 4 + j, 0] -= x[miss, 4 + j]
    N[~active] = np.eye(n_x)
    g[~active] = 0.0
    return np.linalg.solve(N, g)[..., 0], r, v, u


def _gn_batch(sat, rho, w, x, active, *, sagnac=True, max_iter=20, tol=1e-4, isb=None):
    """Iterate :func:`_gn_step` until every active epoch's step is below ``tol`` (m)."""
    x = x.copy()
    r = np.sqrt(np.einsum("msi,msi->ms", sat - x[:, None, :3], sat - x[:, None, :3]))
    iters = np.zeros(len(x), dtype=int)
    todo = active.copy()
    for _ in range(max_iter):
        dx, r, _, _ = _gn_step(sat, rho, w, x, r, todo, sagnac, isb)
        x += dx
        iters += todo
        todo &= np.linalg.norm(dx, axis=1) >= tol
        if not todo.any():
            break
    return x, iters, ~todo


@functools.lru_cache(maxsize=256)
def _chi2_threshold(dof: int, alpha: float) -> float:
    from scipy.special import chdtri       # inverse survival function of chi-square (fast to import)

    return float(chdtri(dof, alpha)) if dof > 0 else float("nan")


def _gn_single(sat, rho, w, x, *, sagnac, fixed, max_iter, tol, isb=None):
    """Gauss–Newton for one epoch (the lean path of :func:`solve_position`).

    ``isb`` (N, G − 1): indicator columns of inter-system biases (``x[4:]``); a system
    without a used satellite gets the constraint that its bias stays put.
    Returns x (4 + G − 1,), residuals (N,), unit vectors (N, 3) to the (rotated) satellites,
    iterations, converged, condition number of the normal matrix.
    """
    x = x.copy()
    nb = 0 if isb is None else isb.shape[1]
    cols = np.array([0, 1, 2] + ([] if fixed else [3]) + list(range(4, 4 + nb)))
    it, ok, cond = 0, False, np.inf
    H = np.ones((len(sat), 4 + nb))
    if nb:
        H[:, 4:] = isb
        empty = ((w > 0)[:, None] * isb).sum(axis=0) == 0
    sx, sy = sat[:, 0], sat[:, 1]
    d = sat - x[:3]
    r = np.sqrt(np.einsum("ij,ij->i", d, d))

    def model_clock(x):
        return x[3] + (isb @ x[4:] if nb else 0.0)

    for it in range(1, max_iter + 1):
        d = sat - x[:3]
        if sagnac:   # Earth rotation during the flight time of the previous range estimate
            th = (OMEGA_E / C) * r
            c, s_ = np.cos(th), np.sin(th)
            d[:, 0] = c * sx + s_ * sy - x[0]
            d[:, 1] = c * sy - s_ * sx - x[1]
        r = np.sqrt(np.einsum("ij,ij->i", d, d))
        H[:, :3] = -d / r[:, None]
        v = rho - r - model_clock(x)
        Hn = H[:, cols]
        Hw = Hn * w[:, None]
        N = Hw.T @ Hn
        g = Hw.T @ v
        if nb and empty.any():
            k = np.flatnonzero(empty) + len(cols) - nb
            N[k, k] += 1.0
            g[k] -= x[4:][empty]
        try:
            dx = np.linalg.solve(N, g)
        except np.linalg.LinAlgError:
            return x, v, -H[:, :3], it, False, np.inf
        if not np.isfinite(dx).all():
            return x, v, -H[:, :3], it, False, np.inf
        x[cols] += dx
        if np.sqrt(dx @ dx) < tol:
            ok = True
            break
    # residuals and geometry at the final estimate
    d = sat - x[:3]
    r = np.sqrt(np.einsum("ij,ij->i", d, d))
    if sagnac:
        for _ in range(2):
            d = sagnac_rotation(sat, r / C) - x[:3]
            r = np.sqrt(np.einsum("ij,ij->i", d, d))
    u = d / r[:, None]
    H[:, :3] = -u
    Hn = H[:, cols] * (w > 0)[:, None]
    NN = Hn.T @ Hn
    if nb and empty.any():
        k = np.flatnonzero(empty) + len(cols) - nb
        NN[k, k] += 1.0
    cond = float(np.linalg.cond(NN))
    return x, rho - r - model_clock(x), u, it, ok, cond


@keyword_only(2)
def solve_position(sat_pos, pseudoranges, *, x0=None, weights=None, sagnac: bool = True, clock_bias=None,
                   sigma: float = 3.0, raim: bool = False, alpha: float = 1e-3, max_iter: int = 20,
                   tol: float = 1e-4, warn_gdop: float = 20.0, systems=None) -> PositionFix:
    """The least-squares fix: receiver position and clock from ≥ 4 pseudoranges (Gauss–Newton).

    Solves ``ρ_k = ‖R_z(ω_e τ_k) p_{s,k} − p_r‖ + b`` for ``p_r`` and ``b`` by
    linearising about the current estimate, ``ρ_k − ρ̂_k ≈ −u_k^T Δp + Δb``, and
    iterating the (weighted) least-squares step until it is below ``tol``.

    Parameters
    ----------
    sat_pos : array_like, shape (N, 3)
        Satellite ECEF positions at signal transmission time (m).
    pseudoranges : array_like, shape (N,)
        Pseudoranges corrected for the satellite clock and the atmosphere (m).
    x0 : array_like, shape (3,) or (4,), optional
        Initial ``[x, y, z]`` or ``[x, y, z, b]``; default the Earth's centre and ``b = 0``
        (Gauss–Newton converges from there for satellites above the horizon).
    weights : array_like, shape (N,), or "elevation", optional
        Weights ``1/σ_k²`` (m⁻²), or ``"elevation"`` for :func:`elevation_weights`
        at the solution. Default: equal weights ``1/sigma²``.
    sagnac : bool, default True
        Apply the Earth-rotation correction inside the iteration (it is worth
        tens of metres). Switch it off only for data simulated without it.
    clock_bias : float, optional
        If given, the clock is *not* estimated but fixed at this value (m): a
        3-unknown fix (what happens if the clock is ignored).
    sigma : float, default 3.0
        Pseudorange error (m) assumed by the χ² test when ``weights`` is None.
    raim : bool, default False
        If the χ² test fails and there are at least 6 satellites, exclude the
        one satellite whose removal makes the residuals consistent.
    alpha : float
        False-alarm probability of the χ² test.
    max_iter, tol : int, float
        Iteration limit and step size (m) at which to stop.
    warn_gdop : float
        Warn (:class:`PoorGeometryWarning`) if GDOP exceeds this.
    systems : array_like of str, shape (N,), optional
        The system of each satellite (``"G"``, ``"C"``, ``"E"``, …). With more than one,
        one inter-system bias per further system (in order of first appearance) is
        estimated beside the clock, and RAIM may exclude a satellite of any system.

    Returns
    -------
    PositionFix
        ``.position``, ``.clock_bias`` (m), ``.dop``, ``.residuals``, ``.iterations``, …

    Raises
    ------
    ValueError
        Fewer than 4 satellites (3 with ``clock_bias`` given); NaN or inf in the
        input; shapes that do not match; a geometry that cannot give a fix
        (e.g. all satellites at the same elevation, GDOP infinite); no convergence.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> truth = geodetic_to_ecef([np.radians(35.0), np.radians(139.6), 50.0])
    >>> sats = random_constellation(truth, 8, rng=rng)
    >>> rho = pseudorange(sats, truth, clock_bias=3000.0)
    >>> fix = solve_position(sats, rho)
    >>> np.round(fix.position - truth, 6) + 0.0, round(fix.clock_bias, 6), fix.iterations
    (array([0., 0., 0.]), 3000.0, 6)

    Two systems whose pseudoranges differ by an inter-system bias of 15 m:

    >>> sys_ = np.array(list("GGGGCCCC"))
    >>> fix = solve_position(sats, rho + np.where(sys_ == "C", 15.0, 0.0), systems=sys_)
    >>> round(fix.isb["C"], 6), bool(np.allclose(fix.position, truth, atol=1e-6))
    (15.0, True)
    """
    sat = _rows3(sat_pos, "sat_pos")
    rho = np.asarray(pseudoranges, dtype=float)
    n = len(sat)
    if rho.shape != (n,):
        raise ValueError(f"pseudoranges must have shape ({n},) to match sat_pos, got {rho.shape}")
    if not np.isfinite(rho).all():
        bad = np.flatnonzero(~np.isfinite(rho)).tolist()
        raise ValueError(f"pseudoranges {bad} are NaN or inf: drop those satellites (rows of sat_pos too)")
    need = 3 if clock_bias is not None else 4
    if n < need:
        raise ValueError(f"a fix needs at least {need} satellites ({need} unknowns: position"
                         f"{'' if need == 3 else ' and receiver clock'}), got {n}")
    if isinstance(weights, str):
        if weights != "elevation":
            raise ValueError(f"weights must be an array of 1/sigma^2, 'elevation' or None, got {weights!r}")
        w_mode = "elevation"
        w = np.full(n, 1.0 / sigma**2)
    elif weights is None:
        w_mode = None
        w = np.full(n, 1.0 / sigma**2)
    else:
        w_mode = "given"
        w = np.asarray(weights, dtype=float)
        if w.shape != (n,) or not np.isfinite(w).all() or (w <= 0).any():
            raise ValueError(f"weights must be {n} positive finite numbers (1/sigma^2), got {w}")
    x = np.zeros(4)
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape not in ((3,), (4,)) or not np.isfinite(x0).all():
            raise ValueError(f"x0 must be [x, y, z] or [x, y, z, b] (finite), got {x0}")
        x[:len(x0)] = x0
    if clock_bias is not None:
        x[3] = float(clock_bias)
    isb, order = None, ""
    if systems is not None:
        sy = np.asarray(systems).astype(str)
        if sy.shape != (n,):
            raise ValueError(f"systems must give one system letter per satellite, shape ({n},), got {sy.shape}")
        order = "".join(dict.fromkeys(sy.tolist()))
        if len(order) > 1:
            isb = _isb_columns(np.array([order.index(c) for c in sy]), n)
            x = np.r_[x, np.zeros(len(order) - 1)]
            need += len(order) - 1
            if n < need:
                raise ValueError(f"a fix with {len(order)} systems needs at least {need} satellites (position, "
                                 f"clock and {len(order) - 1} inter-system bias(es)), got {n}")
    fixed = clock_bias is not None

    def finish(u, xs, v, iters, used, wv):
        return _finish_fix(u, xs, v, iters, used, wv, alpha, fixed, isb, order)

    def run(mask, x_init, wv):
        xs, v, u, it, ok, cond = _gn_single(sat[mask], rho[mask], wv[mask], x_init, sagnac=sagnac,
                                            fixed=fixed, max_iter=max_iter, tol=tol,
                                            isb=None if isb is None else isb[mask])
        vv = np.full(n, np.nan)
        vv[mask] = v
        uu = np.full((n, 3), np.nan)
        uu[mask] = u
        return xs, vv, uu, it, ok, cond

    used = np.ones(n, dtype=bool)
    xs, v, u, iters, ok, cond = run(used, x, w)
    if w_mode == "elevation" and np.isfinite(xs).all():
        _, el = azimuth_elevation(xs[:3], sagnac_rotation(sat, np.linalg.norm(sat - xs[:3], axis=1) / C))
        w = elevation_weights(el)
        xs, v, u, more, ok, cond = run(used, xs, w)
        iters += more
    if not (np.isfinite(cond) and cond < 1e12) or not np.isfinite(xs).all():
        d = _fix_dop(sat, xs if np.isfinite(xs).all() else x, used, sagnac)
        raise ValueError(f"the satellite geometry cannot give a fix ({d}): the satellites' directions "
                         "are (nearly) on one cone, e.g. all at the same elevation. Use more or better "
                         "spread satellites.")
    if not ok:
        raise ValueError(f"Gauss-Newton did not converge in {max_iter} iterations (last step above {tol} m); "
                         "check that the pseudoranges match the satellites and are corrected")
    fix = finish(u, xs, v, iters, used, w)
    if raim and not fix.checks["chi2"]:
        fix = _raim(fix, xs, w, run, finish, need)
    if fix.dop.gdop > warn_gdop:
        warnings.warn(f"poor satellite geometry: {fix.dop}; the fix is valid but its errors are amplified",
                      PoorGeometryWarning, stacklevel=2)
    return fix


def _fix_dop(sat, x, used, sagnac):
    d = sat[used] - x[:3]
    if sagnac:
        d = sagnac_rotation(sat[used], np.linalg.norm(d, axis=1) / C) - x[:3]
    if np.linalg.norm(x[:3]) > 1e6:         # on the Earth: local ENU; else any frame will do
        d = d @ _enu_matrix_of(x[:3]).T
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    return _dop_from_unit(u)[0]


def _finish_fix(u, xs, v, iters, used, w, alpha, fixed, isb=None, order=""):
    """Covariance, DOP and the chi-square test of a converged fix (``u``: unit vectors, NaN if unused)."""
    nb = 0 if isb is None else isb.shape[1]
    present = np.ones(nb, bool) if not nb else isb[used].sum(axis=0) > 0
    n_par = (3 if fixed else 4) + int(present.sum())
    dof = int(used.sum()) - n_par
    chi2 = float(np.sum(w[used] * v[used] ** 2))
    thr = _chi2_threshold(dof, alpha)
    G = np.c_[-u[used], np.ones(int(used.sum()))]
    if nb:
        G = np.c_[G, isb[used][:, present]]
    cols = [0, 1, 2] + ([] if fixed else [3]) + list(range(4, 4 + int(present.sum())))
    Hn = G[:, cols]
    full = [0, 1, 2] + ([] if fixed else [3]) + [4 + j for j in np.flatnonzero(present)]
    cov = np.zeros((4 + nb, 4 + nb))
    cov[np.ix_(full, full)] = np.linalg.inv((Hn * w[used, None]).T @ Hn)
    # DOP of the unknowns actually estimated: with the clock given, TDOP = 0 and GDOP = PDOP
    GG = Hn.T @ Hn
    if np.linalg.cond(GG) > 1e12:
        d = DOP(*([float("inf")] * 5))
    else:
        Q = np.linalg.inv(GG)
        R = _enu_matrix_of(xs[:3]) if np.linalg.norm(xs[:3]) > 1e6 else np.eye(3)
        qp = np.maximum(np.einsum("ij,jk,ik->i", R, Q[:3, :3], R), 0.0)   # diag(R Q_pp R^T): E, N, U
        qt = max(Q[3, 3], 0.0) if not fixed else 0.0
        d = DOP(gdop=float(np.sqrt(qp.sum() + qt)), pdop=float(np.sqrt(qp.sum())),
                hdop=float(np.sqrt(qp[0] + qp[1])), vdop=float(np.sqrt(qp[2])), tdop=float(np.sqrt(qt)))
    res = np.where(used, v, np.nan)
    isb_d = {order[1 + j]: (float(xs[4 + j]) if present[j] else float("nan")) for j in range(nb)}
    ok = bool(dof <= 0 or chi2 <= thr)
    why = "" if ok else (f"the residuals fail the chi-square test (chi2 = {chi2:.1f} > {thr:.1f}): a pseudorange "
                         "is inconsistent with the others or the noise is larger than assumed; try raim=True")
    return PositionFix(position=xs[:3].copy(), clock_bias=float(xs[3]), dop=d, residuals=res, iterations=iters,
                       used=used.copy(), chi2=chi2, chi2_threshold=thr, checks={"chi2": ok}, message=why,
                       covariance=cov, isb=isb_d)


def _raim(fix, xs, w, run, finish, n_par):
    n = len(fix.used)
    if n - 1 < n_par + 2:
        warnings.warn(f"the chi-square test fails (chi2 = {fix.chi2:.1f} > {fix.chi2_threshold:.1f}) but "
                      f"{n} satellites are too few to tell which one is faulty (need {n_par + 3})",
                      RuntimeWarning, stacklevel=3)
        return fix
    best = None
    for k in range(n):
        mask = np.ones(n, dtype=bool)
        mask[k] = False
        xk, vk, uk, itk, okk, condk = run(mask, xs, w)
        if not okk or not (condk < 1e12):
            continue
        f = finish(uk, xk, vk, fix.iterations + itk, mask, w)
        if best is None or f.chi2 < best.chi2:
            best = f
            best.excluded = [k]
    if best is None or not best.checks["chi2"]:
        warnings.warn("the chi-square test fails and no single satellite explains it; the fix is kept "
                      "with all satellites", RuntimeWarning, stacklevel=3)
        return fix
    return best
