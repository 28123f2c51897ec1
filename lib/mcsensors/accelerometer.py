r"""Three-axis accelerometer: error model, calibration and simulation (lecture section 1).

The lecture's error model relates the raw reading ``a'_m`` to the calibrated one
``a_m`` by

.. math:: {}^b\\mathbf a_m = \\mathbf h_a(\\Theta_a, {}^b\\mathbf a'_m)
          = \\mathbf T_a \\mathbf K_a ({}^b\\mathbf a'_m + \\mathbf b'_a),

and calibrates it from the principle that, however a *still* accelerometer is
placed, it measures the local gravity ``g``:

.. math:: \\Theta_a^* = \\arg\\min_{\\Theta_a} \\sum_k
          \\left(\\lVert \\mathbf h_a(\\Theta_a, {}^b\\mathbf a'_{m,k})\\rVert - g\\right)^2 .

The measurement model used by estimators is

.. math:: {}^b\mathbf a_m = {}^b\mathbf f + \mathbf b_a + \mathbf n_a, \qquad
          {}^b\mathbf f = \mathbf R^\mathsf T({}^e\mathbf a - g\,\mathbf e_3), \qquad
          \dot{\mathbf b}_a = \mathbf n_{b_a}

with white noise ``n_a`` and a bias that random-walks.

Conventions: samples are rows ``(N, 3)`` in m/s² (or in raw counts before
calibration), earth frame NED, body frame FRD, so a level accelerometer at rest
reads about ``(0, 0, −g)``. ``R`` rotates body vectors into the earth frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from . import export, noise, validation
from ._compat import keyword_only, warn_deprecated
from .constants import G
from .triaxial import (
    TriaxialCalibration,
    _norm_jacobian,
    check_samples,
    fit_norm,
    infer_model,
    model_matrices,
    param_names,
)

__all__ = [
    "G", "h_a", "calibrate", "cramer_rao_bound",
    "specific_force", "tilt", "measure", "Measurement",
    "simulate_static_poses", "simulate_pose_session", "simulate_rotation", "Session",
    "random_directions",
    "to_imu_tk", "from_imu_tk", "to_px4", "from_px4", "to_ardupilot", "from_ardupilot",
    "write_imu_tk", "read_imu_tk",
]

# G (9.8 m/s², the lecture's gravity) is mcsensors.constants.G, re-exported here.
write_imu_tk = export.write_imu_tk
read_imu_tk = export.read_imu_tk


@keyword_only(2)
def h_a(params, raw, *, model: str | None = None) -> np.ndarray:
    """The lecture's ``h_a(Θ_a, a'_m) = T_a K_a (a'_m + b'_a)``.

    Parameters
    ----------
    params : array_like or TriaxialCalibration
        ``Θ_a``: ``[Δψ Δθ Δφ s_x s_y s_z b'_x b'_y b'_z]`` for ``model="lecture"``,
        ``[s_x s_y s_z b'_x b'_y b'_z]`` for ``model="diagonal"``,
        ``[α_yz α_zy α_zx s_x s_y s_z b'_x b'_y b'_z]`` for ``model="triangular"``;
        or a calibration result (its ``model`` is used).
    raw : array_like, shape (N, 3) or (3,)
        Raw readings ``a'_m``.
    model : {"lecture", "triangular", "diagonal"}, optional
        Default: inferred from ``len(params)``, 6 ``"diagonal"`` and 9 ``"lecture"``
        (so ``h_a(cal.params, raw)`` works for the default diagonal fit).

    Returns
    -------
    ndarray, same shape as ``raw``
        Calibrated readings ``a_m``.

    Examples
    --------
    >>> h_a([1.0, 1.0, 2.0, 0.0, 0.0, 0.5], [0.0, 0.0, -5.4])
    array([ 0. ,  0. , -9.8])
    """
    params, model = infer_model(params, model)
    T, K, b = model_matrices(params, model=model)
    x = np.asarray(raw, dtype=float)
    single = x.ndim == 1
    x = check_samples(np.atleast_2d(x), "raw")
    out = (x + b) @ (T @ K).T
    return out[0] if single else out


@keyword_only(1)
def calibrate(samples, *, g: float = G, model: str = "diagonal", x0=None,
              saturation: float | None = None, target_norm: float | None = None) -> TriaxialCalibration:
    """Calibrate an accelerometer from static readings in many orientations.

    Levenberg–Marquardt on ``Σ_k (‖h_a(Θ_a, a'_{m,k})‖ − g)²`` with an analytic
    Jacobian: the library's own :func:`mcsensors.optimize.levenberg_marquardt`
    (Marquardt's ``diag(JᵀJ)`` damping), through :func:`mcsensors.triaxial.fit_norm`,
    whose ``solver="minpack"`` runs ``scipy.optimize.least_squares(method="lm")``
    instead and reaches the same minimum.

    Parameters
    ----------
    samples : array_like, shape (N, 3)
        Static specific-force readings ``a'_m``, one per row: individual samples
        or per-pose means, from at least six well-spread orientations.
    g : float, default 9.8
        Magnitude of local gravity in the unit the calibrated output should have
        (use 1 to calibrate "in g"): the norm the fit targets.
    model : {"diagonal", "triangular", "lecture"}, default "diagonal"
        ``"diagonal"`` (the default: the six parameters that the lecture's norm
        cost determines without extra assumptions): ``T_a = I``, ``s_x s_y s_z b'_x b'_y b'_z``.
        ``"triangular"``: Tedaldi's observable 9-parameter form (upper
        triangular ``T_a``, body frame = sensor frame).
        ``"lecture"``: the slides' 9 parameters. Its angles ``Δψ Δθ Δφ`` are not
        observable from norms; the fit warns and holds them at ``x0``.
    x0 : array_like, optional
        Initial ``Θ_a``. Default: no misalignment and scales and offsets from a
        closed-form axis-aligned ellipsoid fit (:func:`mcsensors.triaxial.default_x0`),
        which also works for raw ADC counts.
    saturation : float, optional
        Full-scale value of the raw reading; samples at or beyond it on any axis
        are refused (a clipped sample lies about its norm).
    target_norm : float, optional
        The name every other calibration uses for ``g``; give one of the two.

    Returns
    -------
    TriaxialCalibration
        With ``.T``, ``.K``, ``.b``, ``.params``, ``.std``, ``.residuals``,
        ``.cost_before``, ``.cost_after`` and ``.apply(raw)``.

    Raises
    ------
    ValueError
        Wrong shape, NaN/inf, fewer samples than parameters, fewer than six
        distinct orientations, or an axis whose share of gravity never changes.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> truth = [1.02, 0.98, 1.01, 0.1, -0.2, 0.05]
    >>> raw = simulate_static_poses(truth, n_poses=12, samples_per_pose=50,
    ...                             noise_std=0.01, model="diagonal", rng=rng)
    >>> cal = calibrate(raw, g=9.8)
    >>> np.round(cal.params, 2)
    array([ 1.02,  0.98,  1.01,  0.1 , -0.2 ,  0.05])
    >>> cal.cost_after < cal.cost_before
    True
    """
    if target_norm is not None:
        if g != G:
            raise TypeError("calibrate() got both g= and target_norm=, which mean the same: pass one")
        g = target_norm
    if saturation is not None:
        x = check_samples(samples, "accelerometer samples")
        clipped = np.abs(x) >= saturation
        if clipped.any():
            rows = np.flatnonzero(clipped.any(axis=1))
            raise ValueError(
                f"{len(rows)} accelerometer sample(s) reach the full scale ±{saturation} "
                f"(first at row {rows[0]}): the sensor saturated there, so their norm is wrong; "
                "drop them or record the poses again without knocks"
            )
    return fit_norm(samples, g, model=model, x0=x0, what="accelerometer samples")


@keyword_only(2)
def cramer_rao_bound(directions, noise_std: float, *, params=None, model: str = "diagonal",
                     g: float = G, samples_per_pose: int = 1) -> np.ndarray:
    """Lower bound on the covariance of ``Θ_a`` estimated from static poses.

    For readings with white noise ``noise_std`` on each raw axis, the norm
    residual of sample ``k`` has variance ``σ_k² = noise_std² ‖(T K)ᵀ h_k/‖h_k‖‖²``;
    the Fisher information is ``Σ_k J_kᵀ J_k / σ_k²`` over all samples, and its
    inverse bounds the covariance of any unbiased estimator. Compare pose sets
    with it (six faces, twelve poses, random) before recording.

    Parameters
    ----------
    directions : array_like, shape (P, 3)
        Direction of the specific force in the body frame for each pose.
    noise_std : float
        Per-axis noise of one raw sample.
    params : array_like, optional
        True ``Θ_a`` (default: ideal sensor).
    model : {"diagonal", "triangular"}
        The lecture's model has three unobservable angles and no finite bound.
    g : float
    samples_per_pose : int

    Returns
    -------
    ndarray, shape (n, n)

    Examples
    --------
    >>> six = np.vstack([np.eye(3), -np.eye(3)])
    >>> crb = cramer_rao_bound(six, noise_std=0.01, samples_per_pose=100)
    >>> np.round(np.sqrt(np.diag(crb)) * 1e4, 2)   # 1σ bounds, scales then offsets (×1e-4)
    array([0.72, 0.72, 0.72, 7.07, 7.07, 7.07])
    """
    names = param_names(model)
    if model == "lecture":
        raise ValueError("the lecture's angles are unobservable from norms, so no finite bound exists: "
                         "use model='triangular' or 'diagonal'")
    if params is None:
        params = np.r_[np.zeros(len(names) - 6), np.ones(3), np.zeros(3)]
    u = check_samples(directions, "directions")
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    T, K, b = model_matrices(params, model=model)
    raw = g * u @ np.linalg.inv(T @ K).T - b
    J = _norm_jacobian(np.asarray(params, float), raw, model, g)
    grad_x = (u @ (T @ K))  # ∂‖h‖/∂x' = (T K)ᵀ h/‖h‖, as rows
    var = noise_std ** 2 * np.sum(grad_x ** 2, axis=1)
    F = samples_per_pose * (J / var[:, None]).T @ J
    if np.linalg.matrix_rank(F) < len(names):
        raise ValueError("these poses do not determine every parameter (singular Fisher information): "
                         "spread them over the sphere, with each axis up and down and, for the "
                         "misalignment of the triangular model, poses between the axes too")
    return np.linalg.inv(F)


# ---- measurement model ----------------------------------------------------------------------

@keyword_only(1)
def specific_force(R, *, a_earth=None, g: float = G) -> np.ndarray:
    """Specific force in the body frame, ``ᵇf = Rᵀ (ᵉa − g e₃)`` (NED, ``e₃`` points down).

    Parameters
    ----------
    R : array_like, shape (3, 3) or (N, 3, 3)
        Body-to-earth rotations.
    a_earth : array_like, shape (3,) or (N, 3), optional
        Acceleration of the body in the earth frame (default: at rest).
    g : float, default 9.8
        Local gravity (m/s²).

    Examples
    --------
    >>> specific_force(np.eye(3))   # level and still: the accelerometer reads -g on z
    array([ 0. ,  0. , -9.8])
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"R must have shape (3, 3) or (N, 3, 3), got {R.shape}")
    a = np.zeros(3) if a_earth is None else np.asarray(a_earth, dtype=float)
    return np.einsum("...ji,...j->...i", R, a - np.array([0.0, 0.0, g]))


def tilt(f):
    """Pitch ``θ`` and roll ``φ`` (rad) from a calibrated specific force at rest.

    From ``ᵇf = g [sin θ, −cos θ sin φ, −cos θ cos φ]``: ``θ = atan2(f_x, √(f_y² + f_z²))``,
    ``φ = atan2(−f_y, −f_z)``. The result does not depend on the magnitude of
    ``f``, so a wrong ``g`` in the calibration leaves the tilt unchanged.

    Returns
    -------
    theta, phi : ndarray or float

    Examples
    --------
    >>> from mcsensors.rotation import euler_to_matrix
    >>> theta, phi = tilt(specific_force(euler_to_matrix(0.5, 0.2, -0.3)))
    >>> round(float(theta), 12), round(float(phi), 12)
    (0.2, -0.3)
    """
    f = np.asarray(f, dtype=float)
    if f.shape[-1] != 3:
        raise ValueError(f"f must have shape (3,) or (N, 3), got {f.shape}")
    theta = np.arctan2(f[..., 0], np.hypot(f[..., 1], f[..., 2]))
    phi = np.arctan2(-f[..., 1], -f[..., 2])
    return theta, phi


@dataclass
class Measurement:
    """Simulated accelerometer output ``a_m = f + b_a + n_a`` and the bias behind it."""

    a_m: np.ndarray
    bias: np.ndarray


def measure(f, dt: float, *, noise_density: float = 1.5e-3, bias_density: float = 5e-5,
            bias0=0.0, rng: np.random.Generator) -> Measurement:
    """The lecture's measurement model ``ᵇa_m = ᵇf + b_a + n_a`` with ``ḃ_a = n_{b_a}``.

    Parameters
    ----------
    f : array_like, shape (N, 3)
        True specific force (m/s²), e.g. from :func:`specific_force`.
    dt : float
        Sample interval (s).
    noise_density : float
        White-noise density of ``n_a`` (m/s²/√Hz); 1.5e-3 is typical of a MEMS
        IMU (about 150 µg/√Hz).
    bias_density : float
        Density of the bias random walk ``n_{b_a}`` (m/s³/√Hz).
    bias0 : float or array_like, shape (3,)
        Initial bias.

    Examples
    --------
    >>> f = np.tile(specific_force(np.eye(3)), (1000, 1))
    >>> m = measure(f, 0.01, rng=np.random.default_rng(0))
    >>> m.a_m.shape, bool(abs(m.a_m[:, 2].mean() + 9.8) < 0.01)
    ((1000, 3), True)
    """
    f = check_samples(f, "f")
    bias = noise.random_walk(len(f), bias_density, dt, rng=rng, x0=bias0)
    return Measurement(a_m=f + bias + noise.white_noise(len(f), noise_density, dt, rng=rng), bias=bias)


def _inverse_model(a_m, params, model):
    T, K, b = model_matrices(params, model=model)
    return a_m @ np.linalg.inv(T @ K).T - b


@keyword_only(1)
def random_directions(n: int, *, rng: np.random.Generator) -> np.ndarray:
    """``n`` unit vectors drawn uniformly on the sphere, shape ``(n, 3)``.

    Examples
    --------
    >>> u = random_directions(4, rng=np.random.default_rng(0))
    >>> u.shape, np.allclose(np.linalg.norm(u, axis=1), 1.0)
    ((4, 3), True)
    """
    v = validation.generator(rng).standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@keyword_only(1)
def simulate_static_poses(params, *, n_poses: int = 12, samples_per_pose: int = 100,
                          noise_std: float = 0.02, g: float = G, model: str = "diagonal",
                          rng: np.random.Generator, directions=None) -> np.ndarray:
    """Raw readings of a still accelerometer held in several orientations.

    Ground truth for the calibration: in each pose the true specific force has
    norm ``g`` (body frame, pointing *up*, as a resting accelerometer measures);
    the raw reading is the inverse of the error model, ``a'_m = (T_a K_a)⁻¹ a_m − b'_a``,
    plus white Gaussian noise of standard deviation ``noise_std`` on each axis.

    Parameters
    ----------
    params : array_like
        True ``Θ_a`` for ``model``.
    n_poses, samples_per_pose : int
    noise_std : float
        Noise of the raw reading per axis (raw units).
    g : float
    model : {"diagonal", "triangular", "lecture"}
    rng : numpy.random.Generator
        Source of every random draw (pose directions and noise).
    directions : array_like, shape (n_poses, 3), optional
        Directions of the specific force in the body frame; default: uniform
        random on the sphere.

    Returns
    -------
    ndarray, shape (n_poses * samples_per_pose, 3)
        Raw readings, pose after pose.

    Examples
    --------
    >>> raw = simulate_static_poses([1, 1, 1, 0, 0, 0], n_poses=6, samples_per_pose=2,
    ...                             noise_std=0.0, rng=np.random.default_rng(1))
    >>> raw.shape, np.allclose(np.linalg.norm(raw, axis=1), 9.8)
    ((12, 3), True)
    """
    param_names(model)
    validation.generator(rng)
    if n_poses < 1 or samples_per_pose < 1:
        raise ValueError("n_poses and samples_per_pose must be at least 1")
    if directions is None:
        u = random_directions(n_poses, rng=rng)
    else:
        u = check_samples(directions, "directions")
        if len(u) != n_poses:
            raise ValueError(f"directions has {len(u)} rows but n_poses is {n_poses}")
        u = u / np.linalg.norm(u, axis=1, keepdims=True)
    raw = _inverse_model(np.repeat(g * u, samples_per_pose, axis=0), params, model)
    return raw + noise_std * rng.standard_normal(raw.shape)


@dataclass
class Session:
    """A simulated recording: time, raw accelerometer, true body rates and attitude.

    ``acc_raw`` is in raw units (the inverse error model applied to the true
    specific force, plus noise); ``gyro`` is the true angular rate in the body
    frame (rad/s); ``R`` the body-to-earth rotations; ``static`` a mask of the
    samples taken while still.
    """

    t: np.ndarray
    acc_raw: np.ndarray
    gyro: np.ndarray
    R: np.ndarray
    static: np.ndarray


def _body_rates(rotations: Rotation, dt: float) -> np.ndarray:
    # ω_k such that R_{k+1} = R_k exp(ω_k dt): body-frame rates by finite differences.
    rel = rotations[:-1].inv() * rotations[1:]
    w = rel.as_rotvec() / dt
    return np.vstack([w, w[-1:]])


@keyword_only(1)
def simulate_pose_session(params, *, n_poses: int = 20, model: str = "diagonal", rate: float = 100.0,
                          t_init: float = 50.0, t_still: float = 4.0, t_move: float = 2.0,
                          noise_std: float = 0.02, g: float = G, rng: np.random.Generator) -> Session:
    """A Tedaldi-style session: still for ``t_init``, then poses joined by smooth rotations.

    Ground truth for static-interval detection and the accelerometer and
    gyroscope calibrations: each pose is held ``t_still`` seconds, each move
    takes ``t_move`` seconds (a slerp with smooth start and stop).

    Examples
    --------
    >>> s = simulate_pose_session([1, 1, 1, 0, 0, 0], n_poses=3, rng=np.random.default_rng(0))
    >>> s.acc_raw.shape == (len(s.t), 3), bool(s.static[:100].all())
    (True, True)
    """
    validation.generator(rng)
    param_names(model)
    dt = 1.0 / rate
    poses = Rotation.random(n_poses + 1, rng=rng)
    pieces, static = [], []
    n_init, n_still, n_move = (max(int(round(x * rate)), 1) for x in (t_init, t_still, t_move))
    for i in range(n_poses + 1):
        n = n_init if i == 0 else n_still
        pieces.append(Rotation.concatenate([poses[i]] * n))
        static.append(np.ones(n, bool))
        if i < n_poses:
            s = np.linspace(0, 1, n_move + 2)[1:-1]
            s = s * s * (3 - 2 * s)  # smoothstep: zero rate at both ends
            pieces.append(Slerp([0, 1], Rotation.concatenate([poses[i], poses[i + 1]]))(s))
            static.append(np.zeros(n_move, bool))
    rot = Rotation.concatenate(pieces)
    R = rot.as_matrix()
    f = specific_force(R, g=g)
    raw = _inverse_model(f, params, model) + noise_std * rng.standard_normal(f.shape)
    t = np.arange(len(R)) * dt
    gyro = _body_rates(rot, dt)
    # The last sample of a pose already turns towards the next one (forward difference).
    still = np.concatenate(static) & (np.linalg.norm(gyro, axis=1) < 1e-12)
    return Session(t=t, acc_raw=raw, gyro=gyro, R=R, static=still)


@keyword_only(1)
def simulate_rotation(params, *, duration: float = 60.0, rate_dps: float = 10.0, model: str = "diagonal",
                      rate: float = 100.0, noise_std: float = 0.02, g: float = G,
                      rng: np.random.Generator) -> Session:
    """A slowly rotating session: constant body rate ``rate_dps`` (°/s) about a tumbling axis.

    The rotation axis itself turns, so gravity sweeps the whole sphere; the
    readings include the centripetal-free specific force only (the sensor sits
    at the centre of rotation).
    """
    validation.generator(rng)
    dt = 1.0 / rate
    n = int(round(duration * rate))
    t = np.arange(n) * dt
    w = np.deg2rad(rate_dps)
    axis = np.c_[np.cos(0.13 * t), np.sin(0.13 * t) * np.cos(0.07 * t), np.sin(0.07 * t) + 0.3]
    omega = w * axis / np.linalg.norm(axis, axis=1, keepdims=True)
    rot = Rotation.random(rng=rng)
    rots = [rot]
    for k in range(n - 1):
        rot = rot * Rotation.from_rotvec(omega[k] * dt)
        rots.append(rot)
    rot = Rotation.concatenate(rots)
    R = rot.as_matrix()
    f = specific_force(R, g=g)
    raw = _inverse_model(f, params, model) + noise_std * rng.standard_normal(f.shape)
    return Session(t=t, acc_raw=raw, gyro=omega, R=R, static=np.zeros(n, bool))


# ---- conversions to other conventions -------------------------------------------------------

#: imu_tk's ``CalibratedTriad`` parameters, in the order of its constructor.
IMU_TK_KEYS = ("mis_yz", "mis_zy", "mis_zx", "mis_xz", "mis_xy", "mis_yx", "scale", "bias")


def to_imu_tk(cal: TriaxialCalibration) -> dict:
    """imu_tk's ``CalibratedTriad`` parameters of ``cal``: the six ``mis_*``, ``scale`` and ``bias``.

    imu_tk corrects as ``x = T K (x' − b)`` with
    ``T = [[1, −mis_yz, mis_zy], [mis_xz, 1, −mis_zx], [−mis_xy, mis_yx, 1]]``,
    ``K = diag(scale)`` and ``b = bias``; so ``bias = −b'`` and ``T``, ``K`` are the
    lecture's. The triangular model has ``mis_xz = mis_xy = mis_yx = 0`` (imu_tk's
    body frame), the diagonal one all six zero. The keys are those of
    :func:`mcsensors.gyroscope.to_imu_tk`, so :func:`mcsensors.export.write_imu_tk`
    saves either.

    Examples
    --------
    >>> cal = calibrate(simulate_static_poses([1.01, 0.99, 1.0, 0.2, 0, 0], rng=np.random.default_rng(0)))
    >>> d = to_imu_tk(cal)
    >>> sorted(d) == sorted(IMU_TK_KEYS), round(float(d["bias"][0]), 2)
    (True, -0.2)
    >>> np.allclose(from_imu_tk(**d).apply([[1.0, 2.0, 3.0]]), cal.apply([[1.0, 2.0, 3.0]]))
    True
    """
    T = cal.T
    return {"mis_yz": float(-T[0, 1]), "mis_zy": float(T[0, 2]), "mis_zx": float(-T[1, 2]),
            "mis_xz": float(T[1, 0]), "mis_xy": float(-T[2, 0]), "mis_yx": float(T[2, 1]),
            "scale": np.diag(cal.K).copy(), "bias": -np.asarray(cal.b, float)}


def _from_matrices(T, K, b_lecture, target_norm, model):
    T = np.asarray(T, float)
    K = np.asarray(K, float)
    if T.shape != (3, 3) or K.shape != (3, 3):
        raise ValueError("T and K must be 3×3 matrices")
    if not np.allclose(K, np.diag(np.diag(K))):
        raise ValueError("K must be diagonal (scale factors only)")
    if model is None:
        model = "diagonal" if np.allclose(T, np.eye(3)) else "triangular"
    if model == "diagonal":
        if not np.allclose(T, np.eye(3)):
            raise ValueError("T is not the identity: use model='triangular' to keep the misalignment")
        angles = []
    elif model == "triangular":
        if not (np.allclose(np.tril(T, -1), 0) and np.allclose(np.diag(T), 1)):
            raise ValueError("T is not unit upper triangular, so it is not the triangular model")
        angles = [-T[0, 1], T[0, 2], -T[1, 2]]
    else:
        angles = [T[0, 1], -T[0, 2], T[1, 2]]
    params = np.r_[angles, np.diag(K), np.asarray(b_lecture, float)]
    return TriaxialCalibration(model=model, params=params, target_norm=float(target_norm))


def _imu_tk_matrix(mis_yz, mis_zy, mis_zx, mis_xz, mis_xy, mis_yx):
    return np.array([[1.0, -mis_yz, mis_zy], [mis_xz, 1.0, -mis_zx], [-mis_xy, mis_yx, 1.0]])


def from_imu_tk(*args, target_norm: float = G, model: str | None = None, **imu_tk) -> TriaxialCalibration:
    """Build a calibration from imu_tk's ``CalibratedTriad`` parameters (inverse of :func:`to_imu_tk`).

    Call it as ``from_imu_tk(**to_imu_tk(cal))``: keywords ``mis_yz, mis_zy, mis_zx,
    mis_xz, mis_xy, mis_yx`` (rad), ``scale`` (3,) and ``bias`` (3,), imu_tk's
    ``b = −b'``. ``model`` defaults to ``"diagonal"`` when all ``mis_*`` are zero, else
    ``"triangular"`` (which needs ``mis_xz = mis_xy = mis_yx = 0``).

    The old form ``from_imu_tk(T, K, b)`` (matrices, imu_tk's ``b``) still works,
    with a ``DeprecationWarning``.

    Examples
    --------
    >>> cal = from_imu_tk(mis_yz=0.0, mis_zy=0.0, mis_zx=0.0, mis_xz=0.0, mis_xy=0.0, mis_yx=0.0,
    ...                   scale=[1.01, 1.0, 0.99], bias=[-0.1, 0.2, -0.3])
    >>> cal.model, cal.b.tolist()
    ('diagonal', [0.1, -0.2, 0.3])
    """
    if args or set(imu_tk) & {"T", "K", "b"}:
        # The old signature from_imu_tk(T, K, b, target_norm=G, model=None), positionally or by name.
        old = dict(zip(("T", "K", "b", "target_norm", "model"), args))
        if len(args) > 5 or set(old) & set(imu_tk):
            raise TypeError("from_imu_tk() takes imu_tk's keywords (mis_yz, ..., scale, bias), "
                            "or the deprecated (T, K, b)")
        old.update(imu_tk)
        if set(old) - {"T", "K", "b", "target_norm", "model"} or not {"T", "K", "b"} <= set(old):
            raise TypeError("from_imu_tk(T, K, b) needs all three of T, K and b")
        warn_deprecated("from_imu_tk(T, K, b)", "from_imu_tk(**to_imu_tk(cal)) with imu_tk's keys "
                        "mis_yz, mis_zy, mis_zx, mis_xz, mis_xy, mis_yx, scale, bias")
        return _from_matrices(old["T"], old["K"], -np.asarray(old["b"], float),
                              old.get("target_norm", target_norm), old.get("model", model))
    missing = [k for k in IMU_TK_KEYS if k not in imu_tk]
    extra = sorted(set(imu_tk) - set(IMU_TK_KEYS))
    if missing or extra:
        raise TypeError(f"from_imu_tk() needs imu_tk's keys {', '.join(IMU_TK_KEYS)}"
                        + (f"; missing {', '.join(missing)}" if missing else "")
                        + (f"; unknown {', '.join(extra)}" if extra else ""))
    T = _imu_tk_matrix(*(float(imu_tk[k]) for k in IMU_TK_KEYS[:6]))
    K = np.diag(np.broadcast_to(np.asarray(imu_tk["scale"], float), (3,)))
    bias = np.broadcast_to(np.asarray(imu_tk["bias"], float), (3,))
    return _from_matrices(T, K, -bias, target_norm, model)


@keyword_only(1)
def to_px4(cal: TriaxialCalibration, *, instance: int = 0) -> dict:
    """PX4 parameters ``CAL_ACCn_{X,Y,Z}OFF`` (m/s²) and ``CAL_ACCn_{X,Y,Z}SCALE``.

    PX4 corrects a reading as ``(raw − offset) ⊙ scale``, so ``offset = −b'_a`` and
    ``scale = s``. The raw readings must have been in m/s². Names from
    :func:`mcsensors.export.px4_names` (instances 0 … 3).

    Examples
    --------
    >>> cal = from_px4({"CAL_ACC0_XOFF": 0.1, "CAL_ACC0_YOFF": -0.2, "CAL_ACC0_ZOFF": 0.3,
    ...                 "CAL_ACC0_XSCALE": 1.01, "CAL_ACC0_YSCALE": 1.0, "CAL_ACC0_ZSCALE": 0.99})
    >>> p = to_px4(cal); p["CAL_ACC0_XOFF"], p["CAL_ACC0_ZSCALE"]
    (0.1, 0.99)
    """
    names = export.px4_names("accel", instance)
    off, scl = export.offsets_scales(cal.T, cal.K, cal.b, "PX4")
    return _interleave(names["OFF"], off, names["SCALE"], scl)


def _interleave(off_names, off, scl_names, scl):
    out = {}
    for n_off, o, n_scl, s_ in zip(off_names, off, scl_names, scl):
        out[n_off] = float(o)
        out[n_scl] = float(s_)
    return out


def _from_offsets_scales(params, off_names, scl_names, who, target_norm):
    try:
        off = [params[n] for n in off_names]
        scl = [params[n] for n in scl_names]
    except KeyError as e:
        raise ValueError(f"{who} parameter {e.args[0]} is missing") from None
    return _from_matrices(np.eye(3), np.diag(scl), -np.asarray(off, float), target_norm, "diagonal")


@keyword_only(1)
def from_px4(params: dict, *, instance: int = 0, target_norm: float = G) -> TriaxialCalibration:
    """Inverse of :func:`to_px4`."""
    names = export.px4_names("accel", instance)
    return _from_offsets_scales(params, names["OFF"], names["SCALE"], "PX4", target_norm)


@keyword_only(1)
def to_ardupilot(cal: TriaxialCalibration, *, instance: int = 0) -> dict:
    """ArduPilot parameters ``INS_ACCOFFS_*`` (m/s²) and ``INS_ACCSCAL_*`` (``INS_ACC2…`` for IMU 2).

    ArduPilot corrects a reading as ``(raw − offset) · scale`` in the sensor
    frame, so ``offset = −b'_a`` and ``scale = s``. Names from
    :func:`mcsensors.export.ardupilot_names` (instances 0, 1, 2).

    Examples
    --------
    >>> cal = from_ardupilot({"INS_ACC2OFFS_X": 0.1, "INS_ACC2OFFS_Y": -0.2, "INS_ACC2OFFS_Z": 0.3,
    ...                       "INS_ACC2SCAL_X": 1.01, "INS_ACC2SCAL_Y": 1.0, "INS_ACC2SCAL_Z": 0.99},
    ...                      instance=1)
    >>> to_ardupilot(cal, instance=1)["INS_ACC2OFFS_Y"]
    -0.2
    """
    names = export.ardupilot_names("accel", instance)
    off, scl = export.offsets_scales(cal.T, cal.K, cal.b, "ArduPilot")
    return _interleave(names["OFFS"], off, names["SCAL"], scl)


@keyword_only(1)
def from_ardupilot(params: dict, *, instance: int = 0, target_norm: float = G) -> TriaxialCalibration:
    """The lecture's ``K_a``, ``b'_a`` from ArduPilot's ``INS_ACC*OFFS`` / ``INS_ACC*SCAL`` (inverse of :func:`to_ardupilot`).

    ``b'_a = −OFFS``, ``K_a = diag(SCAL)``, ``T_a = I``. ArduPilot (3.3 on) applies them in the
    sensor frame and only then rotates by ``AHRS_ORIENTATION``: undo that rotation before
    inverting logged body-frame readings.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> cal = from_ardupilot(datasets.load_ardupilot_pixhawk_dataflash().params, instance=1)   # real log
    >>> cal.b.round(3).tolist(), np.diag(cal.K).round(4).tolist()
    ([-0.06, 0.136, -1.278], [1.0114, 1.0061, 1.0051])
    """
    names = export.ardupilot_names("accel", instance)
    return _from_offsets_scales(params, names["OFFS"], names["SCAL"], "ArduPilot", target_norm)
