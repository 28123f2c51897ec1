"""Reading only the navigation records a fix can use (``read_rinex_nav(systems=, span=)``) and the
whole-process entry point ``python -m mcsensors.gnss spp`` (what ``benchmarks/bench_gnss.py`` times
against RTKLIB's rnx2rtkp)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mcsensors import datasets, gnss
from mcsensors.gnss import _rinex
from mcsensors.gnss.__main__ import _main

from .tlse_fixtures import nav3, obs3  # noqa: F401 (fixtures)

TL = datasets.load_tlse_2022()
DS = datasets.load_geonet_2005()
HOUR = ("2021-12-31T22:00", "2022-01-01T03:00")      # the TLSE hour, widened by the 2 h an ephemeris is used for


def _gps_seconds(nav, t):
    """A time as seconds of the navigation data's GPS week."""
    t0 = np.datetime64("1980-01-06T00:00:00", "ns") + np.timedelta64(nav.week * 7, "D")
    return (np.datetime64(t, "ns") - t0).astype("int64") / 1e9


def _assert_same_records(part, full, keep):
    assert part.week == full.week and len(part) == int(keep.sum()) > 0
    for name in _rinex._PER_RECORD:
        a, b = getattr(part, name), getattr(full, name)[keep]
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name
    for name in ("alpha", "beta", "bds_alpha", "bds_beta", "bds_iono_hourly", "gal_ai"):
        assert np.array_equal(getattr(part, name), getattr(full, name), equal_nan=True), name


def test_window_and_systems_keep_exactly_those_records_of_a_full_read(nav3):
    part = gnss.read_rinex_nav(TL.nav, systems="ge", span=HOUR)
    lo, hi = (_gps_seconds(nav3, t) for t in HOUR)
    keep = np.isin(nav3.system, ["G", "E"]) & (nav3.toe >= lo) & (nav3.toe <= hi)
    _assert_same_records(part, nav3, keep)
    assert len(part) < len(nav3) / 4                  # most of the day's file is never converted
    only_c = gnss.read_rinex_nav(TL.nav, systems="C")
    _assert_same_records(only_c, nav3, nav3.system == "C")
    window_only = gnss.read_rinex_nav(TL.nav, span=(np.datetime64(HOUR[0]), np.datetime64(HOUR[1])))
    _assert_same_records(window_only, nav3, (nav3.toe >= lo) & (nav3.toe <= hi))


def test_record_by_record_path_filters_the_same(tmp_path, nav3):
    """Lines of uneven length (trailing blanks stripped) take the slower reader; it filters alike."""
    text = _rinex.read_text(TL.nav)
    head, _, body = text.partition("END OF HEADER")
    p = tmp_path / "BRDC_stripped.rnx"
    p.write_text(head + "END OF HEADER" + "\n".join(ln.rstrip() for ln in body.split("\n")))
    stripped = gnss.read_rinex_nav(p, systems="GC", span=HOUR)
    fast = gnss.read_rinex_nav(TL.nav, systems="GC", span=HOUR)
    for name in _rinex._PER_RECORD:
        a, b = getattr(stripped, name), getattr(fast, name)
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name


def test_rinex2_navigation_file_filters_alike():
    full = gnss.read_rinex_nav(DS.nav["0759"])
    t = ("2005-04-02T00:00", "2005-04-02T02:00")
    part = gnss.read_rinex_nav(DS.nav["0759"], systems="G", span=t)
    lo, hi = (_gps_seconds(full, x) for x in t)
    _assert_same_records(part, full, (full.toe >= lo) & (full.toe <= hi))
    with pytest.raises(ValueError, match="holds no BeiDou ephemeris"):
        gnss.read_rinex_nav(DS.nav["0759"], systems="C")


@pytest.mark.parametrize("systems", ["G", "C", "E", "GC", "GEC"])
def test_fixes_from_the_files_are_those_of_a_full_read(obs3, nav3, systems):
    """single_point_positions given paths reads only the records in the observations' window: same fixes."""
    a = gnss.single_point_positions(TL.obs, TL.nav, systems=systems, weights="ura", raim=True)
    b = gnss.single_point_positions(obs3, nav3, systems=systems, weights="ura", raim=True)
    assert np.isfinite(a.positions).all()
    for name in ("positions", "clock_bias", "isb", "n_sats", "used", "residuals", "elevation", "chi2"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert np.array_equal(a.dop.as_array(), b.dop.as_array(), equal_nan=True)
    assert a.raim_excluded == b.raim_excluded


def test_fixes_from_rinex2_files_are_unchanged():
    a = gnss.single_point_positions(DS.obs["0759"], DS.nav["0759"])
    b = gnss.single_point_positions(gnss.read_rinex_obs(DS.obs["0759"]), gnss.read_rinex_nav(DS.nav["0759"]))
    assert np.array_equal(a.positions, b.positions, equal_nan=True)
    assert np.isfinite(a.positions).sum() > 300


def test_window_outside_the_file_and_a_file_of_another_day(tmp_path, nav3):
    with pytest.raises(ValueError, match="holds no GPS ephemeris with toe from 2022-01-03"):
        gnss.read_rinex_nav(TL.nav, systems="G", span=("2022-01-03", "2022-01-04"))
    # an observation file of another day: the message still names the navigation file's whole span
    lines = DS.obs["0759"].read_text().splitlines()
    moved = [ln.replace(" 05  4  2", " 05  4 12", 1) if ln.startswith(" 05  4  2") else ln for ln in lines]
    p = tmp_path / "07591020.05o"
    p.write_text("\n".join(moved) + "\n")
    with pytest.raises(ValueError, match="covers 2005-04-0.*same day"):
        gnss.single_point_positions(p, DS.nav["0759"])


@pytest.mark.parametrize("kw, match", [
    (dict(systems=5), "string of system letters"),
    (dict(systems=""), "string of system letters"),
    (dict(systems="GR"), r"\['R'\] have no Keplerian records"),
    (dict(span="2022-01-01"), "pair"),
    (dict(span=("2022-01-01",)), "pair"),
    (dict(span=(0, 3600)), "dates and times"),
    (dict(span=("2022-01-01", "yesterday")), "not a date and time"),
    (dict(span=("2022-01-02", "2022-01-01")), "end not before the start"),
])
def test_bad_selection_arguments(kw, match):
    with pytest.raises(ValueError, match=match):
        gnss.read_rinex_nav(TL.nav, **kw)


def _read_output(p: Path):
    rows = [ln.split() for ln in p.read_text().splitlines() if not ln.startswith("%")]
    return np.array([[float(v) for v in r[2:5]] for r in rows]), np.array([int(r[5]) for r in rows])


def test_command_line_writes_the_fixes(tmp_path, obs3, nav3, capsys):
    out = tmp_path / "tlse.pos"
    assert _main(["spp", str(TL.obs), str(TL.nav), "--systems", "GEC", "--weights", "ura", "-o", str(out)]) == 0
    xyz, ns = _read_output(out)
    sol = gnss.single_point_positions(obs3, nav3, systems="GEC", weights="ura")
    assert xyz.shape == (120, 3) and np.abs(xyz - sol.positions).max() <= 5e-5
    assert np.array_equal(ns, sol.n_sats)
    first = out.read_text().splitlines()[2]
    assert first.startswith("2022/01/01 00:00:00.000 ")
    assert _main(["spp", str(TL.obs), str(TL.nav), "--systems", "GR"]) == 2
    assert "not supported" in capsys.readouterr().err


def test_python_m_runs_as_a_program(tmp_path):
    lib = str(Path(gnss.__file__).resolve().parents[2])
    env = dict(os.environ, PYTHONPATH=lib + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "mcsensors.gnss", "spp", str(DS.obs["0759"]), str(DS.nav["0759"])],
                       capture_output=True, text=True, env=env, check=True)
    lines = r.stdout.splitlines()
    assert lines[0].startswith("% mcsensors.gnss spp 07590920.05o") and len(lines) > 100
    sol = gnss.single_point_positions(DS.obs["0759"], DS.nav["0759"])
    assert np.isclose(float(lines[2].split()[2]), sol.positions[np.isfinite(sol.positions[:, 0])][0, 0], atol=1e-4)


def test_number_conversion_is_that_of_float():
    texts = ["  23456789.123", "        -0.500", "              ", "12345678901.12", "   -1234.567  "[:14], "1.5",
             "       \t      "]
    u = np.frombuffer("".join(t.ljust(14) + "1 " for t in texts).encode(), np.uint8).reshape(-1, 16)
    got = _rinex._obs_values(u)
    want = [float(t) if t.strip() else np.nan for t in texts]
    assert np.array_equal(got, want, equal_nan=True)
    assert np.isnan(_rinex._obs_values(u[2:3])).all()           # a blank value with flags set
    with pytest.raises(ValueError, match="could not convert"):
        _rinex._obs_values(np.frombuffer("    12x45.123".ljust(14).encode() + b"1 ", np.uint8).reshape(1, 16))
    nav = [" 5.184000000000D+05", "-1.862645149231e-09", " " * 19, " 1.000000000000d-01", "-0.000000000000E+00"]
    v = _rinex._numbers("x", "".join(nav).encode())
    assert np.array_equal(v, [5.184e5, -1.862645149231e-09, np.nan, 0.1, -0.0], equal_nan=True)
    assert np.signbit(v[4])
    with pytest.raises(ValueError, match="x: a navigation record holds a field that is not a number"):
        _rinex._numbers("x", b" 5.18400000000XD+05")


@pytest.mark.parametrize("argv, message", [
    (["spp", "a.rnx"], "an observation file and a navigation file, got 1"),
    (["spp", "a", "b", "--weights", "rtklib"], "--weights must be elevation, ura or none"),
    (["spp", "a", "b", "--mask", "high"], "--mask must be a number"),
    (["spp", "a", "b", "--mask"], "--mask needs a value"),
    (["spp", "a", "b", "--fast"], "unknown option --fast"),
    (["fix", "a", "b"], "unknown command 'fix'"),
    (["spp", "missing.rnx", "b"], "does not exist"),
])
def test_command_line_refuses_bad_arguments(argv, message, capsys):
    assert _main(argv) == 2
    assert message in capsys.readouterr().err


def test_command_line_options_reach_the_fix(tmp_path, capsys):
    assert _main(["--help"]) == 0 and "usage: python -m mcsensors.gnss spp" in capsys.readouterr().out
    out = tmp_path / "x.pos"
    args = ["spp", str(DS.obs["0759"]), str(DS.nav["0759"]), "--mask=10", "--weights", "none", "--no-tropo"]
    assert _main(args + ["--output", str(out)]) == 0
    xyz, ns = _read_output(out)
    sol = gnss.single_point_positions(DS.obs["0759"], DS.nav["0759"], elevation_mask_deg=10, weights=None,
                                      tropo=False)
    ok = np.isfinite(sol.positions[:, 0])
    assert np.abs(xyz - sol.positions[ok]).max() <= 5e-5 and np.array_equal(ns, sol.n_sats[ok])
    assert "weights none, mask 10 deg, iono True, tropo False" in out.read_text().splitlines()[0]


def test_reading_only_some_observables_gives_the_same_values(obs3):
    part = gnss.read_rinex_obs(TL.obs, codes={"G": ["C1C", "L1C"], "e": "C5X", "C": ("C2I", "C9Z")})
    assert sorted(part.data) == ["C1C", "C2I", "C5X", "L1C"]           # C9Z: not in the file, left out
    assert set(part.systems.tolist()) == {"G", "E", "C"} and part.obs_types == obs3.obs_types
    cols = [list(obs3.sats).index(s) for s in part.sats]
    assert list(part.sats) == [s for s in obs3.sats if s[0] in "GEC"]
    asked = {"G": ("C1C", "L1C"), "E": ("C5X",), "C": ("C2I",)}
    for k in part.data:                 # (C5X is a GPS code too: read here for Galileo only)
        mine = np.array([k in asked[s[0]] for s in part.sats])
        assert np.array_equal(part[k][:, mine], obs3[k][:, cols][:, mine], equal_nan=True), k
        assert np.isnan(part[k][:, ~mine]).all() and np.isfinite(part[k][:, mine]).any(), k
    assert np.array_equal(part.tow, obs3.tow) and part.time_tags == obs3.time_tags
    with pytest.raises(KeyError, match="'L2W' was not read"):
        part["L2W"]
    with pytest.raises(KeyError, match="has no 'X1X'"):
        part["X1X"]
    rinex2 = gnss.read_rinex_obs(DS.obs["0759"], codes={"G": "C1C"})   # RINEX 2: read whole
    assert rinex2.codes_read is None and "L2" in rinex2.data


@pytest.mark.parametrize("codes, match", [
    ("C1C", "dict of system letters"),
    ({}, "dict of system letters"),
    ({"GPS": "C1C"}, "keys must be system letters"),
    ({"G": "C1"}, "RINEX 3 observation code"),
    ({"G": []}, "RINEX 3 observation code"),
    ({"G": 5}, "RINEX 3 observation code"),
])
def test_bad_codes_argument(codes, match):
    with pytest.raises(ValueError, match=match):
        gnss.read_rinex_obs(TL.obs, codes=codes)


@pytest.mark.parametrize("code", [None, "C1C", {"E": "C5X"}, {"C": "C7I", "G": "C2W"}])
def test_fixes_with_other_codes_from_the_files_are_those_of_a_full_read(obs3, nav3, code):
    systems = "G" if code == "C1C" else "GEC"
    a = gnss.single_point_positions(TL.obs, TL.nav, systems=systems, code=code)
    b = gnss.single_point_positions(obs3, nav3, systems=systems, code=code)
    assert np.array_equal(a.positions, b.positions, equal_nan=True) and np.isfinite(a.positions).any()
    assert a.options["codes"] == b.options["codes"]


def test_errors_from_the_files_are_unchanged(obs3):
    with pytest.raises(ValueError, match="no 'C1W' pseudoranges for GPS; its GPS code observables are C1C"):
        gnss.single_point_positions(TL.obs, TL.nav, code={"G": "C1W"})
    with pytest.raises(ValueError, match="has no 'C1' pseudoranges for GPS"):
        gnss.single_point_positions(TL.obs, TL.nav, code="C1")
