"""The camera-intrinsics widget: its update works without a browser and it stays silent headless."""

import numpy as np
import pytest

from mcsensors import camera, datasets
from mcsensors.widgets import camera as wcam


@pytest.fixture
def app():
    return wcam.IntrinsicsApp()


def test_state_holds_the_projection(app):
    s = app.state
    assert s["board_uv"].shape == (54, 2) and s["cube_uv"].shape == (8, 2)
    w, h = app.image_size
    assert s["image"].shape == (h + 2 * app.margin, w + 2 * app.margin, 3) and s["image"].dtype == np.uint8
    np.testing.assert_allclose(s["board_uv"], camera.project(app.board, s["K"], R_ce=s["R_ce"], T_ce=s["T_ce"],
                                                             dist=s["dist"]))
    assert s["alpha_x"] == pytest.approx(3.2e-3 / 6e-6)


def test_old_state_keys_warn(app):
    for old, new in (("R", "R_ce"), ("T", "T_ce")):
        with pytest.warns(DeprecationWarning, match=rf'use IntrinsicsApp.state\["{new}"\]'):
            np.testing.assert_array_equal(app.state[old], app.state[new])
    assert "R" not in app.state


def test_slider_change_redraws(app):
    before = {k: np.copy(v) for k, v in app.state.items() if k in ("board_uv", "image")}
    app.update(k1=-0.4)
    assert not np.allclose(app.state["board_uv"], before["board_uv"])
    assert (app.state["image"] != before["image"]).any()
    # through the ipywidgets slider, as a person would
    app._sliders["u_0"].value = 400.0
    assert app.state["K"][0, 2] == 400.0 and app.values["u_0"] == 400.0


def test_each_intrinsic_does_what_the_lecture_says(app):
    app.update(k1=0.0, k2=0.0)
    uv0, c = app.state["board_uv"].copy(), app.state["K"][:2, 2].copy()
    app.update(u_0=c[0] + 30)                               # u_0 shifts every point along u only
    np.testing.assert_allclose(app.state["board_uv"] - uv0, np.tile([30.0, 0.0], (54, 1)), atol=1e-9)
    app.update(u_0=c[0])
    app.update(dX_um=app.values["dX_um"] / 2)               # halving dX doubles alpha_x: u stretches about u_0
    np.testing.assert_allclose(app.state["board_uv"][:, 0] - c[0], 2 * (uv0[:, 0] - c[0]))
    np.testing.assert_allclose(app.state["board_uv"][:, 1], uv0[:, 1])
    app.update(dX_um=app.values["dX_um"] * 2, tz=2 * app.values["tz"])   # farther away: smaller
    assert np.ptp(app.state["board_uv"][:, 0]) < np.ptp(uv0[:, 0])


def test_png_and_text(app):
    assert app.png()[:8] == b"\x89PNG\r\n\x1a\n"
    assert app._image.value == app.png()
    assert "α_x" in app._label.value


def test_board_behind_the_camera_is_not_drawn(app):
    app.update(tz=0.05, rx_deg=0, ry_deg=80)
    s = app.state
    assert np.isnan(s["board_uv"]).any() and s["in_view"] < 1


def test_unknown_parameter_raises(app):
    with pytest.raises(ValueError, match="unknown parameter"):
        app.update(focal=3)
    with pytest.raises(ValueError, match="finite"):
        app.update(f_mm=np.nan)


def test_values_outside_the_range_widen_the_slider(app):
    app.update(f_mm=30.0)
    assert app._sliders["f_mm"].max >= 30.0 and app._sliders["f_mm"].value == 30.0


def test_overlay_on_a_real_view_fits_the_detected_corners(monkeypatch):
    monkeypatch.setenv("MCSENSORS_HEADLESS", "1")
    data = datasets.load_opencv_left_9x6()
    cal = camera.calibrate_chessboard(data.paths[:5])
    app = wcam.intrinsics_widget(cal, view=2, image=data.paths[2])
    err = app.state["board_uv"] - cal.image_points[2]
    assert np.sqrt(np.mean(np.sum(err ** 2, axis=1))) == pytest.approx(cal.per_view_rms[2], rel=1e-4)
    assert app.background is not None
    with pytest.raises(ValueError, match="view"):
        wcam.intrinsics_widget(cal, view=7)


@pytest.mark.parametrize("env", [("NBGRADER_EXECUTION", "autograde"), ("MCSENSORS_HEADLESS", "1")])
def test_silent_when_headless(monkeypatch, env):
    import IPython.display

    monkeypatch.delenv("NBGRADER_EXECUTION", raising=False)
    monkeypatch.delenv("MCSENSORS_HEADLESS", raising=False)
    monkeypatch.setenv(*env)
    shown = []
    monkeypatch.setattr(IPython.display, "display", lambda *a, **k: shown.append(a))
    app = wcam.intrinsics_widget()
    assert shown == [] and app.state["board_uv"].shape == (54, 2)


def test_displays_when_someone_is_there(monkeypatch):
    import IPython.display

    monkeypatch.delenv("NBGRADER_EXECUTION", raising=False)
    monkeypatch.delenv("MCSENSORS_HEADLESS", raising=False)
    shown = []
    monkeypatch.setattr(IPython.display, "display", lambda *a, **k: shown.append(a))
    app = wcam.intrinsics_widget()
    assert len(shown) == 1 and shown[0][0] is app.widget


def test_background_of_the_wrong_size():
    with pytest.raises(ValueError, match="background"):
        wcam.IntrinsicsApp(background=np.zeros((100, 100), np.uint8))
