"""mcsensors.magnetometer: models, closed-form and iterative ellipsoid fits, coverage, quality, heading."""

import datetime
import warnings

import numpy as np
import pytest

from mcsensors import accelerometer as acc
from mcsensors import datasets
from mcsensors import magnetometer as mag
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
    p = mag.params_from_distortion([10, -3, 7], S, field=48.0, field_norm=1.0)
    np.testing.assert_allclose(np.linalg.norm(mag.h_c(p, raw, "ellipsoid"), axis=1), 1.0, rtol=1e-12)


# ---- equal-area sectors and coverage ----------------------------------------------------------

@pytest.mark.parametrize("n", [2, 3, 6, 12, 40, 80, 100, 257, 1000])
def test_sphere_sectors_have_equal_area(n):
    z, counts = mag.sphere_sectors(n)
    assert counts.sum() == n and (counts >= 1).all()
    assert z[0] == pytest.approx(1.0) and z[-1] == pytest.approx(-1.0)
    np.testing.assert_allclose(2 * np.pi * -np.diff(z) / counts, 4 * np.pi / n, rtol=1e-12)


def test_uniform_directions_fill_sectors_evenly():
    rng = np.random.default_rng(2)
    n, N = 100, 200_000
    counts = mag.sector_counts(mag.field_directions(N, rng=rng), n)
    expected = N / n
    # Each count is binomial(N, 1/n): within 5 sigma of N/n if the sectors have equal area.
    assert np.abs(counts - expected).max() < 5 * np.sqrt(expected)
    idx = mag.sector_index(rng.normal(size=(1000, 3)), n)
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
    A = e.correction(1.0)
    np.testing.assert_allclose(np.linalg.norm((raw - e.center) @ A.T, axis=1), 1.0, rtol=1e-8)


def test_li_griffiths_is_always_an_ellipsoid_but_the_quadric_need_not_be():
    rng = np.random.default_rng(5)
    # Turned about one axis only: the unconstrained quadric often becomes a hyperboloid, Li–Griffiths cannot.
    found = False
    for _ in range(20):
        raw = mag.simulate_raw(mag.field_directions(200, rng=rng, kind="plane", height=0.5),
                               noise_std=0.005, rng=rng)
        assert mag.fit_ellipsoid_algebraic(raw, "li-griffiths").is_ellipsoid
        q = mag.fit_ellipsoid_algebraic(raw, "quadric")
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
        num = approx_derivative(lambda q: mag._residuals(q, x, model, 1.0), p)
        np.testing.assert_allclose(mag._jacobian(p, x, model, 1.0), num, atol=1e-7)


@pytest.mark.parametrize("seed", range(5))
def test_ellipsoid_recovers_random_ground_truth(seed):
    rng = np.random.default_rng(100 + seed)
    S = _soft_iron(rng)
    o = rng.normal(0, 200.0, 3)
    F = rng.uniform(200, 600)
    raw = mag.simulate_raw(mag.field_directions(1500, rng=rng), field=F, hard_iron=o, soft_iron=S,
                           noise_std=2.0, rng=rng)
    cal = mag.calibrate(raw, model="ellipsoid")
    truth = mag.params_from_distortion(o, S, field=F)
    assert (np.abs(cal.params - truth) < 6 * cal.std).all(), (cal.params - truth) / cal.std
    assert cal.quality.passed and cal.coverage > 0.95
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
    np.testing.assert_allclose(cal.apply(raw), mag.h_c(cal.params, raw, "ellipsoid"))
    np.testing.assert_allclose(cal.offset, -cal.b)
    in_sensor_units = (raw - cal.offset) @ cal.soft_iron.T
    assert np.mean(np.linalg.norm(in_sensor_units, axis=1)) == pytest.approx(cal.radius, rel=1e-3)
    assert cal.fitness == pytest.approx(cal.rms * cal.radius)
    assert cal.residuals.shape == (len(raw),)
    assert cal.cost_after == pytest.approx(np.sum(cal.residuals ** 2))
    assert cal.cost_after < 1e-3 * cal.cost_before
    assert "a_xy" in cal.as_table()
    assert cal.algebraic is not None and cal.algebraic.is_ellipsoid


def test_field_norm_rescales_the_matrix_only():
    rng = np.random.default_rng(8)
    raw = mag.simulate_raw(mag.field_directions(600, rng=rng), field=300.0, hard_iron=[40, -20, 10],
                           soft_iron=_soft_iron(rng), noise_std=1.0, rng=rng)
    c1 = mag.calibrate(raw, model="ellipsoid")
    c48 = mag.calibrate(raw, model="ellipsoid", field_norm=0.48)
    np.testing.assert_allclose(c48.A, 0.48 * c1.A, rtol=1e-6)
    np.testing.assert_allclose(c48.offset, c1.offset, atol=1e-4)
    assert c48.radius == pytest.approx(c1.radius, rel=1e-8)
    assert np.linalg.norm(c48.apply(raw), axis=1).mean() == pytest.approx(0.48, rel=1e-3)
    with pytest.raises(ValueError, match="positive"):
        mag.calibrate(raw, field_norm=-1.0)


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
    np.testing.assert_allclose(c.offset, [0.3, -0.1, 0.2], atol=1e-3)
    assert c.quality.passed and c.rms < 0.005
    with pytest.warns(mag.CalibrationQualityWarning, match="fitness"):
        cs = mag.calibrate(soft, model="sphere")
    assert cs.rms > 0.05 and not cs.quality.passed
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
    x0 = mag.params_from_distortion([0.5, 0, 0], np.diag([1.1, 1.0, -0.9]), field=2.0)  # z flipped
    cal = mag.calibrate(raw, model="ellipsoid", x0=x0)
    assert np.linalg.eigvalsh(cal.A).min() > 0
    np.testing.assert_allclose(cal.params, mag.params_from_distortion([0.5, 0, 0], np.diag([1.1, 1.0, 0.9]),
                                                                      field=2.0), atol=2e-3)


def test_to_dict_round_trip():
    rng = np.random.default_rng(13)
    raw = mag.simulate_raw(mag.field_directions(400, rng=rng), field=50.0, hard_iron=[5, 1, -2],
                           soft_iron=_soft_iron(rng), noise_std=0.1, rng=rng)
    for model in ("ellipsoid", "sphere", "diagonal"):
        cal = _quiet(mag.calibrate, raw, model=model, field_norm=0.5)
        back = mag.MagCalibration.from_dict(cal.to_dict())
        np.testing.assert_allclose(back.apply(raw), cal.apply(raw))
        assert back.radius == pytest.approx(cal.radius) and back.model == model
    with pytest.raises(ValueError, match="needs parameter"):
        mag.MagCalibration.from_dict({"model": "sphere", "params": {"s": 1.0}})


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
    assert not cal.quality.passed and any("poor coverage" in r for r in cal.quality.reasons)
    # The offset along the uncovered axis is far less certain than across it.
    full = mag.calibrate(mag.simulate_raw(mag.field_directions(2000, rng=rng), field=1.0,
                                          hard_iron=[0.2, 0.1, -0.3], noise_std=0.002, rng=rng), model=model)
    assert cal.std[-1] > 1.5 * full.std[-1]


def test_quality_reasons_and_strict_mode():
    rng = np.random.default_rng(17)
    raw = mag.simulate_raw(mag.field_directions(300, rng=rng), field=0.48, hard_iron=[0.05, 0, 0],
                           noise_std=0.004, rng=rng)
    assert mag.calibrate(raw, model="sphere").quality.passed
    with pytest.warns(mag.CalibrationQualityWarning, match="too few samples"):
        cal = mag.calibrate(raw, model="sphere", min_samples=1000)
    assert cal.quality.reasons[0].startswith("too few samples")
    with pytest.warns(mag.CalibrationQualityWarning, match="radius"):
        c = mag.calibrate(raw, model="sphere", field_range=mag.EARTH_FIELD_UT)  # gauss taken for µT
    assert any("plausible Earth-field range" in r for r in c.quality.reasons)
    assert mag.calibrate(raw, model="sphere", field_range=mag.EARTH_FIELD_GA).quality.passed
    with pytest.warns(mag.CalibrationQualityWarning, match="poor coverage"):
        mag.calibrate(raw, model="sphere", n_sectors=1000)              # 300 samples cannot fill 1000 sectors
    with pytest.raises(ValueError, match="fitness .* above the threshold"):
        mag.calibrate(raw, model="sphere", max_fitness=1e-4, strict=True)
    q = mag.check_quality(cal, raw, min_samples=10, max_fitness=1.0)
    assert q.passed and q.thresholds["max_fitness"] == 1.0 and q.n_samples == 300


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
    assert cal.quality.passed and cal.coverage >= 0.95
    np.testing.assert_allclose(cal.offset, [6195, 252, 3476], atol=5)   # counts
    assert 1060 < cal.radius < 1085
    assert cal.rms < 0.03 < cal.stages["sphere"]                           # soft iron matters here
    assert _quiet(mag.calibrate, rec.mag, model="diagonal").rms > cal.rms  # so do its rotated axes


def test_qmc5883l_ellipsoid_is_px4s():
    # PX4's own LM ellipsoid (mag.PX4_LM_FIT_QMC5883L) reaches the same minimum: the same offset to its
    # float32 precision, the same soft-iron matrix up to its normalisation to PX4's sphere radius.
    rec = datasets.load_qmc5883l_full_sphere()
    cal = mag.calibrate(rec.mag, model="ellipsoid")
    px4 = mag.PX4_LM_FIT_QMC5883L
    (d0, d1, d2), (o0, o1, o2) = px4["diag"], px4["offdiag"]
    S = np.array([[d0, o0, o1], [o0, d1, o2], [o1, o2, d2]])
    np.testing.assert_allclose(cal.offset, px4["offset"], atol=1e-3)                     # counts
    np.testing.assert_allclose(cal.soft_iron * px4["sphere_radius"] / cal.radius, S, atol=1e-6)
    # PX4's sphere stage, started from offset 0 as its commander does, stops elsewhere and PX4 rejects
    # the recording; ours starts from the closed-form ellipsoid.
    assert not px4["accepted_by_px4"] and cal.quality.passed
    assert np.linalg.norm(np.subtract(px4["sphere_offset"], cal.offset)) > 100


def test_px4_bench_log_has_too_little_coverage():
    rec = datasets.load_px4_bench_magnetometer()
    assert rec.unit == "Ga" and rec.acc.shape == rec.mag.shape
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        cal = mag.calibrate(rec.mag, model="sphere", field_range=mag.EARTH_FIELD_GA)
    assert any(issubclass(x.category, mag.PoorCoverageWarning) for x in w)
    assert cal.coverage < 0.1 and not cal.quality.passed
    assert any("radius" in r for r in cal.quality.reasons)
    with pytest.raises(ValueError):
        mag.calibrate(rec.mag, model="ellipsoid")


# ---- ArduPilot's compass parameters ---------------------------------------------------------------

def test_ardupilot_compass_parameters_round_trip_on_the_real_log():
    log = datasets.load_ardupilot_pixhawk_dataflash()
    for i, s in enumerate(("", "2")):
        field = float(np.linalg.norm(log.mag[i].mag, axis=1).mean())
        cal = mag.from_ardupilot(log.params, instance=i, field_norm=field)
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
    back = mag.from_ardupilot(p, instance=1, field_norm=cal.radius)
    # ArduPilot keeps milligauss: its output is the lecture's normalised field times the radius
    np.testing.assert_allclose(back.apply(raw), cal.apply(raw) * cal.radius, rtol=1e-9)
    assert mag.to_ardupilot(back, instance=1) == pytest.approx(p)
    with pytest.raises(ValueError, match="instances"):
        mag.to_ardupilot(cal, instance=5)
    with pytest.raises(ValueError, match="missing"):
        mag.from_ardupilot({}, instance=0)
    with pytest.raises(ValueError, match="positive definite"):
        mag.from_ardupilot({**p, "COMPASS_DIA2_X": -1.0}, instance=1)
    with pytest.raises(ValueError, match="field_norm"):
        mag.from_ardupilot(p, instance=1, field_norm=0.0)
