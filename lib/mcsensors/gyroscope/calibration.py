r"""Tedaldi et al.'s gyroscope calibration against the gravity directions of static intervals (section 2).

A gyroscope cannot be calibrated by a norm: at rest it measures (almost) zero.
The lecture's principle (Tedaldi, Pretto, Menegatti 2014) is that *integrating*
the calibrated rate between two still poses must turn the gravity direction
measured by the calibrated accelerometer in the first pose into the one
measured in the second:

.. math:: \Theta_g^* = \arg\min_{\Theta_g} \sum_{k}
          \left\lVert \mathbf R_k(\Theta_g)^\mathsf T \mathbf u_{k-1} - \mathbf u_k \right\rVert^2 ,

with ``u_k`` the unit gravity direction of static interval ``k`` and ``R_k``
the rotation from the body at the end of the motion to the body at its start,
integrated with imu_tk's RK4 step (:mod:`.quaternions`). Everything is vectorised
over samples and interval pairs, with an exact Jacobian; memory grows linearly
with the recording.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import static, validation
from .._compat import deprecated_alias
from ..optimize import SOLVERS, solve
from ..results import FitResult, normalised_singular_values
from .model import _DT, h_g, model_matrices, param_names
from .quaternions import _qmatrix_soa, _Scan, _skew, _step_factors, _cross_rows

__all__ = ["GyroCalibration", "calibrate"]

def _bounds_of(intervals, n):
    b = intervals.bounds if isinstance(intervals, static.StaticIntervals) else intervals
    b = np.asarray(b)
    if b.ndim != 2 or b.shape[1] != 2:
        raise ValueError(f"intervals must be a StaticIntervals or an (M, 2) array of [start, stop) "
                         f"sample indices, got shape {b.shape}")
    if not np.issubdtype(b.dtype, np.integer):
        if not np.all(np.isfinite(b)) or not np.all(b == np.round(b)):
            raise ValueError("intervals must hold integer sample indices [start, stop)")
        b = b.astype(np.int64)
    if len(b) < 2:
        raise ValueError(f"{len(b)} static interval(s): the gyroscope calibration compares consecutive "
                         "intervals, so at least two are needed (in practice a dozen or more)")
    if (b[:, 0] < 0).any() or (b[:, 1] > n).any() or (b[:, 1] <= b[:, 0]).any():
        raise ValueError(f"every interval must satisfy 0 <= start < stop <= {n} (the number of samples)")
    if (b[1:, 0] <= b[:-1, 1]).any():
        i = int(np.flatnonzero(b[1:, 0] <= b[:-1, 1])[0])
        raise ValueError(f"intervals {i} and {i + 1} overlap or touch ({b[i].tolist()}, {b[i + 1].tolist()}): "
                         "they must be in time order with at least one moving sample between them")
    return b.astype(np.int64)


class _Problem:
    """Residuals ``R_pᵀ u_p − u_{p+1}`` of all interval pairs and their exact Jacobian.

    Jacobian: with ``q_p = φ_1 ⊗ … ⊗ φ_L`` (the RK4 factors of
    :func:`_step_quaternions`) and ``y_j`` the partial products, a change of
    the rates turns the end attitude by the body-frame angle
    ``δ = 2 R(q)ᵀ Σ_j R(y_j) vec(φ_j⁻¹ δφ_j)``, and the residual by
    ``δr = [u]× δ`` with ``u = R(q)ᵀ u_p``. ``vec(φ⁻¹ δφ)`` is linear in the
    rates at both ends of the step, which are linear in ``Θ_g``, so everything
    reduces to per-pair sums of ``A_j ⊗ v_j`` (``v = ω' + b'``): one pass over
    the steps, no Python loop over samples or parameters.
    """

    def __init__(self, t, raw, bounds, gravity, model, free, p0):
        self.model, self.free, self.p0 = model, free, p0
        self.na = len(param_names(model)) - 6
        # Steps of pair p: from sample stop_p − 1 to start_{p+1} − 1 (imu_tk's gyro interval).
        j0 = bounds[:-1, 1] - 1
        j1 = bounds[1:, 0] - 1
        lengths = j1 - j0
        self.scan = _Scan(lengths)
        steps = np.repeat(j0 - self.scan.starts, lengths) + np.arange(int(lengths.sum()))
        self.steps = steps
        self.h = t[steps + 1] - t[steps]
        self.raw_a = np.ascontiguousarray(raw[steps].T)        # (3, S): samples last
        self.raw_b = np.ascontiguousarray(raw[steps + 1].T)
        self.u0 = gravity[:-1]
        self.u1 = gravity[1:]
        self.starts = self.scan.starts
        self.last = self.scan.last
        self._cache = None
        self._jcache = None

    def full(self, x):
        p = self.p0.copy()
        p[self.free] = x
        return p

    def _forward(self, x):
        key = x.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        T, K, b = model_matrices(self.full(x), model=self.model)
        M = T @ K
        va = self.raw_a + b[:, None]
        vb = self.raw_b + b[:, None]
        wa = M @ va
        wb = M @ vb
        phi, parts = _step_factors(wa, wb, self.h)
        # Unit factors keep the products bounded (the vector part of φ⁻¹δφ does not depend on |φ|).
        y = self.scan.soa(phi / np.sqrt(np.einsum("ij,ij->j", phi, phi)))   # (4, S), unit
        Rq = _qmatrix_soa(np.ascontiguousarray(y[:, self.last]))
        u = np.einsum("pji,pj->pi", Rq, self.u0)              # R_pᵀ u0
        r = u - self.u1
        out = dict(T=T, K=K, b=b, va=va, vb=vb, wa=wa, wb=wb, phi=phi, parts=parts, y=y, Rq=Rq, u=u,
                   r=r.ravel())
        self._cache = (key, out)
        return out

    def residuals(self, x):
        return self._forward(np.asarray(x, float))["r"].copy()

    def jacobian(self, x):
        x = np.asarray(x, float)
        key = x.tobytes()
        if self._jcache is not None and self._jcache[0] == key:
            return self._jcache[1].copy()
        f = self._forward(x)
        A, B = _weighted_step_jacobians(f["wa"], f["wb"], self.h, f["phi"], f["parts"],
                                        _qmatrix_soa(f["y"], rows=True))
        S = len(self.h)
        P = len(self.starts)
        Csum = np.empty((3, 3, 3, P))
        for c in range(3):
            Cc = A * f["va"][c] + B * f["vb"][c]
            Csum[:, :, c] = np.add.reduceat(Cc.reshape(9, S), self.starts, axis=1).reshape(3, 3, P)
        Asum = np.add.reduceat((A + B).reshape(9, S), self.starts, axis=1).reshape(3, 3, P)
        T, K = f["T"], f["K"]
        cols = []
        if self.na:
            cols.append(np.einsum("abcp,kbc->pak", Csum, _DT[self.model] @ K))   # ∂/∂angles
        cols.append(np.einsum("abip,bi->pai", Csum, T))                          # ∂/∂s_i
        cols.append(np.einsum("abp,bc->pac", Asum, T @ K))                       # ∂/∂b'
        acc = np.concatenate(cols, axis=2)[:, :, self.free]
        delta = 2 * np.einsum("pji,pjk->pik", f["Rq"], acc)                     # right perturbation
        J = (_skew(f["u"]) @ delta).reshape(-1, acc.shape[-1])                   # δr = [u]× δ
        self._jcache = (key, J)
        return J.copy()


def _weighted_step_jacobians(a, b, h, phi, parts, Ry):
    """``R(y_j) ∂vec(φ_j⁻¹δφ_j)/∂a`` and ``/∂b`` as ``(3, 3, S)`` arrays, fused for speed.

    Equal to ``Ry @ G`` for the ``G`` of :func:`_step_jacobians`; every
    argument has the samples last (``a, b``: ``(3, S)``, ``phi``: ``(4, S)``,
    ``Ry``: ``(3, 3, S)``).
    """
    m, s, p, c, alpha, beta = parts
    h2 = h * h
    h4 = h2 * h2
    phi0, phiv = phi[0], phi[1:]
    inv = 1.0 / (phi0 * phi0 + phiv[0] * phiv[0] + phiv[1] * phiv[1] + phiv[2] * phiv[2])
    # G = ((φ0 I − [φv]×) dv − φv d0ᵀ) / |φ|², dv = (α/2) I − w mᵀ ∓ β[·]×. Row i of
    # R (φ0 I − [φv]×) is φ0 R_i − R_i × φv.
    Q = (phi0 * Ry - _cross_rows(Ry, phiv)) * inv
    rv = (Ry * phiv).sum(axis=1) * inv
    w = (h2 * h / 48) * m + (h4 / 384) * c
    Qw = (Q * w).sum(axis=1)
    base = (alpha / 2) * Q - Qw[:, None, :] * m[None, :, :]
    d0 = (-(h2 / 8) + (h4 / 384) * p) * m
    k4 = (h4 / 384) * s
    A = base - beta * _cross_rows(Q, b) - rv[:, None, :] * (d0 + k4 * b)[None, :, :]
    B = base + beta * _cross_rows(Q, a) - rv[:, None, :] * (d0 + k4 * a)[None, :, :]
    return A, B


@dataclass(repr=False, kw_only=True)
class GyroCalibration(FitResult):
    """Result of a gyroscope calibration ``ω = T_g K_g (ω' + b'_g)``.

    A :class:`~mcsensors.results.FitResult`: ``params`` (``Θ_g`` in the order of
    ``names``; the bias ``b'_g`` in raw units), ``std``, ``covariance``, ``residuals``,
    ``converged`` and ``message`` (from :func:`mcsensors.optimize.solve`), ``rms``,
    ``condition``; ``to_dict``/``from_dict`` save and load it (the fit diagnostics
    below are not saved).

    Attributes
    ----------
    model : str
    T, K : ndarray, shape (3, 3)
        From ``params`` (:func:`~mcsensors.gyroscope.model_matrices`).
    b : ndarray, shape (3,)
        ``b'_g`` (raw units; the lecture's sign: it is *added* to the raw reading).
    std : ndarray
        1σ of every parameter. Fitted ones from ``σ̂² (JᵀJ)⁻¹``; a bias taken
        from the initial still period has the standard error of that mean
        (white-noise assumption).
    covariance : ndarray
        Covariance of the fitted parameters (``nan`` for the fixed bias).
    residuals, residuals_before : ndarray, shape (P, 3)
        ``R_pᵀ u_p − u_{p+1}`` for each pair of consecutive intervals, after and
        before (at the start values) the fit. Their norm is about the angle
        (rad) between the predicted and the measured gravity direction.
    cost_before, cost_after : float
        Sum of squared residuals.
    pairs : ndarray, shape (P, 2)
        Sample ranges ``[first, last]`` integrated for each pair.
    gravity : ndarray, shape (M, 3)
        Unit gravity directions of the intervals (calibrated accelerometer).
    rotation_angle : ndarray, shape (P,)
        Angle (rad) of the integrated rotation of each pair, after the fit.
    refine_bias : bool
    singular_values : ndarray
        Of the column-normalised Jacobian of the free parameters (``condition`` = first / last).

    Examples
    --------
    >>> from mcsensors.gyroscope import from_imu_tk
    >>> cal = from_imu_tk(mis_yz=0.01, mis_zy=0, mis_zx=0, mis_xz=0, mis_xy=0, mis_yx=0,
    ...                   scale=[1e-3, 1e-3, 1e-3], bias=[5.0, -3.0, 1.0])
    >>> GyroCalibration.from_dict(cal.to_dict()).b.tolist()
    [-5.0, 3.0, -1.0]
    """

    model: str = "full"
    residuals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    residuals_before: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    cost_before: float = float("nan")
    cost_after: float = float("nan")
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), int))
    gravity: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    rotation_angle: np.ndarray = field(default_factory=lambda: np.zeros(0))
    refine_bias: bool = False
    singular_values: np.ndarray | None = None

    _saved = ("model", "refine_bias")
    _rms_unit = "rad"

    param_names = deprecated_alias("param_names", "names")

    @property
    def T(self) -> np.ndarray:
        """``T_g``, the misalignment (identity for ``"diagonal"``)."""
        return model_matrices(self.params, model=self.model)[0]

    @property
    def K(self) -> np.ndarray:
        """``K_g = diag(s_x, s_y, s_z)`` (rad/s per raw unit)."""
        return model_matrices(self.params, model=self.model)[1]

    @property
    def b(self) -> np.ndarray:
        """``b'_g`` (raw units, added to the raw reading)."""
        return model_matrices(self.params, model=self.model)[2]

    @property
    def A(self) -> np.ndarray:
        """``T_g K_g``, the matrix :meth:`apply` multiplies by."""
        T, K, _ = model_matrices(self.params, model=self.model)
        return T @ K

    def apply(self, raw) -> np.ndarray:
        """Calibrated rate ``T_g K_g (ω' + b'_g)`` (rad/s) of raw readings ``(N, 3)`` or ``(3,)``."""
        return h_g(self.params, raw, model=self.model)

    @property
    def rms_before(self) -> float:
        """RMS over pairs of ``‖r_p‖`` at the start values (≈ rad); NaN without residuals."""
        return FitResult(residuals=self.residuals_before).rms


def _gravity_directions(acc, bounds, gravity_samples):
    out = np.empty((len(bounds), 3))
    for i, (a, e) in enumerate(bounds):
        stop = e if gravity_samples is None else min(e, a + int(gravity_samples))
        out[i] = acc[a:stop].mean(axis=0)
    norms = np.linalg.norm(out, axis=1)
    if (norms == 0).any():
        raise ValueError("the accelerometer reads exactly zero in a static interval: pass calibrated "
                         "specific force (m/s²), not something centred on zero")
    return out / norms[:, None]


def calibrate(t, gyro, acc_calibrated, intervals, *, model: str = "full", x0=None, scale0=1.0,
              bias=None, t_init: float = 50.0, refine_bias: bool = False, gravity_samples: int | None = None,
              min_rotation: float = np.deg2rad(5.0), solver: str = "lm") -> GyroCalibration:
    """Calibrate a gyroscope against the gravity directions of consecutive static intervals.

    Tedaldi et al.'s gyroscope stage, as imu_tk's ``calibrateAccGyro``: for
    every pair of consecutive static intervals, integrate the calibrated rate
    over the motion between them (RK4 on the sample grid, from the last
    sample of the first interval to the sample before the second), rotate the
    earlier gravity direction into the later body frame and compare; minimise
    the sum of squared differences over ``T_g`` and ``K_g`` by
    Levenberg–Marquardt with an exact Jacobian. The bias is the mean reading
    over the initial still period (optionally refined by the fit too).

    Parameters
    ----------
    t : array_like, shape (N,)
        Time stamps (s), strictly increasing, without gaps.
    gyro : array_like, shape (N, 3)
        Raw gyroscope readings ``ω'_m`` (any unit: ADC counts, rad/s, °/s).
    acc_calibrated : array_like, shape (N, 3)
        Calibrated accelerometer on the same time stamps (only directions matter).
    intervals : StaticIntervals or array_like of int, shape (M, 2)
        ``[start, stop)`` of the static intervals, in time order, e.g. from
        :func:`mcsensors.static.static_intervals`.
    model : {"full", "lecture", "diagonal"}
    x0 : array_like, optional
        Start ``Θ_g`` (its bias part is used unless ``bias`` is given). Default:
        no misalignment, all scales ``scale0``, bias from ``bias`` or ``t_init``.
    scale0 : float, default 1.0
        Start scale factor (rad/s per raw unit): 1 for readings already in
        rad/s, the datasheet sensitivity for counts (imu_tk's demo: 1/6258).
    bias : array_like, shape (3,), optional
        ``b'_g`` (raw units, added to the raw reading). Default: minus the mean
        raw reading over the first ``t_init`` seconds, up to and including the
        sample nearest ``t[0] + t_init``, as imu_tk.
    t_init : float, default 50.0
        Length (s) of the initial still period for the bias.
    refine_bias : bool, default False
        Also fit ``b'_g`` (imu_tk's ``optimize_gyro_bias``, off in its demo).
    gravity_samples : int or None, default None
        Gravity direction of an interval from the mean of its first
        ``gravity_samples`` samples; ``None``: of the whole interval, as
        imu_tk's gyroscope stage does (its accelerometer stage uses the first
        100 samples only).
    min_rotation : float, default 5°
        A pair whose gravity directions differ by less (rad) carries almost no
        information; at least ``ceil(n_free / 2)`` pairs must exceed it.
    solver : {"lm", "minpack"}
        :func:`mcsensors.optimize.levenberg_marquardt` or scipy's MINPACK, through
        :func:`mcsensors.optimize.solve` (a fit that stops on its iteration limit warns
        with :class:`~mcsensors.optimize.ConvergenceWarning` and has ``converged=False``).

    Returns
    -------
    GyroCalibration

    Raises
    ------
    ValueError
        Wrong shapes, NaN/inf, time stamps not increasing or with gaps, bad or
        overlapping intervals, fewer than two intervals, too few pairs with a
        rotation between them, a start period that is not still, or rotations
        that leave some parameter undetermined.

    Examples
    --------
    >>> from mcsensors.gyroscope import simulate_session
    >>> rng = np.random.default_rng(0)
    >>> truth = [0.01, -0.02, 0.015, 0.005, -0.01, 0.02, 1.02, 0.97, 1.01, 0.0, 0.0, 0.0]
    >>> s = simulate_session(gyro_params=truth, n_poses=15, gyro_noise_density=0.0, rng=rng)
    >>> cal = calibrate(s.t, s.gyro_raw, s.acc_true, s.static_bounds, bias=np.zeros(3))
    >>> np.round(cal.params[:6], 4)        # the six misalignment angles
    array([ 0.01 , -0.02 ,  0.015,  0.005, -0.01 ,  0.02 ])
    >>> np.round(cal.params[6:9], 4)       # the scales
    array([1.02, 0.97, 1.01])
    """
    names = param_names(model)
    w = validation.samples(gyro, "gyro")
    a = validation.samples(acc_calibrated, "acc_calibrated")
    if len(a) != len(w):
        raise ValueError(f"gyro has {len(w)} rows but acc_calibrated has {len(a)}: pass both on the same time stamps")
    tt = validation.times(t, len(w), what="gyro")
    bounds = _bounds_of(intervals, len(w))
    if gravity_samples is not None and (not isinstance(gravity_samples, (int, np.integer)) or gravity_samples < 1):
        raise ValueError(f"gravity_samples must be a positive integer or None, got {gravity_samples!r}")
    if solver not in SOLVERS:
        solve(None, None, None, solver=solver)   # raises its one message, before the costly set-up
    na = len(names) - 6
    # --- start values and the bias --------------------------------------------------------
    if x0 is not None:
        p0 = np.asarray(x0, dtype=float)
        if p0.shape != (len(names),):
            raise ValueError(f"x0 must have {len(names)} entries {names}, got shape {p0.shape}")
        p0 = p0.copy()
    else:
        if not np.isfinite(scale0) or scale0 == 0:
            raise ValueError(f"scale0 must be a non-zero number (rad/s per raw unit), got {scale0!r}")
        p0 = np.r_[np.zeros(na), np.full(3, float(scale0)), np.zeros(3)]
    bias_std = np.zeros(3)
    if bias is not None:
        bb = np.asarray(bias, dtype=float)
        if bb.shape != (3,) or not np.isfinite(bb).all():
            raise ValueError(f"bias must be three finite numbers b'_g (raw units), got {bias!r}")
        p0[na + 3:] = bb
    elif x0 is None:
        if not np.isfinite(t_init) or t_init <= 0:
            raise ValueError(f"t_init must be a positive duration in seconds, got {t_init!r}")
        if tt[-1] - tt[0] <= t_init:
            raise ValueError(f"t_init = {t_init} s is not shorter than the record ({tt[-1] - tt[0]:.4g} s)")
        n_init = static.initial_count(tt, t_init)
        if n_init < 10:
            raise ValueError(f"the initial still period t_init = {t_init} s holds {n_init} samples; "
                             "at least 10 are needed for the bias")
        if bounds[0, 0] > 0.5 * n_init:
            raise ValueError(
                f"the first static interval starts at sample {bounds[0, 0]}, after half of the initial "
                f"still period ({n_init} samples, t_init = {t_init} s): the sensor was not still at "
                "the start, so the mean there is not the bias; pass a shorter t_init or bias=")
        p0[na + 3:] = -w[:n_init].mean(axis=0)
        bias_std = w[:n_init].std(axis=0, ddof=1) / np.sqrt(n_init)
    free = np.ones(len(names), dtype=bool)
    if not refine_bias:
        free[na + 3:] = False
    n_free = int(free.sum())

    gravity = _gravity_directions(a, bounds, gravity_samples)
    cosang = np.clip(np.einsum("ij,ij->i", gravity[:-1], gravity[1:]), -1, 1)
    moved = np.arccos(cosang) > min_rotation
    need = int(np.ceil(n_free / 2))
    if moved.sum() < need:
        still_pairs = np.flatnonzero(~moved)
        raise ValueError(
            f"only {moved.sum()} of the {len(moved)} pairs of consecutive intervals have a rotation between "
            f"them (gravity direction changing by more than {np.rad2deg(min_rotation):.3g} degrees; "
            f"e.g. no rotation between intervals {still_pairs[0]} and {still_pairs[0] + 1}); "
            f"{n_free} parameters need at least {need}: turn the sensor to a new pose between "
            "static intervals, about every axis")

    prob = _Problem(tt, w, bounds, gravity, model, free, p0)
    x_start = p0[free]
    T0, K0, b0 = model_matrices(p0, model=model)
    step_angle = float(np.max(np.linalg.norm((prob.raw_a.T + b0) @ (T0 @ K0).T, axis=1) * prob.h))
    if step_angle > 0.35:
        raise ValueError(
            f"with the start values the gyro turns by up to {np.rad2deg(step_angle):.3g} degrees between two "
            "samples, so the rates cannot be integrated: the start scale is wrong for these readings. Pass "
            "scale0 in rad/s per raw unit (for ADC counts the datasheet sensitivity, e.g. 1/6258 for "
            "imu_tk's Xsens data; for °/s readings pi/180)")
    r0 = prob.residuals(x_start)
    sol = solve(prob.residuals, prob.jacobian, x_start, solver=solver, what="the gyroscope fit",
                lm=dict(lam0=1e-3), minpack=dict(xtol=1e-12, ftol=1e-12, gtol=1e-12, x_scale="jac"))
    x_hat = sol.x
    r = prob.residuals(x_hat)
    J = prob.jacobian(x_hat)
    JtJ = J.T @ J
    sn, _ = normalised_singular_values(JtJ)
    if sn[-1] < 1e-3 * sn[0]:
        raise ValueError(
            f"the rotations between the static intervals do not determine all {n_free} gyroscope "
            f"parameters (relative conditioning {sn[-1] / sn[0]:.1e}): rotate about every axis between "
            "poses, and keep the rotations well under a full turn")
    params = prob.full(x_hat)
    P = len(bounds) - 1
    dof = max(2 * P - n_free, 1)  # a difference of unit vectors has two free components
    sigma2 = float(r @ r) / dof
    cov = np.full((len(names), len(names)), np.nan)
    try:
        cov[np.ix_(free, free)] = np.linalg.inv(JtJ) * sigma2
    except np.linalg.LinAlgError:  # pragma: no cover - caught by the conditioning test
        pass
    std = np.sqrt(np.clip(np.diag(cov), 0, None))
    std[~free] = bias_std if not refine_bias else 0.0
    fwd = prob._forward(np.asarray(x_hat, float))
    angle = 2 * np.arccos(np.clip(np.abs(fwd["y"][0, prob.last]), 0, 1))
    return GyroCalibration(
        model=model, params=params, names=names, std=std, covariance=cov,
        residuals=r.reshape(-1, 3), residuals_before=r0.reshape(-1, 3),
        cost_before=float(r0 @ r0), cost_after=float(r @ r),
        pairs=np.c_[bounds[:-1, 1] - 1, bounds[1:, 0] - 1], gravity=gravity, rotation_angle=angle,
        refine_bias=refine_bias, iterations=int(sol.nfev), singular_values=sn,
        converged=sol.converged, message="" if sol.converged else f"the gyroscope fit did not converge: {sol.message}")

