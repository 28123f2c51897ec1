"""mcsensors.accelerometer and the shared three-axis model (triaxial)."""

import warnings

import numpy as np
import pytest

from mcsensors import accelerometer as acc
from mcsensors import triaxial


def test_h_a_known_answer():
    # T = I, K = diag(2, 1, 0.5), b' = (1, 0, -1): a_m = K (a' + b')
    theta = [0, 0, 0, 2.0, 1.0, 0.5, 1.0, 0.0, -1.0]
    out = acc.h_a(theta, [[1.0, 2.0, 3.0]], model="lecture")
    np.testing.assert_allclose(out, [[4.0, 2.0, 1.0]])


def test_misalignment_matrix_is_the_lectures():
    T = triaxial.misalignment_matrix(0.1, 0.2, 0.3)
    np.testing.assert_allclose(T, [[1, 0.1, -0.2], [-0.1, 1, 0.3], [0.2, -0.3, 1]])


def test_h_a_single_sample_keeps_shape():
    assert acc.h_a([1, 1, 1, 0, 0, 0], [0.0, 0.0, -9.8], model="diagonal").shape == (3,)


def test_apply_inverts_the_simulator():
    rng = np.random.default_rng(1)
    truth = [0.01, -0.02, 0.015, 1.02, 0.98, 1.01, 0.1, -0.2, 0.05]
    raw = acc.simulate_static_poses(truth, n_poses=8, samples_per_pose=3, noise_std=0.0,
                                    model="lecture", rng=rng)
    np.testing.assert_allclose(np.linalg.norm(acc.h_a(truth, raw), axis=1), 9.8, rtol=1e-12)


def test_analytic_jacobian_matches_finite_differences():
    from scipy.optimize._numdiff import approx_derivative

    rng = np.random.default_rng(2)
    x = rng.normal(0, 9.8, (25, 3))
    for model, p in [("lecture", [0.02, -0.01, 0.03, 1.1, 0.9, 1.05, 0.2, -0.1, 0.3]),
                     ("diagonal", [1.1, 0.9, 1.05, 0.2, -0.1, 0.3])]:
        p = np.asarray(p)
        num = approx_derivative(lambda q: triaxial._norm_residuals(q, x, model, 9.8), p)
        np.testing.assert_allclose(triaxial._norm_jacobian(p, x, model, 9.8), num, atol=1e-7)


@pytest.mark.parametrize("seed", range(5))
def test_recovers_random_ground_truth(seed):
    rng = np.random.default_rng(seed)
    truth = np.r_[rng.uniform(0.9, 1.1, 3), rng.normal(0, 0.3, 3)]
    raw = acc.simulate_static_poses(truth, n_poses=20, samples_per_pose=50, noise_std=0.01,
                                    model="diagonal", rng=rng)
    cal = acc.calibrate(raw)
    err = np.abs(cal.params - truth)
    assert (err < 6 * cal.std + 1e-6).all(), (err, cal.std)
    assert cal.cost_after < 1e-2 * cal.cost_before
    assert np.abs(np.linalg.norm(cal.apply(raw), axis=1) - 9.8).max() < 0.1


def test_result_matrices_agree_with_params():
    rng = np.random.default_rng(3)
    raw = acc.simulate_static_poses([1.05, 0.95, 1.0, 0.1, 0.2, -0.3], n_poses=12, samples_per_pose=10,
                                    noise_std=0.01, rng=rng)
    cal = acc.calibrate(raw)
    np.testing.assert_allclose(np.diag(cal.K), cal.params[:3])
    np.testing.assert_allclose(cal.b, cal.params[3:])
    np.testing.assert_allclose(cal.T, np.eye(3))
    np.testing.assert_allclose(cal.apply(raw), acc.h_a(cal.params, raw, model="diagonal"))
    assert cal.residuals.shape == (len(raw),)
    assert cal.cost_after == pytest.approx(np.sum(cal.residuals ** 2))
    assert "s_x" in cal.as_table()


def test_g_one_rescales_scales_only():
    rng = np.random.default_rng(4)
    raw = acc.simulate_static_poses([1.02, 0.99, 1.01, 0.1, -0.1, 0.2], n_poses=15, samples_per_pose=20,
                                    noise_std=0.005, rng=rng)
    c98, c1 = acc.calibrate(raw, g=9.8), acc.calibrate(raw, g=1.0)
    np.testing.assert_allclose(c1.params[:3] * 9.8, c98.params[:3], rtol=1e-6)
    np.testing.assert_allclose(c1.b, c98.b, atol=1e-6)


def test_lecture_model_warns_that_angles_are_unobservable_at_identity():
    rng = np.random.default_rng(5)
    raw = acc.simulate_static_poses([1.0, 1.0, 1.0, 0.1, 0.0, -0.1], n_poses=12, samples_per_pose=20,
                                    noise_std=0.01, rng=rng)
    with pytest.warns(triaxial.UnobservableWarning, match="dpsi, dtheta, dphi"):
        cal = acc.calibrate(raw, model="lecture")
    assert cal.rank == 6
    assert cal.unobservable == ("dpsi", "dtheta", "dphi")
    assert np.isinf(cal.std[:3]).all() and np.isfinite(cal.std[3:]).all()


def test_diagonal_model_does_not_warn():
    rng = np.random.default_rng(6)
    raw = acc.simulate_static_poses([1.0, 1.0, 1.0, 0.1, 0.0, -0.1], n_poses=12, samples_per_pose=20,
                                    noise_std=0.01, rng=rng)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert acc.calibrate(raw).rank == 6


@pytest.mark.parametrize(("samples", "match"), [
    (np.zeros((10, 2)), r"shape \(N, 3\)"),
    (np.zeros((3, 12)), "transpose"),
    (np.full((20, 3), np.nan), "NaN or inf"),
    (np.ones((4, 3)), "at least 6"),
])
def test_bad_shapes_and_values(samples, match):
    with pytest.raises(ValueError, match=match):
        acc.calibrate(samples)


def test_one_orientation_is_refused():
    rng = np.random.default_rng(7)
    raw = acc.simulate_static_poses([1, 1, 1, 0, 0, 0], n_poses=1, samples_per_pose=100,
                                    noise_std=0.01, rng=rng)
    with pytest.raises(ValueError, match="distinct orientation"):
        acc.calibrate(raw)


def test_rotation_about_one_axis_is_refused():
    # Gravity always at the same angle to z: the z scale and offset cannot be separated.
    phi = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    dirs = np.c_[np.cos(phi), np.sin(phi), np.full_like(phi, 0.3)]
    raw = acc.simulate_static_poses([1, 1, 1, 0, 0, 0], n_poses=24, samples_per_pose=5, noise_std=0.01,
                                    directions=dirs, rng=np.random.default_rng(8))
    with pytest.raises(ValueError, match="axis z"):
        acc.calibrate(raw)


def test_unknown_model_and_bad_x0():
    raw = acc.simulate_static_poses([1, 1, 1, 0, 0, 0], rng=np.random.default_rng(9))
    with pytest.raises(ValueError, match="unknown model"):
        acc.calibrate(raw, model="full")
    with pytest.raises(ValueError, match="x0 must have 6"):
        acc.calibrate(raw, x0=[1, 1, 1])
    with pytest.raises(ValueError, match="positive"):
        acc.calibrate(raw, g=-9.8)


def test_simulator_needs_a_generator():
    with pytest.raises(ValueError, match="Generator"):
        acc.simulate_static_poses([1, 1, 1, 0, 0, 0], rng=42)


# ---- issue 3: triangular model, bounds, measurement model, conversions --------------------

def test_triangular_model_recovers_misalignment():
    rng = np.random.default_rng(11)
    truth = np.r_[0.004, -0.009, 0.02, 1.02, 0.98, 1.01, 0.1, -0.2, 0.05]
    raw = acc.simulate_static_poses(truth, n_poses=30, samples_per_pose=50, noise_std=0.005,
                                    model="triangular", rng=rng)
    cal = acc.calibrate(raw, model="triangular")
    assert cal.rank == 9 and cal.unobservable == ()
    assert (np.abs(cal.params - truth) < 6 * cal.std).all()
    assert np.isfinite(cal.correlation).all()
    np.testing.assert_allclose(np.diag(cal.correlation), 1.0)


def test_default_start_handles_raw_counts():
    # An ideal sensor read in ADC counts: offset -32768, 1/400 m/s² per count.
    rng = np.random.default_rng(12)
    truth = [1 / 400, 1 / 410, 1 / 395, -32768.0, -32700.0, -32900.0]
    raw = acc.simulate_static_poses(truth, n_poses=15, samples_per_pose=20, noise_std=2.0, rng=rng)
    cal = acc.calibrate(raw)
    np.testing.assert_allclose(cal.params[3:], truth[3:], atol=5.0)
    assert cal.rms < 0.05


def test_saturated_samples_are_refused():
    raw = acc.simulate_static_poses([1, 1, 1, 0, 0, 0], rng=np.random.default_rng(13))
    raw[5, 0] = 16 * 9.8
    with pytest.raises(ValueError, match="full scale"):
        acc.calibrate(raw, saturation=16 * 9.8)


def test_cramer_rao_bound_is_attained_by_monte_carlo():
    directions = acc.random_directions(12, rng=np.random.default_rng(14))
    truth = np.array([1.01, 0.99, 1.0, 0.1, -0.1, 0.05])
    crb = acc.cramer_rao_bound(directions, noise_std=0.05, params=truth, samples_per_pose=20)
    rng = np.random.default_rng(15)
    est = [acc.calibrate(acc.simulate_static_poses(truth, n_poses=12, samples_per_pose=20, noise_std=0.05,
                                                  directions=directions, rng=rng)).params
           for _ in range(200)]
    ratio = np.std(est, axis=0) / np.sqrt(np.diag(crb))
    assert (ratio > 0.8).all() and (ratio < 1.25).all(), ratio


def test_cramer_rao_bound_prefers_spread_poses():
    six = np.vstack([np.eye(3), -np.eye(3)])
    tilted = np.vstack([np.eye(3), -np.eye(3)]) + 0.6
    good = np.trace(acc.cramer_rao_bound(six, noise_std=0.01))
    bad = np.trace(acc.cramer_rao_bound(tilted, noise_std=0.01))
    assert good < bad
    with pytest.raises(ValueError, match="unobservable"):
        acc.cramer_rao_bound(six, 0.01, model="lecture")


def test_specific_force_and_tilt_round_trip():
    from mcsensors.rotation import euler_to_matrix

    rng = np.random.default_rng(16)
    theta = rng.uniform(-1.4, 1.4, 50)
    phi = rng.uniform(-3.0, 3.0, 50)
    f = acc.specific_force(euler_to_matrix(rng.uniform(-3, 3, 50), theta, phi))
    np.testing.assert_allclose(np.linalg.norm(f, axis=1), acc.G)
    t2, p2 = acc.tilt(f)
    np.testing.assert_allclose(t2, theta, atol=1e-12)
    np.testing.assert_allclose(p2, phi, atol=1e-12)
    t3, p3 = acc.tilt(f / acc.G)  # any unit: g = 1 gives the same angles
    np.testing.assert_allclose(t3, theta, atol=1e-12)


def test_specific_force_includes_acceleration():
    # Accelerating north at 1 m/s² while level: the accelerometer reads +1 on x.
    np.testing.assert_allclose(acc.specific_force(np.eye(3), a_earth=[1.0, 0.0, 0.0]), [1.0, 0.0, -acc.G])


def test_measure_noise_and_bias_statistics():
    dt = 0.01
    f = np.tile([0.0, 0.0, -acc.G], (100_000, 1))
    m = acc.measure(f, dt, noise_density=2e-3, bias_density=0.0, bias0=[0.1, 0, 0],
                    rng=np.random.default_rng(17))
    np.testing.assert_allclose(m.bias, [[0.1, 0, 0]] * len(f))
    np.testing.assert_allclose((m.a_m - f - m.bias).std(axis=0), 2e-3 / np.sqrt(dt), rtol=0.02)
    walk = acc.measure(f[:1000], dt, noise_density=0.0, bias_density=1e-3, rng=np.random.default_rng(18))
    assert np.ptp(walk.bias) > 0


def test_pose_session_is_still_where_it_says():
    s = acc.simulate_pose_session([1, 1, 1, 0, 0, 0], n_poses=5, noise_std=0.0, rng=np.random.default_rng(19))
    assert np.abs(s.gyro[s.static]).max() < 1e-9
    assert s.static.sum() > 0.9 * (50 + 5 * 4) * 100
    assert np.abs(s.gyro[~s.static]).max() > 0.1
    np.testing.assert_allclose(np.linalg.norm(s.acc_raw, axis=1), acc.G)


def test_rotation_session_sweeps_the_sphere():
    s = acc.simulate_rotation([1, 1, 1, 0, 0, 0], duration=120, rate_dps=30, noise_std=0.01,
                              rng=np.random.default_rng(20))
    cal = acc.calibrate(s.acc_raw)
    np.testing.assert_allclose(cal.params, [1, 1, 1, 0, 0, 0], atol=5e-3)


def _diagonal(scale, b_lecture):
    """A diagonal calibration with scales ``scale`` and offset ``b'``."""
    return acc.from_imu_tk(**dict.fromkeys(acc.IMU_TK_KEYS[:6], 0.0), scale=scale, bias=-np.asarray(b_lecture))


@pytest.mark.parametrize("model", ["diagonal", "triangular"])
def test_imu_tk_round_trip(model):
    rng = np.random.default_rng(21)
    truth = [1.01, 0.99, 1.0, 0.2, -0.1, 0.3] if model == "diagonal" else [0.01, -0.02, 0.005, 1.01, 0.99, 1.0, 0.2, -0.1, 0.3]
    cal = acc.calibrate(acc.simulate_static_poses(truth, model=model, n_poses=20, rng=rng), model=model)
    d = acc.to_imu_tk(cal)
    assert set(d) == set(acc.IMU_TK_KEYS)                         # imu_tk's CalibratedTriad, as the gyroscope's
    np.testing.assert_allclose(d["bias"], -cal.b)
    assert d["mis_xz"] == d["mis_xy"] == d["mis_yx"] == 0.0       # imu_tk's body frame
    back = acc.from_imu_tk(**d, model=model)
    np.testing.assert_allclose(back.params, cal.params, atol=1e-12)
    x = rng.normal(size=(5, 3))
    # imu_tk's own formula T K (x - b), with its T of the mis_* angles, gives what we give
    T = np.array([[1, -d["mis_yz"], d["mis_zy"]], [d["mis_xz"], 1, -d["mis_zx"]], [-d["mis_xy"], d["mis_yx"], 1]])
    np.testing.assert_allclose((x - d["bias"]) @ (T @ np.diag(d["scale"])).T, cal.apply(x))


def test_imu_tk_keys_match_the_gyroscope():
    from mcsensors import gyroscope

    g = gyroscope.to_imu_tk(gyroscope.from_imu_tk(**dict.fromkeys(acc.IMU_TK_KEYS[:6], 0.0),
                                                  scale=[1.0, 1.0, 1.0], bias=[0.0, 0.0, 0.0]))
    assert set(g) == set(acc.IMU_TK_KEYS)


def test_from_imu_tk_old_matrices_form_warns():
    with pytest.warns(DeprecationWarning, match="mcsensors: from_imu_tk"):
        cal = acc.from_imu_tk(np.eye(3), np.diag([1.01, 0.98, 1.02]), [0.3, -0.2, 0.1])
    assert cal.model == "diagonal"
    np.testing.assert_allclose(cal.b, [-0.3, 0.2, -0.1])
    with pytest.warns(DeprecationWarning):
        cal = acc.from_imu_tk(T=np.eye(3), K=np.eye(3), b=np.zeros(3), target_norm=1.0)
    assert cal.target_norm == 1.0
    with pytest.raises(TypeError, match="imu_tk's keys"):
        acc.from_imu_tk(mis_yz=0.0, scale=[1, 1, 1], bias=[0, 0, 0])


def test_imu_tk_file_round_trip(tmp_path):
    from mcsensors import export

    rng = np.random.default_rng(23)
    truth = [0.01, -0.02, 0.005, 1.01, 0.99, 1.0, 0.2, -0.1, 0.3]
    cal = acc.calibrate(acc.simulate_static_poses(truth, model="triangular", n_poses=20, rng=rng), model="triangular")
    path = tmp_path / "test_imu_acc.calib"
    acc.write_imu_tk(cal, path)
    # imu_tk's CalibratedTriad_::save layout: 3 rows of T, blank, 3 rows of K, blank, 3 rows of b
    blocks = path.read_text().strip("\n").split("\n\n")
    assert [len(b.splitlines()) for b in blocks] == [3, 3, 3]
    T = np.array(blocks[0].split(), float).reshape(3, 3)
    np.testing.assert_allclose(T, cal.T, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.array(blocks[2].split(), float), -cal.b, rtol=1e-15)
    back = export.read_imu_tk(path, kind="acc", target_norm=9.8)
    assert back.model == "triangular"
    np.testing.assert_array_equal(back.params, cal.params)      # written at full precision
    x = rng.normal(size=(4, 3))
    np.testing.assert_allclose(back.apply(x), cal.apply(x), rtol=1e-15)
    # what imu_tk itself writes (Eigen's 6 significant digits) loads too
    path.write_text("       1 -0.01  0.02\n       0        1 -0.005\n       0        0        1\n\n"
                    "1.01    0    0\n   0 0.99    0\n   0    0    1\n\n-0.2\n 0.1\n-0.3\n\n")
    back = acc.read_imu_tk(path)
    np.testing.assert_allclose(back.params, [0.01, 0.02, 0.005, 1.01, 0.99, 1.0, 0.2, -0.1, 0.3])
    path.write_text("1 2 3\n")
    with pytest.raises(ValueError, match="holds 3 numbers"):
        acc.read_imu_tk(path)


def test_flight_stack_parameters_round_trip_and_signs():
    cal = _diagonal([1.01, 0.98, 1.02], [-0.3, 0.2, -0.1])
    raw = np.array([[0.5, 0.5, -9.0]])
    for to, back, off, scl in [(acc.to_px4, acc.from_px4, "CAL_ACC0_XOFF", "CAL_ACC0_XSCALE"),
                               (acc.to_ardupilot, acc.from_ardupilot, "INS_ACCOFFS_X", "INS_ACCSCAL_X")]:
        p = to(cal)
        # what the flight stack computes: (raw - offset) * scale
        corrected_x = (raw[0, 0] - p[off]) * p[scl]
        assert corrected_x == pytest.approx(cal.apply(raw)[0, 0])
        np.testing.assert_allclose(back(p).params, cal.params)
    assert "INS_ACC3SCAL_Z" in acc.to_ardupilot(cal, instance=2)


# The names of the flight stacks' parameter references (PX4 parameter reference, ArduPilot Copter).
DOCUMENTED = {"px4": {"CAL_ACC0_XOFF", "CAL_ACC0_XSCALE"}, "ardupilot": {"INS_ACCOFFS_X", "INS_ACCSCAL_X"}}


@pytest.mark.parametrize("instance", [0, 1, 2])
def test_flight_stack_round_trip_uses_documented_names(instance):
    from mcsensors import export

    cal = _diagonal([1.01, 0.98, 1.02], [-0.3, 0.2, -0.1])
    px4 = acc.to_px4(cal, instance=instance)
    ap = acc.to_ardupilot(cal, instance=instance)
    assert set(px4) == {n for v in export.px4_names("accel", instance).values() for n in v}
    assert set(ap) == {n for v in export.ardupilot_names("accel", instance).values() for n in v}
    if instance == 0:
        assert DOCUMENTED["px4"] <= set(px4) and DOCUMENTED["ardupilot"] <= set(ap)
    for back, p in ((acc.from_px4, px4), (acc.from_ardupilot, ap)):
        got = back(p, instance=instance)
        np.testing.assert_allclose(got.params, cal.params)
        assert got.target_norm == acc.G


def test_exporters_old_positional_instance_warns():
    cal = _diagonal([1.0, 1.0, 1.0], [0.1, 0.0, 0.0])
    with pytest.warns(DeprecationWarning, match="instance=1"):
        p = acc.to_px4(cal, 1)
    assert "CAL_ACC1_XOFF" in p
    with pytest.warns(DeprecationWarning):
        assert "INS_ACC2OFFS_X" in acc.to_ardupilot(cal, 1)
    with pytest.warns(DeprecationWarning):
        acc.from_px4(p, 1)


def test_flight_stacks_refuse_misalignment():
    cal = acc.from_imu_tk(mis_yz=0.01, mis_zy=0.01, mis_zx=0.01, mis_xz=0.0, mis_xy=0.0, mis_yx=0.0,
                          scale=[1.0, 1.0, 1.0], bias=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="misalignment"):
        acc.to_px4(cal)
    with pytest.raises(ValueError, match="missing"):
        acc.from_px4({"CAL_ACC0_XOFF": 0.0})
    with pytest.raises(ValueError, match="instances"):
        acc.to_px4(_diagonal([1, 1, 1], [0, 0, 0]), instance=4)


def test_to_dict_is_json_safe_and_round_trips():
    import json

    from mcsensors.triaxial import TriaxialCalibration

    raw = acc.simulate_static_poses([1.02, 0.99, 1.0, 0.1, 0.0, -0.1], rng=np.random.default_rng(22))
    cal = acc.calibrate(raw)
    d = json.loads(json.dumps(cal.to_dict()))
    back = TriaxialCalibration.from_dict(d)
    np.testing.assert_allclose(back.apply(raw), cal.apply(raw))
    np.testing.assert_allclose(back.std, cal.std)


def test_from_ardupilot_on_the_real_logs_parameters():
    """ArduCopter 3.3's stored INS_ACC*OFFS/SCAL: the lecture's b' = -OFFS, K = diag(SCAL), and back."""
    from mcsensors import datasets

    log = datasets.load_ardupilot_pixhawk_dataflash()
    for i, prefix in enumerate(("INS_ACC", "INS_ACC2", "INS_ACC3")):
        cal = acc.from_ardupilot(log.params, instance=i)
        off = np.array([log.params[f"{prefix}OFFS_{ax}"] for ax in "XYZ"])
        scl = np.array([log.params[f"{prefix}SCAL_{ax}"] for ax in "XYZ"])
        np.testing.assert_array_equal(cal.b, -off)
        np.testing.assert_array_equal(np.diag(cal.K), scl)
        back = acc.to_ardupilot(cal, instance=i)
        assert back == {k: log.params[k] for k in back}                # exactly the log's values
        # the lecture's T K (a' + b') is ArduPilot's (a' - OFFS) * SCAL
        raw = np.array([[0.3, -0.5, -9.2]])
        np.testing.assert_allclose(cal.apply(raw), (raw - off) * scl)
    assert acc.from_ardupilot(log.params, instance=1).b[2] == pytest.approx(-1.2784321)   # IMU2's large z offset
    with pytest.raises(ValueError, match="instances"):
        acc.from_ardupilot(log.params, instance=3)


# ---- the shared result shape (issue 20) -------------------------------------------------------

def _fit(model="diagonal", seed=30):
    truth = [1.02, 0.99, 1.0, 0.1, 0.0, -0.1] if model == "diagonal" else [0.01, -0.02, 0.005, 1.02, 0.99, 1.0, 0.1, 0.0, -0.1]
    raw = acc.simulate_static_poses(truth, model=model, n_poses=20, samples_per_pose=30, rng=np.random.default_rng(seed))
    return raw, acc.calibrate(raw, model=model)


def test_result_is_a_fit_result_with_a_short_repr():
    from mcsensors.results import FitResult

    raw, cal = _fit(seed=31)
    assert isinstance(cal, FitResult)
    assert cal.converged and cal.passed and cal.message == ""
    assert len(repr(cal)) <= 300 and "model='diagonal'" in repr(cal)
    assert cal.names == ("s_x", "s_y", "s_z", "b_x", "b_y", "b_z")
    np.testing.assert_allclose(cal.A, cal.T @ cal.K)
    np.testing.assert_allclose(cal.apply(raw), (raw + cal.b) @ cal.A.T)
    assert cal.rms == pytest.approx(np.sqrt(np.mean(cal.residuals ** 2)))


def test_param_names_is_a_deprecated_alias():
    _, cal = _fit(seed=32)
    with pytest.warns(DeprecationWarning, match="use TriaxialCalibration.names"):
        assert cal.param_names == cal.names
    from mcsensors.triaxial import TriaxialCalibration

    with pytest.warns(DeprecationWarning, match=r"names="):
        old = TriaxialCalibration(model="diagonal", params=cal.params, param_names=cal.names)
    assert old.names == cal.names


def test_to_dict_keeps_the_old_keys_and_loads_old_dicts():
    from mcsensors.triaxial import TriaxialCalibration

    raw, cal = _fit("triangular", seed=33)
    d = cal.to_dict()
    old_keys = {"model", "params", "std", "target_norm", "rms", "cost_before", "cost_after", "unobservable"}
    assert old_keys <= set(d) and d["type"] == "TriaxialCalibration" and d["converged"] is True
    back = TriaxialCalibration.from_dict(d)
    np.testing.assert_allclose(back.apply(raw), cal.apply(raw))
    assert back.names == cal.names and back.model == "triangular"
    # a dict saved before the change (no type, version, converged; params in any order)
    old = {k: d[k] for k in old_keys}
    old["params"] = dict(reversed(list(d["params"].items())))
    back = TriaxialCalibration.from_dict(old)
    np.testing.assert_allclose(back.params, cal.params)
    with pytest.raises(ValueError, match="needs parameter 'b_z'"):
        TriaxialCalibration.from_dict({**old, "params": {k: v for k, v in d["params"].items() if k != "b_z"}})


def test_h_a_infers_the_model_from_the_parameters():
    raw, cal = _fit(seed=34)
    np.testing.assert_allclose(acc.h_a(cal.params, raw), cal.apply(raw))   # 6 parameters: diagonal
    np.testing.assert_allclose(acc.h_a(cal, raw), cal.apply(raw))          # a result: its model
    theta = np.r_[0.01, -0.02, 0.03, cal.params]
    np.testing.assert_array_equal(acc.h_a(theta, raw), acc.h_a(theta, raw, model="lecture"))
    from mcsensors.triaxial import model_matrices

    np.testing.assert_array_equal(model_matrices(cal.params)[1], cal.K)
    with pytest.raises(ValueError, match="cannot tell the model"):
        acc.h_a(np.ones(7), raw)
    with pytest.warns(DeprecationWarning, match="model='diagonal'"):
        acc.h_a(cal.params, raw, "diagonal")


def test_fit_that_does_not_converge_warns_and_says_so(monkeypatch):
    from mcsensors import optimize
    from mcsensors.optimize import ConvergenceWarning

    raw = acc.simulate_static_poses([1.02, 0.99, 1.0, 0.1, 0.0, -0.1], rng=np.random.default_rng(35))
    original = optimize.levenberg_marquardt
    monkeypatch.setattr(optimize, "levenberg_marquardt", lambda *a, **k: original(*a, **{**k, "max_iter": 1}))
    with pytest.warns(ConvergenceWarning, match="accelerometer samples"):
        cal = acc.calibrate(raw)
    assert not cal.converged and not cal.passed
    assert "without converging" in cal.message and "NOT converged" in repr(cal)


def test_minpack_gives_the_same_fit_and_converges():
    from mcsensors.triaxial import fit_norm

    raw, cal = _fit(seed=36)
    mp = fit_norm(raw, 9.8, solver="minpack", what="accelerometer samples")
    assert mp.converged
    np.testing.assert_allclose(mp.params, cal.params, atol=1e-9)
    with pytest.raises(ValueError, match="unknown solver"):
        fit_norm(raw, 9.8, solver="ceres")
    with pytest.warns(DeprecationWarning, match="model='diagonal'"):
        fit_norm(raw, 9.8, "diagonal")


def test_old_positional_options_warn_and_still_work():
    raw, cal = _fit(seed=37)
    with pytest.warns(DeprecationWarning, match=r"calibrate\(samples, g=9.8, model='diagonal'\)"):
        old = acc.calibrate(raw, 9.8, "diagonal")
    np.testing.assert_array_equal(old.params, cal.params)
    np.testing.assert_array_equal(acc.calibrate(raw, target_norm=9.8).params, cal.params)
    with pytest.warns(DeprecationWarning, match="rng="):
        u = acc.random_directions(3, np.random.default_rng(0))
    np.testing.assert_array_equal(u, acc.random_directions(3, rng=np.random.default_rng(0)))
    with pytest.warns(DeprecationWarning):
        acc.simulate_static_poses([1, 1, 1, 0, 0, 0], 6, 2, rng=np.random.default_rng(0))
    with pytest.warns(DeprecationWarning):
        acc.specific_force(np.eye(3), [0.0, 0.0, 0.0])
    with pytest.warns(DeprecationWarning):
        acc.simulate_pose_session([1, 1, 1, 0, 0, 0], 2, t_init=1.0, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
        acc.random_directions(3, rng=0)
