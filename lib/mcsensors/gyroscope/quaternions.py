r"""Quaternion integration of body rates: imu_tk's RK4 step and a vectorised product scan.

Quaternions are scalar first, ``q = (w, x, y, z)``, Hamilton product; ``q`` rotates
body vectors into the reference frame, as ``R`` does. :func:`quaternion_rk4_step` is
imu_tk's ``quatIntegrationStepRK4`` (fourth order for a constant rate, second order
when the rate varies); :func:`integrate` chains it over a record at once. The private
kernels (``_step_factors``, ``_segmented_scan``, ``_Scan``, the ``_soa`` products) are
what the calibration's residuals and exact Jacobian are built from.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .. import validation

__all__ = ["quaternion_rk4_step", "integrate"]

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
    w = validation.samples(omega, "omega")
    tt = validation.times(t, len(w), what="omega")
    h = np.diff(tt)
    phi, _ = _step_quaternions(w[:-1], w[1:], h)
    y = _Scan([len(h)])(phi)
    q = np.vstack([[1.0, 0.0, 0.0, 0.0], y])
    rel = Rotation.from_quat(q[:, [1, 2, 3, 0]])
    if R0 is None:
        return rel
    R0 = R0 if isinstance(R0, Rotation) else Rotation.from_matrix(np.asarray(R0, float))
    return R0 * rel

