"""Hidden checks of assignment 07 (instructors' edition only; see mcsensors_instructor.verdicts).

Each check asks the student's kernel for answers on inputs drawn from the course secret and
compares them, here in the grader's process, with the reference library.

Task 7 reads named values computed on the real TLSE hour with the library's multi-GNSS fix.

Tasks 5 and 6 take the notebook's ``EpochData`` objects (``ep[s]``), which cannot travel as plain
data: their test cells' hidden parts define two small adapters before ``grading.answer_checks``,
``_spp_of(station, iono, tropo, mask_deg)`` = ``spp(ep[station], iono=iono, tropo=tropo, mask_deg=mask_deg)`` and
``_dgps_of(rover, base, base_position)`` = ``dgps(ep[rover], ep[base], base_position)``. Those two
tasks use the real GEONET hour (fixed data), as the old hidden tests did.
"""

import numpy as np

from mcsensors import datasets, gnss
from mcsensors_instructor.verdicts import check

# the data set the notebook draws with grading.seed(name, default): the simulated sky of tasks 1, 2
# and 4 (only its visible tests and explore cells use it; the hidden checks draw their own skies)
SEEDS = ("sky",)
# what the answers must compute themselves: stubbed in the grading kernel's copy of the library.
# Besides the solvers the tasks ask for, the private helpers that compute a task's answer: _gn_single (the
# fix of solve_position: tasks 1, 4), the batch fix of single_point_positions (task 5: _solve_epochs, its
# Gauss-Newton _gn_batch / _gn_step and DOP _dop_from_unit) and the DGPS of task 6. None of them is used by
# the set-up cells, the visible tests or the allowed building blocks; task 7 analyses fixes stored with the
# data (datasets.load_tlse_2022().fixes) instead of running the solver.
FORBIDDEN = {"gnss.fix": ("solve_position", "dop", "_gn_single", "_gn_batch", "_gn_step", "_dop_from_unit"),
             "gnss.spp": ("single_point_positions", "_solve_epochs"),
             "gnss.dgps": ("dgps_positions", "pseudorange_corrections")}

STATIONS = ("0759", "3040")


def geonet(c):
    """The real hour as the notebook loads it: ``(obs, nav, ref)``."""
    def make():
        ds = datasets.load_geonet_2005()
        obs = {s: gnss.read_rinex_obs(ds.obs[s]) for s in ds.stations}
        return obs, gnss.read_rinex_nav(ds.nav["0759"]), ds.reference_positions
    return c.cached("geonet", make)


def _receiver(r, height=None):
    h = r.uniform(0, 2000) if height is None else height
    return gnss.geodetic_to_ecef([r.uniform(-1.2, 1.2), r.uniform(-3, 3), h])


@check("07-t1-tests")
def t1(c):
    r = c.rng()
    for k in range(6):
        rx = _receiver(r)
        sv = gnss.random_constellation(rx, int(r.integers(4, 11)), rng=r, elevation_mask_deg=10.0)
        bb = r.uniform(-3e5, 3e5)
        rh = gnss.pseudorange(sv, rx, clock_bias=bb, sagnac=False) + r.normal(0, 2.0, len(sv))
        x0 = None if k % 2 else rx + r.normal(0, 1e4, 3)
        got = c.call("solve_fix", sv, rh, x0=x0)
        if c.judging:
            want = gnss.solve_position(sv, rh, sagnac=False, warn_gdop=np.inf)
            c.require(isinstance(got, list) and len(got) == 2, "solve_fix should return two values, (p, b)")
            c.close("solve_fix position", got[0], want.position, atol=1e-3, rtol=0)
            c.close("solve_fix clock bias b", got[1], want.clock_bias, atol=1e-3, rtol=0)


@check("07-t2-tests")
def t2(c):
    r = c.rng()
    for _ in range(6):
        rx = _receiver(r)
        sv = gnss.random_constellation(rx, int(r.integers(5, 12)), rng=r, elevation_mask_deg=5.0)
        got = c.call("dop_values", sv, rx)
        c.close("[GDOP, PDOP, HDOP, VDOP, TDOP]", got, gnss.dop(sv, rx).as_array(), rtol=1e-6)


@check("07-t3-tests")
def t3(c):
    r = c.rng()
    masks = [0, 10, 20, 30, 40]
    for _ in range(5):
        rx = _receiver(r, 100.0)
        sv = gnss.random_constellation(rx, 9, rng=r, elevation_mask_deg=0.0)
        got = c.call("gdop_vs_mask", sv, rx, masks)
        if not c.judging:
            continue
        _, el = gnss.azimuth_elevation(rx, sv)
        want = np.array([gnss.dop(sv[el >= np.radians(m)], rx).gdop if (el >= np.radians(m)).sum() >= 4
                         else np.nan for m in masks])
        try:
            got = np.asarray(got, dtype=float)
        except (TypeError, ValueError):
            raise AssertionError(f"gdop_vs_mask should return an array of numbers, got {got!r}") from None
        c.require(got.shape == (5,), f"gdop_vs_mask should return one value per mask, got shape {got.shape}")
        c.require(np.array_equal(np.isnan(got), np.isnan(want)),
                  f"NaN where fewer than 4 satellites: {got} vs {want}")
        f = np.isfinite(want)
        c.close("GDOP per mask", got[f], want[f], rtol=1e-6)


@check("07-t4-tests")
def t4(c):
    r = c.rng()
    for _ in range(5):
        rx = _receiver(r, 100.0)
        sv = gnss.random_constellation(rx, int(r.integers(5, 11)), rng=r, elevation_mask_deg=10.0)
        rh = gnss.pseudorange(sv, rx, clock_bias=r.uniform(-3000, 3000), sagnac=False) + r.normal(0, 2.0, len(sv))
        got = c.call("fix_without_clock", sv, rh)
        if c.judging:
            want = gnss.solve_position(sv, rh, clock_bias=0.0, sagnac=False, warn_gdop=np.inf).position
            c.close("fix_without_clock", got, want, atol=1e-3, rtol=0)


def _as_positions(name, got):
    try:
        return np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        raise AssertionError(f"{name} should return an array of positions, got {got!r}") from None


@check("07-t5-tests")
def t5(c):
    r = c.rng()
    for s in STATIONS:
        for io, tr in ((True, True), (False, False), (True, False)):
            # the elevation mask from the secret: no table of fixes prepared in advance anticipates it
            mask = float(r.uniform(10.0, 20.0))
            got = c.call("_spp_of", s, io, tr, mask)
            if not c.judging:
                continue
            obs, nav, _ = geonet(c)
            want = gnss.single_point_positions(obs[s], nav, iono=io, tropo=tr, weights=None,
                                               elevation_mask_deg=mask).positions
            got = _as_positions("spp", got)
            c.require(got.shape == want.shape, f"spp should return shape {want.shape}, got {got.shape}")
            c.require(np.array_equal(np.isnan(got[:, 0]), np.isnan(want[:, 0])), "NaN rows differ from the reference")
            dif = np.linalg.norm(got - want, axis=1)[np.isfinite(want[:, 0])]
            c.require(np.median(dif) < 0.02 and np.percentile(dif, 90) < 0.1,
                      f"{s} iono={io} tropo={tr} mask {mask:.1f} deg: fixes differ from the reference by {np.median(dif):.3f} m "
                      f"(median), {np.percentile(dif, 90):.3f} m (90th percentile)")


@check("07-t6-tests")
def t6(c):
    for rov, bas in (("3040", "0759"), ("0759", "3040")):
        _, _, ref = geonet(c)
        got = c.call("_dgps_of", rov, bas, np.asarray(ref[bas], dtype=float))
        if not c.judging:
            continue
        obs, nav, _ = geonet(c)
        want = gnss.dgps_positions(obs[rov], obs[bas], nav, base_position=ref[bas], iono=False, tropo=False,
                                   weights=None).positions
        got = _as_positions("dgps", got)
        c.require(got.shape == want.shape, f"dgps should return shape {want.shape}, got {got.shape}")
        f = np.isfinite(want[:, 0]) & np.isfinite(got[:, 0])
        c.require(f.sum() >= 110, "too many epochs without a fix")
        dif = np.linalg.norm(got - want, axis=1)[f]
        c.require(np.median(dif) < 0.02 and np.percentile(dif, 90) < 0.1,
                  f"rover {rov}: fixes differ from the reference by {np.median(dif):.3f} m (median)")


SYSTEMS7 = ("G", "C", "GC", "GEC")


def tlse_summary(c):
    """Task 7's numbers from the library: per system combination, on the real TLSE hour."""
    def make():
        tl = datasets.load_tlse_2022()
        out = {k: {} for k in ("n_sats7", "pdop7", "up_median7", "up_spread7")}
        for s in SYSTEMS7:
            sol = tl.fixes[s]  # what the notebook analyses (a test keeps it equal to the solver's output)
            fixed = np.isfinite(sol.positions[:, 0])
            up = sol.enu_errors(tl.header_position)[fixed, 2]
            out["n_sats7"][s] = float(np.median(sol.n_sats[fixed]))
            out["pdop7"][s] = float(np.nanmedian(sol.dop.pdop))
            out["up_median7"][s] = float(np.median(up))
            out["up_spread7"][s] = float(np.percentile(np.abs(up - np.median(up)), 95))
            if s == "GC":
                out["isb7"] = float(np.nanmedian(sol.isb[:, 0]))
        return out
    return c.cached("tlse", make)


@check("07-t7-tests")
def t7(c):
    names = ("n_sats7", "pdop7", "up_median7", "up_spread7")
    got = {k: c.value(k) for k in names}
    isb = c.value("isb7")
    if not c.judging:
        return
    want = tlse_summary(c)
    for k in names:
        c.require(isinstance(got[k], dict) and set(got[k]) == set(SYSTEMS7),
                  f"{k} should be a dict with the keys {SYSTEMS7}")
        for s in SYSTEMS7:
            c.close(f"{k}[{s!r}]", got[k][s], want[k][s], rtol=1e-4, atol=1e-3)
    c.close("isb7 (BeiDou's inter-system bias in 'GC', m)", isb, want["isb7"], rtol=1e-4, atol=1e-3)
