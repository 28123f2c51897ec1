"""mcsensors.gyroscope: error model, RK4 integration, Tedaldi calibration, start-up bias, simulation."""

import numpy as np
import pytest
from scipy.optimize._numdiff import approx_derivative
from scipy.spatial.transform import Rotation

from mcsensors import datasets, export, static, triaxial
from mcsensors import gyroscope as gy
from mcsensors.gyroscope import reference
from mcsensors.gyroscope.calibration import _gravity_directions, _Problem, _weighted_step_jacobians
from mcsensors.gyroscope.export import _calibration_from_params
from mcsensors.gyroscope.quaternions import (_qmatrix_soa, _qmul, _qmul_soa, _Scan, _segmented_scan,
                                             _step_jacobians, _step_quaternions)
from mcsensors.optimize import ConvergenceWarning
from mcsensors.results import MAX_REPR

TRUTH = np.array([0.004, -0.006, 0.003, 0.008, -0.005, 0.002, 1.02, 0.98, 1.01, 0.01, -0.02, 0.015])


@pytest.fixture(scope="module")
def session():
    return gy.simulate_session(gyro_params=TRUTH, n_poses=18, rng=np.random.default_rng(11))


@pytest.fixture(scope="module")
def xsens():
    rec = datasets.load_imu_tk_xsens()
    return rec, gy.calibrate_imu(rec.t, rec.acc, rec.gyro, **gy.IMU_TK_XSENS)


# ---- error model --------------------------------------------------------------------------

def test_full_misalignment_is_imu_tks_layout():
    p = np.r_[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 1, 1, 1, 0, 0, 0]
    T, K, b = gy.model_matrices(p, model="full")
    # imu_tk: [[1, -mis_yz, mis_zy], [mis_xz, 1, -mis_zx], [-mis_xy, mis_yx, 1]]
    np.testing.assert_allclose(T, [[1, -0.1, 0.2], [0.4, 1, -0.3], [-0.5, 0.6, 1]])


def test_lecture_misalignment_is_the_slides():
    T, _, _ = gy.model_matrices([0.1, 0.2, 0.3, 1, 1, 1, 0, 0, 0], model="lecture")
    np.testing.assert_allclose(T, triaxial.misalignment_matrix(0.1, 0.2, 0.3))


def test_h_g_known_answer_and_inverse():
    p = [0, 0, 0, 2.0, 1.0, 0.5, 1.0, 0.0, -1.0]
    np.testing.assert_allclose(gy.h_g(p, [[1.0, 2.0, 3.0]], model="lecture"), [[4.0, 2.0, 1.0]])
    assert gy.h_g(p, [1.0, 2.0, 3.0], model="lecture").shape == (3,)
    w = np.random.default_rng(0).normal(size=(20, 3))
    np.testing.assert_allclose(gy.h_g(TRUTH, gy.raw_from_rate(TRUTH, w)), w, atol=1e-12)


def test_imu_tk_conversion_round_trip():
    cal = _calibration_from_params(TRUTH)
    d = gy.to_imu_tk(cal)
    np.testing.assert_allclose(d["bias"], -TRUTH[9:])
    back = gy.from_imu_tk(**d)
    np.testing.assert_allclose(back.params, TRUTH, atol=1e-15)
    raw = np.random.default_rng(1).normal(size=(5, 3))
    T, K = np.asarray(back.T), np.asarray(back.K)
    np.testing.assert_allclose(back.apply(raw), (raw - d["bias"]) @ (T @ K).T)


# ---- integration --------------------------------------------------------------------------

def test_rk4_step_closed_form_equals_the_written_out_step():
    rng = np.random.default_rng(2)
    a, b = rng.normal(0, 3, (100, 3)), rng.normal(0, 3, (100, 3))
    h = rng.uniform(1e-3, 0.05, 100)
    q = rng.normal(size=(100, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    phi, _ = _step_quaternions(a, b, h)
    fused = _qmul(q, phi)
    fused /= np.linalg.norm(fused, axis=1, keepdims=True)
    np.testing.assert_allclose(fused, gy.quaternion_rk4_step(q, a, b, h), atol=1e-14)


def test_rk4_is_fourth_order_for_a_constant_rate():
    w = np.array([0.3, -1.2, 2.0])

    def err(dt):
        q = gy.quaternion_rk4_step([1.0, 0, 0, 0], w, w, dt)
        return np.abs(q - Rotation.from_rotvec(w * dt).as_quat()[[3, 0, 1, 2]]).max()

    assert err(0.01) < 1e-11
    assert 20 < err(0.1) / err(0.05) < 45          # local error O(dt⁵): halving dt divides it by 32


def test_integrate_matches_a_loop_of_steps_and_composes_with_R0():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.009, 0.011, 300))
    w = np.cumsum(rng.normal(0, 0.3, (300, 3)), axis=0)
    R = gy.integrate(t, w)
    q = np.array([1.0, 0, 0, 0])
    for k in range(299):
        q = gy.quaternion_rk4_step(q, w[k], w[k + 1], t[k + 1] - t[k])
    np.testing.assert_allclose(R[-1].as_quat()[[3, 0, 1, 2]] * np.sign(q[0] * R[-1].as_quat()[3]), q, atol=1e-12)
    R0 = Rotation.from_rotvec([0.1, 0.2, 0.3])
    np.testing.assert_allclose((gy.integrate(t, w, R0=R0.as_matrix())[-1]).as_matrix(), (R0 * R[-1]).as_matrix(),
                               atol=1e-12)


def test_integrate_constant_rate_about_z():
    t = np.arange(201) * 0.005
    R = gy.integrate(t, np.tile([0.0, 0.0, 1.0], (201, 1)))
    np.testing.assert_allclose(R[-1].as_rotvec(), [0, 0, 1.0], atol=1e-12)


@pytest.mark.parametrize("block", [2, 3, 16, 64])
def test_segmented_scan_equals_sequential_products(block):
    rng = np.random.default_rng(4)
    lengths = np.r_[1, rng.integers(1, 90, 25), 1, 200]
    sc = _Scan(lengths)
    phi = rng.normal(size=(4, lengths.sum()))
    ref = np.empty_like(phi)
    for s0, n in zip(sc.starts, lengths):
        q = phi[:, s0]
        ref[:, s0] = q
        for j in range(1, n):
            q = _qmul_soa(q, phi[:, s0 + j])
            ref[:, s0 + j] = q
    ref /= np.linalg.norm(ref, axis=0)
    np.testing.assert_allclose(_segmented_scan(phi, sc.first, block), ref, atol=1e-12)


# ---- calibration --------------------------------------------------------------------------

def test_step_jacobians_are_exact():
    rng = np.random.default_rng(5)
    a, b = rng.normal(0, 3, (30, 3)), rng.normal(0, 3, (30, 3))
    h = rng.uniform(0.005, 0.05, 30)
    phi, parts = _step_quaternions(a, b, h)
    Ga, Gb = _step_jacobians(a, b, h, phi, parts)

    def vec(aa, bb):
        inv = phi * [1, -1, -1, -1] / np.sum(phi ** 2, axis=1, keepdims=True)
        return _qmul(inv, _step_quaternions(aa, bb, h)[0])[:, 1:]

    for i in range(3):
        d = np.zeros(3)
        d[i] = 1e-6
        np.testing.assert_allclose((vec(a + d, b) - vec(a - d, b)) / 2e-6, Ga[:, :, i], atol=1e-8)
        np.testing.assert_allclose((vec(a, b + d) - vec(a, b - d)) / 2e-6, Gb[:, :, i], atol=1e-8)
    Ry = _qmatrix_soa(np.ascontiguousarray(rng.normal(size=(4, 30)) / 2), rows=False)
    Ry = Ry / 1.0
    A, B = _weighted_step_jacobians(a.T.copy(), b.T.copy(), h, phi.T.copy(),
                                       tuple(v.T.copy() if np.ndim(v) == 2 else v for v in parts),
                                       np.moveaxis(Ry, 0, 2).copy())
    np.testing.assert_allclose(np.moveaxis(A, 2, 0), Ry @ Ga, atol=1e-13)
    np.testing.assert_allclose(np.moveaxis(B, 2, 0), Ry @ Gb, atol=1e-13)


@pytest.mark.parametrize("model", ["full", "lecture", "diagonal"])
@pytest.mark.parametrize("refine", [False, True])
def test_problem_jacobian_matches_finite_differences(session, model, refine):
    names = gy.param_names(model)
    na = len(names) - 6
    p0 = np.r_[np.full(na, 0.01), 1.01, 0.99, 1.0, 0.01, -0.02, 0.015]
    free = np.ones(len(names), bool)
    free[-3:] = refine
    grav = _gravity_directions(session.acc_true, session.static_bounds, 100)
    prob = _Problem(session.t, session.gyro_raw, session.static_bounds, grav, model, free, p0)
    x = p0[free]
    np.testing.assert_allclose(prob.jacobian(x), approx_derivative(prob.residuals, x, method="3-point"),
                               atol=1e-8)


def test_recovers_exact_parameters_without_noise():
    s = gy.simulate_session(gyro_params=TRUTH, n_poses=15, gyro_noise_density=0.0, rng=np.random.default_rng(6))
    cal = gy.calibrate(s.t, s.gyro_raw, s.acc_true, s.static_bounds, bias=TRUTH[9:])
    np.testing.assert_allclose(cal.params, TRUTH, atol=2e-6)
    assert cal.rms < 1e-5


@pytest.mark.parametrize("seed", range(4))
def test_recovers_random_ground_truth_within_its_uncertainty(seed):
    rng = np.random.default_rng(100 + seed)
    truth = np.r_[rng.normal(0, 0.01, 6), rng.uniform(0.9, 1.1, 3), rng.normal(0, 0.02, 3)]
    s = gy.simulate_session(gyro_params=truth, n_poses=20, gyro_noise_density=3e-4, rng=rng)
    cal = gy.calibrate(s.t, s.gyro_raw, s.acc_true, s.static_bounds, t_init=20.0)
    err = np.abs(cal.params - truth)
    assert (err[:9] < 5 * cal.std[:9]).all(), (err / cal.std)
    assert (err[9:] < 6 * cal.std[9:] + 1e-5).all()
    assert cal.cost_after < 1e-3 * cal.cost_before
    np.testing.assert_allclose(cal.apply(s.gyro_raw[:5]), gy.h_g(cal.params, s.gyro_raw[:5]))


def test_refined_bias_and_minpack_agree(session):
    a = gy.calibrate(session.t, session.gyro_raw, session.acc_true, session.static_bounds, t_init=20.0,
                     refine_bias=True)
    b = gy.calibrate(session.t, session.gyro_raw, session.acc_true, session.static_bounds, t_init=20.0,
                     refine_bias=True, solver="minpack")
    np.testing.assert_allclose(a.params, b.params, rtol=1e-6, atol=1e-9)
    assert np.all(np.isfinite(a.std)) and (a.std[9:] > 0).all()
    assert np.abs(a.params[9:] - TRUTH[9:]).max() < 5 * a.std[9:].max()


def test_lecture_angles_are_observable_for_the_gyro():
    # The slides' experiment: T_g with angles of 0.1 rad, K_g = I, b'_g = 2e-4 (simulated here).
    truth = np.r_[0.1, 0.1, 0.1, 1.0, 1.0, 1.0, 2e-4, 2e-4, 2e-4]
    s = gy.simulate_session(gyro_params=truth, gyro_model="lecture", n_poses=15, gyro_noise_density=1e-4,
                            rng=np.random.default_rng(7))
    cal = gy.calibrate(s.t, s.gyro_raw, s.acc_true, s.static_bounds, model="lecture", t_init=20.0)
    assert np.abs(cal.params[:3] - 0.1).max() < 5 * cal.std[:3].max()
    assert cal.std[:3].max() < 1e-3


def test_calibrate_imu_on_a_simulated_session():
    acc_truth = np.r_[0.002, -0.003, 0.004, 1.01, 0.99, 1.02, 0.1, -0.05, 0.2]
    s = gy.simulate_session(acc_params=acc_truth, acc_model="triangular", gyro_params=TRUTH, n_poses=18,
                            rng=np.random.default_rng(8))
    res = gy.calibrate_imu(s.t, s.acc_raw, s.gyro_raw, g=9.8, t_init=20.0)
    assert len(res.intervals) >= 18
    np.testing.assert_allclose(res.acc.params, acc_truth, atol=5e-3)
    assert np.abs(res.gyro.params[:9] - TRUTH[:9]).max() < 5e-3
    a, w = res.apply(s.acc_raw[:3], s.gyro_raw[:3])
    assert a.shape == w.shape == (3, 3)


def test_xsens_recording_reproduces_the_imu_tk_configuration(xsens):
    rec, res = xsens
    assert res.intervals.k == 6 and len(res.intervals) == 38
    assert min(res.sum_costs, key=res.sum_costs.get) == 6
    g = res.gyro
    # Scale near 2.09e-4 rad/s per count (imu_tk's start 1/6258 = 1.60e-4 is 24 % low).
    np.testing.assert_allclose(np.diag(g.K), 2.094e-4, rtol=3e-3)
    # imu_tk's initial interval: samples 0 … the one nearest t0 + 50 s, inclusive (5002 here).
    assert static.initial_count(rec.t, 50.0) == 5002
    np.testing.assert_allclose(-g.b, rec.gyro[:5002].mean(axis=0))
    assert 0.6 < g.rms_before < 0.75 and g.rms < 0.01
    assert np.abs(g.params[:6]).max() < 0.06
    assert (g.std[:9] > 0).all() and (g.std[:6] < 3e-3).all()


def test_xsens_reproduces_imu_tks_own_output(xsens):
    # imu_tk itself (C++/Ceres, its demo on this recording): data/imu/imu_tk_xsens/imu_tk_reference.json.
    rec, res = xsens
    ref = reference.imu_tk_xsens_output()
    assert (res.intervals.k, len(res.intervals)) == (ref["k"], ref["intervals"])
    # Our sums of squares are Ceres's ½ Σ r² doubled, for every multiplier tried.
    assert set(res.sum_costs) == set(ref["acc_cost"])
    for k, c in ref["acc_cost"].items():
        assert res.sum_costs[k] == pytest.approx(2 * c, rel=1e-8)
    T, K, b = res.acc.T, res.acc.K, -res.acc.b
    np.testing.assert_allclose([-T[0, 1], T[0, 2], -T[1, 2]],
                               [ref["acc"][m] for m in ("mis_yz", "mis_zy", "mis_zx")], atol=1e-7)
    np.testing.assert_allclose(np.diag(K), ref["acc"]["scale"], rtol=1e-7)
    np.testing.assert_allclose(b, ref["acc"]["bias"], atol=1e-4)        # counts
    ours = gy.to_imu_tk(res.gyro)
    for m in ("mis_yz", "mis_zy", "mis_zx", "mis_xz", "mis_xy", "mis_yx"):
        assert ours[m] == pytest.approx(ref["gyro"][m], abs=1e-7), m
    np.testing.assert_allclose(ours["scale"], ref["gyro"]["scale"], rtol=1e-7)
    np.testing.assert_allclose(ours["bias"], ref["gyro"]["bias"], rtol=1e-12)
    # Both stop at the same minimum; ours is not higher (Ceres stops on its function tolerance).
    assert res.gyro.cost_after / 2 == pytest.approx(ref["gyro_cost"], rel=1e-5)
    assert res.gyro.cost_after / 2 <= ref["gyro_cost"] * (1 + 1e-9)


def test_xsens_gravity_drift_is_much_smaller_after_calibration(xsens):
    rec, res = xsens
    acc = res.acc.apply(rec.acc)
    nominal = gy.gravity_drift(rec.t, (rec.gyro - 32768.0) / 6258.0, acc, res.intervals)
    calibrated = gy.gravity_drift(rec.t, res.gyro.apply(rec.gyro), acc, res.intervals)
    # Over the first minute of poses the calibrated attitude stays within 3.5 degrees, the nominal
    # one is off by tens of degrees; later a pose-dependent bias (g-sensitivity) makes both drift.
    assert calibrated.angle[1:5].max() < np.deg2rad(3.5) and nominal.angle[1:5].min() > np.deg2rad(20)
    assert calibrated.angle[-1] < 0.25 * nominal.angle[-1]


def test_gravity_drift_grows_with_an_uncompensated_bias():
    s = gy.simulate_session(n_poses=4, gyro_noise_density=0.0, rng=np.random.default_rng(9))
    bias = np.array([0.0, 0.0, 1e-3])
    d = gy.gravity_drift(s.t, s.gyro_true + bias, s.acc_true, s.static_bounds)
    assert d.angle[0] == pytest.approx(0.0, abs=1e-6)
    assert d.angle[-1] > d.angle[1] > 0
    assert d.angle[-1] < 1e-3 * (d.t[-1] - d.t[0]) + 1e-6      # at most |b| t


# ---- bad input ----------------------------------------------------------------------------

def _args(s):
    return s.t, s.gyro_raw, s.acc_true, s.static_bounds


@pytest.mark.parametrize(("mutate", "match"), [
    (lambda t, w, a, b: (t[::-1], w, a, b), "strictly increasing"),
    (lambda t, w, a, b: (np.r_[t[:500], t[500:] + 1.0], w, a, b), "irregular"),
    (lambda t, w, a, b: (t, np.where(np.arange(len(w))[:, None] == 7, np.nan, w), a, b), "NaN"),
    (lambda t, w, a, b: (t, w.T, a, b), "shape"),
    (lambda t, w, a, b: (t[:-1], w, a, b), "must match"),
    (lambda t, w, a, b: (t, w, a[:-1], b), "same time stamps"),
    (lambda t, w, a, b: (t, w, a, b[:1]), "at least two"),
    (lambda t, w, a, b: (t, w, a, b[:, :1]), "shape"),
    (lambda t, w, a, b: (t, w, a, np.r_[b[:2], b[1:2] + [5, 5]]), "overlap"),
    (lambda t, w, a, b: (t, w, a, b + 10 ** 7), "0 <= start"),
    (lambda t, w, a, b: (t, w, np.tile(a[b[0, 0]], (len(a), 1)), b), "rotation between"),
])
def test_bad_input_raises_clearly(session, mutate, match):
    with pytest.raises(ValueError, match=match):
        gy.calibrate(*mutate(*_args(session)), t_init=20.0)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"model": "skew"}, "unknown gyroscope model"),
    ({"solver": "ceres"}, "unknown solver"),
    ({"t_init": 1e6}, "not shorter"),
    ({"t_init": 0.01}, "at least 10"),
    ({"bias": [1.0, 2.0]}, "three finite"),
    ({"x0": np.zeros(3)}, "x0 must have"),
    ({"scale0": 0.0}, "non-zero"),
    ({"gravity_samples": 0}, "gravity_samples"),
    ({"scale0": 1e3}, "start scale is wrong"),
])
def test_bad_options_raise_clearly(session, kwargs, match):
    kw = {"t_init": 20.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        gy.calibrate(*_args(session), **kw)


def test_moving_start_period_is_refused(session):
    b = session.static_bounds.copy()
    b[0, 0] = b[0, 1] - 150            # the first interval starts long after the start period began
    with pytest.raises(ValueError, match="not still at the start"):
        gy.calibrate(session.t, session.gyro_raw, session.acc_true, b, t_init=20.0)


def test_rotations_about_one_axis_cannot_determine_everything():
    # Poses that differ only by rotations about the body x axis leave the other scales unobservable.
    rng = np.random.default_rng(12)
    n_init, n_still, n_move = 500, 200, 100
    angles = np.r_[0.0, np.cumsum(rng.choice([-1.0, 1.0], 12) * rng.uniform(0.6, 1.4, 12))]
    ang = [np.full(n_init, angles[0])]
    for a0, a1 in zip(angles[:-1], angles[1:]):
        s = np.linspace(0, 1, n_move + 2)[1:-1]
        ang += [a0 + (a1 - a0) * s * s * (3 - 2 * s), np.full(n_still, a1)]
    ang = np.concatenate(ang)
    t = np.arange(len(ang)) * 0.01
    R = Rotation.from_rotvec(np.c_[ang, 0 * ang, 0 * ang]) * Rotation.from_rotvec([0.3, 0.2, 0.0])
    acc = R.inv().apply([0, 0, -9.8])
    w = np.c_[np.gradient(ang, t), 0 * ang, 0 * ang]
    w = Rotation.from_rotvec([0.3, 0.2, 0.0]).inv().apply(w) + 1e-4 * rng.standard_normal((len(t), 3))
    still = np.r_[np.ones(n_init, bool), *[np.r_[np.zeros(n_move, bool), np.ones(n_still, bool)]
                                           for _ in range(12)]]
    edges = np.diff(np.r_[0, still.astype(int), 0])
    b = np.c_[np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)] + [[5, -5]]
    with pytest.raises(ValueError, match="do not determine"), pytest.warns(ConvergenceWarning):
        gy.calibrate(t, w, acc, b, t_init=4.0)


def test_calibrate_imu_bad_input(session):
    with pytest.raises(ValueError, match="k_rule"):
        gy.calibrate_imu(session.t, session.acc_raw, session.gyro_raw, g=9.81, k_rule="median")
    with pytest.raises(ValueError, match="share time stamps"):
        gy.calibrate_imu(session.t, session.acc_raw, session.gyro_raw[:-1], g=9.81)
    with pytest.raises(ValueError, match="static intervals"):
        gy.calibrate_imu(session.t, session.acc_raw, session.gyro_raw, g=9.81, t_init=20.0, min_intervals=200)


# ---- start-up bias ------------------------------------------------------------------------

def test_startup_bias_converges_at_rest():
    rng = np.random.default_rng(13)
    t = np.arange(4000) * 0.004
    truth = np.array([0.01, -0.02, 0.005])
    b = gy.startup_bias(t, truth + 2e-3 * rng.standard_normal((4000, 3)))
    assert b.converged and b.rounds == 2 and not b.rejected
    np.testing.assert_allclose(b.bias, truth, atol=5e-4)


def test_startup_bias_rejects_rounds_while_the_vehicle_moves():
    rng = np.random.default_rng(14)
    n = 5000
    t = np.arange(n) * 0.004
    gyro = 0.01 + 2e-3 * rng.standard_normal((n, 3))
    acc = np.tile([0.0, 0.0, -9.8], (n, 1)) + 0.02 * rng.standard_normal((n, 3))
    turning = t < 4.0                                      # carried, turning steadily at 5 °/s about x
    rate = np.deg2rad(5.0)
    gyro[turning, 0] += rate
    roll = np.where(turning, rate * t, rate * 4.0)
    acc[:, 1] = 9.8 * np.sin(roll) + 0.02 * rng.standard_normal(n)
    acc[:, 2] = -9.8 * np.cos(roll)
    b = gy.startup_bias(t, gyro, acc)
    assert b.converged and len(b.rejected) >= 6 and b.t_end > 4.0
    np.testing.assert_allclose(b.bias, 0.01, atol=5e-4)
    # Without the accelerometer the steady turn looks like a bias: the averages agree at once.
    fooled = gy.startup_bias(t, gyro)
    assert fooled.converged and fooled.t_end < 4.0
    assert fooled.bias[0] == pytest.approx(0.01 + rate, abs=5e-4)


def test_startup_bias_reports_no_convergence():
    rng = np.random.default_rng(15)
    t = np.arange(3000) * 0.004
    b = gy.startup_bias(t, 0.05 * rng.standard_normal((3000, 3)), max_rounds=6)
    assert not b.converged and b.rounds == 6 and "no two" in b.message


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"round_duration": 0.0}, "round_duration"),
    ({"round_duration": 0.004}, "fewer than two"),
    ({"round_duration": 100.0}, "at least two"),
    ({"tolerance": -1.0}, "tolerance"),
])
def test_startup_bias_bad_input(kwargs, match):
    t = np.arange(1000) * 0.004
    with pytest.raises(ValueError, match=match):
        gy.startup_bias(t, np.zeros((1000, 3)), **kwargs)


# ---- measurement model and simulation -----------------------------------------------------

def test_measurement_model_bias_random_walk():
    rng = np.random.default_rng(16)
    finals = np.array([gy.measure(np.zeros((1001, 3)), 0.01, noise_density=0.0, bias_density=1e-3,
                                  rng=rng).bias[-1] for _ in range(400)])
    assert finals.var() == pytest.approx(1e-6 * 10.0, rel=0.15)       # Var b(t) = K² t
    m = gy.measure(np.ones((50_000, 3)), 0.01, noise_density=0.01, bias_density=0.0, rng=rng)
    assert m.omega_m.std(axis=0) == pytest.approx(0.1, rel=0.02)


def test_simulated_session_is_consistent(session):
    s = session
    for a, e in s.static_bounds:
        assert s.static[a:e].all()
        assert np.abs(s.gyro_true[a:e]).max() < 1e-12
    R = gy.integrate(s.t, s.gyro_true, R0=s.R[0])
    ang = (Rotation.from_matrix(s.R).inv() * R).magnitude()
    inside = np.zeros(len(s.t), bool)
    for a, e in s.static_bounds:
        inside[a:e] = True
    # RK4 on forward-difference rates lags by half a sample during a move, exact again at rest.
    assert ang[inside].max() < 1e-6 and ang.max() < 0.05


def test_simulate_session_needs_params_for_other_models():
    with pytest.raises(ValueError, match="gyro_params"):
        gy.simulate_session(gyro_model="lecture", rng=np.random.default_rng(0))


def test_static_intervals_object_is_accepted(session):
    found = static.static_intervals(session.t, session.acc_raw, t_init=20.0, g=9.8)
    cal = gy.calibrate(session.t, session.gyro_raw, session.acc_true, found, t_init=20.0)
    assert cal.residuals.shape == (len(found) - 1, 3)


# ---- one shape for every calibration (issue 20) -------------------------------------------

def test_gyro_calibration_is_a_fit_result(session):
    cal = gy.calibrate(*_args(session), t_init=20.0)
    assert cal.converged and cal.passed and cal.message == ""
    assert cal.names == gy.param_names("full")
    # Singular values of the column-normalised Jacobian, as every other fit.
    assert cal.singular_values[0] >= cal.singular_values[-1] > 0
    assert 1.0 <= cal.condition < 1e3
    np.testing.assert_allclose(cal.A, cal.T @ cal.K)
    r = repr(cal)
    assert len(r) <= MAX_REPR and r.startswith("GyroCalibration(model='full', 12 params, rms=") and "rad" in r


def test_gyro_calibration_saves_and_loads(session):
    import json
    cal = gy.calibrate(*_args(session), t_init=20.0)
    d = json.loads(json.dumps(cal.to_dict()))          # strict JSON
    back = gy.GyroCalibration.from_dict(d)
    assert back.model == "full" and back.names == cal.names and back.converged
    np.testing.assert_array_equal(back.params, cal.params)
    np.testing.assert_array_equal(back.std[:9], cal.std[:9])
    raw = session.gyro_raw[:7]
    np.testing.assert_array_equal(back.apply(raw), cal.apply(raw))
    with pytest.raises(ValueError, match="holds a 'ImuCalibration', not a GyroCalibration"):
        gy.GyroCalibration.from_dict({**d, "type": "ImuCalibration"})


def test_gyro_fit_that_does_not_converge_warns(session, monkeypatch):
    import functools

    from mcsensors import optimize
    monkeypatch.setattr(optimize, "levenberg_marquardt", functools.partial(optimize.levenberg_marquardt, max_iter=1))
    with pytest.warns(ConvergenceWarning, match="the gyroscope fit"):
        cal = gy.calibrate(*_args(session), t_init=20.0)
    assert not cal.converged and not cal.passed and "did not converge" in cal.message
    assert "NOT converged" in repr(cal)


def test_imu_calibration_saves_and_loads(xsens):
    import json
    rec, res = xsens
    assert res.converged
    assert len(repr(res)) <= MAX_REPR
    back = gy.ImuCalibration.from_dict(json.loads(json.dumps(res.to_dict())))
    assert back.k_rule == "sum" and back.intervals is None
    a0, w0 = res.apply(rec.acc[:5], rec.gyro[:5])
    a1, w1 = back.apply(rec.acc[:5], rec.gyro[:5])
    np.testing.assert_allclose(a1, a0, rtol=1e-12)
    np.testing.assert_array_equal(w1, w0)
    with pytest.raises(ValueError, match="'acc' and 'gyro'"):
        gy.ImuCalibration.from_dict({"acc": {}})


def test_containers_have_a_short_repr(session):
    b = gy.startup_bias(session.t[:2000], session.gyro_true[:2000])
    d = gy.gravity_drift(session.t, session.gyro_true, session.acc_true, session.static_bounds)
    m = gy.measure(np.zeros((100, 3)), 0.01, rng=np.random.default_rng(0))
    for obj in (b, d, m, session):
        assert len(repr(obj)) <= MAX_REPR, type(obj).__name__


def test_model_is_inferred_from_the_number_of_parameters():
    raw = np.random.default_rng(3).normal(size=(4, 3))
    for model in ("full", "lecture", "diagonal"):
        p = TRUTH[-len(gy.param_names(model)):]
        np.testing.assert_array_equal(gy.h_g(p, raw), gy.h_g(p, raw, model=model))
    with pytest.raises(ValueError, match="6 .diagonal., 9 .lecture. or 12 .full."):
        gy.model_matrices(np.zeros(7))


def test_imu_tk_reference_is_a_data_file_with_provenance():
    ref = reference.imu_tk_xsens_output()
    assert set(ref) == {"acc", "gyro", "k", "intervals", "acc_cost", "gyro_cost", "run"}
    assert set(ref["run"]) == {"seconds", "peak_rss_mb"} and sorted(ref["acc_cost"]) == list(range(2, 11))
    source = datasets.path("imu", "imu_tk_xsens", "SOURCE.md").read_text(encoding="utf-8")
    assert "imu_tk_reference.json" in source and "g++ 12" in source and "Ceres 2.1" in source


# ---- exports ------------------------------------------------------------------------------

def _rad_s_calibration(b):
    return _calibration_from_params(np.r_[1.0, 1.0, 1.0, b], model="diagonal")


@pytest.mark.parametrize("instance", [0, 1, 2])
def test_px4_and_ardupilot_round_trip(instance):
    cal = _rad_s_calibration([-0.01, 0.02, -0.005])
    px4 = gy.to_px4(cal, instance=instance)
    assert list(px4) == export.px4_names("gyro", instance)["OFF"]
    assert list(px4.values()) == [0.01, -0.02, 0.005]            # PX4 corrects raw − OFF: OFF = −b'
    np.testing.assert_array_equal(gy.from_px4(px4, instance=instance).b, cal.b)
    ap = gy.to_ardupilot(cal, instance=instance)
    assert list(ap) == export.ardupilot_names("gyro", instance)["OFFS"]
    np.testing.assert_array_equal(gy.from_ardupilot(ap, instance=instance).b, cal.b)
    raw = np.random.default_rng(0).normal(size=(5, 3))
    np.testing.assert_allclose(cal.apply(raw), raw - np.array(list(px4.values())), atol=1e-15)


def test_exports_use_the_documented_names():
    cal = _rad_s_calibration([0.0, 0.0, 0.0])
    assert "CAL_GYRO0_XOFF" in gy.to_px4(cal)
    assert "INS_GYROFFS_X" in gy.to_ardupilot(cal)
    assert "INS_GYR2OFFS_X" in gy.to_ardupilot(cal, instance=1)


def test_startup_bias_exports_its_bias():
    rng = np.random.default_rng(13)
    t = np.arange(4000) * 0.004
    b = gy.startup_bias(t, [0.01, -0.02, 0.005] + 2e-3 * rng.standard_normal((4000, 3)))
    px4 = gy.to_px4(b)
    np.testing.assert_array_equal(list(px4.values()), b.bias)   # a flight stack's offset is the reading at rest
    np.testing.assert_array_equal(list(gy.to_ardupilot(b, instance=2).values()), b.bias)
    np.testing.assert_array_equal(gy.from_px4(px4).b, -b.bias)


def test_exports_refuse_misalignment_and_scales(session):
    counts = _calibration_from_params(np.r_[np.full(3, 1 / 6258.0), 0.0, 0.0, 0.0], model="diagonal")
    for to in (gy.to_px4, gy.to_ardupilot):
        with pytest.raises(ValueError, match="offsets only .* model='diagonal' and raw in rad/s"):
            to(counts)
        with pytest.raises(ValueError, match="offsets only"):
            to(_calibration_from_params(TRUTH))
    with pytest.raises(ValueError, match="PX4 has gyroscope instances 0, 1, 2 and 3"):
        gy.to_px4(_rad_s_calibration(np.zeros(3)), instance=4)
    with pytest.raises(TypeError, match="GyroCalibration or a StartupBias"):
        gy.to_px4({"b": 1})


# ---- old spellings (one release, DeprecationWarning) --------------------------------------

def test_old_spellings_warn_and_still_work(session):
    cal = _calibration_from_params(TRUTH)
    with pytest.warns(DeprecationWarning, match="mcsensors: GyroCalibration.param_names .* use GyroCalibration.names"):
        assert cal.param_names == gy.param_names("full")
    with pytest.warns(DeprecationWarning, match="mcsensors: mcsensors.gyroscope.IMU_TK_XSENS_OUTPUT"):
        old = gy.IMU_TK_XSENS_OUTPUT
    ref = reference.imu_tk_xsens_output()
    assert old["seconds"] == ref["run"]["seconds"] and old["peak_rss_mb"] == ref["run"]["peak_rss_mb"]
    assert old["gyro"] == ref["gyro"] and "run" not in old
    with pytest.warns(DeprecationWarning, match=r"model_matrices\(params, 'lecture'\)"):
        T, _, _ = gy.model_matrices([0.1, 0.2, 0.3, 1, 1, 1, 0, 0, 0], "lecture")
    np.testing.assert_allclose(T, triaxial.misalignment_matrix(0.1, 0.2, 0.3))
    with pytest.warns(DeprecationWarning, match=r"use h_g\(params, raw, model='full'\)"):
        gy.h_g(TRUTH, np.zeros(3), "full")
    with pytest.warns(DeprecationWarning, match="from_imu_tk"):
        back = gy.from_imu_tk(*gy.to_imu_tk(cal).values())
    np.testing.assert_allclose(back.params, TRUTH, atol=1e-15)
    with pytest.warns(DeprecationWarning, match="to_px4"):
        gy.to_px4(_rad_s_calibration(np.zeros(3)), 1)
    b = gy.startup_bias(session.t[:2000], session.gyro_true[:2000])
    with pytest.warns(DeprecationWarning, match="StartupBias.reason .* use StartupBias.message"):
        assert b.reason == b.message


def test_old_positional_options_warn():
    with pytest.warns(DeprecationWarning, match=r"use simulate_session\(acc_params=None, gyro_params="):
        s = gy.simulate_session(None, TRUTH, 3, rng=np.random.default_rng(0))
    assert len(s.static_bounds) == 4
    # calibrate_imu(t, acc, gyro, g, t_init): both options keyword-only now; the old call gives the old answer.
    s = gy.simulate_session(gyro_params=TRUTH, n_poses=14, rng=np.random.default_rng(3))
    with pytest.warns(DeprecationWarning, match=r"use calibrate_imu\(t, acc_raw, gyro_raw, g=9.8, t_init=20.0\)"):
        old = gy.calibrate_imu(s.t, s.acc_raw, s.gyro_raw, 9.8, 20.0)
    new = gy.calibrate_imu(s.t, s.acc_raw, s.gyro_raw, g=9.8, t_init=20.0)
    np.testing.assert_array_equal(old.gyro.params, new.gyro.params)
