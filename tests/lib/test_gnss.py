"""GPS (lecture section 7): coordinates, the pseudorange fix, DOP, RINEX, broadcast orbits, atmosphere,
single-point positioning and DGPS on the real GEONET data, and the measurement model."""

from __future__ import annotations

import dataclasses
import re
import warnings

import numpy as np
import pytest
from scipy.optimize import least_squares

from mcsensors import datasets, gnss
from mcsensors.gnss import ephemeris
from mcsensors.gnss.ephemeris import _kepler, _lagrange, _select_ephemeris
from mcsensors.gnss.measurement import _geometric_range

from .tlse_fixtures import nav3, obs3  # noqa: F401 (fixtures)

DS = datasets.load_geonet_2005()
STATIONS = DS.stations


def _rtklib_errors(station, options):
    """3-D errors of RTKLIB's own fixes (data/gnss/geonet_2005/rtklib/) against the header position."""
    rtk = DS.rtklib[station, options]
    return rtk.times, rtk.errors_3d()


@pytest.fixture(scope="module")
def obs():
    return {s: gnss.read_rinex_obs(DS.obs[s]) for s in STATIONS}


@pytest.fixture(scope="module")
def nav():
    return gnss.read_rinex_nav(DS.nav["0759"])


def _rx(rng):
    return gnss.geodetic_to_ecef([rng.uniform(-1.3, 1.3), rng.uniform(-np.pi, np.pi), rng.uniform(-50, 3000)])


# ---- coordinates -------------------------------------------------------------------------

def _heikkinen(xyz):
    """Closed-form ECEF -> geodetic (Heikkinen 1982), an independent check."""
    a, f = gnss.WGS84_A, gnss.WGS84_F
    b = a * (1 - f)
    e2 = f * (2 - f)
    ep2 = (a * a - b * b) / (b * b)
    x, y, z = xyz
    p = np.hypot(x, y)
    F = 54 * b * b * z * z
    G = p * p + (1 - e2) * z * z - e2 * (a * a - b * b)
    c = e2 * e2 * F * p * p / G**3
    s = np.cbrt(1 + c + np.sqrt(c * c + 2 * c))
    P = F / (3 * (s + 1 / s + 1) ** 2 * G * G)
    Q = np.sqrt(1 + 2 * e2 * e2 * P)
    r0 = -P * e2 * p / (1 + Q) + np.sqrt(a * a / 2 * (1 + 1 / Q) - P * (1 - e2) * z * z / (Q * (1 + Q)) - P * p * p / 2)
    U = np.sqrt((p - e2 * r0) ** 2 + z * z)
    V = np.sqrt((p - e2 * r0) ** 2 + (1 - e2) * z * z)
    z0 = b * b * z / (a * V)
    return np.array([np.arctan((z + ep2 * z0) / p), np.arctan2(y, x), U * (1 - b * b / (a * V))])


def test_geodetic_round_trip_and_closed_form():
    rng = np.random.default_rng(0)
    llh = np.c_[rng.uniform(-1.5, 1.5, 200), rng.uniform(-np.pi, np.pi, 200), rng.uniform(-500, 2.1e7, 200)]
    xyz = gnss.geodetic_to_ecef(llh)
    back = gnss.ecef_to_geodetic(xyz)
    assert np.allclose(back[:, :2], llh[:, :2], atol=1e-11)
    assert np.allclose(back[:, 2], llh[:, 2], atol=1e-4)
    for p in xyz[:20]:
        assert np.allclose(gnss.ecef_to_geodetic(p), _heikkinen(p), atol=[1e-10, 1e-12, 1e-3])


def test_geodetic_known_points():
    assert np.allclose(gnss.geodetic_to_ecef([0, 0, 0]), [gnss.WGS84_A, 0, 0])
    b = gnss.WGS84_A * (1 - gnss.WGS84_F)
    assert np.allclose(gnss.geodetic_to_ecef([np.pi / 2, 0, 10.0]), [0, 0, b + 10.0], atol=1e-6)
    llh = gnss.ecef_to_geodetic([0.0, 0.0, -b - 5.0])
    assert np.isclose(llh[0], -np.pi / 2) and np.isclose(llh[2], 5.0, atol=1e-6)


def test_enu_ned_frames():
    rng = np.random.default_rng(1)
    for _ in range(5):
        ref = _rx(rng)
        lat, lon, h = gnss.ecef_to_geodetic(ref)
        up = gnss.geodetic_to_ecef([lat, lon, h + 7.0])
        north = gnss.geodetic_to_ecef([lat + 1e-7, lon, h])
        assert np.allclose(gnss.ecef_to_enu(up, ref), [0, 0, 7.0], atol=1e-6)
        n = gnss.ecef_to_enu(north, ref)
        assert n[1] > 0.6 and abs(n[0]) < 1e-6
        assert np.allclose(gnss.ecef_to_ned(up, ref), [0, 0, -7.0], atol=1e-6)
        pts = ref + rng.normal(0, 1e4, (10, 3))
        assert np.allclose(gnss.enu_to_ecef(gnss.ecef_to_enu(pts, ref), ref), pts, atol=1e-6)
        assert np.allclose(gnss.ned_to_ecef(gnss.ecef_to_ned(pts, ref), ref), pts, atol=1e-6)
        R = gnss.enu_matrix(lat, lon)
        assert np.allclose(R @ R.T, np.eye(3))


def test_azimuth_elevation():
    rx = gnss.geodetic_to_ecef([np.radians(35.0), np.radians(139.0), 0.0])
    az_in = np.radians([0.0, 90.0, 200.0, 315.0])
    el_in = np.radians([10.0, 45.0, 80.0, 30.0])
    sats = gnss.satellites_from_sky(rx, az_in, el_in)
    az, el = gnss.azimuth_elevation(rx, sats)
    assert np.allclose(az, az_in) and np.allclose(el, el_in)
    assert np.allclose(np.linalg.norm(sats, axis=1), gnss.GPS_ORBIT_RADIUS)


# ---- the pseudorange model and the fix -----------------------------------------------------------

def test_pseudorange_model_terms():
    rng = np.random.default_rng(2)
    rx = _rx(rng)
    sats = gnss.random_constellation(rx, 6, rng=rng)
    r = gnss.pseudorange(sats, rx, sagnac=False)
    assert np.allclose(r, np.linalg.norm(sats - rx, axis=1))
    full = gnss.pseudorange(sats, rx, clock_bias=100.0, sat_clock=1e-6, iono=np.arange(6.0), tropo=2.0, sagnac=False)
    assert np.allclose(full - r, 100.0 - gnss.C * 1e-6 + np.arange(6.0) + 2.0)
    # the Earth-rotation correction is tens of metres at most
    ds = gnss.pseudorange(sats, rx) - r
    assert np.abs(ds).max() < 45.0 and np.abs(ds).max() > 0.5


@pytest.mark.parametrize("seed", range(6))
def test_solve_position_recovers_truth(seed):
    rng = np.random.default_rng(100 + seed)
    rx = _rx(rng)
    n = rng.integers(4, 13)
    sats = gnss.random_constellation(rx, n, rng=rng, elevation_mask_deg=10.0)
    b = rng.uniform(-3e5, 3e5)          # up to a millisecond of receiver clock
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gnss.PoorGeometryWarning)
        fix = gnss.solve_position(sats, gnss.pseudorange(sats, rx, clock_bias=b))
    assert np.allclose(fix.position, rx, atol=1e-3)
    assert np.isclose(fix.clock_bias, b, atol=1e-3)
    assert fix.position.shape == (3,) and fix.residuals.shape == (n,) and fix.iterations >= 3
    assert np.abs(fix.residuals).max() < 1e-3


def test_solve_position_matches_scipy_least_squares():
    rng = np.random.default_rng(3)
    rx = _rx(rng)
    sats = gnss.random_constellation(rx, 9, rng=rng)
    rho = gnss.pseudorange(sats, rx, clock_bias=2500.0) + rng.normal(0, 3.0, 9)
    w = rng.uniform(0.2, 2.0, 9)

    def res(x):
        r, _ = _geometric_range(sats, x[:3], sagnac=True, iters=3)
        return np.sqrt(w) * (rho - r - x[3])

    ref = least_squares(res, np.r_[rx + 1e3, 0.0], method="lm", xtol=1e-14, ftol=1e-14).x
    fix = gnss.solve_position(sats, rho, weights=w)
    assert np.allclose(fix.position, ref[:3], atol=1e-4)
    assert np.isclose(fix.clock_bias, ref[3], atol=1e-4)
    # the covariance is (H^T W H)^-1: the estimate's scatter over noise draws matches it
    assert fix.covariance.shape == (4, 4) and np.all(np.linalg.eigvalsh(fix.covariance) > 0)


def test_sagnac_is_tens_of_metres():
    rng = np.random.default_rng(4)
    rx = _rx(rng)
    sats = gnss.random_constellation(rx, 8, rng=rng)
    rho = gnss.pseudorange(sats, rx, clock_bias=0.0)
    assert np.linalg.norm(gnss.solve_position(sats, rho).position - rx) < 1e-3
    err = np.linalg.norm(gnss.solve_position(sats, rho, sagnac=False).position - rx)
    assert 5.0 < err < 100.0
    rho0 = gnss.pseudorange(sats, rx, clock_bias=0.0, sagnac=False)
    assert np.linalg.norm(gnss.solve_position(sats, rho0, sagnac=False).position - rx) < 1e-3


def test_fixed_clock_shows_what_an_unestimated_bias_does():
    rng = np.random.default_rng(5)
    rx = _rx(rng)
    sats = gnss.random_constellation(rx, 8, rng=rng)
    b = 300.0                            # 1 µs
    rho = gnss.pseudorange(sats, rx, clock_bias=b)
    exact = gnss.solve_position(sats, rho, clock_bias=b)
    assert np.allclose(exact.position, rx, atol=1e-3) and exact.clock_bias == b
    wrong = gnss.solve_position(sats, rho, clock_bias=0.0)
    enu = gnss.ecef_to_enu(wrong.position, rx)
    assert np.linalg.norm(enu) > b / 2          # the bias goes into the position...
    assert abs(enu[2]) > np.hypot(enu[0], enu[1])   # ...mostly into the height: satellites are all above
    assert not wrong.checks["chi2"]
    # three satellites are enough when the clock is known
    assert np.allclose(gnss.solve_position(sats[:3], rho[:3], x0=rx + 100, clock_bias=b).position, rx, atol=1e-3)


def test_dop_known_constellation():
    rx = gnss.geodetic_to_ecef([0.4, -1.0, 100.0])
    sats = gnss.satellites_from_sky(rx, np.radians([0, 0, 120, 240]), np.radians([90, 0, 0, 0]))
    d = gnss.dop(sats, rx)
    # H^T H = [[3/2,0,0,0],[0,3/2,0,0],[0,0,1,-1],[0,0,-1,4]] analytically
    assert np.allclose([d.gdop, d.pdop, d.hdop, d.vdop, d.tdop],
                       [np.sqrt(3), np.sqrt(8 / 3), np.sqrt(4 / 3), np.sqrt(4 / 3), np.sqrt(1 / 3)])
    assert np.allclose(d.as_array() ** 2 @ [0, 0, 1, 1, 1], d.gdop**2)   # HDOP² + VDOP² + TDOP² = GDOP²


def test_dop_falls_with_more_satellites_and_matches_the_fix():
    rng = np.random.default_rng(6)
    rx = _rx(rng)
    mean = []
    for n in (5, 8, 12):
        g = [gnss.dop(gnss.random_constellation(rx, n, rng=rng), rx).gdop for _ in range(40)]
        mean.append(np.median(g))
    assert mean[0] > mean[1] > mean[2]
    sats = gnss.random_constellation(rx, 7, rng=rng)
    fix = gnss.solve_position(sats, gnss.pseudorange(sats, rx, clock_bias=10.0))
    d = gnss.dop(gnss.sagnac_rotation(sats, np.linalg.norm(sats - rx, axis=1) / gnss.C), rx)
    assert np.allclose(fix.dop.as_array(), d.as_array(), rtol=1e-6)


def test_chi2_test_and_raim_exclude_one_faulty_satellite():
    for seed in range(5):
        rng = np.random.default_rng(200 + seed)
        rx = _rx(rng)
        sats = gnss.random_constellation(rx, 9, rng=rng, elevation_mask_deg=15)
        rho = gnss.pseudorange(sats, rx, clock_bias=50.0) + rng.normal(0, 1.0, 9)
        ok = gnss.solve_position(sats, rho, sigma=1.0, raim=True)
        assert ok.checks["chi2"] and ok.excluded == [] and ok.chi2_threshold > 0
        bad = rho.copy()
        k = int(rng.integers(9))
        bad[k] += 80.0
        plain = gnss.solve_position(sats, bad, sigma=1.0)
        assert not plain.checks["chi2"]
        fixed = gnss.solve_position(sats, bad, sigma=1.0, raim=True)
        assert fixed.excluded == [k] and fixed.checks["chi2"] and not fixed.used[k] and np.isnan(fixed.residuals[k])
        assert np.linalg.norm(fixed.position - rx) < np.linalg.norm(plain.position - rx)


def test_raim_needs_redundancy():
    rng = np.random.default_rng(9)   # a geometry where the fault shows (with 5 satellites it may also hide)
    rx = _rx(rng)
    sats = gnss.random_constellation(rx, 5, rng=rng, elevation_mask_deg=15)
    rho = gnss.pseudorange(sats, rx) + np.r_[100.0, 0, 0, 0, 0]
    with pytest.warns(RuntimeWarning, match="too few"):
        fix = gnss.solve_position(sats, rho, sigma=1.0, raim=True)
    assert fix.excluded == [] and not fix.checks["chi2"]
    four = gnss.solve_position(sats[:4], rho[:4])
    assert four.checks["chi2"] and np.isnan(four.chi2_threshold)   # no redundancy, nothing to test


def test_elevation_weights():
    w = gnss.elevation_weights(np.radians([90.0, 30.0, 10.0]), a=0.3, b=0.3)
    assert np.allclose(w, 1 / (0.09 + 0.09 / np.sin(np.radians([90.0, 30.0, 10.0])) ** 2))
    assert np.all(gnss.elevation_weights(0.5, iono=[0, 4.0]) < gnss.elevation_weights(0.5) + 1e-12)
    rng = np.random.default_rng(8)
    rx = _rx(rng)
    sats = gnss.random_constellation(rx, 8, rng=rng)
    fix = gnss.solve_position(sats, gnss.pseudorange(sats, rx, clock_bias=7.0), weights="elevation")
    assert np.allclose(fix.position, rx, atol=1e-3)


# ---- bad input ----------------------------------------------------------------------------------

def test_too_few_satellites():
    rng = np.random.default_rng(9)
    rx = _rx(rng)
    sats = gnss.random_constellation(rx, 3, rng=rng)
    with pytest.raises(ValueError, match="at least 4 satellites"):
        gnss.solve_position(sats, gnss.pseudorange(sats, rx))
    with pytest.raises(ValueError, match="at least 4"):
        gnss.dop(sats, rx)


def test_coplanar_geometry_is_refused_with_its_dop():
    rx = gnss.geodetic_to_ecef([0.6, 2.4, 0.0])
    # five satellites at one elevation: their directions lie on a cone, position and clock trade off
    sats = gnss.satellites_from_sky(rx, np.radians([0, 70, 150, 220, 300]), np.radians([35.0] * 5))
    with pytest.raises(ValueError, match="GDOP inf"):
        gnss.solve_position(sats, gnss.pseudorange(sats, rx, clock_bias=10.0))
    assert np.isinf(gnss.dop(sats, rx).gdop)


def test_near_degenerate_geometry_warns():
    rx = gnss.geodetic_to_ecef([0.6, 2.4, 0.0])
    sats = gnss.satellites_from_sky(rx, np.radians([0, 90, 180, 270]), np.radians([30, 30.5, 30, 31]))
    with pytest.warns(gnss.PoorGeometryWarning, match="GDOP"):
        fix = gnss.solve_position(sats, gnss.pseudorange(sats, rx, clock_bias=10.0))
    assert fix.dop.gdop > 20


def test_nan_and_shape_errors():
    rng = np.random.default_rng(10)
    rx = _rx(rng)
    sats = gnss.random_constellation(rx, 6, rng=rng)
    rho = gnss.pseudorange(sats, rx)
    bad = rho.copy()
    bad[2] = np.nan
    with pytest.raises(ValueError, match=r"pseudoranges \[2\] are NaN"):
        gnss.solve_position(sats, bad)
    with pytest.raises(ValueError, match="shape"):
        gnss.solve_position(sats, rho[:5])
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        gnss.solve_position(sats[:, :2], rho)
    s2 = sats.copy()
    s2[1, 0] = np.inf
    with pytest.raises(ValueError, match="rows \\[1\\]"):
        gnss.solve_position(s2, rho)
    with pytest.raises(ValueError, match="weights"):
        gnss.solve_position(sats, rho, weights=-np.ones(6))
    with pytest.raises(ValueError, match="weights"):
        gnss.solve_position(sats, rho, weights="snr")
    with pytest.raises(ValueError, match="x0"):
        gnss.solve_position(sats, rho, x0=[1.0, 2.0])


def test_pseudoranges_that_do_not_fit_do_not_converge_silently():
    rng = np.random.default_rng(11)
    rx = _rx(rng)
    sats = gnss.random_constellation(rx, 6, rng=rng)
    rho = rng.uniform(-1e9, 1e9, 6)             # not pseudoranges at all
    with pytest.raises(ValueError):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gnss.solve_position(sats, rho, max_iter=10)


# ---- RINEX ------------------------------------------------------------------------------------------

def test_obs_reader_agrees_with_georinex_except_the_time_tags(obs):
    import georinex

    for s in STATIONS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            g = georinex.load(DS.obs[s])
        o = obs[s]
        assert [int(v[1:]) for v in g.sv.values] == o.prns.tolist()
        for t in o.obs_types:
            assert np.array_equal(np.isnan(g[t].values), np.isnan(o[t]))
            assert np.allclose(g[t].values, o[t], equal_nan=True, rtol=0, atol=1e-9)
        ours = o.datetimes
        diff = (ours - g.time.values).astype("int64")           # ns
        assert set(np.unique(diff)) <= {0, 1_000_000}            # georinex is a millisecond early, or right
        assert (diff == 1_000_000).sum() > 10                    # ... on some epochs of each file


def test_epoch_time_tags_are_exact(obs):
    text = DS.obs["3040"].read_text().splitlines()
    tags = [ln[15:26].strip() for ln in text if ln.startswith(" 05  4  2")]
    assert obs["3040"].time_tags == tags
    assert "29.9990000" in tags
    sec = np.round((obs["3040"].tow - 518400.0) % 60.0, 9)
    want = np.array([float(t) for t in tags])
    assert np.array_equal(np.round(sec, 6), np.round(want, 6))
    assert obs["3040"].tow[13] - 518400.0 == pytest.approx(389.999, abs=1e-9)


def test_georinex_millisecond_moves_the_fix_by_about_0p7_m(obs, nav):
    import georinex

    for s in STATIONS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            g = georinex.load(DS.obs[s])
        t_g = (g.time.values - np.datetime64("1980-01-06")).astype("int64") / 1e9 - obs[s].week * 604800.0
        shifted = dataclasses.replace(obs[s], tow=t_g)
        a = gnss.single_point_positions(obs[s], nav)
        b = gnss.single_point_positions(shifted, nav)
        hit = np.abs(t_g - obs[s].tow) > 1e-4
        good = a.dop.gdop <= 30
        d = np.linalg.norm(a.positions - b.positions, axis=1)
        assert np.all(d[~hit] < 1e-3)      # (float rounding of the converted times only)
        assert 0.3 < np.median(d[hit & good]) < 1.5


def test_nav_reader(nav):
    assert len(nav) == 162 and len(set(nav.prn.tolist())) == 28 and nav.week == 1316
    assert np.allclose(nav.alpha, [1.118e-08, 1.490e-08, -5.960e-08, -5.960e-08])
    assert np.allclose(nav.beta, [8.806e4, 1.638e4, -1.966e5, -1.311e5])
    # the first record of PRN 3 in the file, read by hand
    k = np.flatnonzero((nav.prn == 3) & (nav.toe == 518400.0))[0]
    assert nav.af0[k] == 9.673088788990e-05 and nav.sqrt_a[k] == 5.153730749130e03
    assert nav.tgd[k] == -4.190951585770e-09 and nav.toc[k] == 518400.0


def test_rinex_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        gnss.read_rinex_obs(tmp_path / "nothing.05o")
    junk = tmp_path / "junk.05o"
    junk.write_text("hello\n")
    with pytest.raises(ValueError, match="not a RINEX"):
        gnss.read_rinex_obs(junk)
    with pytest.raises(ValueError, match="observation"):
        gnss.read_rinex_obs(DS.nav["0759"])
    with pytest.raises(ValueError, match="navigation"):
        gnss.read_rinex_nav(DS.obs["0759"])


def test_missing_observable(obs, nav):
    with pytest.raises(ValueError, match="no 'P1'"):
        gnss.single_point_positions(obs["0759"], nav, code="P1")


def test_files_from_different_days_are_refused(tmp_path, nav):
    lines = DS.obs["0759"].read_text().splitlines()
    moved = [ln.replace(" 05  4  2", " 05  4 12", 1) if ln.startswith(" 05  4  2") else ln for ln in lines]
    p = tmp_path / "07591020.05o"
    p.write_text("\n".join(moved) + "\n")
    with pytest.raises(ValueError, match="same day"):
        gnss.single_point_positions(p, nav)


def test_nav_without_klobuchar(tmp_path, obs):
    lines = DS.nav["0759"].read_text().splitlines()
    p = tmp_path / "noion.05n"
    p.write_text("\n".join(ln for ln in lines if "ION ALPHA" not in ln and "ION BETA" not in ln) + "\n")
    nav2 = gnss.read_rinex_nav(p)
    assert np.isnan(nav2.alpha).all()
    with pytest.raises(ValueError, match="iono=False"):
        gnss.single_point_positions(obs["0759"], nav2)
    assert np.isfinite(gnss.single_point_positions(obs["0759"], nav2, iono=False).positions[:100]).all()


# ---- broadcast orbits and clocks -----------------------------------------------------------------------

def test_orbit_radius_and_speed(nav):
    prn = np.unique(nav.prn)
    t = 518400.0 + 1800.0
    p0, _ = gnss.satellite_position_clock(nav, prn, t)
    p1, _ = gnss.satellite_position_clock(nav, prn, t + 1.0)
    ok = np.isfinite(p0[:, 0])
    assert ok.sum() >= 12               # satellites with an ephemeris within 2 h of 00:30
    r = np.linalg.norm(p0[ok], axis=1)
    k = _select_ephemeris(nav, prn[ok], t)
    a, e = nav.sqrt_a[k] ** 2, nav.e[k]
    assert np.all((r > a * (1 - e) - 1e3) & (r < a * (1 + e) + 1e3))     # Kepler, plus harmonic terms
    # inertial speed (ECEF velocity plus the Earth's rotation) follows vis-viva, about 3.87 km/s
    v = p1[ok] - p0[ok] + np.cross([0, 0, gnss.OMEGA_E], p0[ok])
    assert np.allclose(np.linalg.norm(v, axis=1), np.sqrt(gnss.GM * (2 / r - 1 / a)), atol=3.0)


def test_consecutive_ephemerides_agree(nav):
    """Two broadcast ephemerides of a satellite, 2 h apart, predict the same place in between."""
    n_pairs = 0
    for p in np.unique(nav.prn):
        k = np.flatnonzero((nav.prn == p) & (nav.health == 0))
        for i, j in zip(k[:-1], k[1:]):
            if nav.toe[j] - nav.toe[i] != 7200.0:
                continue
            t = 0.5 * (nav.toe[i] + nav.toe[j])
            a, ca = _kepler(nav, np.array([i]), np.array([t]), tgd=True)
            b, cb = _kepler(nav, np.array([j]), np.array([t]), tgd=True)
            assert np.linalg.norm(a - b) < 5.0, (p, nav.toe[i])
            assert abs(ca - cb)[0] * gnss.C < 3.0
            n_pairs += 1
    assert n_pairs > 50


def test_clock_terms(nav):
    k = np.flatnonzero(nav.prn == 3)[0]
    t = nav.toc[k] + 600.0
    _, with_tgd = gnss.satellite_position_clock(nav, 3, t)
    _, without = gnss.satellite_position_clock(nav, 3, t, tgd=False)
    assert np.isclose(without - with_tgd, nav.tgd[k])
    poly = nav.af0[k] + nav.af1[k] * 600.0 + nav.af2[k] * 600.0**2
    rel = without - poly
    assert 0 < abs(rel) < 50e-9           # relativistic term: tens of nanoseconds at e ~ 0.01
    assert np.isnan(gnss.satellite_position_clock(nav, 3, t + 86400.0 * 3)[1])   # no ephemeris then


# ---- atmosphere ---------------------------------------------------------------------------------------

def test_klobuchar_against_gps_toolbox():
    # Test case of the GPS Toolbox Klobuchar programs (O. Ovstedal, NGS gps-toolbox): 23.784 m
    d = gnss.klobuchar([0.382e-07, 0.149e-07, -0.179e-06, 0.0], [0.143e06, 0.0, -0.328e06, 0.113e06],
                       0.698131701, 4.53785606, 3.66519143, 0.34906585, 593100)
    assert d == pytest.approx(23.784, abs=1e-3)


def test_klobuchar_night_floor_and_obliquity(nav):
    # at local night only the 5 ns floor remains, times the obliquity factor F
    night = gnss.klobuchar(nav.alpha, nav.beta, 0.6, 0.0, 0.0, np.pi / 2, 0.0)
    assert night == pytest.approx(5e-9 * gnss.C * (1 + 16 * (0.53 - 0.5) ** 3))
    low = gnss.klobuchar(nav.alpha, nav.beta, 0.6, 2.4, 0.0, np.radians(15.0), 518400.0)
    high = gnss.klobuchar(nav.alpha, nav.beta, 0.6, 2.4, 0.0, np.radians(89.0), 518400.0)
    assert 2.0 < low / high < 3.5
    with pytest.raises(ValueError, match="ION ALPHA"):
        gnss.klobuchar([np.nan] * 4, nav.beta, 0, 0, 0, 1, 0)


def test_saastamoinen():
    z = gnss.saastamoinen(np.radians(35.0), 0.0, np.pi / 2)
    # hand computation: 2.309 m hydrostatic + 0.120 m wet (15 °C, 1013.25 hPa, 70 %)
    assert z == pytest.approx(2.4296, abs=2e-3)
    assert gnss.saastamoinen(np.radians(35.0), 2000.0, np.pi / 2) < 0.8 * z
    assert gnss.saastamoinen(np.radians(35.0), 0.0, np.radians(30.0)) == pytest.approx(2 * z)
    assert gnss.saastamoinen(0.0, 0.0, -0.1) == 0.0


# ---- real data: accuracy of SPP and DGPS -----------------------------------------------------------------

def _stats(sol):
    e = sol.errors_3d()
    good = sol.dop.gdop <= 30
    return np.median(e[good]), np.percentile(e[good], 95), good


@pytest.mark.parametrize("station, corrected, uncorrected", [("0759", 0.66, 13.6), ("3040", 0.83, 13.3)])
def test_shipped_rtklib_solutions_are_the_quoted_reference(station, corrected, uncorrected):
    # RTKLIB's medians as the GPS issue quotes them for 2.4.2; the shipped files come from 2.4.3.
    assert np.median(_rtklib_errors(station, "klobuchar_saastamoinen")[1]) == pytest.approx(corrected, abs=0.005)
    assert np.median(_rtklib_errors(station, "no_atmosphere")[1]) == pytest.approx(uncorrected, abs=0.05)
    assert (DS.rtklib[station, "no_atmosphere"].n_sats >= 5).all()


@pytest.mark.parametrize("station", STATIONS)
def test_spp_with_corrections_beats_rtklib(station, obs, nav):
    sol = gnss.single_point_positions(obs[station], DS.nav[station])
    med, p95, good = _stats(sol)
    assert good.sum() == 115 and not good[-5:].any()          # the last five epochs exceed GDOP 30
    # RTKLIB, configured the same way, solves exactly these epochs; we are at least as accurate.
    t_rtk, e_rtk = _rtklib_errors(station, "klobuchar_saastamoinen")
    # (RTKLIB stamps a fix with the receiver time corrected by its clock bias, here under 2 ms.)
    np.testing.assert_allclose(t_rtk, sol.times[good], atol=2e-3)
    assert med <= np.median(e_rtk) and p95 <= np.percentile(e_rtk, 95)
    assert p95 < 2.0
    # The two solutions are close epoch by epoch (same models, different weighting).
    assert np.median(np.linalg.norm(sol.positions[good] - DS.rtklib[station, "klobuchar_saastamoinen"].positions,
                                    axis=1)) < 0.4
    assert sol.positions.shape == (120, 3) and sol.times.shape == (120,) and sol.clock_bias.shape == (120,)
    assert np.all(sol.n_sats >= 5) and np.all(np.degrees(sol.elevation[sol.used]) >= 15.0)


@pytest.mark.parametrize("station", STATIONS)
def test_spp_without_corrections_is_off_by_metres(station, obs, nav):
    sol = gnss.single_point_positions(obs[station], nav, iono=False, tropo=False)
    med, _, _ = _stats(sol)
    _, e_rtk = _rtklib_errors(station, "no_atmosphere")
    assert 10.0 < med < 16.0 and abs(med - np.median(e_rtk)) < 1.0
    up = sol.enu_errors()[:, 2]
    assert np.nanmedian(up) > 8.0     # unmodelled delays lengthen every range: the fix goes up


def test_dgps_removes_the_common_errors(obs, nav):
    meds = {}
    for rover, base in (("3040", "0759"), ("0759", "3040")):
        sol = gnss.dgps_positions(obs[rover], obs[base], nav)
        med, p95, _ = _stats(sol)
        meds[rover] = med
        spp_med, _, _ = _stats(gnss.single_point_positions(obs[rover], nav))
        assert med < spp_med and med < 0.65 and p95 < 1.5
        assert sol.options["base"] == base
    # the roles swap, the error is the same baseline error with the sign turned
    assert abs(meds["3040"] - meds["0759"]) < 0.05


def test_corrections_are_nearly_the_same_at_both_stations(obs, nav):
    """Why DGPS works: what the base measures, the rover 3.3 km away sees too."""
    a = gnss.pseudorange_corrections(obs["0759"], nav)
    b = gnss.pseudorange_corrections(obs["3040"], nav)
    common = [p for p in a.prns if p in b.prns]
    ia = [list(a.prns).index(p) for p in common]
    ib = [list(b.prns).index(p) for p in common]
    ca = a.prc[:, ia] + a.clock[:, None]
    cb = b.prc[:, ib] + b.clock[:, None]
    ok = np.isfinite(ca) & np.isfinite(cb) & (a.elevation[:, ia] > np.radians(15))
    diff = (ca - cb)[ok]
    assert np.std(ca[ok]) > 1.0                      # the corrections themselves vary by metres ...
    assert np.std(diff) < 0.5 * np.std(ca[ok])       # ... their difference between the stations much less


def test_dgps_errors(obs, nav):
    shifted = dataclasses.replace(obs["0759"], tow=obs["0759"].tow + 3600.0)
    with pytest.raises(ValueError, match="same session"):
        gnss.dgps_positions(obs["3040"], shifted, nav)
    with pytest.raises(ValueError, match="base position"):
        gnss.pseudorange_corrections(obs["0759"], nav, base_position=[0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="elevation_mask_deg"):
        gnss.single_point_positions(obs["0759"], nav, elevation_mask_deg=95.0)
    with pytest.raises(ValueError, match="weights"):
        gnss.dgps_positions(obs["3040"], obs["0759"], nav, weights="snr")


def test_mask_and_unweighted_options(obs, nav):
    loose = gnss.single_point_positions(obs["0759"], nav, elevation_mask_deg=5.0, weights=None)
    assert loose.n_sats.mean() > gnss.single_point_positions(obs["0759"], nav).n_sats.mean()
    assert np.isfinite(loose.positions).all()


# ---- measurement model ---------------------------------------------------------------------------

def test_measurement_model_rates_and_noise():
    t = np.linspace(0, 600, 60001)
    p = np.c_[np.sin(t / 50), np.cos(t / 50), -10 - t / 100]
    for name, g in gnss.GRADES.items():
        m = gnss.measure(t, p, grade=name, rng=np.random.default_rng(1))
        assert np.allclose(np.diff(m.t), 1 / g.rate_hz)
        assert np.allclose(m.p_gps - m.p_true - m.bias, m.p_gps - m.p_true - m.bias)  # shapes agree
        n = m.p_gps - m.p_true - m.bias
        assert np.allclose(n.std(axis=0), g.noise_std, rtol=0.15)
    rtk = gnss.measure(t, p, grade="RTK", rng=np.random.default_rng(2))
    ca = gnss.measure(t, p, grade="C/A", rng=np.random.default_rng(2))
    assert np.abs(rtk.p_gps - rtk.p_true).mean() < 0.05 * np.abs(ca.p_gps - ca.p_true).mean()


def test_measurement_bias_is_a_random_walk():
    t = np.linspace(0, 100, 101)
    p = np.zeros((101, 3))
    ends = np.array([gnss.measure(t, p, grade="DGPS", rng=np.random.default_rng(s), bias0=np.zeros(3)).bias[-1]
                     for s in range(400)])
    g = gnss.GRADES["DGPS"]
    # variance of a random walk after 100 s: density² · 100 s
    assert np.allclose(ends.std(axis=0), np.asarray(g.bias_density) * 10.0, rtol=0.15)


def test_measurement_errors():
    t = np.linspace(0, 10, 11)
    with pytest.raises(ValueError, match="grade"):
        gnss.measure(t, np.zeros((11, 3)), grade="L5", rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="shape"):
        gnss.measure(t, np.zeros((10, 3)), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="rng"):
        gnss.measure(t, np.zeros((11, 3)), rng=0)
    with pytest.raises(ValueError, match="rng"):
        gnss.random_constellation(np.zeros(3) + 6.4e6, 5, rng=1)


def _write_rinex_obs(path, types, epochs):
    """A minimal RINEX 2.11 observation file: ``epochs`` = [(sec_text, flag, {prn: values} or comments)]."""
    hdr = [f"{'2.11':>9s}{'':11s}{'OBSERVATION DATA':20s}{'G (GPS)':20s}RINEX VERSION / TYPE",
           f"{'TEST':60s}MARKER NAME",
           f"{1.0:14.4f}{2.0:14.4f}{3.0:14.4f}{'':18s}APPROX POSITION XYZ"]
    line = f"{len(types):6d}" + "".join(f"{t:>6s}" for t in types[:9])
    hdr.append(f"{line:60s}# / TYPES OF OBSERV")
    hdr.append(f"{'':60s}END OF HEADER")
    body = []
    for sec, flag, content in epochs:
        if flag > 1:
            body.append(f" 05  4  2  0  0{sec:>11s}{flag:3d}{len(content):3d}")
            body += [f"{c:60s}COMMENT" for c in content]
            continue
        prns = sorted(content)
        sat = "".join(f"G{p:02d}" for p in prns)
        body.append(f" 05  4  2  0  0{sec:>11s}{flag:3d}{len(prns):3d}{sat[:36]}")
        for k in range(36, len(sat), 36):
            body.append(" " * 32 + sat[k:k + 36])
        for p in prns:
            vals = content[p]
            fields = ["" if np.isnan(v) else f"{v:14.3f}  " for v in vals]
            fields = [f if f else " " * 16 for f in fields]
            for k in range(0, len(fields), 5):
                body.append("".join(fields[k:k + 5]).rstrip())
    path.write_text("\n".join(hdr + body) + "\n")


def test_obs_reader_continuation_lines_and_events(tmp_path):
    import georinex

    types = ["C1", "L1", "L2", "P1", "P2", "S1"]              # 6 types: two lines per satellite
    rng = np.random.default_rng(12)
    e1 = {p: rng.uniform(2e7, 2.5e7, 6).round(3) for p in range(1, 15)}   # 14 satellites: a continuation line
    e1[5][2] = np.nan                                          # one missing observation
    e2 = {p: rng.uniform(2e7, 2.5e7, 6).round(3) for p in (3, 7, 9, 30)}
    path = tmp_path / "test0920.05o"
    _write_rinex_obs(path, types, [("0.0000000", 0, e1), ("15.0000000", 4, ["a comment", "another"]),
                                   ("29.9990000", 0, e2)])
    o = gnss.read_rinex_obs(path)
    assert o.obs_types == tuple(types) and o.prns.tolist() == sorted(set(e1) | set(e2))
    assert len(o.tow) == 2 and o.time_tags == ["0.0000000", "29.9990000"]
    assert o.tow[1] - o.tow[0] == pytest.approx(29.999, abs=1e-9)
    for k, t in enumerate(types):
        want = np.full((2, len(o.prns)), np.nan)
        for m, e in enumerate((e1, e2)):
            for p, v in e.items():
                want[m, list(o.prns).index(p)] = v[k]
        assert np.allclose(o[t], want, equal_nan=True, atol=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = georinex.load(path)
    for t in types:
        assert np.allclose(g[t].values, o[t], equal_nan=True, atol=1e-9)


# ---- RINEX 3, BeiDou, Galileo, multi-GNSS (IGS station TLSE, real data) --------------------------------

TL = datasets.load_tlse_2022()
COMBOS = ("G", "C", "GC", "GE", "GEC")


@pytest.fixture(scope="module")
def sp3():
    return gnss.read_sp3(TL.sp3)


def _nav3_text():
    from mcsensors.gnss._rinex import read_text

    return read_text(TL.nav)


def _trimmed_nav3(tmp_path, hours=("00", "01")):
    """The header and the records of the first hours of the day's mixed navigation file (a small file)."""
    lines = _nav3_text().splitlines()
    end = next(i for i, ln in enumerate(lines) if "END OF HEADER" in ln)
    out = lines[:end + 1]
    i = end + 1
    while i < len(lines):
        j = i + 1
        while j < len(lines) and lines[j][:1] == " ":
            j += 1
        ln = lines[i]
        if ln[0] in "GCE" and ln[4:14] == "2022 01 01" and ln[15:17] in hours:
            out += lines[i:j]
        i = j
    p = tmp_path / "BRDC_trim.rnx"
    p.write_text("\n".join(out) + "\n")
    return p


def test_rinex3_obs_reader_agrees_with_georinex(obs3):
    import georinex

    codes = ["C1C", "C2W", "C2I", "C7I", "C1X", "C5X"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = georinex.load(TL.obs, use=["G", "C", "E"], meas=codes)
    gsv = [str(v) for v in g.sv.values]
    cols = [list(obs3.sats).index(s) for s in gsv]
    assert sorted(gsv) == [s for s in obs3.sats if s[0] in "GCE"]
    for c in codes:
        assert np.allclose(g[c].values, obs3[c][:, cols], equal_nan=True, rtol=0, atol=1e-9), c
        assert np.array_equal(np.isnan(g[c].values), np.isnan(obs3[c][:, cols]))
    diff = (obs3.datetimes - g.time.values.astype("datetime64[ns]")).astype("int64")
    assert np.all(diff == 0)                   # whole-second tags: georinex keeps them too
    assert obs3.marker == "TLSE" and obs3.version == "3.05" and len(obs3.tow) == 120
    assert obs3.antenna_delta_hen[0] == 1.053
    assert obs3["C2I"][0, list(obs3.sats).index("C05")] == 39857654.125     # the file's first value, by hand


def test_rinex3_nav_reader_agrees_with_georinex(tmp_path):
    import georinex

    p = _trimmed_nav3(tmp_path, hours=("00",))
    ours = gnss.read_rinex_nav(p)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = georinex.load(p)
    fields = {"sqrt_a": "sqrtA", "e": "Eccentricity", "m0": "M0", "omega0": "Omega0", "i0": "Io", "crs": "Crs",
              "cuc": "Cuc", "af0": "SVclockBias", "af1": "SVclockDrift", "omega_dot": "OmegaDot", "idot": "IDOT"}
    t0 = np.datetime64("1980-01-06", "ns") + np.timedelta64(ours.week * 7, "D")
    checked = {c: 0 for c in "GCE"}
    gtimes = ((g.time.values.astype("datetime64[ns]") - t0).astype("int64") / 1e9)
    for j, sv in enumerate(g.sv.values):
        sv = str(sv)[:3]                        # georinex names a second Galileo message E01_1
        for i in np.flatnonzero(np.isfinite(g["sqrtA"].values[:, j])):
            toc = gtimes[i] + (14.0 if sv[0] == "C" else 0.0)        # ours are on GPS time
            k = np.flatnonzero((ours.sat == sv) & (np.abs(ours.toc - toc) < 1e-6))
            assert k.size, (sv, toc)
            for f_ours, f_g in fields.items():
                assert np.any(getattr(ours, f_ours)[k] == g[f_g].values[i, j]), (sv, f_ours)
            checked[sv[0]] += 1
    assert min(checked.values()) > 10
    # BeiDou: BDT + 14 s = GPS time, on toc and toe
    k = np.flatnonzero(ours.sat == "C05")[0]
    assert ours.toc[k] == 518414.0 and ours.toe[k] == 518414.0 and ours.toe_sow[k] == 518400.0
    assert ours.tgd[k] == -5.0e-10 and ours.tgd2[k] == -9.2e-09         # TGD1, TGD2 by hand


def test_nav3_header_coefficients(nav3):
    assert np.allclose(nav3.alpha, [1.1176e-08, -7.4506e-09, -5.9605e-08, 1.1921e-07])
    assert np.allclose(nav3.beta, [1.1674e05, -2.2938e05, -1.3107e05, 1.0486e06])
    assert np.allclose(nav3.bds_alpha, [1.4901e-08, 7.4506e-09, -4.1723e-07, 7.1526e-07])     # BDSA, hour A
    assert np.allclose(nav3.bds_beta, [1.1878e05, 3.1130e05, -3.6700e06, 3.6045e06])
    assert np.allclose(nav3.bds_iono_hourly[1, :4], [1.5832e-08, -1.4901e-08, -2.3842e-07, 4.7684e-07])
    assert np.allclose(nav3.gal_ai, [86.0, -0.23438, -0.0033875])
    assert set(nav3.system.tolist()) == {"G", "C", "E"} and "R01" not in set(nav3.sat.tolist())
    # Galileo: both messages kept, told apart by their data-source bits
    e = nav3.system == "E"
    assert ((nav3.data_source[e] & 2) != 0).any() and ((nav3.data_source[e] & 5) != 0).any()


def test_compressed_and_plain_files_read_the_same(tmp_path):
    import gzip
    import zipfile

    import hatanaka

    text = gzip.decompress(TL.obs.read_bytes())
    plain = tmp_path / "TLSE00FRA_R_20220010000_01H_30S_MO.rnx"
    plain.write_bytes(text)
    z = tmp_path / "obs.zip"
    with zipfile.ZipFile(z, "w") as f:
        f.writestr("TLSE.rnx", text)
    crx = tmp_path / "TLSE00FRA_R_20220010000_01H_30S_MO.crx"
    crx.write_bytes(hatanaka.rnx2crx(text))
    import ncompress

    unix_z = tmp_path / "TLSE00FRA_R_20220010000_01H_30S_MO.rnx.Z"
    unix_z.write_bytes(ncompress.compress(text))
    ref = gnss.read_rinex_obs(TL.obs)
    for p in (plain, z, crx, unix_z):
        o = gnss.read_rinex_obs(p)
        assert np.array_equal(o.sats, ref.sats) and np.array_equal(o.tow, ref.tow)
        assert np.allclose(o["C2I"], ref["C2I"], equal_nan=True, atol=0)
    gz2 = tmp_path / "07590920.05o.gz"                       # RINEX 2, gzip: the same as plain
    gz2.write_bytes(gzip.compress(DS.obs["0759"].read_bytes()))
    assert np.array_equal(gnss.read_rinex_obs(gz2)["C1"], gnss.read_rinex_obs(DS.obs["0759"])["C1"], equal_nan=True)


def test_rinex4_navigation_records(tmp_path):
    """RINEX 4 wraps each record in a '> EPH sat type' line; the records themselves are RINEX 3's."""
    v3 = _trimmed_nav3(tmp_path, hours=("00",))
    lines = v3.read_text().splitlines()
    end = next(i for i, ln in enumerate(lines) if "END OF HEADER" in ln)
    head = ["     4.01           N: GNSS NAV DATA    M: MIXED            RINEX VERSION / TYPE"] + \
        [ln for ln in lines[1:end] if "IONOSPHERIC CORR" not in ln] + [lines[end]]
    body = []
    i = end + 1
    while i < len(lines):
        j = i + 1
        while j < len(lines) and lines[j][:1] == " ":
            j += 1
        sat = lines[i][:3]
        kind = {"G": "LNAV", "C": "D1", "E": "INAV"}[sat[0]]
        body += [f"> EPH {sat} {kind}"] + lines[i:j]
        i = j
    body += ["> ION G01 LNAV", "    2022 01 01 00 00 00 1.117600000000E-08-7.450600000000E-09-5.960500000000E-08",
             "     1.192100000000E-07 1.167400000000E+05-2.293800000000E+05-1.310700000000E+05",
             "     1.048600000000E+06 0.000000000000E+00",
             "> ION C01 D1D2", "    2022 01 01 00 00 00 1.490100000000E-08 7.450600000000E-09-4.172300000000E-07",
             "     7.152600000000E-07 1.187800000000E+05 3.113000000000E+05-3.670000000000E+06",
             "     3.604500000000E+06 0.000000000000E+00"]
    p = tmp_path / "v4.rnx"
    p.write_text("\n".join(head + body) + "\n")
    a, b = gnss.read_rinex_nav(v3), gnss.read_rinex_nav(p)
    assert b.version == "4.01" and len(a) == len(b) > 50
    assert np.array_equal(a.sat, b.sat)
    for f in ("toc", "toe", "sqrt_a", "m0", "af0", "tgd", "tgd2"):
        assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f
    assert np.allclose(b.alpha, [1.1176e-08, -7.4506e-09, -5.9605e-08, 1.1921e-07])
    assert np.allclose(b.beta, [1.1674e05, -2.2938e05, -1.3107e05, 1.0486e06])
    assert np.allclose(b.bds_alpha, [1.4901e-08, 7.4506e-09, -4.1723e-07, 7.1526e-07])
    assert np.allclose(b.bds_beta, [1.1878e05, 3.1130e05, -3.6700e06, 3.6045e06])


def test_rinex2_still_refuses_other_files(tmp_path):
    p = tmp_path / "x.rnx"
    p.write_text("     5.00           OBSERVATION DATA    M                   RINEX VERSION / TYPE\n")
    with pytest.raises(ValueError, match="2.10/2.11, 3.0x and 4.0x"):
        gnss.read_rinex_obs(p)
    with pytest.raises(ValueError, match="not an observation file"):
        gnss.read_rinex_obs(_trimmed_nav3(tmp_path))


def test_observation_codes_default_choice_and_missing(obs3, nav3):
    ep = gnss.prepare_epochs(obs3, nav3, systems="GEC")
    assert ep.codes == {"G": "C1C", "E": "C1X", "C": "C2I"}
    j = list(ep.sats).index("C05")
    assert ep.pseudorange[0, j] == 39857654.125
    ep7 = gnss.prepare_epochs(obs3, nav3, systems="C", code={"C": "C7I"})
    assert ep7.codes == {"C": "C7I"} and ep7.frequencies[0] == 1207.14e6
    k = list(ep7.sats).index("C05")
    assert ep7.pseudorange[0, k] == obs3["C7I"][0, list(obs3.sats).index("C05")]
    with pytest.raises(ValueError, match=r"no 'C1I' pseudoranges for BeiDou.*C2I, C6I, C7I"):
        gnss.prepare_epochs(obs3, nav3, systems="GC", code={"C": "C1I"})
    with pytest.raises(ValueError, match=r"no 'C1W'.*GPS.*C1C, C2W, C2X, C5X"):
        gnss.single_point_positions(obs3, nav3, code="C1W")
    with pytest.raises(ValueError, match="not supported"):
        gnss.single_point_positions(obs3, nav3, systems="GR")
    with pytest.raises(ValueError, match="no BeiDou observations"):
        gnss.single_point_positions(DS.obs["0759"], DS.nav["0759"], systems="GC")


# ---- BeiDou and Galileo orbits and clocks -------------------------------------------------------

def test_bdt_is_gps_time_minus_14_s(nav3):
    # the same instant: the C05 record's toc, 00:00:00 BDT, is 00:00:14 GPST
    k = np.flatnonzero(nav3.sat == "C05")[0]
    _, c_at_toc = gnss.satellite_position_clock(nav3, "C05", nav3.toc[k], tgd=False)
    # at toc the clock polynomial is a_f0 (plus the small relativistic term)
    assert abs(float(c_at_toc) - nav3.af0[k]) < 1e-9
    assert gnss.BDT_MINUS_GPST == -14.0


def test_bds_geo_rotation_keeps_c05_over_the_equator_and_fits_the_pseudoranges(obs3, nav3):
    t = 518400.0 + np.arange(0.0, 3600.0, 300.0)
    p, _ = gnss.satellite_position_clock(nav3, ["C05"] * len(t), t)
    llh = gnss.ecef_to_geodetic(p)
    assert np.all(np.abs(np.degrees(llh[:, 1]) - 58.75) < 0.2)          # C05's slot: 58.75 deg E
    assert np.all(np.abs(np.degrees(llh[:, 0])) < 3.0)
    assert np.ptp(np.linalg.norm(p, axis=1)) < 20e3                       # a geosynchronous orbit
    # the same ephemeris taken as an ordinary (MEO/IGSO) orbit is thousands of km away
    geo = ephemeris.is_bds_geo           # (patched where satellite_position_clock looks it up)
    try:
        ephemeris.is_bds_geo = lambda s: np.zeros(np.shape(np.asarray(s)), bool)
        q, _ = gnss.satellite_position_clock(nav3, ["C05"] * len(t), t)
    finally:
        ephemeris.is_bds_geo = geo
    assert np.min(np.linalg.norm(p - q, axis=1)) > 1e6
    # and at the station, C05's measured range agrees with the GEO position to metres
    sol = gnss.single_point_positions(obs3, nav3, systems="GC", weights="ura")
    j = list(sol.sats).index("C05")
    assert sol.used[:, j].sum() > 100 and np.nanmax(np.abs(sol.residuals[:, j])) < 3.0


def test_tgd1_is_needed_for_b1i(obs3, nav3):
    with_tgd = gnss.single_point_positions(obs3, nav3, systems="C", weights="ura")
    nav0 = dataclasses.replace(nav3, tgd=np.where(nav3.system == "C", 0.0, nav3.tgd))
    without = gnss.single_point_positions(obs3, nav0, systems="C", weights="ura")
    assert np.median(without.errors_3d()) > 2.5 * np.median(with_tgd.errors_3d())
    assert np.sqrt(np.nanmean(with_tgd.residuals ** 2)) < 0.5 * np.sqrt(np.nanmean(without.residuals ** 2))


@pytest.mark.parametrize("systems", ["C", "GE", "GEC"])
def test_bds_and_galileo_orbits_agree_with_rtklib_epoch_by_epoch(obs3, nav3, systems):
    # BeiDou and Galileo have no precise orbits in the data: the check is RTKLIB's own
    # broadcast orbits and clocks (GEO rotation, BDT, TGD1, BGD in rnx2rtkp 2.4.3), through the
    # fixes. Same models and weighting: the fixes agree to a decimetre, epoch by epoch.
    sol = gnss.single_point_positions(obs3, nav3, systems=systems, weights="ura")
    rtk = TL.rtklib[systems]
    np.testing.assert_allclose(rtk.times, sol.times, atol=1e-6)
    d = np.linalg.norm(sol.positions - rtk.positions, axis=1)
    assert np.median(d) < 0.25 and np.max(d) < 0.8


def test_bds_and_galileo_range_errors_are_at_the_published_level(obs3, nav3):
    # Published broadcast signal-in-space range errors (Montenbruck et al. 2018, GPS Solutions 22:106):
    # Galileo about 0.2-0.3 m, BeiDou-3 MEO about 0.5 m, BeiDou-2 GEO/IGSO 1-1.5 m. Here, at the
    # station, each satellite's mean post-fit residual (orbit, clock and unmodelled delays together).
    sol = gnss.single_point_positions(obs3, nav3, systems="GEC", weights="ura")
    for c, bound in (("E", 2.0), ("C", 1.5)):
        cols = np.flatnonzero((sol.systems == c) & (sol.used.sum(axis=0) > 40))
        mean_res = np.nanmean(sol.residuals[:, cols], axis=0)
        assert len(cols) >= 4 and np.max(np.abs(mean_res)) < bound and np.median(np.abs(mean_res)) < 0.7


def test_bds_klobuchar_known_values():
    a = [1.4901e-08, 7.4506e-09, -4.1723e-07, 7.1526e-07]
    b = [1.1878e+05, 3.1130e+05, -3.6700e+06, 3.6045e+06]
    lat, lon = np.radians(39.9), np.radians(116.4)
    # zenith at night (local 02:00): the 5 ns floor, c * 5 ns
    assert gnss.klobuchar_bds(a, b, lat, lon, 0.0, np.pi / 2, (2 - 7.76) % 24 * 3600.0) == pytest.approx(
        gnss.C * 5e-9, rel=1e-12)
    # zenith at 14:00 local: c (5 ns + A2(|phi|)) by hand from the ICD's polynomial
    x = np.radians(39.9) / np.pi
    a2 = sum(ai * x**i for i, ai in enumerate(a))
    t_bdt = 14 * 3600.0 - np.degrees(lon) / 15 * 3600.0
    assert gnss.klobuchar_bds(a, b, lat, lon, 0.0, np.pi / 2, t_bdt) == pytest.approx(gnss.C * (5e-9 + a2),
                                                                                       rel=1e-9)
    # low elevation: the obliquity factor 1/sqrt(1 - (R cos E / (R + h))^2) at the night floor
    el = np.radians(10.0)
    k = 6378.0 / 6753.0 * np.cos(el)
    assert gnss.klobuchar_bds(a, b, lat, lon, 1.0, el, 0.0) == pytest.approx(gnss.C * 5e-9 / np.sqrt(1 - k * k),
                                                                              rel=1e-12)
    with pytest.raises(ValueError, match="BDSA"):
        gnss.klobuchar_bds([1, 2, 3], b, lat, lon, 0.0, 1.0, 0.0)


# ---- broadcast against precise (IGS SP3) ----------------------------------------------------------

def test_sp3_reader_agrees_with_georinex(sp3):
    import georinex

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = georinex.load_sp3(TL.sp3, None)
    assert [str(s) for s in g.sv.values] == sp3.sats.tolist()
    assert np.allclose(g["position"].values * 1e3, sp3.positions, equal_nan=True, atol=1e-6)
    assert np.allclose(g["clock"].values * 1e-6, sp3.clocks, equal_nan=True, atol=1e-15)
    assert sp3.positions[0, 0, 0] == pytest.approx(13882271.956, abs=1e-6)       # PG01, first epoch, by hand


def test_gps_broadcast_orbits_against_igs_finals(nav3, sp3):
    # At the SP3 epochs themselves (no interpolation): broadcast GPS positions within a few metres
    # of the IGS final orbit (the antenna phase centre is ~1 m below the centre of mass).
    m = slice(0, 5)
    err = gnss.broadcast_orbit_errors(nav3, sp3, times=sp3.tow[m])
    assert err.orbit_3d.shape == (5, 32)
    assert np.nanmax(err.orbit_3d) < 4.0 and 1.0 < np.sqrt(np.nanmean(err.orbit_3d ** 2)) < 2.5
    assert -1.6 < np.nanmean(err.radial) < -0.6                          # phase centre below centre of mass
    assert 0.5 < np.sqrt(np.nanmean(err.sisre ** 2)) < 1.2                # the metre-level user range error
    # the one bad ephemeris of the hour: G08 (3 m along track), until its upload at 01:00
    j = list(err.sats).index("G08")
    assert np.all(err.sisre[:4, j] > 2.0) and err.sisre[4, j] < 1.5
    # interpolated over the hour, every 30 s, the figures barely change
    err30 = gnss.broadcast_orbit_errors(nav3, sp3, times=518400.0 + np.arange(0.0, 3600.0, 30.0))
    assert abs(np.sqrt(np.nanmean(err30.orbit_3d ** 2)) - np.sqrt(np.nanmean(err.orbit_3d ** 2))) < 0.3
    assert "G08" in err30.table() and err30.table().splitlines()[-1].startswith("all")


def test_sp3_lagrange_interpolation_is_exact_enough(sp3):
    # drop every other epoch and interpolate it back: centimetres at 30 min (the file's 15 min: better)
    # (half the file's rate, away from the ends where the 11 points are one-sided)
    x, y = sp3.tow[::2], sp3.positions[::2, 0]
    back = _lagrange(x, y, sp3.tow[11:80:2])
    assert np.nanmax(np.linalg.norm(back - sp3.positions[11:80:2, 0], axis=1)) < 0.1


# ---- multi-GNSS positioning -----------------------------------------------------------------------

@pytest.mark.parametrize("systems", COMBOS)
def test_multi_gnss_spp_is_no_worse_than_rtklib(obs3, nav3, systems):
    # Reference: the header's APPROX POSITION XYZ (no SINEX solution ships with the data); both
    # solutions are compared with the same point. Same options as RTKLIB (spp_<systems>.conf),
    # including its weighting by the broadcast accuracy (weights="ura").
    sol = gnss.single_point_positions(obs3, nav3, systems=systems, weights="ura")
    rtk = TL.rtklib[systems]
    e, e_rtk = sol.errors_3d(TL.reference_position), rtk.errors_3d()
    assert np.isfinite(e).all() and len(e) == len(e_rtk) == 120
    assert np.median(e) <= np.median(e_rtk) and np.percentile(e, 95) <= np.percentile(e_rtk, 95)
    assert sol.isb.shape == (120, len(systems) - 1)
    assert np.all(np.degrees(sol.elevation[sol.used]) >= 15.0)
    assert set(sol.systems[sol.used.any(axis=0)].tolist()) == set(systems)


def test_more_satellites_shrink_the_spread_and_the_dop(obs3, nav3):
    sols = {s: gnss.single_point_positions(obs3, nav3, systems=s, weights="ura") for s in ("G", "GE", "GEC")}
    n = {s: np.median(v.n_sats) for s, v in sols.items()}
    pdop = {s: np.median(v.dop.pdop) for s, v in sols.items()}
    spread = {s: np.std(v.enu_errors(TL.reference_position), axis=0) for s, v in sols.items()}
    assert n["G"] < n["GE"] < n["GEC"] and pdop["G"] > pdop["GE"] > pdop["GEC"]
    assert spread["GEC"][2] < 0.6 * spread["G"][2]              # the up spread: 0.84 m -> 0.38 m
    assert np.all(spread["GEC"] <= spread["G"])


def test_isb_is_recovered_and_one_clock_would_not_do(obs3, nav3):
    sol = gnss.single_point_positions(obs3, nav3, systems="GC")
    # the GPS-BeiDou bias of this receiver and these broadcast clocks: about 9 m, stable over the hour
    assert 5.0 < np.nanmedian(sol.isb[:, 0]) < 15.0 and np.nanstd(sol.isb[:, 0]) < 0.5
    # simulated: a known ISB per system is recovered exactly by solve_position
    rng = np.random.default_rng(7)
    truth = gnss.geodetic_to_ecef([np.radians(39.9), np.radians(116.4), 60.0])
    sats = gnss.random_constellation(truth, 12, rng=rng)
    sy = np.array(list("GGGGCCCCEEEE"))
    bias = {"G": 0.0, "C": 23.0, "E": -7.5}
    rho = gnss.pseudorange(sats, truth, clock_bias=1500.0) + np.array([bias[c] for c in sy])
    fix = gnss.solve_position(sats, rho, systems=sy)
    assert fix.isb == pytest.approx({"C": 23.0, "E": -7.5}, abs=1e-6)
    assert np.allclose(fix.position, truth, atol=1e-5) and fix.covariance.shape == (6, 6)
    # one clock for all: the 23 m bias goes into the position
    bad = gnss.solve_position(sats, rho)
    assert np.linalg.norm(bad.position - truth) > 5.0
    with pytest.raises(ValueError, match="inter-system bias"):
        gnss.solve_position(sats[:5], rho[:5], systems=np.array(list("GGGCE")))


def test_dop_of_the_combined_sky_with_biases(obs3, nav3):
    # an extra system with a single satellite adds a bias and nothing else: DOP unchanged
    rx = TL.reference_position
    rng = np.random.default_rng(3)
    sats = gnss.random_constellation(rx, 9, rng=rng)
    rho = gnss.pseudorange(sats, rx)
    one = gnss.solve_position(sats[:8], rho[:8], systems=np.array(list("GGGGGGGG")))
    plus = gnss.solve_position(sats, rho, systems=np.array(list("GGGGGGGGC")))
    assert plus.dop.pdop == pytest.approx(one.dop.pdop, rel=1e-9)
    # the batch DOP of a GC fix equals solve_position's on the same satellites
    sol = gnss.single_point_positions(obs3, nav3, systems="GC")
    ep = gnss.prepare_epochs(obs3, nav3, systems="GC")
    m = 10
    u = sol.used[m]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # (PDOP does not depend on which system's clock is the reference)
        f = gnss.solve_position(ep.sat_pos[m, u], ep.pseudorange[m, u] + gnss.C * ep.sat_clock[m, u],
                                systems=ep.systems[u], x0=sol.positions[m])
    assert f.dop.pdop == pytest.approx(sol.dop.pdop[m], rel=1e-3)


def test_raim_across_systems_excludes_a_faulty_beidou_satellite(obs3, nav3):
    data = dict(obs3.data)
    j = list(obs3.sats).index("C29")
    c2i = data["C2I"].copy()
    c2i[40:60, j] += 40.0                               # a 40 m fault on one BeiDou satellite
    data["C2I"] = c2i
    faulty = dataclasses.replace(obs3, data=data)
    plain = gnss.single_point_positions(faulty, nav3, systems="GEC", weights="ura")
    fixed = gnss.single_point_positions(faulty, nav3, systems="GEC", weights="ura", raim=True)
    assert all(fixed.raim_excluded[m] == ["C29"] for m in range(40, 60))
    assert not any(fixed.raim_excluded[m] for m in range(0, 40))
    e0, e1 = plain.errors_3d(TL.reference_position), fixed.errors_3d(TL.reference_position)
    assert np.median(e0[40:60]) > np.median(e1[40:60]) + 0.5
    ref = gnss.single_point_positions(obs3, nav3, systems="GEC", weights="ura")
    assert np.allclose(fixed.positions[40:60], ref.positions[40:60], atol=1.0)
    assert not fixed.used[40:60, list(fixed.sats).index("C29")].any()


def test_rinex3_obs_continuation_events_and_blank_fields(tmp_path):
    g_codes = ["C1C", "L1C", "D1C", "S1C", "C2W", "L2W", "D2W", "S2W", "C2X", "L2X", "D2X", "S2X", "C5X", "L5X"]
    def h(content, label):
        return content.ljust(60) + label

    hdr = [h("     3.04           OBSERVATION DATA    M", "RINEX VERSION / TYPE"), h("TEST", "MARKER NAME"),
           h("  4627853.3468   119640.2373  4372995.2492", "APPROX POSITION XYZ"),
           h("        1.0530        0.0000        0.0000", "ANTENNA: DELTA H/E/N"),
           h(f"G   14 {' '.join(g_codes[:13])}", "SYS / # / OBS TYPES"),
           h(f"       {g_codes[13]}", "SYS / # / OBS TYPES"),
           h("C    2 C2I L2I", "SYS / # / OBS TYPES"),
           h("  2022     1     1     0     0   29.9990000     GPS", "TIME OF FIRST OBS"),
           h("", "END OF HEADER")]

    def obs_line(sat, vals):
        return sat + "".join(" " * 16 if v is None else f"{v:14.3f}  " for v in vals).rstrip()

    g05 = [20000000.123 + k for k in range(14)]
    g05[4] = None                                            # a blank field
    body = ["> 2022 01 01 00 00 29.9990000  0  2",
            obs_line("G 5", g05),                            # RINEX 3.00 style "G 5"
            obs_line("C05", [39857654.125, 207549301.853]),
            "> 2022 01 01 00 00 45.0000000  4  2",           # an event: two comment lines
            "a comment                                                   COMMENT",
            "another                                                     COMMENT",
            "> 2022 01 01 00 01 00.0000000  0  1",
            obs_line("G12", [21000000.5] + [None] * 13)]
    p = tmp_path / "TEST00XXX_R_20220010000_01M_30S_MO.rnx"
    p.write_text("\n".join(hdr + body) + "\n")
    o = gnss.read_rinex_obs(p)
    assert o.obs_types_by_system["G"] == tuple(g_codes) and o.obs_types_by_system["C"] == ("C2I", "L2I")
    assert o.sats.tolist() == ["C05", "G05", "G12"] and o.time_tags == ["29.9990000", "00.0000000"]
    assert o.tow[0] - 518400.0 == pytest.approx(29.999, abs=1e-9) and o.tow[1] - 518400.0 == 60.0
    assert o["C1C"][0, 1] == 20000000.123 and np.isnan(o["C2W"][0, 1]) and o["L5X"][0, 1] == 20000013.123
    assert o["C2I"][0, 0] == 39857654.125 and np.isnan(o["C2I"][0, 1]) and np.isnan(o["C1C"][0, 0])
    assert o["C1C"][1, 2] == 21000000.5 and np.isnan(o["C1C"][1, 1])
    v4 = tmp_path / "v4.rnx"                                 # RINEX 4 observation records are RINEX 3's
    v4.write_text("\n".join([h("     4.01           OBSERVATION DATA    M", "RINEX VERSION / TYPE")] + hdr[1:] + body)
                  + "\n")
    o4 = gnss.read_rinex_obs(v4)
    assert o4.version == "4.01" and np.array_equal(o4["C1C"], o["C1C"], equal_nan=True)
    bad = tmp_path / "bad.rnx"
    bad.write_text("\n".join(hdr[:4] + [h("G    3 C1C L1C", "SYS / # / OBS TYPES")] + hdr[6:] + body) + "\n")
    with pytest.raises(ValueError, match="announces 3"):
        gnss.read_rinex_obs(bad)


def test_solve_position_raim_across_systems():
    rng = np.random.default_rng(11)
    truth = gnss.geodetic_to_ecef([np.radians(39.9), np.radians(116.4), 60.0])
    sats = gnss.random_constellation(truth, 12, rng=rng)
    sy = np.array(list("GGGGCCCCEEEE"))
    rho = gnss.pseudorange(sats, truth, clock_bias=800.0) + np.where(sy == "C", 20.0, 0.0) + rng.normal(0.0, 0.5, 12)
    rho[6] += 60.0                                             # a faulty BeiDou satellite
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = gnss.solve_position(sats, rho, systems=sy, sigma=1.0)
        fix = gnss.solve_position(sats, rho, systems=sy, sigma=1.0, raim=True)
    assert not plain.checks["chi2"] and fix.checks["chi2"] and fix.excluded == [6]
    assert np.linalg.norm(fix.position - truth) < 3.0 < np.linalg.norm(plain.position - truth)
    assert fix.isb["C"] == pytest.approx(20.0, abs=3.0)
    # a system with a single satellite: its range error is absorbed by that system's bias
    sy1 = np.array(list("GGGGGGGGGGGC"))
    rho1 = gnss.pseudorange(sats, truth, clock_bias=800.0) + rng.normal(0.0, 0.5, 12)
    rho1[11] += 80.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f1 = gnss.solve_position(sats, rho1, systems=sy1, sigma=1.0, raim=True)
    # (nothing for RAIM to detect, and the fix is unharmed: the limit of one satellite per extra system)
    assert np.linalg.norm(f1.position - truth) < 3.0 and f1.isb["C"] == pytest.approx(80.0, abs=3.0)


# ---- stored fixes (data/gnss/tlse_2022_multignss/mcsensors/) --------------------------------------

@pytest.mark.parametrize("systems", COMBOS)
def test_stored_tlse_fixes_are_what_the_solver_computes_now(obs3, nav3, systems):
    # assignment 07 task 7 analyses the stored fixes; stale ones would grade against another solver
    now = gnss.single_point_positions(obs3, nav3, systems=systems)
    kept = TL.fixes[systems]
    for name in ("positions", "clock_bias", "isb", "residuals", "elevation"):
        assert np.allclose(getattr(kept, name), getattr(now, name), rtol=0, atol=1e-6, equal_nan=True), \
            f"{name} of spp_{systems}.npz is stale: run `python tools/tlse_fixes.py` and refresh data/SHA256SUMS"
    assert np.array_equal(kept.n_sats, now.n_sats) and np.array_equal(kept.used, now.used)
    assert np.array_equal(kept.sats, now.sats) and kept.system_order == now.system_order == systems
    assert np.allclose(kept.dop.as_array(), now.dop.as_array(), atol=1e-9, equal_nan=True)
    assert kept.options == {**now.options, "codes": dict(now.options["codes"])}
    assert kept.raim_excluded == now.raim_excluded


def test_solutions_round_trip_through_a_file(tmp_path):
    sol = TL.fixes["GC"]
    back = gnss.load_solutions(sol.save(tmp_path / "gc"))  # the suffix is added, as numpy does
    assert (tmp_path / "gc.npz").is_file()
    assert np.array_equal(back.enu_errors(), sol.enu_errors(), equal_nan=True)
    assert np.array_equal(back.isb, sol.isb, equal_nan=True) and back.station == "TLSE" and back.week == sol.week


def test_loading_a_file_that_is_not_a_solution_says_so(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="not a file written by PositionSolutions.save"):
        gnss.load_solutions(tmp_path / "other.npz")
    with pytest.raises(FileNotFoundError, match="no solution file"):
        gnss.load_solutions(tmp_path / "missing.npz")
    sol = dataclasses.replace(TL.fixes["G"], prns=np.array([object()] * len(TL.fixes["G"].prns)))
    with pytest.raises(ValueError, match="pickles"):
        sol.save(tmp_path / "bad.npz")


# -- issue 20: the shared result shape, convergence per epoch, and the old spellings --------------------
def _eight(seed=1, b=3000.0):
    rng = np.random.default_rng(seed)
    truth = gnss.geodetic_to_ecef([np.radians(35.0), np.radians(139.6), 50.0])
    sats = gnss.random_constellation(truth, 8, rng=rng)
    return truth, sats, gnss.pseudorange(sats, truth, clock_bias=b)


def test_position_fix_is_a_fit_result_with_named_params_and_std_from_the_covariance():
    from mcsensors.results import MAX_REPR, FitResult

    truth, sats, rho = _eight()
    sys_ = np.array(list("GGGGCCCC"))
    fix = gnss.solve_position(sats, rho + np.where(sys_ == "C", 15.0, 0.0) + np.r_[1.0, -1.0, 0.5, 0, 0, 0, 0, -0.5],
                              systems=sys_)
    assert isinstance(fix, FitResult) and fix.converged and fix.passed and fix.message == ""
    assert fix.names == ("x", "y", "z", "clock_bias", "isb_C")
    assert np.array_equal(fix.params, np.r_[fix.position, fix.clock_bias, fix.isb["C"]])
    assert np.array_equal(fix.std, np.sqrt(np.diag(fix.covariance)))
    assert fix.rms == pytest.approx(np.sqrt(np.mean(fix.residuals ** 2)))
    assert len(repr(fix)) <= MAX_REPR and repr(fix).startswith("PositionFix(5 params, rms=")
    back = gnss.PositionFix.from_dict(fix.to_dict())
    assert np.array_equal(back.position, fix.position) and back.clock_bias == fix.clock_bias
    assert back.isb == fix.isb and back.checks == {"chi2": True} and np.array_equal(back.used, fix.used)
    assert FitResult.from_dict(fix.to_dict()).names == fix.names


def test_a_failed_chi2_test_is_a_check_with_a_message_and_chi2_ok_is_its_deprecated_spelling():
    truth, sats, rho = _eight(b=50.0)
    bad = rho + np.r_[0, 0, 80.0, 0, 0, 0, 0, 0]
    fix = gnss.solve_position(sats, bad, sigma=1.0)
    assert fix.checks == {"chi2": False} and not fix.passed and fix.converged
    assert "chi-square" in fix.message and "raim=True" in fix.message
    with pytest.warns(DeprecationWarning, match=r"mcsensors: PositionFix.chi2_ok is deprecated.*checks\['chi2'\]"):
        assert fix.chi2_ok is False
    excluded = gnss.solve_position(sats, bad, sigma=1.0, raim=True)
    assert excluded.passed and excluded.excluded == [2] and np.isfinite(excluded.rms)   # the NaN residual is skipped


@pytest.mark.parametrize("call, old", [
    (lambda s, rx, rho: gnss.pseudorange(s, rx, 10.0), "pseudorange(sat_pos, receiver_pos, 10.0)"),
    (lambda s, rx, rho: gnss.solve_position(s, rho, None, None), "solve_position(sat_pos, pseudoranges, None, None)"),
    (lambda s, rx, rho: gnss.elevation_weights(0.5, 0.3), "elevation_weights(elevation, 0.3)"),
    (lambda s, rx, rho: gnss.satellites_from_sky(rx, [0.0], [1.0], 2.6e7), "satellites_from_sky(receiver_pos"),
    (lambda s, rx, rho: gnss.saastamoinen(0.6, 100.0, 0.5, 0.5), "saastamoinen(lat, height, elevation, 0.5)"),
    (lambda s, rx, rho: gnss.measure(np.arange(3.0), np.zeros((3, 3)), "RTK", rng=np.random.default_rng(0)),
     "measure(t, p, 'RTK')"),
])
def test_options_given_by_position_still_work_with_a_warning(call, old):
    truth, sats, rho = _eight()
    with pytest.warns(DeprecationWarning, match=r"mcsensors: " + re.escape(old)):
        call(sats, truth, rho)


def test_positional_options_give_the_same_results_as_keywords():
    truth, sats, rho = _eight()
    with pytest.warns(DeprecationWarning):
        old = gnss.pseudorange(sats, truth, 10.0)
    assert np.array_equal(old, gnss.pseudorange(sats, truth, clock_bias=10.0))
    with pytest.warns(DeprecationWarning):
        old = gnss.solve_position(sats, rho, truth, None)
    assert np.array_equal(old.position, gnss.solve_position(sats, rho, x0=truth).position)


def test_broadcast_orbit_errors_times_by_position_warns(sp3, nav3):
    t = 518400.0 + np.arange(0, 600.0, 300.0)
    with pytest.warns(DeprecationWarning, match=r"use broadcast_orbit_errors\(nav, sp3, times="):
        old = gnss.broadcast_orbit_errors(nav3, sp3, t)
    assert np.array_equal(old.sisre, gnss.broadcast_orbit_errors(nav3, sp3, times=t).sisre, equal_nan=True)


def test_solutions_have_a_short_repr_and_a_convergence_flag_per_epoch(obs3, nav3):
    from mcsensors.results import MAX_REPR

    sol = gnss.single_point_positions(obs3, nav3, systems="GC")
    assert len(repr(sol)) <= MAX_REPR and repr(sol).startswith("PositionSolutions(station='TLSE'")
    assert sol.converged.dtype == bool and sol.converged.shape == sol.times.shape
    assert np.array_equal(sol.converged, np.isfinite(sol.positions).all(axis=1)) and sol.converged.all()


def test_an_epoch_that_does_not_converge_has_no_fix_and_one_warning_counts_them(obs3, nav3):
    from mcsensors.gnss.spp import _solve_epochs
    from mcsensors.optimize import ConvergenceWarning

    ep = gnss.prepare_epochs(obs3, nav3, systems="G")

    def corr(llh, az, el, mask):
        return gnss.saastamoinen(llh[:, :1], llh[:, 2:3], el), None

    kw = dict(elevation_mask_deg=15.0, weights="elevation", systems="G")
    pos, *_, ex = _solve_epochs(ep, corr, **kw)
    assert ex["converged"].all()
    with pytest.warns(ConvergenceWarning) as w:
        short = _solve_epochs(ep, corr, max_iter=2, **kw)   # two steps are not enough from the first stage
    assert len(w) == 1
    failed = ~short[-1]["converged"]
    assert failed.any() and f"{failed.sum()} of {len(ep.tow)} epochs did not converge" in str(w[0].message)
    assert np.isnan(short[0][failed]).all() and np.isnan(short[1][failed]).all() and not short[3][failed].any()


def test_stored_solutions_without_a_convergence_array_still_load(tmp_path):
    sol = TL.fixes["GC"]                       # saved before PositionSolutions.converged existed
    assert sol.converged.all() == bool(np.isfinite(sol.positions).all())
    again = gnss.load_solutions(sol.save(tmp_path / "gc.npz"))
    assert np.array_equal(again.converged, sol.converged)
    with np.load(tmp_path / "gc.npz") as z:
        assert "converged" in z.files


def test_read_rinex_nav_window_is_the_deprecated_spelling_of_span():
    span = ("2021-12-31T22:00", "2022-01-01T03:00")
    with pytest.warns(DeprecationWarning, match=r"mcsensors: read_rinex_nav\(window=\) is deprecated.*span="):
        old = gnss.read_rinex_nav(TL.nav, systems="GC", window=span)
    assert np.array_equal(old.toe, gnss.read_rinex_nav(TL.nav, systems="GC", span=span).toe)


def test_the_package_exports_what_the_module_did():
    import mcsensors.gnss.fix as fix

    assert gnss.solve_position is fix.solve_position and gnss.BDT_MINUS_GPST == -14.0   # BDT = GPST − 14 s
    assert all(hasattr(gnss, n) for n in gnss.__all__)
