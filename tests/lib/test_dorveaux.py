"""mcsensors.dorveaux: Dorveaux et al. 2009, iterated linear least squares on the sphere, against LM."""

import warnings

import numpy as np
import pytest

from mcsensors import accelerometer as acc
from mcsensors import dorveaux, triaxial

TRI = np.array([0.004, -0.009, 0.02, 1.02, 0.98, 1.01, 0.1, -0.2, 0.05])
MAG = np.array([0.05, -0.03, 0.02, 1.3, 0.8, 1.1, 0.4, -0.3, 0.25])  # strong "soft and hard iron", norm 1


def _poses(truth, g, n_poses=30, per_pose=20, noise=0.01, model="triangular", seed=0):
    rng = np.random.default_rng(seed)
    return acc.simulate_static_poses(truth, n_poses=n_poses, samples_per_pose=per_pose, noise_std=noise * g,
                                     g=g, model=model, rng=rng)


@pytest.mark.parametrize(("truth", "g"), [(TRI, 9.8), (MAG, 1.0)], ids=["accelerometer", "magnetometer-like"])
def test_agrees_with_levenberg_marquardt_on_the_same_data(truth, g):
    raw = _poses(truth, g, n_poses=60, per_pose=5, noise=0.002)
    d = dorveaux.calibrate(raw, target_norm=g, tol=1e-15)
    lm = acc.calibrate(raw, g=g, model="triangular")
    assert d.converged
    np.testing.assert_allclose(d.params, lm.params, atol=1e-7)
    assert d.cost_after == pytest.approx(lm.cost_after, rel=1e-8)
    np.testing.assert_allclose(d.std, lm.std, rtol=1e-4)


def test_diagonal_model_agrees_with_levenberg_marquardt():
    truth = [1.03, 0.97, 1.01, 0.2, -0.1, 0.05]
    raw = _poses(truth, 9.8, model="diagonal", noise=0.005)
    d = dorveaux.calibrate(raw, target_norm=9.8, model="diagonal", tol=1e-15)
    lm = acc.calibrate(raw, g=9.8, model="diagonal")
    np.testing.assert_allclose(d.params, lm.params, atol=1e-8)
    np.testing.assert_allclose(d.rotation, np.eye(3))
    assert np.allclose(d.A_composed, np.diag(np.diag(d.A_composed)))


def test_recovers_a_random_truth_without_noise():
    rng = np.random.default_rng(5)
    for _ in range(3):
        truth = np.r_[rng.normal(0, 0.02, 3), rng.uniform(0.8, 1.2, 3), rng.normal(0, 0.3, 3)]
        raw = acc.simulate_static_poses(truth, n_poses=40, samples_per_pose=1, noise_std=0.0, g=1.0,
                                        model="triangular", rng=rng)
        d = dorveaux.calibrate(raw, target_norm=1.0, tol=1e-16, max_iter=20000)
        np.testing.assert_allclose(d.params, truth, atol=1e-7)
        np.testing.assert_allclose(np.linalg.norm(d.apply(raw), axis=1), 1.0, atol=1e-7)


def test_the_fast_form_equals_the_papers_composed_loop():
    raw = _poses(MAG, 1.0, noise=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dorveaux.ConvergenceWarning)
        d = dorveaux.calibrate(raw, target_norm=1.0, x0="identity", max_iter=25, tol=0.0)
    A, B, costs = dorveaux.iterate_composed(raw, 1.0, 25)
    np.testing.assert_allclose(d.A_composed, A, atol=1e-10)
    np.testing.assert_allclose(d.B_composed, B, atol=1e-10)
    np.testing.assert_allclose(d.cost_history, costs, rtol=1e-9)
    Ad, Bd, _ = dorveaux.iterate_composed(raw, 1.0, 10, diagonal=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dorveaux.ConvergenceWarning)
        dd = dorveaux.calibrate(raw, target_norm=1.0, model="diagonal", x0="identity", max_iter=10, tol=0.0)
    np.testing.assert_allclose(dd.A_composed, Ad, atol=1e-10)
    np.testing.assert_allclose(dd.B_composed, Bd, atol=1e-10)


def test_every_iteration_lowers_the_cost():
    raw = _poses(MAG, 1.0, noise=0.02)
    d = dorveaux.calibrate(raw, target_norm=1.0, x0="identity")
    steps = np.diff(d.cost_history)
    assert np.all(steps <= 1e-12 * d.cost_history[:-1])
    assert d.cost_history[-1] < 0.01 * d.cost_history[0]


def test_raw_counts_need_the_ellipsoid_start():
    # A 16-bit sensor: zero at mid-scale, about 1000 counts per unit.
    raw = _poses(MAG, 1.0, noise=0.002) * 1000.0 + 32768.0
    d = dorveaux.calibrate(raw, target_norm=1.0)
    lm = triaxial.fit_norm(raw, 1.0, model="triangular")
    np.testing.assert_allclose(d.params / lm.params, 1.0, rtol=1e-5)
    with pytest.raises(ValueError, match="centred near zero"):
        dorveaux.calibrate(raw, target_norm=1.0, x0="identity")


def test_affine_to_params_splits_off_the_hidden_rotation():
    A, B = dorveaux.params_to_affine(TRI)
    quarter_turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    for R in [np.eye(3), quarter_turn]:
        p, Q = dorveaux.affine_to_params(R @ A, R @ B)
        np.testing.assert_allclose(p, TRI, atol=1e-12)
        np.testing.assert_allclose(Q, R, atol=1e-12)
    # A mirror is invisible to the norm as well: same parameters, det Q = -1.
    M = np.diag([1.0, -1.0, 1.0])
    p, Q = dorveaux.affine_to_params(M @ A, M @ B)
    np.testing.assert_allclose(p, TRI, atol=1e-12)
    assert np.linalg.det(Q) == pytest.approx(-1.0)


def test_affine_to_params_with_a_random_rotation():
    from scipy.spatial.transform import Rotation

    A, B = dorveaux.params_to_affine(MAG)
    R = Rotation.random(rng=np.random.default_rng(3)).as_matrix()
    p, Q = dorveaux.affine_to_params(R @ A, R @ B)
    np.testing.assert_allclose(p, MAG, atol=1e-12)
    np.testing.assert_allclose(Q, R, atol=1e-12)
    x = np.random.default_rng(4).normal(size=(10, 3))
    T, K, b = triaxial.model_matrices(p, model="triangular")
    np.testing.assert_allclose(np.linalg.norm((x + b) @ (T @ K).T, axis=1),
                               np.linalg.norm(x @ (R @ A).T + R @ B, axis=1))


def test_affine_to_params_errors():
    with pytest.raises(ValueError, match="singular"):
        dorveaux.affine_to_params(np.zeros((3, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="not diagonal"):
        dorveaux.affine_to_params(np.eye(3) + 0.1, np.zeros(3), model="diagonal")
    with pytest.raises(ValueError, match="3×3"):
        dorveaux.affine_to_params(np.eye(2), np.zeros(2))


def test_planar_samples_are_refused():
    # A magnetometer turned about its z axis only: every reading has the same z.
    phi = np.linspace(0, 2 * np.pi, 200)
    x = np.c_[np.cos(phi), np.sin(phi), np.full_like(phi, 0.4)]
    with pytest.raises(ValueError, match="plane"):
        dorveaux.calibrate(x, target_norm=1.0)


def test_too_few_orientations_are_refused():
    raw = _poses(TRI, 9.8, n_poses=3, per_pose=10, noise=0.01)
    with pytest.raises(ValueError, match="orientation|plane"):
        dorveaux.calibrate(raw, target_norm=9.8)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"model": "lecture"}, "unobservable"),
    ({"model": "nonsense"}, "unknown model"),
    ({"target_norm": -1.0}, "positive"),
    ({"target_norm": np.nan}, "positive"),
    ({"x0": "zeros"}, "x0 must be"),
    ({"x0": [1.0, 2.0]}, "x0 must have 9"),
    ({"max_iter": 0}, "max_iter"),
])
def test_bad_arguments(kwargs, match):
    raw = _poses(TRI, 9.8)
    kw = {"target_norm": 9.8, **kwargs}
    with pytest.raises(ValueError, match=match):
        dorveaux.calibrate(raw, **kw)


def test_bad_samples():
    with pytest.raises(ValueError, match="shape"):
        dorveaux.calibrate(np.zeros((3, 20)), target_norm=1.0)
    raw = _poses(TRI, 9.8)
    raw[4, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        dorveaux.calibrate(raw, target_norm=9.8)
    with pytest.raises(ValueError, match="at least"):
        dorveaux.calibrate(_poses(TRI, 9.8)[:5], target_norm=9.8)


def test_stopping_early_warns_and_says_so():
    raw = _poses(MAG, 1.0)
    with pytest.warns(dorveaux.ConvergenceWarning, match="did not settle"):
        d = dorveaux.calibrate(raw, target_norm=1.0, max_iter=2, tol=0.0)
    assert not d.converged and d.iterations == 2 and len(d.cost_history) == 3


def test_result_is_a_triaxial_calibration():
    raw = _poses(TRI, 9.8)
    d = dorveaux.calibrate(raw, target_norm=9.8)
    assert isinstance(d, triaxial.TriaxialCalibration)
    np.testing.assert_allclose(d.apply(raw), (raw + d.b) @ (d.T @ d.K).T)
    np.testing.assert_allclose(d.apply(raw) @ d.rotation.T, raw @ d.A_composed.T + d.B_composed, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(d.apply(raw), axis=1), np.linalg.norm(raw @ d.A_composed.T + d.B_composed, axis=1))
    assert d.to_dict()["model"] == "triangular"


def test_convergence_is_the_base_field_and_the_warning_is_optimizes():
    from mcsensors import optimize

    assert dorveaux.ConvergenceWarning is optimize.ConvergenceWarning
    raw = _poses(MAG, 1.0)
    with pytest.warns(UserWarning, match="did not settle"):    # dorveaux's old filters still catch it
        d = dorveaux.calibrate(raw, target_norm=1.0, max_iter=2, tol=0.0)
    assert not d.passed and "raise max_iter" in d.message and "NOT converged" in repr(d)
    ok = dorveaux.calibrate(raw, target_norm=1.0)
    assert ok.passed and ok.message == "" and len(repr(ok)) <= 300


def test_old_A_and_B_warn_and_return_the_composed_map():
    raw = _poses(TRI, 9.8)
    d = dorveaux.calibrate(raw, target_norm=9.8)
    with pytest.warns(DeprecationWarning, match="A_composed"):
        np.testing.assert_array_equal(d.A, d.A_composed)
    with pytest.warns(DeprecationWarning, match="B_composed"):
        np.testing.assert_array_equal(d.B, d.B_composed)
    np.testing.assert_allclose(d.A_composed, d.rotation @ d.T @ d.K, atol=1e-12)


def test_old_positional_calls_warn():
    raw = _poses(TRI, 9.8)
    with pytest.warns(DeprecationWarning, match=r"target_norm=9.8"):
        old = dorveaux.calibrate(raw, 9.8)
    np.testing.assert_array_equal(old.params, dorveaux.calibrate(raw, target_norm=9.8).params)
    with pytest.warns(DeprecationWarning, match="model='diagonal'"):
        dorveaux.params_to_affine([1.0, 1.0, 1.0, 0.0, 0.0, 0.0], "diagonal")


def test_to_dict_round_trips_as_a_dorveaux_calibration():
    raw = _poses(TRI, 9.8)
    d = dorveaux.calibrate(raw, target_norm=9.8)
    back = triaxial.TriaxialCalibration.from_dict(d.to_dict())
    assert type(back) is dorveaux.DorveauxCalibration
    np.testing.assert_allclose(back.apply(raw), d.apply(raw))
