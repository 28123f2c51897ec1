"""Plausible wrong answers for 02_gyroscope."""

_QUAT_MUL = '''
def quat_mul(p, q):
    pw, pv = p[0], np.asarray(p[1:], dtype=float)
    qw, qv = q[0], np.asarray(q[1:], dtype=float)
    return np.r_[pw * qw - pv @ qv, pw * qv + qw * pv + np.cross(pv, qv)]
'''

WRONG = {
    # Wrong quaternion order: the rate multiplied on the left, (0, ω) ⊗ q, as for earth-frame rates.
    # Right from the identity (the visible test), wrong for any other attitude.
    "quaternion_order": {
        "02-t1-answer": _QUAT_MUL + '''

def rk4_step(q, omega0, omega1, dt):
    q = np.asarray(q, dtype=float)
    w0 = np.asarray(omega0, dtype=float)
    w1 = np.asarray(omega1, dtype=float)
    wm = 0.5 * (w0 + w1)

    def f(quat, w):
        return 0.5 * quat_mul(np.r_[0.0, w], quat)

    k1 = f(q, w0)
    k2 = f(q + 0.5 * dt * k1, wm)
    k3 = f(q + 0.5 * dt * k2, wm)
    k4 = f(q + dt * k3, w1)
    out = q + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out / np.linalg.norm(out)
''',
    },
    # Scipy's quaternions are scalar *last*; passing the scalar-first q straight to Rotation.from_quat.
    "scalar_last_confusion": {
        "02-t3-answer": '''
def predict_gravity(t, raw, scale, offset, f0):
    omega = (np.asarray(raw, dtype=float) + np.asarray(offset, dtype=float)) * np.asarray(scale, dtype=float)
    q = integrate(t, omega)
    R = Rotation.from_quat(np.asarray(q)).as_matrix()
    f0 = np.asarray(f0, dtype=float)
    u = R.T @ f0
    return u / np.linalg.norm(u)


_still3 = t3 < t3[0] + 2.0
offset3 = -raw3[_still3].mean(axis=0)
g_pred = predict_gravity(t3, raw3, SCALE, offset3, acc3[_still3].mean(axis=0))
''',
    },
    # Bias sign: the offset subtracted (imu_tk's b) although the lecture's b'_g is added, and estimated as +mean.
    "bias_sign": {
        "02-t3-answer": '''
def predict_gravity(t, raw, scale, offset, f0):
    omega = (np.asarray(raw, dtype=float) - np.asarray(offset, dtype=float)) * np.asarray(scale, dtype=float)
    q = integrate(t, omega)
    R = Rotation.from_quat(np.asarray(q)[[1, 2, 3, 0]]).as_matrix()
    f0 = np.asarray(f0, dtype=float)
    u = R.T @ f0
    return u / np.linalg.norm(u)


_still3 = t3 < t3[0] + 2.0
offset3 = raw3[_still3].mean(axis=0)
g_pred = predict_gravity(t3, raw3, SCALE, offset3, acc3[_still3].mean(axis=0))
''',
    },
    # R f0 instead of Rᵀ f0: the earth vector turned with the body instead of against it.
    "rotation_not_transposed": {
        "02-t3-answer": '''
def predict_gravity(t, raw, scale, offset, f0):
    omega = (np.asarray(raw, dtype=float) + np.asarray(offset, dtype=float)) * np.asarray(scale, dtype=float)
    q = integrate(t, omega)
    R = Rotation.from_quat(np.asarray(q)[[1, 2, 3, 0]]).as_matrix()
    f0 = np.asarray(f0, dtype=float)
    u = R @ f0
    return u / np.linalg.norm(u)


_still3 = t3 < t3[0] + 2.0
offset3 = -raw3[_still3].mean(axis=0)
g_pred = predict_gravity(t3, raw3, SCALE, offset3, acc3[_still3].mean(axis=0))
''',
    },
    # Non-overlapping clusters: a valid Allan deviation, but not the overlapping estimator asked for.
    "non_overlapping_allan": {
        "02-t7-answer": '''
from scipy.optimize import nnls


def allan_deviation(x, dt, m):
    x = np.asarray(x, dtype=float)
    out = []
    for mi in np.asarray(m, dtype=int):
        n = len(x) // mi
        means = x[:n * mi].reshape(n, mi).mean(axis=1)
        out.append(np.sqrt(0.5 * np.mean(np.diff(means) ** 2)))
    return np.array(out)


def identify(taus, adev):
    taus = np.asarray(taus, dtype=float)
    adev = np.asarray(adev, dtype=float)
    w = np.sqrt(taus.min() / taus)
    A = np.c_[1 / taus, np.full_like(taus, 2 * np.log(2) / np.pi), taus / 3] / adev[:, None] ** 2
    coef, _ = nnls(A * w[:, None], w)
    return tuple(np.sqrt(coef))


adev7 = allan_deviation(still, dt7, m7)
N_hat, B_hat, K_hat = identify(m7 * dt7, adev7)
''',
    },
    # Reading the floor as B itself (forgetting the factor 0.664 of the flicker floor), lines for N and K.
    "floor_is_B": {
        "02-t7-answer": '''
def allan_deviation(x, dt, m):
    x = np.asarray(x, dtype=float)
    theta = np.r_[0.0, np.cumsum(x - x.mean())] * dt
    out = []
    for mi in np.asarray(m, dtype=int):
        d = theta[2 * mi:] - 2 * theta[mi:-mi] + theta[:-2 * mi]
        out.append(np.sqrt(np.mean(d ** 2) / (2 * (mi * dt) ** 2)))
    return np.array(out)


def identify(taus, adev):
    taus = np.asarray(taus, dtype=float)
    adev = np.asarray(adev, dtype=float)
    N = adev[np.argmin(abs(taus - 1.0))] * np.sqrt(taus[np.argmin(abs(taus - 1.0))])
    B = adev.min()
    K = adev[-1] * np.sqrt(3 / taus[-1])
    return N, B, K


adev7 = allan_deviation(still, dt7, m7)
N_hat, B_hat, K_hat = identify(m7 * dt7, adev7)
''',
    },
    # The rate integrated in the wrong frame: the step matrix of (0, ω) ⊗ q (reference-frame rates) instead of
    # q ⊗ (0, ω). Shapes are right and LM still converges, to other parameters.
    "rate_in_reference_frame": {
        "02-t8-answer": '''from scipy.optimize import least_squares


def step_matrices(omega0, omega1, h):
    def A(w):
        x, y, z = 0.5 * w[:, 0], 0.5 * w[:, 1], 0.5 * w[:, 2]
        o = np.zeros_like(x)
        return np.stack([np.stack([o, -x, -y, -z], -1), np.stack([x, o, -z, y], -1),
                         np.stack([y, z, o, -x], -1), np.stack([z, -y, x, o], -1)], -2)

    h = np.asarray(h, dtype=float)[:, None, None]
    w0, w1 = np.asarray(omega0, dtype=float), np.asarray(omega1, dtype=float)
    A0, Am, A1 = A(w0), A(0.5 * (w0 + w1)), A(w1)
    I = np.eye(4)
    K1 = A0
    K2 = Am @ (I + 0.5 * h * K1)
    K3 = Am @ (I + 0.5 * h * K2)
    K4 = A1 @ (I + h * K3)
    return I + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4)


def gyro_residuals(theta, t, raw, bounds, gravity, bias):
    g = np.asarray(theta, dtype=float)
    T = np.array([[1, -g[0], g[1]], [g[3], 1, -g[2]], [-g[4], g[5], 1]])
    omega = (np.asarray(raw, dtype=float) + bias) @ (T @ np.diag(g[6:9])).T
    t = np.asarray(t, dtype=float)
    gravity = np.asarray(gravity, dtype=float)
    out = []
    for p in range(len(bounds) - 1):
        j0, j1 = bounds[p][1] - 1, bounds[p + 1][0] - 1
        M = step_matrices(omega[j0:j1], omega[j0 + 1:j1 + 1], np.diff(t[j0:j1 + 1]))
        while len(M) > 1:                       # later steps on the left, pairwise
            if len(M) % 2:
                M = np.concatenate([M, np.eye(4)[None]])
            M = M[1::2] @ M[0::2]
        q = M[0][:, 0] / np.linalg.norm(M[0][:, 0])          # from the identity
        R = Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix()
        out.append(R.T @ gravity[p] - gravity[p + 1])
    return np.concatenate(out)


def calibrate_gyro(t, raw, bounds, gravity, bias, scale0):
    x0 = np.r_[np.zeros(6), np.full(3, scale0)]
    sol = least_squares(gyro_residuals, x0, args=(t, raw, bounds, gravity, bias), method="lm", x_scale="jac")
    return sol.x


theta8 = calibrate_gyro(t8, gyro8, bounds8, u8, bias8, SCALE8)
''',
    },
}
