"""The GPS pseudorange widget: silent when headless, and its state follows the controls."""

from __future__ import annotations

import numpy as np
import pytest

from mcsensors import gnss
from mcsensors.widgets import gps


@pytest.fixture
def headless(monkeypatch):
    monkeypatch.setenv("MCSENSORS_HEADLESS", "1")
    import IPython.display

    def fail(*a, **k):
        raise AssertionError("a widget was displayed in a headless run")

    monkeypatch.setattr(IPython.display, "display", fail)


@pytest.fixture
def w(headless):
    return gps.pseudorange_widget(np.random.default_rng(0), render=False)


def test_headless_builds_computes_and_displays_nothing(headless, monkeypatch):
    monkeypatch.delenv("MCSENSORS_HEADLESS")
    monkeypatch.setenv("NBGRADER_EXECUTION", "autograde")
    w = gps.pseudorange_widget(np.random.default_rng(0))
    assert w.state["fix"] is not None and w.image.value[:8] == b"\x89PNG\r\n\x1a\n"
    import ipywidgets

    assert isinstance(w, ipywidgets.VBox)


def test_noise_free_fix_is_exact_and_clock_recovered(w):
    st = w.update(noise_m=0.0, iono=False, clock_bias_us=123.0)
    assert st["error_3d"] < 1e-3
    assert st["clock_bias"] == pytest.approx(123e-6 * gnss.C, abs=1e-3)
    assert "3-D 0.00 m" in st["error_text"]


def test_controls_change_what_is_shown(w):
    before = dict(w.state)
    st = w.update(n_sats=4)
    assert st["n_used"] == 4 and st["dop_text"] != before["dop_text"]
    assert st["dop"].gdop > before["dop"].gdop            # fewer satellites, worse geometry
    st = w.update(n_sats=7, sky=3)
    assert st["dop_text"] != before["dop_text"]
    st2 = w.update(rotate_deg=90.0)
    assert np.allclose(np.mod(st2["az"] - st["az"], 2 * np.pi), np.pi / 2)


def test_clock_not_estimated_moves_the_fix_by_about_the_bias(w):
    st = w.update(noise_m=0.0, iono=False, clock_bias_us=1.0, estimate_clock=False)
    assert st["error_3d"] > 150.0              # c × 1 µs = 300 m, most of it in height
    assert abs(st["error_enu"][2]) > np.hypot(*st["error_enu"][:2])
    assert "NOT estimated" in st["fix_text"]


def test_ionosphere_switches(w):
    on = w.update(noise_m=0.0, iono=True, iono_model=False)["error_3d"]
    half = w.update(iono_model=True)["error_3d"]
    off = w.update(iono=False)["error_3d"]
    assert on > half > off and off < 1e-3 and on > 1.0


def test_high_mask_leaves_too_few_satellites(w):
    st = w.update(elevation_mask_deg=45.0, n_sats=12)
    if st["n_used"] < 4:
        assert st["fix"] is None and "a fix needs 4" in st["error_text"] and st["dop_text"] == "DOP: –"
    assert np.all(np.degrees(st["el"][st["used"]]) >= 45.0)


def test_range_lines_meet_at_the_fix(w):
    w.update(noise_m=0.0, iono=False)
    lines = w.range_lines()
    assert len(lines) >= 4
    e = w.state["error_enu"][:2]
    for pt, d in lines.values():
        off = (e - pt) - ((e - pt) @ d) * d          # distance of the fix from the line
        assert np.linalg.norm(off) < 1e-3


def test_render_and_bad_controls(w):
    png = w.render_png()
    assert png[:4] == b"\x89PNG" and len(png) > 10_000
    with pytest.raises(ValueError, match="unknown control"):
        w.update(satellites=5)
    with pytest.raises(ValueError, match="rng"):
        gps.PseudorangeWidget(rng=42, render=False)


def test_compute_is_pure(w):
    """compute() does not touch the controls; the slider callback path gives the same state."""
    st = w.compute(n_sats=5)
    assert w.controls["n_sats"].value != 5 or st["n_used"] == 5
    w.controls["n_sats"].value = 5              # as a slider drag would
    assert w.state["dop_text"] == st["dop_text"]


def test_beidou_adds_satellites_and_its_inter_system_bias(w):
    gps_only = w.update(noise_m=0.0, iono=False)
    both = w.update(beidou=True)
    assert both["n_used"] > gps_only["n_used"] and both["dop"].pdop < gps_only["dop"].pdop
    assert both["error_3d"] < 1e-3                              # noise-free: exact, with the bias estimated
    assert both["isb"] == pytest.approx(gps.BDS_ISB_M, abs=1e-3)
    assert "inter-system bias" in both["fix_text"] and "inter-system" not in gps_only["fix_text"]
    n_c = int((both["systems"][both["used"]] == "C").sum())
    assert n_c >= 6 and np.all(np.degrees(both["el"][both["used"]]) >= both["values"]["elevation_mask_deg"])
    # GEO satellites stay put when the GPS sky is redrawn or turned
    geo = slice(12, 15)
    moved = w.update(sky=5, rotate_deg=40.0)
    assert np.allclose(moved["az"][geo], both["az"][geo]) and np.allclose(moved["el"][geo], both["el"][geo])
    # the range lines of both systems meet at the fix
    e = moved["error_enu"][:2]
    lines = w.range_lines()
    assert any(k > 12 for k in lines)
    for pt, d in lines.values():
        off = (e - pt) - ((e - pt) @ d) * d
        assert np.linalg.norm(off) < 1e-3
    # switched off again: exactly the GPS-only state
    back = w.update(beidou=False, sky=0, rotate_deg=0.0)
    assert back["dop_text"] == gps_only["dop_text"] and back["fix_text"] == gps_only["fix_text"]


def test_beidou_sky_renders(headless):
    w = gps.PseudorangeWidget(np.random.default_rng(0), beidou=True)
    assert w.image.value[:4] == b"\x89PNG" and w.state["isb"] is not None
    labels = [t.get_text() for t in w._artists["labels"] if t.get_visible()]
    assert "C60" in labels and "1" in labels


def test_the_range_line_title_follows_the_clock_box():
    """Issue 17: with the clock not estimated the panel no longer says "clock removed"."""
    from mcsensors.widgets.gps import PseudorangeWidget

    w = PseudorangeWidget()
    title = lambda: w.figure().axes[1].get_title()  # noqa: E731
    w.update(estimate_clock=True)
    assert title().endswith("(clock removed)")
    w.update(estimate_clock=False)
    assert title().endswith("(clock not removed)")
