"""mcsensors.magnetometer: models, closed-form and iterative ellipsoid fits, coverage, quality, heading, exports."""

import datetime
import json
import warnings

import numpy as np
import pytest

from mcsensors import accelerometer as acc
from mcsensors import datasets
from mcsensors import _ulog, triaxial
from mcsensors import magnetometer as mag
from mcsensors.magnetometer import fit as mag_fit
from mcsensors.magnetometer.fit import _jacobian, _residuals
from mcsensors.optimize import ConvergenceWarning, solve
from mcsensors.results import MAX_REPR
from mcsensors.rotation import euler_to_matrix


def _soft_iron(rng, spread=0.15):
    """A random symmetric positive-definite soft-iron matrix."""
    Q = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    return (Q * rng.uniform(1 - spread, 1 + spread, 3)) @ Q.T


def _quiet(f, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return f(*args, **kwargs)


# ---- models -------------------------------------------------------------------------------------

def test_h_c_known_answers():
    x = np.array([[4.0, 1.0, 0.5]])
    np.testing.assert_allclose(mag.h_c([0.5, 1.0, 2.0, -2.0, 0.0, 0.0], x, model="diagonal"), [[1.0, 1.0, 1.0]])
    np.testing.assert_allclose(mag.h_c([2.0, -1.0, 0.0, 0.0], x, model="sphere"), [[6.0, 2.0, 1.0]])
    # A = [[1, 0.5, 0], [0.5, 1, 0], [0, 0, 2]], b' = 0
    np.testing.assert_allclose(mag.h_c([1, 1, 2, 0.5, 0, 0, 0, 0, 0], x, model="ellipsoid"), [[4.5, 3.0, 1.0]])
    # The lecture's model with its T: the same as the accelerometer's h_a.
    theta = [0.01, -0.02, 0.03, 1.1, 0.9, 1.0, 0.1, 0.2, -0.3]
    np.testing.assert_allclose(mag.h_c(theta, x), acc.h_a(theta, x))
    assert mag.h_c([1, 1, 1, 0, 0, 0], [1.0, 2.0, 3.0], model="diagonal").shape == (3,)


def test_ellipsoid_params_round_trip_and_symmetry():
    rng = np.random.default_rng(0)
    A = _soft_iron(rng)
    b = rng.normal(size=3)
    A2, b2 = mag.ellipsoid_matrix(mag.ellipsoid_params(A, b))
    np.testing.assert_allclose(A2, A)
    np.testing.assert_allclose(b2, b)
    with pytest.raises(ValueError, match="symmetric"):
        mag.ellipsoid_params(A + np.triu(np.ones((3, 3)), 1), b)
    with pytest.raises(ValueError, match="9 parameters"):
        mag.ellipsoid_matrix(np.ones(8))
    with pytest.raises(ValueError, match="unknown model"):
        mag.h_c(np.ones(6), np.ones((2, 3)), model="triangle")


def test_params_from_distortion_undo_the_simulator_exactly():
    rng = np.random.default_rng(1)
    S = rng.normal(0, 0.2, (3, 3)) + np.eye(3)        # not symmetric: contains a rotation
    raw = mag.simulate_raw(mag.field_directions(50, rng=rng), field=48.0, hard_iron=[10, -3, 7], soft_iron=S)
    p = mag.params_from_distortion([10, -3, 7], soft_iron=S, field=48.0, target_norm=1.0)
    np.testing.assert_allclose(np.linalg.norm(mag.h_c(p, raw, model="ellipsoid"), axis=1), 1.0, rtol=1e-12)


# ---- equal-area sectors and coverage ----------------------------------------------------------

@pytest.mark.parametrize("n", [2, 3, 6, 12, 40, 80, 100, 257, 1000])
def test_sphere_sectors_have_equal_area(n):
    z, counts = mag.sphere_sectors(n=n)
    assert counts.sum() == n and (counts >= 1).all()
    assert z[0] == pytest.approx(1.0) and z[-1] == pytest.approx(-1.0)
    np.testing.assert_allclose(2 * np.pi * -np.diff(z) / counts, 4 * np.pi / n, rtol=1e-12)


def test_uniform_directions_fill_sectors_evenly():
    rng = np.random.default_rng(2)
    n, N = 100, 200_000
    counts = mag.sector_counts(mag.field_directions(N, rng=rng), n=n)
    expected = N / n
    # Each count is binomial(N, 1/n): within 5 sigma of N/n if the sectors have equal area.
    assert np.abs(counts - expected).max() < 5 * np.sqrt(expected)
    idx = mag.sector_index(rng.normal(size=(1000, 3)), n=n)
    assert idx.min() >= 0 and idx.max() < n


def test_coverage_of_partial_recordings():
    rng = np.random.default_rng(3)
    assert mag.coverage(mag.field_directions(20_000, rng=rng)) == 1.0
    half = mag.coverage(mag.field_directions(20_000, rng=rng, kind="hemisphere"))
    assert 0.45 <= half <= 0.56
    cap = mag.coverage(mag.field_directions(20_000, rng=rng, kind="cap", max_angle=np.deg2rad(25)))
    assert cap < 0.1
    ring = mag.coverage(mag.field_directions(20_000, rng=rng, kind="plane"))
    assert ring < 0.25
    # Scale does not matter, only directions; a zero vector has none.
    u = mag.field_directions(100, rng=rng)
    np.testing.assert_array_equal(mag.sector_index(u), mag.sector_index(123.0 * u))
    with pytest.raises(ValueError, match="length zero"):
        mag.sector_index([[0.0, 0.0, 0.0]])


# ---- closed-form ellipsoid --------------------------------------------------------------------

@pytest.mark.parametrize("method", ["li-griffiths", "quadric"])
def test_algebraic_fit_is_exact_without_noise(method):
    rng = np.random.default_rng(4)
    S = _soft_iron(rng, spread=0.2)                   # rotated axes; mildly elongated
    o = np.array([6000.0, 250.0, 3500.0])             # raw counts, far from the origin
    raw = mag.simulate_raw(mag.field_directions(400, rng=rng), field=1000.0, hard_iron=o, soft_iron=S)
    e = mag.fit_ellipsoid_algebraic(raw, method=method)
    assert e.is_ellipsoid
    np.testing.assert_allclose(e.center, o, rtol=1e-8)
    np.testing.assert_allclose(np.sort(e.semi_axes), 1000.0 * np.sort(np.linalg.eigvalsh(S)), rtol=1e-8)
    A = e.correction(target_norm=1.0)
    np.testing.assert_allclose(np.linalg.norm((raw - e.center) @ A.T, axis=1), 1.0, rtol=1e-8)


def test_li_griffiths_is_always_an_ellipsoid_but_the_quadric_need_not_be():
    rng = np.random.default_rng(5)
    # Turned about one axis only: the unconstrained quadric often becomes a hyperboloid, Li–Griffiths cannot.
    found = False
    for _ in range(20):
        raw = mag.simulate_raw(mag.field_directions(200, rng=rng, kind="plane", height=0.5),
                               noise_std=0.005, rng=rng)
        assert mag.fit_ellipsoid_algebraic(raw, method="li-griffiths").is_ellipsoid
        q = mag.fit_ellipsoid_algebraic(raw, method="quadric")
        if not q.is_ellipsoid:
            found = True
            with pytest.raises(ValueError, match="not an ellipsoid"):
                q.correction()
            assert np.isnan(q.semi_axes).any()
            break
    assert found


def test_algebraic_fit_errors():
    with pytest.raises(ValueError, match="identical"):
        mag.fit_ellipsoid_algebraic(np.ones((20, 3)))
    with pytest.raises(ValueError, match="unknown method"):
        mag.fit_ellipsoid_algebraic(np.random.default_rng(0).normal(size=(20, 3)), method="merayo")
    with pytest.raises(ValueError, match="at least 10"):
        mag.fit_ellipsoid_algebraic(np.ones((5, 3)))


# ---- iterative fits ---------------------------------------------------------------------------

def test_analytic_jacobians_match_finite_differences():
    from scipy.optimize._numdiff import approx_derivative

    rng = np.random.default_rng(6)
    x = rng.normal(0, 1.0, (30, 3)) + [0.3, -0.2, 0.1]
    for model, p in [("sphere", np.array([1.2, 0.1, -0.2, 0.3])),
                     ("ellipsoid", np.r_[1.1, 0.9, 1.05, 0.05, -0.03, 0.02, 0.1, -0.2, 0.3])]:
        num = approx_derivative(lambda q: _residuals(q, x, model, 1.0), p)
        np.testing.assert_allclose(_jacobian(p, x, model, 1.0), num, atol=1e-7)


@pytest.mark.parametrize("seed", range(5))
def test_ellipsoid_recovers_random_ground_truth(seed):
    rng = np.random.default_rng(100 + seed)
    S = _soft_iron(rng)
    o = rng.normal(0, 200.0, 3)
    F = rng.uniform(200, 600)
    raw = mag.simulate_raw(mag.field_directions(1500, rng=rng), field=F, hard_iron=o, soft_iron=S,
                           noise_std=2.0, rng=rng)
    cal = mag.calibrate(raw, model="ellipsoid")
    truth = mag.params_from_distortion(o, soft_iron=S, field=F)
    assert (np.abs(cal.params - truth) < 6 * cal.std).all(), (cal.params - truth) / cal.std
    assert cal.passed and cal.quality.passed and cal.converged and cal.coverage > 0.95
    assert cal.radius == pytest.approx(F * np.cbrt(np.linalg.det(S)), rel=3e-3)
    assert cal.fitness == pytest.approx(2.0, rel=0.2)       # RMS norm residual ≈ the noise, sensor units
    assert cal.stages["ellipsoid"] <= cal.stages["sphere"] and cal.stages["ellipsoid"] == pytest.approx(cal.rms)


def test_result_fields_agree():
    rng = np.random.default_rng(7)
    S = _soft_iron(rng)
    raw = mag.simulate_raw(mag.field_directions(800, rng=rng), field=0.48, hard_iron=[0.1, 0.2, -0.05],
                           soft_iron=S, noise_std=0.002, rng=rng)
    cal = mag.calibrate(raw, model="ellipsoid")
    np.testing.assert_allclose(cal.T @ cal.K, cal.A)
    np.testing.assert_allclose(cal.A, cal.A.T)
    assert np.linalg.eigvalsh(cal.A).min() > 0
    assert np.linalg.det(cal.T) == pytest.approx(1.0)
    assert np.linalg.det(cal.soft_iron) == pytest.approx(1.0)
    np.testing.assert_allclose(cal.apply(raw), mag.h_c(cal.params, raw, model="ellipsoid"))
    np.testing.assert_allclose(cal.apply(raw), mag.h_c(cal, raw))                  # a result knows its model
    np.testing.assert_allclose(cal.center, -cal.b)
    in_sensor_units = (raw - cal.center) @ cal.soft_iron.T
    assert np.mean(np.linalg.norm(in_sensor_units, axis=1)) == pytest.approx(cal.radius, rel=1e-3)
    assert cal.fitness == pytest.approx(cal.rms * cal.radius)
    assert cal.residuals.shape == (len(raw),)
    assert cal.cost_after == pytest.approx(np.sum(cal.residuals ** 2))
    assert cal.cost_after < 1e-3 * cal.cost_before
    assert "a_xy" in cal.as_table()
    assert cal.algebraic is not None and cal.algebraic.is_ellipsoid


def test_target_norm_rescales_the_matrix_only():
    rng = np.random.default_rng(8)
    raw = mag.simulate_raw(mag.field_directions(600, rng=rng), field=300.0, hard_iron=[40, -20, 10],
                           soft_iron=_soft_iron(rng), noise_std=1.0, rng=rng)
    c1 = mag.calibrate(raw, model="ellipsoid")
    c48 = mag.calibrate(raw, model="ellipsoid", target_norm=0.48)
    np.testing.assert_allclose(c48.A, 0.48 * c1.A, rtol=1e-6)
    np.testing.assert_allclose(c48.center, c1.center, atol=1e-4)
    assert c48.radius == pytest.approx(c1.radius, rel=1e-8)
    assert np.linalg.norm(c48.apply(raw), axis=1).mean() == pytest.approx(0.48, rel=1e-3)
    with pytest.raises(ValueError, match="^target_norm must be a positive number, got -1.0$"):
        mag.calibrate(raw, target_norm=-1.0)


def test_lm_agrees_with_minpack():
    rng = np.random.default_rng(9)
    raw = mag.simulate_raw(mag.field_directions(1000, rng=rng), field=500.0, hard_iron=[30, -60, 90],
                           soft_iron=_soft_iron(rng), noise_std=3.0, rng=rng)
    for model in ("sphere", "ellipsoid", "diagonal"):
        ours = _quiet(mag.calibrate, raw, model=model)
        ref = _quiet(mag.calibrate, raw, model=model, solver="minpack")
        np.testing.assert_allclose(ours.params, ref.params, rtol=1e-6, atol=1e-9)


def test_sphere_model_sees_hard_iron_but_not_soft_iron():
    rng = np.random.default_rng(10)
    u = mag.field_directions(2000, rng=rng)
    hard = mag.simulate_raw(u, field=1.0, hard_iron=[0.3, -0.1, 0.2], noise_std=0.003, rng=rng)
    soft = mag.simulate_raw(u, field=1.0, hard_iron=[0.3, -0.1, 0.2], soft_iron=np.diag([1.2, 1.0, 0.8]),
                            noise_std=0.003, rng=rng)
    c = mag.calibrate(hard, model="sphere")
    np.testing.assert_allclose(c.center, [0.3, -0.1, 0.2], atol=1e-3)
    assert c.passed and c.rms < 0.005 and c.message == ""
    with pytest.warns(mag.CalibrationQualityWarning, match="fitness"):
        cs = mag.calibrate(soft, model="sphere")
    assert cs.rms > 0.05 and not cs.passed and not cs.quality.passed
    assert cs.converged and not cs.checks["fitness"] and cs.checks["coverage"]
    assert cs.message.startswith("fitness") and cs.message == "; ".join(cs.quality.reasons)
    assert mag.calibrate(soft, model="ellipsoid").rms < 0.005


def test_the_lectures_model_warns_and_equals_the_diagonal():
    rng = np.random.default_rng(11)
    raw = mag.simulate_raw(mag.field_directions(800, rng=rng), field=400.0, hard_iron=[50, 0, -20],
                           soft_iron=np.diag([1.1, 0.95, 1.0]), noise_std=1.0, rng=rng)
    with pytest.warns(mag.UnobservableWarning, match="dpsi"):
        lec = mag.calibrate(raw, model="lecture")
    diag = mag.calibrate(raw, model="diagonal")
    np.testing.assert_allclose(lec.params[3:], diag.params, rtol=1e-6)
    assert lec.unobservable == ("dpsi", "dtheta", "dphi") and np.isinf(lec.std[:3]).all()
    assert lec.radius == pytest.approx(diag.radius)


def test_negative_eigenvalues_are_flipped_to_the_positive_definite_factor():
    rng = np.random.default_rng(12)
    raw = mag.simulate_raw(mag.field_directions(500, rng=rng), field=2.0, hard_iron=[0.5, 0, 0],
                           soft_iron=np.diag([1.1, 1.0, 0.9]), noise_std=0.001, rng=rng)
    x0 = mag.params_from_distortion([0.5, 0, 0], soft_iron=np.diag([1.1, 1.0, -0.9]), field=2.0)  # z flipped
    cal = mag.calibrate(raw, model="ellipsoid", x0=x0)
    assert np.linalg.eigvalsh(cal.A).min() > 0
    np.testing.assert_allclose(cal.params, mag.params_from_distortion([0.5, 0, 0], soft_iron=np.diag([1.1, 1.0, 0.9]),
                                                                      field=2.0), atol=2e-3)


def test_to_dict_round_trip():
    rng = np.random.default_rng(13)
    raw = mag.simulate_raw(mag.field_directions(400, rng=rng), field=50.0, hard_iron=[5, 1, -2],
                           soft_iron=_soft_iron(rng), noise_std=0.1, rng=rng)
    for model in ("ellipsoid", "sphere", "diagonal"):
        cal = _quiet(mag.calibrate, raw, model=model, target_norm=0.5)
        d = cal.to_dict()
        assert d["type"] == "MagCalibration" and d["model"] == model and d["target_norm"] == 0.5
        back = mag.MagCalibration.from_dict(json.loads(json.dumps(d, allow_nan=False)))   # strict JSON
        np.testing.assert_allclose(back.apply(raw), cal.apply(raw))
        assert back.radius == pytest.approx(cal.radius) and back.model == model
        assert back.coverage == pytest.approx(cal.coverage) and back.converged
        np.testing.assert_allclose(back.std, cal.std)
        assert back.to_dict()["params"] == d["params"]
        again = json.loads(json.dumps(back.to_dict(), allow_nan=False))   # no residuals: rms, costs None
        assert again["rms"] is None and mag.MagCalibration.from_dict(again).radius == back.radius
    with pytest.raises(ValueError, match="needs parameter"):
        mag.MagCalibration.from_dict({"model": "sphere", "params": {"s": 1.0}})
    with pytest.raises(ValueError, match="holds a 'GyroCalibration'"):
        mag.MagCalibration.from_dict({**d, "type": "GyroCalibration"})
    with pytest.raises(ValueError, match="newer mcsensors"):
        mag.MagCalibration.from_dict({**d, "version": 2})
    # a result saved before this release (no type, no converged) still loads
    old = {k: v for k, v in d.items() if k not in ("type", "version", "converged", "message")}
    np.testing.assert_allclose(mag.MagCalibration.from_dict(old).apply(raw), cal.apply(raw))


# ---- bad input and poor coverage --------------------------------------------------------------

def test_bad_input_is_refused_with_a_message():
    rng = np.random.default_rng(14)
    raw = mag.simulate_raw(mag.field_directions(200, rng=rng), field=1.0, noise_std=0.01, rng=rng)
    with pytest.raises(ValueError, match="transpose"):
        mag.calibrate(raw.T[:, :50])
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        mag.calibrate(raw[:, :2])
    bad = raw.copy()
    bad[17, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or inf .* row 17"):
        mag.calibrate(bad, model="ellipsoid")
    with pytest.raises(ValueError, match="at least 10"):
        mag.calibrate(raw[:9], model="ellipsoid")
    with pytest.raises(ValueError, match="identical"):
        mag.calibrate(np.ones((50, 3)), model="sphere")
    with pytest.raises(ValueError, match="unknown model"):
        mag.calibrate(raw, model="full")
    with pytest.raises(ValueError, match="unknown solver"):
        mag.calibrate(raw, model="ellipsoid", solver="newton")
    with pytest.raises(ValueError, match="x0 must have 9"):
        mag.calibrate(raw, model="ellipsoid", x0=np.ones(6))


@pytest.mark.parametrize("model", ["diagonal", "sphere", "ellipsoid"])
def test_one_plane_of_rotation_is_refused(model):
    rng = np.random.default_rng(15)
    u = mag.field_directions(1000, rng=rng, kind="plane", height=np.sin(np.deg2rad(55)))  # yaw on a table
    raw = mag.simulate_raw(u, field=1.0, hard_iron=[0.2, 0.1, -0.3], noise_std=0.002, rng=rng)
    with pytest.raises(ValueError, match="one plane .* about one axis"):
        mag.calibrate(raw, model=model)


@pytest.mark.parametrize("model, pair", [("ellipsoid", ("b_z", "a_zz")), ("sphere", ("b_z", "s")),
                                         ("diagonal", ("b_z", "s_z"))])
def test_one_hemisphere_warns_and_names_what_is_unobservable(model, pair):
    rng = np.random.default_rng(16)
    u = mag.field_directions(2000, rng=rng, kind="hemisphere")            # never turned upside down
    raw = mag.simulate_raw(u, field=1.0, hard_iron=[0.2, 0.1, -0.3], noise_std=0.002, rng=rng)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        cal = mag.calibrate(raw, model=model)
    cover = [str(x.message) for x in w if issubclass(x.category, mag.PoorCoverageWarning)]
    assert cover and "one hemisphere" in cover[0] and all(p in cover[0] for p in pair), cover
    assert any(issubclass(x.category, mag.CalibrationQualityWarning) for x in w)
    assert not cal.passed and any("poor coverage" in r for r in cal.quality.reasons)
    assert cal.checks["coverage"] is False
    # The offset along the uncovered axis is far less certain than across it.
    full = mag.calibrate(mag.simulate_raw(mag.field_directions(2000, rng=rng), field=1.0,
                                          hard_iron=[0.2, 0.1, -0.3], noise_std=0.002, rng=rng), model=model)
    assert cal.std[-1] > 1.5 * full.std[-1]


def test_quality_reasons_and_strict_mode():
    rng = np.random.default_rng(17)
    raw = mag.simulate_raw(mag.field_directions(300, rng=rng), field=0.48, hard_iron=[0.05, 0, 0],
                           noise_std=0.004, rng=rng)
    assert mag.calibrate(raw, model="sphere").passed
    with pytest.warns(mag.CalibrationQualityWarning, match="too few samples"):
        cal = mag.calibrate(raw, model="sphere", min_samples=1000)
    assert cal.quality.reasons[0].startswith("too few samples")
    with pytest.warns(mag.CalibrationQualityWarning, match="radius"):
        c = mag.calibrate(raw, model="sphere", field_range=mag.EARTH_FIELD_UT)  # gauss taken for µT
    assert any("plausible Earth-field range" in r for r in c.quality.reasons) and c.checks["radius"] is False
    good = mag.calibrate(raw, model="sphere", field_range=mag.EARTH_FIELD_GA)
    assert good.passed and good.checks == {"samples": True, "coverage": True, "fitness": True, "radius": True,
                                           "positive_definite": True}
    with pytest.warns(mag.CalibrationQualityWarning, match="poor coverage"):
        mag.calibrate(raw, model="sphere", n_sectors=1000)              # 300 samples cannot fill 1000 sectors
    with pytest.raises(ValueError, match="fitness .* above the threshold"):
        mag.calibrate(raw, model="sphere", max_fitness=1e-4, strict=True)
    q = mag.check_quality(cal, raw, min_samples=10, max_fitness=1.0)
    assert q.passed and q.thresholds["max_fitness"] == 1.0 and q.n_samples == 300
    assert all(q.checks.values()) and "radius" not in q.checks          # no field_range: not checked
    assert len(repr(q)) <= MAX_REPR


# ---- measurement model ------------------------------------------------------------------------

def test_measure_without_noise_is_the_rotated_field():
    rng = np.random.default_rng(18)
    R = euler_to_matrix(rng.uniform(-3, 3, 50), rng.uniform(-1.4, 1.4, 50), rng.uniform(-3, 3, 50))
    m_e = mag.earth_field(1.0, np.deg2rad(58.0), np.deg2rad(-7.0))
    assert np.linalg.norm(m_e) == pytest.approx(1.0)
    m = mag.measure(R, m_e, 0.01, noise_density=0.0, bias_density=0.0, rng=rng)
    np.testing.assert_allclose(m.m_m, np.einsum("nji,j->ni", R, m_e), atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(m.m_m, axis=1), 1.0)


def test_measure_bias_random_walk_and_current_interference():
    rng = np.random.default_rng(19)
    n, dt = 20_000, 0.01
    current = np.where(np.arange(n) < n // 2, 0.0, 25.0)                 # motors start half-way
    gain = np.array([0.004, -0.002, 0.01])                                 # per ampere
    m = mag.measure(np.eye(3), mag.earth_field(1.0, 1.0), dt, noise_density=4e-4, bias_density=1e-4,
                    current=current, current_gain=gain, rng=rng)
    np.testing.assert_allclose(m.interference[-1], 25.0 * gain)
    np.testing.assert_allclose(m.interference[0], 0.0)
    steps = np.diff(m.bias, axis=0)
    assert steps.std() == pytest.approx(1e-4 * np.sqrt(dt), rel=0.05)
    white = m.m_m - mag.earth_field(1.0, 1.0) - m.bias - m.interference
    assert white.std() == pytest.approx(4e-4 / np.sqrt(dt), rel=0.05)
    with pytest.raises(ValueError, match="current_gain"):
        mag.measure(np.eye(3), mag.earth_field(), dt, current=current, rng=rng)
    with pytest.raises(ValueError, match="one value per sample"):
        mag.measure(np.broadcast_to(np.eye(3), (5, 3, 3)), mag.earth_field(), dt, current=np.ones(4),
                    current_gain=gain, rng=rng)
    with pytest.raises(ValueError, match="m_earth"):
        mag.measure(np.eye(3), [1.0, 0.0], dt, rng=rng)


def test_fit_current_gain_recovers_the_interference():
    rng = np.random.default_rng(20)
    I = rng.uniform(0, 30, 3000)
    gain = np.array([0.004, -0.002, 0.01])
    m = mag.measure(np.eye(3), mag.earth_field(1.0, 1.0), 0.01, bias_density=0.0, current=I,
                    current_gain=gain, rng=rng)
    m0, k = mag.fit_current_gain(m.m_m, I)
    np.testing.assert_allclose(k, gain, atol=2e-5)
    np.testing.assert_allclose(m0, mag.earth_field(1.0, 1.0), atol=5e-4)
    with pytest.raises(ValueError, match="never changes"):
        mag.fit_current_gain(m.m_m, np.full(3000, 5.0))


# ---- heading ----------------------------------------------------------------------------------

# NOAA/NCEI's published WMM-2025 test values (WMM2025_TEST_VALUES.txt): date, height (km),
# lat, lon (deg), X, Y, Z, F (nT), I, D (deg).
WMM2025_TEST_VALUES = [
    (2025.0, 0.0, 80.0, 0.0, 6521.6, 145.9, 54791.5, 55178.5, 83.21, 1.28),
    (2025.0, 0.0, 0.0, 120.0, 39677.8, -109.6, -10580.2, 41064.3, -14.93, -0.16),
    (2025.0, 0.0, -80.0, 240.0, 6117.5, 15751.9, -52022.5, 54698.2, -72.00, 68.78),
    (2025.0, 100.0, 80.0, 0.0, 6216.0, 92.4, 52598.8, 52964.9, 83.26, 0.85),
    (2027.5, 0.0, 0.0, 120.0, 39701.6, -167.4, -10381.8, 41036.9, -14.65, -0.24),
    (2027.5, 100.0, -80.0, 240.0, 5984.0, 14760.1, -49317.7, 51825.7, -72.10, 67.93),
]


@pytest.mark.parametrize("year, h_km, lat, lon, X, Y, Z, F, I, D", WMM2025_TEST_VALUES)
def test_geomagnetic_field_matches_noaa_test_values(year, h_km, lat, lon, X, Y, Z, F, I, D):
    g = mag.geomagnetic_field(np.deg2rad(lat), np.deg2rad(lon), h_km * 1e3, date=year)
    np.testing.assert_allclose(g.vector * 1e9, [X, Y, Z], atol=0.06)   # the table rounds to 0.1 nT
    assert g.intensity * 1e9 == pytest.approx(F, abs=0.06)
    assert np.rad2deg(g.inclination) == pytest.approx(I, abs=0.006)
    assert np.rad2deg(g.declination) == pytest.approx(D, abs=0.006)
    assert g.model == "WMM-2025" and g.year == year
    # The parts agree with each other and with the lecture's earth_field.
    np.testing.assert_allclose(mag.earth_field(g.intensity, g.inclination, g.declination), g.vector, rtol=1e-9)
    assert g.horizontal == pytest.approx(np.hypot(*g.vector[:2]))


def test_geomagnetic_field_dates_and_models():
    lat, lon = np.deg2rad(39.98), np.deg2rad(116.35)
    a = mag.geomagnetic_field(lat, lon, date="2026-10-01")
    for same in (datetime.date(2026, 10, 1), np.datetime64("2026-10-01"), 2026 + 273 / 365):
        assert mag.geomagnetic_field(lat, lon, date=same).declination == pytest.approx(a.declination, abs=1e-12)
    # Beijing's declination is west and drifts west by a few hundredths of a degree a year.
    later = mag.geomagnetic_field(lat, lon, date=2029.9)
    assert -8.5 < np.rad2deg(a.declination) < -6.5
    assert -0.2 < np.rad2deg(later.declination - a.declination) / 3.15 < 0.0
    assert 0 < a.declination_uncertainty < np.deg2rad(1.0)
    assert mag.geomagnetic_field(lat, lon, date=2022.0).model == "WMM-2020"
    # Longitude east of 180° and its negative twin are the same place.
    assert mag.geomagnetic_field(lat, lon - 2 * np.pi, date=2026.0).declination == pytest.approx(
        mag.geomagnetic_field(lat, lon, date=2026.0).declination, abs=1e-12)


def test_geomagnetic_field_bad_input_and_pole_warning():
    with pytest.raises(ValueError, match="radians.*deg2rad"):
        mag.geomagnetic_field(39.98, 116.35, date=2026.0)          # degrees by mistake
    with pytest.raises(ValueError, match="outside the World Magnetic Models"):
        mag.geomagnetic_field(0.7, 2.0, date=2031.0)
    with pytest.raises(ValueError, match="height"):
        mag.geomagnetic_field(0.7, 2.0, 2e6, date=2026.0)
    with pytest.raises(ValueError, match="one number"):
        mag.geomagnetic_field([0.7, 0.8], 2.0, date=2026.0)
    with pytest.raises(ValueError, match="finite"):
        mag.geomagnetic_field(np.nan, 2.0, date=2026.0)
    with pytest.raises(ValueError, match="ISO date"):
        mag.geomagnetic_field(0.7, 2.0, date="1 October")
    with pytest.raises(TypeError, match="decimal year"):
        mag.geomagnetic_field(0.7, 2.0, date=None)
    # Near the north magnetic pole (about 86° N, 140° E in 2026) the horizontal field vanishes.
    with pytest.warns(mag.HorizontalFieldWarning, match="blackout"):
        mag.geomagnetic_field(np.deg2rad(86.0), np.deg2rad(140.0), date=2026.0)


def test_tilt_compensated_heading_with_declination():
    rng = np.random.default_rng(21)
    n = 200
    psi = rng.uniform(-np.pi, np.pi, n)
    R = euler_to_matrix(psi, rng.uniform(-1.3, 1.3, n), rng.uniform(-3.0, 3.0, n))
    D = np.deg2rad(-7.0)
    m_e = mag.earth_field(0.5, np.deg2rad(58.0), D)
    m_b = np.einsum("nji,j->ni", R, m_e)
    f = acc.specific_force(R)
    got = mag.heading(m_b, f, declination=D)
    np.testing.assert_allclose(mag.wrap_angle(got - psi), 0.0, atol=1e-9)
    # Magnetic heading: the same minus the declination; the scale of m and f does not matter.
    np.testing.assert_allclose(mag.wrap_angle(mag.heading(3.0 * m_b, f / 9.8) - (psi - D)), 0.0, atol=1e-9)
    theta, phi = acc.tilt(f)
    np.testing.assert_allclose(mag.heading(m_b, theta=theta, phi=phi, declination=D), got)
    assert (got >= -np.pi).all() and (got < np.pi).all()


def test_tilt_compensation_matters_when_tilted():
    R = euler_to_matrix(0.0, 0.0, np.deg2rad(20.0))                  # rolled 20°, heading north
    m_b = R.T @ mag.earth_field(1.0, np.deg2rad(60.0), 0.0)
    naive = np.arctan2(-m_b[1], m_b[0])                                # ignores the tilt
    assert abs(np.rad2deg(naive)) > 30
    assert mag.heading(m_b, acc.specific_force(R)) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(mag.tilt_compensate(m_b, 0.0, np.deg2rad(20.0)),
                               mag.earth_field(1.0, np.deg2rad(60.0), 0.0), atol=1e-12)
    with pytest.raises(ValueError, match="theta and phi"):
        mag.heading(m_b)


def test_wrap_angle():
    np.testing.assert_allclose(mag.wrap_angle([np.pi, -np.pi, 3 * np.pi / 2, 0.1]), [-np.pi, -np.pi, -np.pi / 2, 0.1])


def test_field_directions_kinds_and_errors():
    rng = np.random.default_rng(22)
    u = mag.field_directions(500, rng=rng, kind="hemisphere", axis=0)
    assert (u[:, 0] >= 0).all()
    u = mag.field_directions(500, rng=rng, kind="cap", axis=1, max_angle=0.3)
    assert (u[:, 1] >= np.cos(0.3) - 1e-12).all()
    u = mag.field_directions(10, rng=rng, kind="plane", axis=0, height=-0.2)
    np.testing.assert_allclose(u[:, 0], -0.2)
    with pytest.raises(ValueError, match="max_angle"):
        mag.field_directions(5, rng=rng, kind="cap")
    with pytest.raises(ValueError, match="unknown kind"):
        mag.field_directions(5, rng=rng, kind="torus")
    with pytest.raises(ValueError, match="Generator"):
        mag.field_directions(5, rng=0)
    with pytest.raises(ValueError, match="rng"):
        mag.simulate_raw(u, noise_std=0.1)


# ---- real data --------------------------------------------------------------------------------

def test_qmc5883l_recording_calibrates():
    rec = datasets.load_qmc5883l_full_sphere()
    assert rec.mag.shape == (22745, 3) and rec.rate == 50.0 and rec.static.sum() == 3000
    cal = mag.calibrate(rec.mag, model="ellipsoid")
    assert cal.passed and cal.coverage >= 0.95
    np.testing.assert_allclose(cal.center, [6195, 252, 3476], atol=5)   # counts
    assert 1060 < cal.radius < 1085
    assert cal.rms < 0.03 < cal.stages["sphere"]                           # soft iron matters here
    assert _quiet(mag.calibrate, rec.mag, model="diagonal").rms > cal.rms  # so do its rotated axes


def test_qmc5883l_ellipsoid_is_px4s():
    # PX4's own LM ellipsoid (mag.reference.px4_lm_fit()) reaches the same minimum: the same offset to its
    # float32 precision, the same soft-iron matrix up to its normalisation to PX4's sphere radius.
    rec = datasets.load_qmc5883l_full_sphere()
    cal = mag.calibrate(rec.mag, model="ellipsoid")
    px4 = mag.reference.px4_lm_fit()
    (d0, d1, d2), (o0, o1, o2) = px4["diag"], px4["offdiag"]
    S = np.array([[d0, o0, o1], [o0, d1, o2], [o1, o2, d2]])
    np.testing.assert_allclose(cal.center, px4["offset"], atol=1e-3)                     # counts
    np.testing.assert_allclose(cal.soft_iron * px4["sphere_radius"] / cal.radius, S, atol=1e-6)
    # PX4's sphere stage, started from offset 0 as its commander does, stops elsewhere and PX4 rejects
    # the recording; ours starts from the closed-form ellipsoid.
    assert not px4["accepted_by_px4"] and cal.passed
    assert np.linalg.norm(np.subtract(px4["sphere_offset"], cal.center)) > 100
    assert px4["commit"] == "25ed6b67fb1174d88b4834076ec812c3fabd139d" and px4["run"]["seconds"] == 0.22


def test_px4_bench_log_has_too_little_coverage():
    rec = datasets.load_px4_bench_magnetometer()
    assert rec.unit == "Ga" and rec.acc.shape == rec.mag.shape
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        cal = mag.calibrate(rec.mag, model="sphere", field_range=mag.EARTH_FIELD_GA)
    assert any(issubclass(x.category, mag.PoorCoverageWarning) for x in w)
    assert cal.coverage < 0.1 and not cal.passed
    assert any("radius" in r for r in cal.quality.reasons)
    with pytest.raises(ValueError):
        mag.calibrate(rec.mag, model="ellipsoid")


# ---- ArduPilot's compass parameters ---------------------------------------------------------------

def test_ardupilot_compass_parameters_round_trip_on_the_real_log():
    log = datasets.load_ardupilot_pixhawk_dataflash()
    for i, s in enumerate(("", "2")):
        field = float(np.linalg.norm(log.mag[i].mag, axis=1).mean())
        cal = mag.from_ardupilot(log.params, instance=i, target_norm=field)
        np.testing.assert_array_equal(cal.b, [log.params[f"COMPASS_OFS{s}_{ax}"] for ax in "XYZ"])
        M = cal.A
        np.testing.assert_allclose(np.diag(M), [log.params[f"COMPASS_DIA{s}_{ax}"] for ax in "XYZ"])
        assert M[0, 1] == pytest.approx(log.params[f"COMPASS_ODI{s}_X"])
        assert M[1, 2] == pytest.approx(log.params[f"COMPASS_ODI{s}_Z"])
        back = mag.to_ardupilot(cal, instance=i)
        for k, v in back.items():
            assert v == pytest.approx(log.params[k], rel=1e-12, abs=1e-12), k
        # ArduPilot's correction M (m' + ofs) is the lecture's T_c K_c (m' + b'_c)
        raw = np.array([[300.0, -50.0, -500.0]])
        np.testing.assert_allclose(cal.apply(raw), (raw + cal.b) @ M.T)
        assert cal.target_norm == cal.radius == pytest.approx(field)
    # the log's MAG rows carry the offsets in use (whole milligauss)
    assert log.dataflash["MAG"]["OfsX"][0] == int(log.params["COMPASS_OFS_X"])


def test_ardupilot_compass_round_trip_of_a_fit():
    rng = np.random.default_rng(19)
    soft = np.array([[1.05, 0.02, 0.0], [0.02, 0.97, -0.01], [0.0, -0.01, 1.0]])
    raw = mag.simulate_raw(mag.field_directions(600, rng=rng), field=550.0, hard_iron=[-120, 80, 200],
                           soft_iron=soft, noise_std=0.5, rng=rng)
    cal = mag.calibrate(raw, model="ellipsoid")
    p = mag.to_ardupilot(cal, instance=1)
    np.testing.assert_allclose([p[f"COMPASS_OFS2_{ax}"] for ax in "XYZ"], [120, -80, -200], atol=1.0)
    back = mag.from_ardupilot(p, instance=1, target_norm=cal.radius)
    # ArduPilot keeps milligauss: its output is the lecture's normalised field times the radius
    np.testing.assert_allclose(back.apply(raw), cal.apply(raw) * cal.radius, rtol=1e-9)
    assert mag.to_ardupilot(back, instance=1) == pytest.approx(p)
    with pytest.raises(ValueError, match="instances"):
        mag.to_ardupilot(cal, instance=5)
    missing = r"^ArduPilot parameter COMPASS_OFS_X is missing \(is compass 0 configured\?\)$"
    with pytest.raises(ValueError, match=missing):
        mag.from_ardupilot({}, instance=0)
    with pytest.raises(ValueError, match="^COMPASS_DIA/ODI of instance 1 do not form a positive definite matrix"):
        mag.from_ardupilot({**p, "COMPASS_DIA2_X": -1.0}, instance=1)
    with pytest.raises(ValueError, match="^target_norm must be a positive number, got 0.0$"):
        mag.from_ardupilot(p, instance=1, target_norm=0.0)


def _gauss_fit(rng, n=600):
    """A calibration of raw readings in gauss (PX4's unit), with soft iron."""
    soft = np.array([[1.05, 0.02, 0.01], [0.02, 0.97, -0.01], [0.01, -0.01, 1.0]])
    raw = mag.simulate_raw(mag.field_directions(n, rng=rng), field=0.5, hard_iron=[0.12, -0.05, 0.2],
                           soft_iron=soft, noise_std=5e-4, rng=rng)
    return raw, mag.calibrate(raw, model="ellipsoid")


# ---- PX4's magnetometer parameters ------------------------------------------------------------------

def test_px4_parameters_round_trip_of_a_fit():
    raw, cal = _gauss_fit(np.random.default_rng(23))
    p = mag.to_px4(cal, instance=2)
    assert sorted(p) == sorted(f"CAL_MAG2_{ax}{w}" for ax in "XYZ" for w in ("OFF", "SCALE", "ODIAG"))
    np.testing.assert_allclose([p[f"CAL_MAG2_{ax}OFF"] for ax in "XYZ"], [0.12, -0.05, 0.2], atol=2e-4)
    S = cal.soft_iron
    assert (p["CAL_MAG2_XODIAG"], p["CAL_MAG2_YODIAG"], p["CAL_MAG2_ZODIAG"]) == (S[0, 1], S[0, 2], S[1, 2])
    # PX4's correction S (raw − OFF) is the lecture's, in gauss
    back = mag.from_px4(p, instance=2, target_norm=cal.radius)
    np.testing.assert_allclose(back.apply(raw), cal.apply(raw) * cal.radius, rtol=1e-9)
    np.testing.assert_allclose(back.center, cal.center)
    assert mag.to_px4(back, instance=2) == pytest.approx(p)
    # the documented names, and the same matrix as ArduPilot's (another offset sign)
    names = set(mag.to_px4(cal))
    assert {"CAL_MAG0_XOFF", "CAL_MAG0_XSCALE", "CAL_MAG0_XODIAG", "CAL_MAG0_YODIAG", "CAL_MAG0_ZODIAG"} <= names
    ap = mag.to_ardupilot(cal)
    assert ap["COMPASS_DIA_X"] == p["CAL_MAG2_XSCALE"] and ap["COMPASS_ODI_Z"] == p["CAL_MAG2_ZODIAG"]
    assert ap["COMPASS_OFS_Y"] == -p["CAL_MAG2_YOFF"]


def test_px4_parameters_refuse_what_px4_cannot_store():
    raw, cal = _gauss_fit(np.random.default_rng(24))
    tilted = mag.MagCalibration.from_dict({"model": "lecture", "params": {
        "dpsi": 0.05, "dtheta": 0.0, "dphi": 0.0, "s_x": 1.0, "s_y": 1.0, "s_z": 1.0, "b_x": 0, "b_y": 0, "b_z": 0}})
    for to, who in ((mag.to_px4, "PX4"), (mag.to_ardupilot, "ArduPilot")):
        with pytest.raises(ValueError, match=f"^{who} stores a symmetric correction matrix.*model='ellipsoid'"):
            to(tilted)
    with pytest.raises(ValueError, match=r"^PX4 has compass instances 0, 1, 2 and 3, got 4$"):
        mag.to_px4(cal, instance=4)
    with pytest.raises(ValueError, match=r"^PX4 parameter CAL_MAG1_XOFF is missing"):
        mag.from_px4({}, instance=1)
    with pytest.raises(ValueError, match="positive definite"):
        mag.from_px4({**mag.to_px4(cal), "CAL_MAG0_YSCALE": -1.0})
    with pytest.raises(ValueError, match="^target_norm must be a positive number"):
        mag.from_px4(mag.to_px4(cal), target_norm=-0.5)
    with pytest.raises(TypeError):
        mag.to_px4(cal, 1)                     # instance is keyword-only (a new function: no old form)


def test_px4_parameters_read_back_from_a_real_ulog():
    # the PX4 bench log's own calibration (firmware of its day: offsets and scales, no ODIAG yet)
    log = _ulog.open_ulog(datasets.path("imu", "px4_bench_ulog", "sample.ulg"))
    params = log.initial_parameters
    cal = mag.from_px4(params, target_norm=0.5)
    np.testing.assert_array_equal(cal.center, [params[f"CAL_MAG0_{ax}OFF"] for ax in "XYZ"])
    np.testing.assert_allclose(cal.soft_iron, np.eye(3))
    back = mag.to_px4(cal)
    for k in back:
        assert back[k] == pytest.approx(params.get(k, 0.0), rel=1e-12, abs=1e-12), k
    assert len([k for k in back if k in params]) == 6                 # OFF and SCALE were logged
    # PX4 corrects as raw − OFF: the lecture's b'_c is −OFF
    np.testing.assert_allclose(cal.apply([[0.3, 0.0, 0.4]]), [[0.3, 0.0, 0.4]] - cal.center)


# ---- the shape every calibration shares (issue 20) ----------------------------------------------------

def test_repr_is_short_and_names_the_fit():
    raw, cal = _gauss_fit(np.random.default_rng(25), n=2000)
    text = repr(cal)
    assert len(text) <= MAX_REPR and text.startswith("MagCalibration(model='ellipsoid', 9 params")
    assert "passed" in text and "NOT" not in text
    assert len(repr(cal.algebraic)) <= MAX_REPR and len(repr(cal.quality)) <= MAX_REPR
    m = mag.measure(np.broadcast_to(np.eye(3), (5000, 3, 3)), mag.earth_field(), 0.01, rng=np.random.default_rng(0))
    assert len(repr(m)) <= MAX_REPR


def test_singular_values_are_of_the_column_normalised_jacobian():
    # the same data give the same conditioning as the generic norm fit (the accelerometer's)
    rng = np.random.default_rng(26)
    raw = mag.simulate_raw(mag.field_directions(800, rng=rng), field=400.0, hard_iron=[50, 0, -20],
                           soft_iron=np.diag([1.1, 0.95, 1.0]), noise_std=1.0, rng=rng)
    cal = mag.calibrate(raw, model="diagonal")
    ref = triaxial.fit_norm(raw, 1.0, model="diagonal")
    np.testing.assert_allclose(cal.singular_values, ref.singular_values, rtol=1e-8)
    assert cal.condition == pytest.approx(ref.condition, rel=1e-8) and cal.condition < 50
    assert cal.singular_values[0] == pytest.approx(np.sqrt(6) * 1.0, rel=0.5)   # scale-free: O(1), not O(counts)
    ell = mag.calibrate(raw, model="ellipsoid")
    assert ell.rank == 9 and ell.condition < 100


def test_a_fit_that_stops_on_its_iteration_limit_warns(monkeypatch):
    rng = np.random.default_rng(27)
    raw = mag.simulate_raw(mag.field_directions(800, rng=rng), field=300.0, hard_iron=[40, -20, 10],
                           soft_iron=_soft_iron(rng), noise_std=1.0, rng=rng)

    def one_step(*args, **kwargs):
        return solve(*args, **{**kwargs, "lm": {**kwargs["lm"], "max_iter": 1}})

    monkeypatch.setattr(mag_fit, "solve", one_step)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        cal = mag.calibrate(raw, model="ellipsoid")
    stops = [str(x.message) for x in w if issubclass(x.category, ConvergenceWarning)]
    assert len(stops) == 1 and stops[0].startswith("the magnetometer's 'ellipsoid' fit did not converge "
                                                   "(the iteration limit max_iter=1 was reached)"), stops
    assert not cal.converged and not cal.passed
    assert cal.message.startswith("the magnetometer's 'ellipsoid' fit did not converge")


# ---- old spellings: one release, with a warning --------------------------------------------------------

def test_old_spellings_of_calibrate_warn_and_agree():
    rng = np.random.default_rng(28)
    raw = mag.simulate_raw(mag.field_directions(600, rng=rng), field=300.0, hard_iron=[40, -20, 10],
                           soft_iron=_soft_iron(rng), noise_std=1.0, rng=rng)
    new = mag.calibrate(raw, model="ellipsoid", target_norm=0.5)
    with pytest.warns(DeprecationWarning, match=r"^mcsensors: calibrate\(samples, 'ellipsoid', 0.5\) .*"
                                                r"use calibrate\(samples, model='ellipsoid', target_norm=0.5\)"):
        old = mag.calibrate(raw, "ellipsoid", 0.5)
    np.testing.assert_array_equal(old.params, new.params)
    with pytest.warns(DeprecationWarning, match=r"use calibrate\(samples, model='ellipsoid'\)"):
        mag.calibrate(raw, "ellipsoid")
    with pytest.warns(DeprecationWarning,
                      match=r"calibrate\(field_norm=\) is deprecated.*use calibrate\(target_norm=\)"):
        old = mag.calibrate(raw, model="ellipsoid", field_norm=0.5)
    np.testing.assert_array_equal(old.params, new.params)
    # a number where the model goes meant the norm (it used to fail with "unknown model 1.0")
    with pytest.warns(DeprecationWarning, match=r"a number where the model goes: taken as target_norm.*"
                                                r"use calibrate\(samples, target_norm=0.5\)"):
        diag = mag.calibrate(raw, 0.5)
    np.testing.assert_array_equal(diag.params, mag.calibrate(raw, target_norm=0.5).params)
    assert diag.model == "diagonal"
    with pytest.raises(TypeError, match="both field_norm= .* and target_norm="):
        mag.calibrate(raw, field_norm=1.0, target_norm=1.0)
    with pytest.raises(TypeError, match="model both by position and by keyword"):
        mag.calibrate(raw, "sphere", model="sphere")
    with pytest.raises(TypeError, match="1 positional argument"):
        mag.calibrate(raw, "sphere", 1.0, None)
    with pytest.warns(DeprecationWarning, match=r"MagCalibration.offset is deprecated.*use MagCalibration.center"):
        np.testing.assert_array_equal(new.offset, new.center)


def test_old_spellings_of_the_helpers_warn_and_agree():
    rng = np.random.default_rng(29)
    S = np.diag([1.2, 1.0, 0.8])
    new = mag.params_from_distortion([1, 2, 3], soft_iron=S, field=2.0, target_norm=0.5)
    with pytest.warns(DeprecationWarning,
                      match=r"(?s)params_from_distortion\(hard_iron, soft_iron=.*field=2.0, target_norm=0.5\)"):
        np.testing.assert_array_equal(mag.params_from_distortion([1, 2, 3], S, 2.0, 0.5), new)
    with pytest.warns(DeprecationWarning, match="field_norm="):
        np.testing.assert_array_equal(mag.params_from_distortion([1, 2, 3], soft_iron=S, field=2.0,
                                                                 field_norm=0.5), new)
    raw = mag.simulate_raw(mag.field_directions(300, rng=rng), field=2.0, soft_iron=S)
    e = mag.fit_ellipsoid_algebraic(raw, method="quadric")
    with pytest.warns(DeprecationWarning, match=r"fit_ellipsoid_algebraic\(samples, method='quadric'\)"):
        np.testing.assert_array_equal(mag.fit_ellipsoid_algebraic(raw, "quadric").M, e.M)
    with pytest.warns(DeprecationWarning,
                      match=r"AlgebraicEllipsoid.correction\(0.5\) is .*correction\(target_norm=0.5\)"):
        np.testing.assert_array_equal(e.correction(0.5), e.correction(target_norm=0.5))
    with pytest.warns(DeprecationWarning, match=r"correction\(field_norm=\)"):
        np.testing.assert_array_equal(e.correction(field_norm=0.5), e.correction(target_norm=0.5))
    theta = [0.01, -0.02, 0.03, 1.1, 0.9, 1.0, 0.1, 0.2, -0.3]
    with pytest.warns(DeprecationWarning, match=r"use h_c\(params, raw, model='diagonal'\)"):
        np.testing.assert_array_equal(mag.h_c(theta[3:], raw, "diagonal"), mag.h_c(theta[3:], raw))
    with pytest.raises(ValueError, match="cannot tell the model from 5 parameters"):
        mag.h_c(np.ones(5), raw)
    u = mag.field_directions(500, rng=rng)
    for f, args in ((mag.sector_index, (u, 40)), (mag.sector_counts, (u, 40)), (mag.coverage, (u, 40))):
        with pytest.warns(DeprecationWarning, match=rf"use {f.__name__}\(directions, n=40\)"):
            np.testing.assert_array_equal(f(*args), f(u, n=40))
    with pytest.warns(DeprecationWarning, match=r"use coverage\(directions, n=40, min_count=2\)"):
        assert mag.coverage(u, 40, 2) == mag.coverage(u, n=40, min_count=2)
    with pytest.warns(DeprecationWarning, match=r"sphere_sectors\(40\) is deprecated.*use sphere_sectors\(n=40\)$"):
        np.testing.assert_array_equal(mag.sphere_sectors(40)[1], mag.sphere_sectors(n=40)[1])


def test_old_spellings_of_the_exports_and_the_reference_constant():
    raw, cal = _gauss_fit(np.random.default_rng(30))
    p = mag.to_ardupilot(cal, instance=1)
    with pytest.warns(DeprecationWarning, match=r"use to_ardupilot\(cal, instance=1\)"):
        assert mag.to_ardupilot(cal, 1) == p
    new = mag.from_ardupilot(p, instance=1, target_norm=500.0)
    with pytest.warns(DeprecationWarning, match=r"use from_ardupilot\(params, instance=1, target_norm=500.0\)"):
        old = mag.from_ardupilot(p, 1, 500.0)
    with pytest.warns(DeprecationWarning, match=r"from_ardupilot\(field_norm=\)"):
        old2 = mag.from_ardupilot(p, instance=1, field_norm=500.0)
    for o in (old, old2):
        np.testing.assert_array_equal(o.params, new.params)
        assert o.target_norm == 500.0
    with pytest.warns(DeprecationWarning, match=r"magnetometer.PX4_LM_FIT_QMC5883L is deprecated.*"
                                                r"use mcsensors.magnetometer.reference.px4_lm_fit\(\)"):
        const = mag.PX4_LM_FIT_QMC5883L
    # today's constant, value for value (tuples, seconds at the top level)
    assert const == {
        "commit": "25ed6b67fb1174d88b4834076ec812c3fabd139d",
        "sphere_radius": 1233.7371826171875,
        "sphere_offset": (6230.41455078125, 479.1904296875, 3507.16259765625),
        "accepted_by_px4": False,
        "offset": (6194.85546875, 251.53813171386719, 3476.475830078125),
        "diag": (1.1396421194076538, 1.7205694913864136, 0.77785766124725342),
        "offdiag": (-0.035132378339767456, -0.0074113938026130199, -0.050681676715612411),
        "seconds": 0.22,
    }
    assert "PX4_LM_FIT_QMC5883L" not in mag.__all__
    with pytest.raises(AttributeError, match="has no attribute 'PX4_LM_FIT'"):
        mag.PX4_LM_FIT
