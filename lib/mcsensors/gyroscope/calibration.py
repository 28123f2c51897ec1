r"""Three-axis gyroscope: error model, calibration against gravity, start-up bias and simulation (section 2).

The lecture's error model relates the raw reading ``ω'_m`` to the calibrated
angular rate ``ω_m`` (rad/s, body frame FRD) by

.. math:: {}^b\mathbf\omega_m = \mathbf h_g(\Theta_g, {}^b\mathbf\omega'_m)
          = \mathbf T_g \mathbf K_g ({}^b\mathbf\omega'_m + \mathbf b'_g).

A gyroscope cannot be calibrated by a norm: at rest it measures (almost) zero.
The lecture's principle (Tedaldi, Pretto, Menegatti 2014) is that *integrating*
the calibrated rate between two still poses must turn the gravity direction
measured by the calibrated accelerometer in the first pose into the one
measured in the second:

.. math:: \Theta_g^* = \arg\min_{\Theta_g} \sum_{k}
          \left\lVert \mathbf R_k(\Theta_g)^\mathsf T \mathbf u_{k-1} - \mathbf u_k \right\rVert^2 ,

with ``u_k`` the unit gravity direction of static interval ``k`` and ``R_k``
the rotation from the body at the end of the motion to the body at its start,
obtained by integrating ``q̇ = ½ q ⊗ (0, ω)`` with Runge–Kutta on the sample
grid (imu_tk's ``quatIntegrationStepRK4``: fourth order for a constant rate,
second order when the rate varies, since the mid-step rate is the mean of two
samples). Everything is vectorised over samples and interval pairs, with an
exact Jacobian; memory grows linearly with the recording.

Models of ``T_g`` (``Θ_g`` always ends with ``s_x s_y s_z b'_x b'_y b'_z``):

* ``"full"`` (default, Tedaldi's and imu_tk's): six small angles,
  ``T_g = [[1, −γ_yz, γ_zy], [γ_xz, 1, −γ_zx], [−γ_xy, γ_yx, 1]]``. The gyro's
  axes are expressed in the accelerometer's frame, so besides the three
  non-orthogonalities, the rotation between the two triads is observable:
  gravity is a *vector* reference here, not a norm.
* ``"lecture"``: the slides' skew ``T_g`` with ``Δψ Δθ Δφ`` (a small rotation,
  orthogonal axes). Unlike the accelerometer's, these angles are observable.
* ``"diagonal"``: ``T_g = I``.

Measurement model used by estimators:

.. math:: {}^b\mathbf\omega_m = {}^b\mathbf\omega + \mathbf b_\omega + \mathbf n_\omega, \qquad
          \dot{\mathbf b}_\omega = \mathbf n_{b_\omega}.

Quaternions here are scalar first, ``q = (w, x, y, z)``, Hamilton product;
``q`` rotates body vectors into the reference frame, as ``R`` does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from . import accelerometer, noise, static
from .optimize import levenberg_marquardt
from .triaxial import TriaxialCalibration, check_samples, parameter_table

__all__ = [
    "PARAM_NAMES", "model_matrices", "param_names", "h_g", "raw_from_rate",
    "quaternion_rk4_step", "integrate", "gravity_drift", "GravityDrift",
    "GyroCalibration", "calibrate", "ImuCalibration", "calibrate_imu",
    "StartupBias", "startup_bias", "Measurement", "measure",
    "ImuSession", "simulate_session", "to_imu_tk", "from_imu_tk",
    "IMU_TK_XSENS", "IMU_TK_XSENS_OUTPUT",
]

_SCALE_BIAS = ("s_x", "s_y", "s_z", "b_x", "b_y", "b_z")
#: Names of the parameters of each gyroscope model, in the order of ``Θ_g``.
PARAM_NAMES = {
    "full": ("gamma_yz", "gamma_zy", "gamma_zx", "gamma_xz", "gamma_xy", "gamma_yx", *_SCALE_BIAS),
    "lecture": ("dpsi", "dtheta", "dphi", *_SCALE_BIAS),
    "diagonal": _SCALE_BIAS,
}

# T = I + Σ_k angle_k D_k for each model.
_E = np.zeros((3, 3, 3, 3))
for _i in range(3):
    for _j in range(3):
        _E[_i, _j, _i, _j] = 1.0
_DT = {
    # [[1, −γ_yz, γ_zy], [γ_xz, 1, −γ_zx], [−γ_xy, γ_yx, 1]]  (imu_tk's CalibratedTriad)
    "full": np.array([-_E[0, 1], _E[0, 2], -_E[1, 2], _E[1, 0], -_E[2, 0], _E[2, 1]]),
    # [[1, Δψ, −Δθ], [−Δψ, 1, Δφ], [Δθ, −Δφ, 1]]
    "lecture": np.array([_E[0, 1] - _E[1, 0], _E[2, 0] - _E[0, 2], _E[1, 2] - _E[2, 1]]),
    "diagonal": np.zeros((0, 3, 3)),
}

#: What imu_tk's demo (``test_imu_calib``) uses for its Xsens recording: pass
#: ``**IMU_TK_XSENS`` to :func:`calibrate_imu`.
IMU_TK_XSENS = {"g": 9.81744, "t_init": 50.0, "window": 1.01, "k": range(2, 11), "min_intervals": 12,
                "samples_per_interval": 100, "gyro_scale0": 1.0 / 6258.0, "acc_model": "triangular",
                "gyro_model": "full", "refine_bias": False, "k_rule": "sum"}

#: What imu_tk itself prints for that demo: the upstream library (A. Pretto, final version) built
#: with g++ 12 against Debian's Ceres 2.1, run on ``data/imu/imu_tk_xsens`` on 2026-12-17. Its
#: layout: ``mis_*`` as in :func:`to_imu_tk`, scales in rad/s (or m/s²) per count, biases as the
#: raw reading at zero (``−b'``); ``cost`` is Ceres's final ``½ Σ r²`` per multiplier ``k``.
IMU_TK_XSENS_OUTPUT = {
    "acc": {"mis_yz": 0.003359299033234669, "mis_zy": -0.0089063947432312159, "mis_zx": 0.02133411938518472,
            "scale": (0.0024127846281317392, 0.0024271227955775117, 0.002411680275513924),
            "bias": (33124.182564561655, 33275.179434180718, 32364.415649443108)},
    "gyro": {"mis_yz": -0.0059363404568289245, "mis_zy": 0.0011110094938067108, "mis_zx": 0.053556861838479131,
             "mis_xz": 0.0080881184058236855, "mis_xy": -0.025306721418430801, "mis_yx": -0.0025513028663729669,
             "scale": (0.00020929452594210579, 0.00020989853973601207, 0.00020948298421848358),
             "bias": (32777.13994402239, 32459.802878848459, 32511.847461015594)},
    "k": 6, "intervals": 38,
    "acc_cost": {2: 0.13472444451001428, 3: 0.13134514403399325, 4: 0.12612577438757286,
                 5: 0.12055820524393772, 6: 0.12013119337772278, 7: 0.12058580371463005,
                 8: 0.1213383453935702, 9: 0.12142219672141542, 10: 0.13824031030668113},
    "gyro_cost": 0.001506956104124115,
    "seconds": (0.67, 0.89, 0.73), "peak_rss_mb": 77.6,
}


def param_names(model: str) -> tuple[str, ...]:
    """Names of the parameters of gyroscope ``model`` (``"full"``, ``"lecture"`` or ``"diagonal"``)."""
    try:
        return PARAM_NAMES[model]
    except KeyError:
        raise ValueError(f"unknown gyroscope model {model!r}: choose one of "
                         f"{', '.join(map(repr, PARAM_NAMES))}") from None


def model_matrices(params, model: str = "full"):
    """Split ``Θ_g`` into ``(T_g, K_g, b'_g)``.

    Examples
    --------
    >>> T, K, b = model_matrices([0.01, 0, 0, 0, 0, 0, 2.0, 2.0, 2.0, 1.0, 0, 0])
    >>> float(T[0, 1]), np.diag(K), b
    (-0.01, array([2., 2., 2.]), array([1., 0., 0.]))
    """
    names = param_names(model)
    p = np.asarray(params, dtype=float)
    if p.shape != (len(names),):
        raise ValueError(f"gyroscope model {model!r} has {len(names)} parameters {names}, "
                         f"got an array of shape {p.shape}")
    na = len(names) - 6
    T = np.eye(3) + np.tensordot(p[:na], _DT[model], axes=1)
    return T, np.diag(p[na:na + 3]), p[na + 3:].copy()


def _as_rows(x, name):
    x = np.asarray(x, dtype=float)
    single = x.ndim == 1
    return check_samples(np.atleast_2d(x), name), single


def h_g(params, raw, model: str = "full") -> np.ndarray:
    """The lecture's ``h_g(Θ_g, ω'_m) = T_g K_g (ω'_m + b'_g)``.

    Examples
    --------
    >>> h_g([0, 0, 0, 1e-3, 1e-3, 1e-3, -100.0, 0, 0], [[100.0, 0, 1000.0]], model="lecture")
    array([[0., 0., 1.]])
    """
    T, K, b = model_matrices(params, model)
    x, single = _as_rows(raw, "raw")
    out = (x + b) @ (T @ K).T
    return out[0] if single else out


def raw_from_rate(params, omega, model: str = "full") -> np.ndarray:
    """The inverse of :func:`h_g`: the raw reading ``(T_g K_g)⁻¹ ω − b'_g`` of a true rate ``ω``.

    Examples
    --------
    >>> p = [0.01, -0.02, 0.005, 0.0, 0.01, -0.01, 1e-3, 2e-3, 1e-3, 5.0, -3.0, 1.0]
    >>> w = np.array([[0.1, -0.2, 0.3]])
    >>> np.allclose(h_g(p, raw_from_rate(p, w)), w)
    True
    """
    T, K, b = model_matrices(params, model)
    w, single = _as_rows(omega, "omega")
    out = w @ np.linalg.inv(T @ K).T - b
    return out[0] if single else out


# ---- quaternions ------------------------------------------------------------------------------

def _qmul(p, q):
    """Hamilton product of quaternion arrays ``(..., 4)``, scalar first."""
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(np.broadcast_shapes(p.shape, q.shape))
    out[..., 0] = pw * qw - px * qx - py * qy - pz * qz
    out[..., 1] = pw * qx + px * qw + py * qz - pz * qy
    out[..., 2] = pw * qy - px * qz + py * qw + pz * qx
    out[..., 3] = pw * qz + px * qy - py * qx + pz * qw
    return out


def _qmatrix(q):
    """Rotation matrices ``(..., 3, 3)`` of quaternions ``(..., 4)`` (normalised here)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quaternion_rk4_step(q, omega0, omega1, dt):
    """One RK4 step of ``q̇ = ½ q ⊗ (0, ω)`` from ``ω(t) = omega0`` to ``ω(t + dt) = omega1``.

    Written out as in imu_tk's ``quatIntegrationStepRK4``: the rate is
    ``omega0`` at the start, the mean of the two in the middle, ``omega1`` at
    the end, and the result is normalised. ``q`` is scalar first and rotates
    body vectors into the reference frame, so ``ω`` is the body rate.

    Parameters
    ----------
    q : array_like, shape (4,) or (N, 4)
    omega0, omega1 : array_like, shape (3,) or (N, 3)
        Body rates (rad/s) at the start and end of the step.
    dt : float or array_like, shape (N,)

    Examples
    --------
    >>> q = quaternion_rk4_step([1.0, 0, 0, 0], [0, 0, np.pi], [0, 0, np.pi], 0.05)
    >>> np.round(q, 6)      # 9 degrees about z: (cos 4.5°, 0, 0, sin 4.5°) = (0.996917, 0, 0, 0.078459)
    array([0.996917, 0.      , 0.      , 0.078459])
    """
    q = np.asarray(q, float)
    dt = np.asarray(dt, float)[..., None]

    def f(quat, w):
        w4 = np.concatenate([np.zeros(w.shape[:-1] + (1,)), w], axis=-1)
        return 0.5 * _qmul(quat, w4)

    w0 = np.asarray(omega0, float)
    w1 = np.asarray(omega1, float)
    wm = 0.5 * (w0 + w1)
    k1 = f(q, w0)
    k2 = f(q + 0.5 * dt * k1, wm)
    k3 = f(q + 0.5 * dt * k2, wm)
    k4 = f(q + dt * k3, w1)
    out = q + dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def _cross_rows(u, v):
    """Cross product along axis −2 (vectors stored as rows of components, samples last)."""
    u0, u1, u2 = u[..., 0, :], u[..., 1, :], u[..., 2, :]
    v0, v1, v2 = v[..., 0, :], v[..., 1, :], v[..., 2, :]
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))
    np.subtract(u1 * v2, u2 * v1, out=out[..., 0, :])
    np.subtract(u2 * v0, u0 * v2, out=out[..., 1, :])
    np.subtract(u0 * v1, u1 * v0, out=out[..., 2, :])
    return out


def _step_factors(a, b, h):
    """RK4 right factors ``φ`` for rates stored as rows ``(3, S)``; returns ``(4, S)`` and the parts."""
    m = 0.5 * (a + b)
    s = m[0] * m[0] + m[1] * m[1] + m[2] * m[2]
    p = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    c = _cross_rows(a, b)
    h2 = h * h
    phi = np.empty((4, len(h)))
    phi[0] = 1 - h2 * s / 8 + h2 * h2 * s * p / 384
    alpha = h / 2 - h2 * h * s / 48
    beta = h2 / 24 - h2 * h2 * s / 384
    phi[1:] = alpha * m + beta * c
    return phi, (m, s, p, c, alpha, beta)


def _step_quaternions(a, b, h):
    """The RK4 step as a right factor: ``quaternion_rk4_step(q, a, b, h) ∝ q ⊗ φ(a, b, h)``.

    The RK4 map is linear in ``q`` and built from right multiplications by
    pure quaternions, so it is ``q ⊗ φ`` with, for ``m = (a + b)/2``,
    ``s = |m|²``, ``p = a·b``, ``c = a × b``:
    ``φ = (1 − h²s/8 + h⁴sp/384,  (h/2 − h³s/48) m + (h²/24 − h⁴s/384) c)``.
    Normalising after every step only rescales, so a product of these factors,
    normalised once, is imu_tk's integration exactly. Rows are samples here,
    ``(S, 3)`` in and ``(S, 4)`` out.
    """
    phi, (m, s, p, c, alpha, beta) = _step_factors(np.ascontiguousarray(a.T), np.ascontiguousarray(b.T),
                                                   np.asarray(h, float))
    return phi.T, (m.T, s, p, c.T, alpha, beta)


def _skew(v):
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _step_jacobians(a, b, h, phi, parts):
    """``∂ vec(φ⁻¹ δφ) / ∂a`` and ``/ ∂b``, shape ``(S, 3, 3)`` each (exact derivatives of φ)."""
    m, s, p, c, alpha, beta = parts
    h2 = h * h
    h3, h4 = h2 * h, h2 * h2
    I3 = np.eye(3)
    mmT = m[:, :, None] * m[:, None, :]
    cmT = c[:, :, None] * m[:, None, :]
    common = (alpha / 2)[:, None, None] * I3 - (h3 / 48)[:, None, None] * mmT - (h4 / 384)[:, None, None] * cmT
    dv_a = common - beta[:, None, None] * _skew(b)
    dv_b = common + beta[:, None, None] * _skew(a)
    d0_a = -(h2 / 8)[:, None] * m + (h4 / 384)[:, None] * (p[:, None] * m + s[:, None] * b)
    d0_b = -(h2 / 8)[:, None] * m + (h4 / 384)[:, None] * (p[:, None] * m + s[:, None] * a)
    phi0, phiv = phi[:, 0], phi[:, 1:]
    n2 = np.einsum("ij,ij->i", phi, phi)[:, None, None]
    Sv = _skew(phiv)
    out = []
    for dv, d0 in ((dv_a, d0_a), (dv_b, d0_b)):
        G = phi0[:, None, None] * dv - phiv[:, :, None] * d0[:, None, :] - Sv @ dv
        out.append(G / n2)
    return out


def _qmul_soa(p, q):
    """Hamilton product of quaternions stored as rows ``(4, ...)`` (contiguous components: fast)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    out = np.empty(np.broadcast_shapes(p.shape, q.shape))
    out[0] = pw * qw - px * qx - py * qy - pz * qz
    out[1] = pw * qx + px * qw + py * qz - pz * qy
    out[2] = pw * qy - px * qz + py * qw + pz * qx
    out[3] = pw * qz + px * qy - py * qx + pz * qw
    return out


def _qmatrix_soa(q, rows: bool = False):
    """Rotation matrices of unit quaternions stored as rows ``(4, S)``: ``(S, 3, 3)``, or ``(3, 3, S)``."""
    w, x, y, z = q
    if rows:
        R = np.empty((3, 3, q.shape[1]))
        R = np.moveaxis(R, 2, 0)      # fill through an (S, 3, 3) view of the (3, 3, S) block
        out = np.moveaxis(R, 0, 2)
    else:
        R = np.empty((q.shape[1], 3, 3))
        out = R
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    R[:, 0, 0] = 1 - 2 * (yy + zz)
    R[:, 0, 1] = 2 * (xy - wz)
    R[:, 0, 2] = 2 * (xz + wy)
    R[:, 1, 0] = 2 * (xy + wz)
    R[:, 1, 1] = 1 - 2 * (xx + zz)
    R[:, 1, 2] = 2 * (yz - wx)
    R[:, 2, 0] = 2 * (xz - wy)
    R[:, 2, 1] = 2 * (yz + wx)
    R[:, 2, 2] = 1 - 2 * (xx + yy)
    return out


_ID = np.array([1.0, 0.0, 0.0, 0.0])


def _segmented_scan(phi, first, block: int = 16):
    """Inclusive segmented product scan of quaternions stored as rows ``(4, S)``.

    ``first[j]`` marks the first factor of a segment; the result is
    ``y_j = φ_{s} ⊗ … ⊗ φ_j`` from the start ``s`` of ``j``'s segment, normalised.
    Blocked: a sequential pass inside blocks of ``block`` factors (all blocks
    at once), the same scan recursively over the block totals, and one fix-up
    product per level: about ``block · log_block S`` vectorised steps, memory
    linear in ``S``.
    """
    S = phi.shape[1]
    B = min(block, S)
    nb = -(-S // B)
    pad = nb * B - S
    y = np.concatenate([phi, np.repeat(_ID[:, None], pad, axis=1)], axis=1)
    y = np.ascontiguousarray(y.reshape(4, nb, B).transpose(0, 2, 1))   # (4, B, nb): position, then block
    f = np.ascontiguousarray(np.concatenate([first, np.ones(pad, bool)]).reshape(nb, B).T)
    for i in range(1, B):
        np.copyto(y[:, i], _qmul_soa(y[:, i - 1], y[:, i]), where=~f[i])
    if nb > 1:
        seen = np.logical_or.accumulate(f, axis=0)      # a segment started in this block, up to here
        carry = _segmented_scan(np.ascontiguousarray(y[:, -1]), seen[-1], block)
        carry = np.concatenate([_ID[:, None], carry[:, :-1]], axis=1)
        np.copyto(y, _qmul_soa(carry[:, None, :], y), where=~seen)
    y = y.transpose(0, 2, 1).reshape(4, -1)[:, :S]
    return y / np.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2] + y[3] * y[3])


class _Scan:
    """Segmented scan over segments of the given lengths laid end to end (see :func:`_segmented_scan`)."""

    def __init__(self, lengths):
        lengths = np.asarray(lengths, dtype=np.int64)
        self.lengths = lengths
        self.starts = np.r_[0, np.cumsum(lengths)[:-1]].astype(np.int64)
        self.last = self.starts + lengths - 1
        self.first = np.zeros(int(lengths.sum()), bool)
        self.first[self.starts] = True

    def soa(self, phi_soa):
        """Scan of factors stored as rows ``(4, S)``; returns unit quaternions ``(4, S)``."""
        return _segmented_scan(phi_soa, self.first)

    def __call__(self, phi):
        return np.ascontiguousarray(self.soa(np.ascontiguousarray(phi.T)).T)


def _check_time(t, n, what="gyro", regular: bool = True):
    return static.check_times(t, n, what, regular=regular, min_samples=2)


def integrate(t, omega, R0=None) -> Rotation:
    """Attitude from body rates by RK4 quaternion integration on the sample grid.

    ``R_{k+1} = R_k ⊗ step(ω_k, ω_{k+1}, t_{k+1} − t_k)`` with
    :func:`quaternion_rk4_step`, computed for all samples at once (a parallel
    prefix product, so no Python loop over samples).

    Parameters
    ----------
    t : array_like, shape (N,)
        Time stamps (s), strictly increasing.
    omega : array_like, shape (N, 3)
        Calibrated body rates (rad/s).
    R0 : scipy.spatial.transform.Rotation or array_like (3, 3), optional
        Attitude at ``t[0]`` (body to reference); default: identity.

    Returns
    -------
    scipy.spatial.transform.Rotation
        ``N`` rotations, body to reference, ``R[0] = R0``.

    Examples
    --------
    >>> t = np.arange(101) * 0.01
    >>> R = integrate(t, np.tile([0.0, 0.0, np.pi / 2], (101, 1)))   # 90 °/s about z for 1 s
    >>> np.round(R[-1].as_rotvec(), 6)
    array([0.      , 0.      , 1.570796])
    """
    w = check_samples(omega, "omega")
    tt = _check_time(t, len(w), "omega")
    h = np.diff(tt)
    phi, _ = _step_quaternions(w[:-1], w[1:], h)
    y = _Scan([len(h)])(phi)
    q = np.vstack([[1.0, 0.0, 0.0, 0.0], y])
    rel = Rotation.from_quat(q[:, [1, 2, 3, 0]])
    if R0 is None:
        return rel
    R0 = R0 if isinstance(R0, Rotation) else Rotation.from_matrix(np.asarray(R0, float))
    return R0 * rel


# ---- the calibration problem ------------------------------------------------------------------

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
        T, K, b = model_matrices(self.full(x), self.model)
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


@dataclass
class GyroCalibration:
    """Result of a gyroscope calibration ``ω = T_g K_g (ω' + b'_g)``.

    Attributes
    ----------
    model : str
    params : ndarray
        ``Θ_g`` in the order of ``param_names``; the bias ``b'_g`` is in raw units.
    param_names : tuple of str
    T, K : ndarray, shape (3, 3)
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
    iterations : int
    """

    model: str
    params: np.ndarray
    param_names: tuple
    T: np.ndarray
    K: np.ndarray
    b: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    residuals: np.ndarray
    residuals_before: np.ndarray
    cost_before: float
    cost_after: float
    pairs: np.ndarray
    gravity: np.ndarray
    rotation_angle: np.ndarray
    refine_bias: bool = False
    iterations: int = 0
    singular_values: np.ndarray = field(default=None, repr=False)

    def apply(self, raw) -> np.ndarray:
        """Calibrated rate ``T_g K_g (ω' + b'_g)`` (rad/s) of raw readings ``(N, 3)`` or ``(3,)``."""
        return h_g(self.params, raw, self.model)

    @property
    def rms(self) -> float:
        """RMS over pairs of ``‖r_p‖`` after the fit (≈ rad)."""
        return float(np.sqrt(np.mean(np.sum(self.residuals ** 2, axis=1))))

    @property
    def rms_before(self) -> float:
        """RMS over pairs of ``‖r_p‖`` at the start values (≈ rad)."""
        return float(np.sqrt(np.mean(np.sum(self.residuals_before ** 2, axis=1))))

    def as_table(self) -> str:
        """Parameters with their 1σ, one per line."""
        return parameter_table(self.param_names, self.params, self.std)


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
        :func:`mcsensors.optimize.levenberg_marquardt` or scipy's MINPACK.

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
    w = check_samples(gyro, "gyro")
    a = check_samples(acc_calibrated, "acc_calibrated")
    if len(a) != len(w):
        raise ValueError(f"gyro has {len(w)} rows but acc_calibrated has {len(a)}: pass both on the same time stamps")
    tt = _check_time(t, len(w))
    bounds = _bounds_of(intervals, len(w))
    if gravity_samples is not None and (not isinstance(gravity_samples, (int, np.integer)) or gravity_samples < 1):
        raise ValueError(f"gravity_samples must be a positive integer or None, got {gravity_samples!r}")
    if solver not in ("lm", "minpack"):
        raise ValueError(f"unknown solver {solver!r}: use 'lm' or 'minpack'")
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
    T0, K0, b0 = model_matrices(p0, model)
    step_angle = float(np.max(np.linalg.norm((prob.raw_a.T + b0) @ (T0 @ K0).T, axis=1) * prob.h))
    if step_angle > 0.35:
        raise ValueError(
            f"with the start values the gyro turns by up to {np.rad2deg(step_angle):.3g} degrees between two "
            "samples, so the rates cannot be integrated: the start scale is wrong for these readings. Pass "
            "scale0 in rad/s per raw unit (for ADC counts the datasheet sensitivity, e.g. 1/6258 for "
            "imu_tk's Xsens data; for °/s readings pi/180)")
    r0 = prob.residuals(x_start)
    if solver == "lm":
        sol = levenberg_marquardt(prob.residuals, prob.jacobian, x_start, lam0=1e-3)
        x_hat, nfev = sol.x, sol.nfev
    else:
        sol = least_squares(prob.residuals, x_start, jac=prob.jacobian, method="lm",
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, x_scale="jac")
        x_hat, nfev = sol.x, sol.nfev
    r = prob.residuals(x_hat)
    J = prob.jacobian(x_hat)
    JtJ = J.T @ J
    d = np.sqrt(np.diag(JtJ))
    d[d == 0] = 1.0
    sv = np.sqrt(np.clip(np.linalg.eigvalsh(JtJ)[::-1], 0, None))
    sn = np.sqrt(np.clip(np.linalg.eigvalsh(JtJ / np.outer(d, d)), 0, None))[::-1]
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
    T, K, b = model_matrices(params, model)
    return GyroCalibration(
        model=model, params=params, param_names=names, T=T, K=K, b=b, std=std, covariance=cov,
        residuals=r.reshape(-1, 3), residuals_before=r0.reshape(-1, 3),
        cost_before=float(r0 @ r0), cost_after=float(r @ r),
        pairs=np.c_[bounds[:-1, 1] - 1, bounds[1:, 0] - 1], gravity=gravity, rotation_angle=angle,
        refine_bias=refine_bias, iterations=int(nfev), singular_values=sv)


# ---- the whole pipeline -----------------------------------------------------------------------

@dataclass
class ImuCalibration:
    """Accelerometer and gyroscope calibrations from one recording, and the intervals used."""

    acc: TriaxialCalibration
    gyro: GyroCalibration
    intervals: static.StaticIntervals
    k_rule: str = "mean"
    #: ``k →`` sum of squared accelerometer residuals (imu_tk's criterion, times 2).
    sum_costs: dict = field(default_factory=dict)

    def apply(self, acc_raw, gyro_raw):
        """Calibrated specific force (m/s²) and rate (rad/s)."""
        return self.acc.apply(acc_raw), self.gyro.apply(gyro_raw)


def calibrate_imu(t, acc_raw, gyro_raw, g: float = 9.81, t_init: float = 50.0, *, window: float = 1.01,
                  k=range(2, 11), min_intervals: int = 12, samples_per_interval: int = 100,
                  acc_model: str = "triangular", gyro_model: str = "full", gyro_scale0: float = 1.0,
                  gyro_bias=None, refine_bias: bool = False, k_rule: str = "mean",
                  gravity_samples: int | None = None) -> ImuCalibration:
    """Tedaldi et al.'s whole pipeline: static intervals, accelerometer fit, gyroscope fit.

    1. :func:`mcsensors.static.static_intervals` with the detector window
       ``window`` (s), base threshold from the first ``t_init`` seconds,
       multipliers ``k`` (kept if they give ``min_intervals`` intervals), and
       the first ``samples_per_interval`` samples of every interval in the
       accelerometer cost ``Σ(‖h_a‖ − g)²`` (model ``acc_model``).
    2. The ``k`` whose accelerometer fit is best is kept: by the mean squared
       residual (``k_rule="mean"``, this library's default, see
       :func:`~mcsensors.static.static_intervals`) or by the sum of squared
       residuals, imu_tk's final Ceres cost (``k_rule="sum"``).
    3. :func:`calibrate` on the calibrated accelerometer, bias from the mean
       over ``t_init``, gravity directions from the means of whole intervals,
       RK4 between consecutive intervals.

    ``calibrate_imu(t, acc, gyro, **IMU_TK_XSENS)`` is imu_tk's demo on its
    Xsens recording; it reproduces imu_tk's own output
    (:data:`IMU_TK_XSENS_OUTPUT`) to 10⁻⁷.

    Parameters
    ----------
    t : array_like, shape (N,)
    acc_raw, gyro_raw : array_like, shape (N, 3)
        Raw readings on the same time stamps (any units, e.g. ADC counts).
    g : float, default 9.81
        Local gravity (m/s²).
    t_init : float, default 50.0
        The still period at the start (s).
    window : float, default 1.01
        Detector window (s): 101 samples at 100 Hz, as imu_tk.
    k : iterable, default range(2, 11)
    min_intervals : int, default 12
    samples_per_interval : int, default 100
    acc_model : {"triangular", "diagonal", "lecture"}, default "triangular"
    gyro_model : {"full", "lecture", "diagonal"}, default "full"
    gyro_scale0 : float, default 1.0
        Start gyro scale (rad/s per raw unit).
    gyro_bias : array_like, shape (3,), optional
        ``b'_g``; default from the mean over ``t_init``.
    refine_bias : bool, default False
    k_rule : {"mean", "sum"}, default "mean"
    gravity_samples : int, optional
        Samples per interval for the gravity direction of the gyroscope stage;
        default the whole interval (imu_tk).

    Returns
    -------
    ImuCalibration
        ``.acc``, ``.gyro``, ``.intervals`` (and ``.apply``).

    Examples
    --------
    >>> s = simulate_session(n_poses=14, rng=np.random.default_rng(3))
    >>> res = calibrate_imu(s.t, s.acc_raw, s.gyro_raw, g=9.8, t_init=20.0)
    >>> len(res.intervals) >= 12, bool(res.gyro.rms < 0.1 * res.gyro.rms_before)
    (True, True)
    """
    if k_rule not in ("mean", "sum"):
        raise ValueError(f"unknown k_rule {k_rule!r}: 'mean' (mean squared residual) or 'sum' (imu_tk)")
    acc = check_samples(acc_raw, "acc_raw")
    gyr = check_samples(gyro_raw, "gyro_raw")
    if len(acc) != len(gyr):
        raise ValueError(f"acc_raw has {len(acc)} rows but gyro_raw has {len(gyr)}: they must share time stamps")
    _check_time(t, len(acc), "acc_raw")
    ks = list(k)
    found = static.static_intervals(t, acc, t_init=t_init, window=window, k=ks, min_intervals=min_intervals,
                                    samples_per_interval=samples_per_interval, g=g, model=acc_model)
    # imu_tk keeps the lowest final Ceres cost ½ Σ r², a sum over all feature samples.
    sums = {kk: c * found.counts[kk] * samples_per_interval for kk, c in found.costs.items() if c is not None}
    if k_rule == "sum":
        k_sum = min(sums, key=sums.get)
        if k_sum != found.k:
            costs, counts, rejected = found.costs, found.counts, found.rejected
            found = static.static_intervals(t, acc, t_init=t_init, window=window, k=[k_sum],
                                            min_intervals=min_intervals,
                                            samples_per_interval=samples_per_interval, g=g, model=acc_model)
            found.costs, found.counts, found.rejected = costs, counts, rejected   # the record of every k
    acc_cal = found.calibration
    gyro_cal = calibrate(t, gyr, acc_cal.apply(acc), found, model=gyro_model, scale0=gyro_scale0,
                         bias=gyro_bias, t_init=t_init, refine_bias=refine_bias, gravity_samples=gravity_samples)
    return ImuCalibration(acc=acc_cal, gyro=gyro_cal, intervals=found, k_rule=k_rule, sum_costs=sums)


# ---- checking a calibration: drift of the predicted gravity direction -------------------------

@dataclass
class GravityDrift:
    """Angle between predicted and measured gravity directions in each static interval.

    ``t`` (s): time of each interval's gravity reading; ``angle`` (rad); ``predicted``
    and ``measured``: unit directions ``(M, 3)``.
    """

    t: np.ndarray
    angle: np.ndarray
    predicted: np.ndarray
    measured: np.ndarray


def gravity_drift(t, omega, acc, intervals, *, gravity_samples: int = 100, start: int = 0) -> GravityDrift:
    """Integrate ``omega`` through the whole record and compare gravity directions with the accelerometer.

    Starting from the gravity direction measured in interval ``start``, the
    body rates are integrated across everything that follows (motions *and*
    still periods, where a bias keeps turning the estimate), and the
    predicted direction ``R_kᵀ R_s u_s`` is compared with the measured one in
    every later interval. With a good calibration the angle stays at the
    level of the accelerometer's own error; with a wrong scale it jumps at
    every motion, with a bias it grows steadily.

    Examples
    --------
    >>> s = simulate_session(n_poses=6, gyro_noise_density=0.0, rng=np.random.default_rng(1))
    >>> d = gravity_drift(s.t, s.gyro_true, s.acc_true, s.static_bounds)
    >>> bool(np.degrees(d.angle).max() < 0.01)
    True
    """
    w = check_samples(omega, "omega")
    a = check_samples(acc, "acc")
    if len(a) != len(w):
        raise ValueError(f"omega has {len(w)} rows but acc has {len(a)}")
    tt = _check_time(t, len(w), "omega")
    b = _bounds_of(intervals, len(w))
    if not 0 <= start < len(b):
        raise ValueError(f"start must index one of the {len(b)} intervals, got {start}")
    b = b[start:]
    u = _gravity_directions(a, b, gravity_samples)
    k = np.minimum(b[:, 0] + gravity_samples // 2, b[:, 1] - 1)
    R = integrate(tt[k[0]:], w[k[0]:])
    Rk = R[k - k[0]].as_matrix()
    pred = np.einsum("kji,j->ki", Rk, u[0])
    ang = np.arccos(np.clip(np.einsum("ij,ij->i", pred, u), -1, 1))
    return GravityDrift(t=tt[k], angle=ang, predicted=pred, measured=u)


# ---- start-up bias, as flight stacks do it ----------------------------------------------------

@dataclass
class StartupBias:
    """Result of :func:`startup_bias`.

    ``bias``: estimated ``b_ω`` (the reading at rest, unit of the input; the
    lecture's ``b'_g`` is its negative in raw units); ``converged``;
    ``rounds``: rounds used; ``rejected``: indices of rounds rejected for
    motion; ``round_means`` ``(R, 3)``; ``t_end``: time when it finished (s);
    ``reason``: why it stopped.
    """

    bias: np.ndarray
    converged: bool
    rounds: int
    rejected: list
    round_means: np.ndarray
    t_end: float
    reason: str


def startup_bias(t, gyro, acc=None, *, round_duration: float = 0.5, tolerance: float = np.deg2rad(0.1),
                 acc_tolerance: float = 0.2, max_rounds: int = 20) -> StartupBias:
    """Gyro bias at power-up: successive short averages that must agree, motion rejected.

    What flight stacks do before arming (ArduPilot's ``_init_gyro`` works this
    way): average the gyro over a short round (``round_duration``), then over
    the next; when two successive averages agree within ``tolerance``, their
    mean is the bias. A round during which the accelerometer moved (its mean
    over the round's two halves differs by more than ``acc_tolerance``), or
    whose mean differs by that much from the previous round's (a slow, steady
    turn, which a gyro average alone cannot see), is rejected and breaks the
    chain, so picking the vehicle up does not end up in the bias. After ``max_rounds`` without agreement the best pair so far is
    returned with ``converged=False`` (a flight stack would refuse to arm).

    Parameters
    ----------
    t : array_like, shape (N,)
    gyro : array_like, shape (N, 3)
        Gyro readings in rad/s (or any unit, with ``tolerance`` in it).
    acc : array_like, shape (N, 3), optional
        Accelerometer on the same stamps (m/s²) for the motion test.
    round_duration : float, default 0.5 s
    tolerance : float, default 0.1 °/s in rad/s
    acc_tolerance : float, default 0.2 m/s² (about 1° of tilt)
    max_rounds : int, default 20

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> t = np.arange(2000) * 0.005
    >>> gyro = [0.01, -0.02, 0.005] + noise.white_noise(2000, 2e-4, 0.005, rng=rng)
    >>> b = startup_bias(t, gyro)
    >>> b.converged, np.round(b.bias, 3)
    (True, array([ 0.01 , -0.02 ,  0.005]))
    """
    w = check_samples(gyro, "gyro")
    tt = _check_time(t, len(w), regular=False)         # averages do not mind a dropped sample
    if acc is not None:
        a = check_samples(acc, "acc")
        if len(a) != len(w):
            raise ValueError(f"acc has {len(a)} rows but gyro has {len(w)}")
    if not (np.isfinite(round_duration) and round_duration > 0):
        raise ValueError(f"round_duration must be a positive duration in seconds, got {round_duration!r}")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be positive, got {tolerance!r}")
    dt = float(np.median(np.diff(tt)))
    n = int(round(round_duration / dt))
    if n < 2:
        raise ValueError(f"round_duration = {round_duration} s is fewer than two samples at {1 / dt:.4g} Hz")
    rounds = min(max_rounds, len(w) // n)
    if rounds < 2:
        raise ValueError(f"the record holds {len(w) // n} round(s) of {round_duration} s; at least two are needed")
    means, rejected = [], []
    best, best_diff, prev, prev_acc = None, np.inf, None, None
    for i in range(rounds):
        sl = slice(i * n, (i + 1) * n)
        m = w[sl].mean(axis=0)
        means.append(m)
        if acc is not None:
            ar = a[sl]
            am = ar.mean(axis=0)
            # Moved within the round (first half against second), or since the round it is paired with.
            if np.linalg.norm(ar[: n // 2].mean(axis=0) - ar[n // 2:].mean(axis=0)) > acc_tolerance:
                rejected.append(i)                      # moved within the round
                prev = prev_acc = None
                continue
            if prev_acc is not None and np.linalg.norm(am - prev_acc) > acc_tolerance:
                rejected.append(i)                      # turned since the previous round: a new chain
                prev, prev_acc = m, am
                continue
            prev_acc = am
        if prev is not None:
            diff = float(np.linalg.norm(m - prev))
            avg = 0.5 * (m + prev)
            if diff < tolerance:
                return StartupBias(bias=avg, converged=True, rounds=i + 1, rejected=rejected,
                                   round_means=np.array(means), t_end=float(tt[min((i + 1) * n, len(tt) - 1)]),
                                   reason=f"two successive {round_duration} s averages agree within "
                                          f"{diff:.3g} < {tolerance:.3g}")
            if diff < best_diff:
                best, best_diff = avg, diff
        prev = m
    if best is None:
        best = np.full(3, np.nan)
    return StartupBias(bias=best, converged=False, rounds=rounds, rejected=rejected, round_means=np.array(means),
                       t_end=float(tt[min(rounds * n, len(tt) - 1)]),
                       reason=f"no two successive averages agreed within {tolerance:.3g} in {rounds} rounds "
                              f"({len(rejected)} rejected for motion); best difference {best_diff:.3g}")


# ---- measurement model and simulation ---------------------------------------------------------

@dataclass
class Measurement:
    """Simulated gyroscope output ``ω_m = ω + b_ω + n_ω`` and the bias behind it."""

    omega_m: np.ndarray
    bias: np.ndarray


def measure(omega, dt: float, *, noise_density: float = 1.7e-4, bias_density: float = 2e-5,
            bias0=0.0, bias_instability: float = 0.0, rng: np.random.Generator) -> Measurement:
    """The lecture's measurement model ``ω_m = ω + b_ω + n_ω`` with ``ḃ_ω = n_{b_ω}``.

    Parameters
    ----------
    omega : array_like, shape (N, 3)
        True body rate (rad/s).
    dt : float
        Sample interval (s).
    noise_density : float, default 1.7e-4 rad/s/√Hz
        Angle random walk (0.01 °/s/√Hz, a typical MEMS gyro).
    bias_density : float, default 2e-5 rad/s²/√Hz
        Density of the bias random walk ``n_{b_ω}``.
    bias0 : float or array_like, shape (3,)
        Initial bias (rad/s).
    bias_instability : float, default 0
        Add flicker noise of this bias instability ``B`` (rad/s) to the bias.
    rng : numpy.random.Generator

    Examples
    --------
    >>> m = measure(np.zeros((1000, 3)), 0.01, bias0=[0.01, 0, 0], rng=np.random.default_rng(0))
    >>> m.omega_m.shape, bool(abs(m.omega_m[:, 0].mean() - 0.01) < 1e-3)
    ((1000, 3), True)
    """
    w = check_samples(omega, "omega")
    bias = noise.random_walk(len(w), bias_density, dt, rng=rng, x0=bias0)
    if bias_instability:
        bias = bias + noise.flicker_noise(len(w), bias_instability, dt, rng=rng)
    return Measurement(omega_m=w + bias + noise.white_noise(len(w), noise_density, dt, rng=rng), bias=bias)


@dataclass
class ImuSession:
    """A simulated multi-position recording with ground truth.

    ``t`` (s); ``acc_raw`` and ``gyro_raw`` raw readings; ``acc_true``
    (specific force, m/s²) and ``gyro_true`` (body rate, rad/s); ``R`` body to
    earth; ``static`` mask of still samples; ``static_bounds`` ``(M, 2)`` the
    still periods as ``[start, stop)``, ``margin`` samples inside each (as a
    detector would find them); ``acc_params``/``gyro_params`` the truth and
    ``gyro_bias`` the bias path (rad/s).
    """

    t: np.ndarray
    acc_raw: np.ndarray
    gyro_raw: np.ndarray
    acc_true: np.ndarray
    gyro_true: np.ndarray
    R: np.ndarray
    static: np.ndarray
    static_bounds: np.ndarray
    acc_params: np.ndarray
    gyro_params: np.ndarray
    gyro_bias: np.ndarray


_DEFAULT_GYRO = np.array([0.004, -0.006, 0.003, 0.008, -0.005, 0.002, 1.02, 0.98, 1.01, 0.01, -0.02, 0.015])


def simulate_session(acc_params=None, gyro_params=None, n_poses: int = 20, *, acc_model: str = "diagonal",
                     gyro_model: str = "full", rate: float = 100.0, t_init: float = 20.0, t_still: float = 3.0,
                     t_move: float = 2.0, acc_noise_std: float = 0.02, g: float = accelerometer.G,
                     gyro_noise_density: float = 1.7e-4, gyro_bias_density: float = 0.0,
                     margin: int = 5, rng: np.random.Generator) -> ImuSession:
    """A Tedaldi-style recording of accelerometer and gyroscope with known parameters.

    Built on :func:`mcsensors.accelerometer.simulate_pose_session` (still for
    ``t_init``, then ``n_poses`` poses joined by smooth rotations); the raw gyro
    is the inverse error model of the true rate plus the measurement model's
    white noise and bias random walk (in rad/s, before the inverse model).

    Examples
    --------
    >>> s = simulate_session(n_poses=3, rng=np.random.default_rng(0))
    >>> s.gyro_raw.shape == s.acc_raw.shape, len(s.static_bounds)
    (True, 4)
    """
    if acc_params is None:
        acc_params = np.r_[np.zeros(len(accelerometer.param_names(acc_model)) - 6), 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    gp = _DEFAULT_GYRO if gyro_params is None else np.asarray(gyro_params, float)
    if gyro_params is None and gyro_model != "full":
        raise ValueError("pass gyro_params for a gyro_model other than 'full'")
    model_matrices(gp, gyro_model)
    s = accelerometer.simulate_pose_session(acc_params, n_poses, model=acc_model, rate=rate, t_init=t_init,
                                            t_still=t_still, t_move=t_move, noise_std=acc_noise_std, g=g, rng=rng)
    dt = 1.0 / rate
    f = accelerometer.specific_force(s.R, g=g)
    m = measure(s.gyro, dt, noise_density=gyro_noise_density, bias_density=gyro_bias_density, rng=rng)
    raw = raw_from_rate(gp, m.omega_m, gyro_model)
    edges = np.diff(np.r_[0, s.static.astype(np.int8), 0])
    bounds = np.c_[np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)]
    # Like a detector, keep a margin inside every still period (the sample before a move already
    # carries the move's first forward-difference rate).
    bounds = bounds + [[margin, -margin]]
    bounds = bounds[bounds[:, 1] - bounds[:, 0] > 0]
    return ImuSession(t=s.t, acc_raw=s.acc_raw, gyro_raw=raw, acc_true=f, gyro_true=s.gyro, R=s.R,
                      static=s.static, static_bounds=bounds, acc_params=np.asarray(acc_params, float),
                      gyro_params=gp, gyro_bias=m.bias)


# ---- conversions ------------------------------------------------------------------------------

def to_imu_tk(cal: GyroCalibration) -> dict:
    """imu_tk's ``CalibratedTriad``: ``ω = T K (ω' − b)``, the six ``mis_*`` angles, scales and ``b = −b'_g``.

    Examples
    --------
    >>> p = [0.01, -0.02, 0.015, 0.005, -0.01, 0.02, 1e-3, 2e-3, 1e-3, 5.0, -3.0, 1.0]
    >>> d = to_imu_tk(from_imu_tk(**to_imu_tk(_calibration_from_params(p))))
    >>> d["mis_yz"], d["bias"].tolist()
    (0.01, [-5.0, 3.0, -1.0])
    """
    T = cal.T
    return {"mis_yz": float(-T[0, 1]), "mis_zy": float(T[0, 2]), "mis_zx": float(-T[1, 2]),
            "mis_xz": float(T[1, 0]), "mis_xy": float(-T[2, 0]), "mis_yx": float(T[2, 1]),
            "scale": np.diag(cal.K).copy(), "bias": -cal.b}


def _calibration_from_params(params, model="full"):
    names = param_names(model)
    T, K, b = model_matrices(params, model)
    n = len(names)
    return GyroCalibration(model=model, params=np.asarray(params, float), param_names=names, T=T, K=K, b=b,
                           std=np.full(n, np.inf), covariance=np.full((n, n), np.nan),
                           residuals=np.zeros((0, 3)), residuals_before=np.zeros((0, 3)),
                           cost_before=np.nan, cost_after=np.nan, pairs=np.zeros((0, 2), int),
                           gravity=np.zeros((0, 3)), rotation_angle=np.zeros(0))


def from_imu_tk(mis_yz, mis_zy, mis_zx, mis_xz, mis_xy, mis_yx, scale, bias) -> GyroCalibration:
    """Build a calibration from imu_tk's gyroscope parameters (inverse of :func:`to_imu_tk`)."""
    scale = np.broadcast_to(np.asarray(scale, float), (3,))
    bias = np.broadcast_to(np.asarray(bias, float), (3,))
    return _calibration_from_params(np.r_[mis_yz, mis_zy, mis_zx, mis_xz, mis_xy, mis_yx, scale, -bias])

