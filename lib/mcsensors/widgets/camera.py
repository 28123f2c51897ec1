"""Camera-intrinsics widget (lecture section 8, 摄像机).

Sliders for the focal length ``f``, the pixel pitches ``dX``, ``dY``, the
principal point ``u_0``, ``v_0``, the radial distortion ``k1``, ``k2`` and the
pose (``R_ce`` as three angles, ``T_ce``: board → camera) of a chessboard with a cube on it. Every
change projects the scene with :func:`mcsensors.camera.project` and draws it,
with the border of the sensor, into an image (OpenCV drawing, no matplotlib,
so an update takes a few milliseconds). Given a calibration, it starts from
the calibrated camera and the pose of one view and overlays the projection on
that real image.

The computation is separate from the display, so it can be tested without a
browser::

    app = intrinsics_widget()
    app.update(f_mm=6.0)
    app.state["board_uv"], app.state["image"]

Under nbgrader or a headless run (see :func:`mcsensors.widgets.is_headless`)
the widget is built and computed once but not displayed.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial.transform import Rotation

from .. import camera
from .._compat import warn_deprecated
from . import show

__all__ = ["IntrinsicsApp", "intrinsics_widget"]

# name: (label, min, max, step, default)
_SLIDERS = {
    "f_mm": ("f (mm)", 1.0, 12.0, 0.05, 3.2),
    "dX_um": ("dX (µm/px)", 2.0, 12.0, 0.05, 6.0),
    "dY_um": ("dY (µm/px)", 2.0, 12.0, 0.05, 6.0),
    "u_0": ("u₀ (px)", 0.0, 640.0, 1.0, 320.0),
    "v_0": ("v₀ (px)", 0.0, 480.0, 1.0, 240.0),
    "k1": ("k1", -0.6, 0.6, 0.01, 0.0),
    "k2": ("k2", -0.3, 0.3, 0.01, 0.0),
    "rx_deg": ("R: about x (°)", -70.0, 70.0, 1.0, 20.0),
    "ry_deg": ("R: about y (°)", -70.0, 70.0, 1.0, -15.0),
    "rz_deg": ("R: about z (°)", -180.0, 180.0, 1.0, 5.0),
    "tx": ("T x (m)", -0.5, 0.5, 0.005, 0.0),
    "ty": ("T y (m)", -0.5, 0.5, 0.005, 0.0),
    "tz": ("T z, depth (m)", 0.05, 2.0, 0.005, 0.3),
}
PARAMS = tuple(_SLIDERS)


class _State(dict):
    """The widget's state; the old keys ``"R"``, ``"T"`` read ``"R_ce"``, ``"T_ce"`` with a warning (one release)."""

    _OLD = {"R": "R_ce", "T": "T_ce"}

    def __getitem__(self, key):
        if key in self._OLD and not super().__contains__(key):
            warn_deprecated(f'IntrinsicsApp.state["{key}"]', f'IntrinsicsApp.state["{self._OLD[key]}"]')
            key = self._OLD[key]
        return super().__getitem__(key)


def _polylines(pts, segments, samples):
    """Densely sampled straight 3-D segments, so that distortion shows as curvature."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    return [pts[a] + s * (pts[b] - pts[a]) for a, b in segments]


class IntrinsicsApp:
    """The state and drawing of the intrinsics widget; ``.widget`` is the ipywidgets box.

    Parameters
    ----------
    image_size : (width, height)
        Sensor size in pixels.
    background : array_like, optional
        A real image (grayscale or BGR, ``image_size``) drawn inside the sensor border.
    pattern_size, square_size
        The chessboard (inner corners, m).
    extra_dist : (p1, p2, k3)
        Distortion terms kept fixed (from a calibration); the sliders set ``k1``, ``k2``.
    margin : float
        Border around the sensor, as a fraction of its width, so that points
        projected outside the sensor stay visible.
    **values
        Initial slider values (names in :data:`PARAMS`).
    """

    def __init__(self, image_size=(640, 480), background=None, pattern_size=(9, 6), square_size=0.025,
                 extra_dist=(0.0, 0.0, 0.0), margin: float = 0.25, **values):
        self.image_size = tuple(int(v) for v in image_size)
        w, h = self.image_size
        self.margin = int(round(margin * w))
        self.background = None
        if background is not None:
            bg = camera._read_image(background, "background")
            if (bg.shape[1], bg.shape[0]) != self.image_size:
                raise ValueError(f"background is {bg.shape[1]}x{bg.shape[0]} but image_size is {w}x{h}")
            self.background = bg
        self.extra_dist = np.asarray(extra_dist, dtype=float).ravel()
        if self.extra_dist.shape != (3,):
            raise ValueError("extra_dist should be (p1, p2, k3)")
        board = camera.board_points(pattern_size=pattern_size, square_size=square_size)
        self.board_centre = board.mean(axis=0)
        self.board = board - self.board_centre          # earth frame: origin at the board's centre
        cols, rows = pattern_size
        # grid lines through the corners, and the outline one square further out
        g = self.board.reshape(rows, cols, 3)
        self._grid = [g[i] for i in range(rows)] + [g[:, j] for j in range(cols)]
        side = 3 * square_size
        c = np.array([[x, y, z] for z in (0.0, -side) for y in (-side / 2, side / 2) for x in (-side / 2, side / 2)])
        self.cube = c                                    # z = −side: towards the camera
        edges = [(0, 1), (1, 3), (3, 2), (2, 0), (4, 5), (5, 7), (7, 6), (6, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
        self._cube_lines = _polylines(c, edges, 24)
        self.values = {k: v[4] for k, v in _SLIDERS.items()}
        self.values.update({"u_0": w / 2, "v_0": h / 2})
        self._ranges = {k: [v[1], v[2]] for k, v in _SLIDERS.items()}
        self._ranges["u_0"] = [0.0, float(w)]
        self._ranges["v_0"] = [0.0, float(h)]
        self.state: dict = {}
        self._sliders = {}
        self._image = None
        self._label = None
        self._syncing = False
        self.update(**values)
        self.widget = self._build()

    # ---- computation -------------------------------------------------------------------
    def update(self, **values) -> dict:
        """Set slider values (names in :data:`PARAMS`), recompute and redraw; return :attr:`state`."""
        unknown = set(values) - set(PARAMS)
        if unknown:
            raise ValueError(f"unknown parameter(s) {sorted(unknown)}; the widget has {list(PARAMS)}")
        for k, v in values.items():
            v = float(v)
            if not np.isfinite(v):
                raise ValueError(f"{k} must be finite")
            lo, hi = self._ranges[k]
            self._ranges[k] = [min(lo, v), max(hi, v)]
            self.values[k] = v
        t0 = time.perf_counter()
        self.state = self._compute()
        self.state["compute_s"] = time.perf_counter() - t0
        self._push()
        return self.state

    def _compute(self) -> dict:
        import cv2

        v = self.values
        K = camera.intrinsic_matrix(f=v["f_mm"] * 1e-3, dX=v["dX_um"] * 1e-6, dY=v["dY_um"] * 1e-6,
                                    u_0=v["u_0"], v_0=v["v_0"])
        dist = np.r_[v["k1"], v["k2"], self.extra_dist]
        R = Rotation.from_euler("xyz", [v["rx_deg"], v["ry_deg"], v["rz_deg"]], degrees=True).as_matrix()
        T = np.array([v["tx"], v["ty"], v["tz"]])
        w, h = self.image_size
        m = self.margin
        # normalised radius of the canvas corner: beyond ~1.5 times it the distortion polynomial
        # folds back, so such points are not drawn
        corner = np.linalg.solve(K[:2, :2], np.array([w + m, h + m]) - K[:2, 2])
        corner2 = max(np.sum(corner ** 2), np.sum(np.linalg.solve(K[:2, :2], np.array([-m, -m]) - K[:2, 2]) ** 2))

        def proj(P):
            Pc = P @ R.T + T
            with np.errstate(divide="ignore", invalid="ignore"):
                x = Pc[:, :2] / Pc[:, 2:]
            x[Pc[:, 2] <= 1e-6] = np.nan
            x[np.sum(x ** 2, axis=1) > 2.25 * corner2] = np.nan
            xd = camera._distort(np.nan_to_num(x), dist)
            xd[np.isnan(x).any(axis=1)] = np.nan
            return xd @ K[:2, :2].T + K[:2, 2]

        board_uv = proj(self.board)
        cube_uv = proj(self.cube)
        canvas = np.full((h + 2 * m, w + 2 * m, 3), 40, np.uint8)
        if self.background is not None:
            canvas[m:m + h, m:m + w] = self.background[:, :, None]
        else:
            canvas[m:m + h, m:m + w] = 90
        cv2.rectangle(canvas, (m, m), (m + w - 1, m + h - 1), (255, 255, 255), 2)
        cv2.drawMarker(canvas, (int(round(m + v["u_0"])), int(round(m + v["v_0"]))), (255, 0, 255),
                       cv2.MARKER_CROSS, 16, 1)

        def draw(lines, colour, thickness):
            for P in lines:
                uv = proj(P) + m
                ok = np.isfinite(uv).all(axis=1) & (np.abs(uv) < 1e5).all(axis=1)
                # split at invisible points
                idx = np.flatnonzero(ok)
                if idx.size < 2:
                    continue
                runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
                for r in runs:
                    if r.size >= 2:
                        pts = np.round(uv[r] * 4).astype(np.int32).reshape(-1, 1, 2)
                        cv2.polylines(canvas, [pts], False, colour, thickness, cv2.LINE_AA, shift=2)

        grid = [np.linspace(a[0], a[-1], 8 * len(a)) for a in self._grid]
        draw(grid, (0, 200, 255), 1)
        for p in board_uv + m:
            if np.isfinite(p).all() and (np.abs(p) < 1e5).all():
                cv2.circle(canvas, (int(round(p[0] * 4)), int(round(p[1] * 4))), 8, (0, 255, 0), 1, cv2.LINE_AA,
                           shift=2)
        draw(self._cube_lines, (255, 80, 80), 2)
        inside = np.isfinite(board_uv).all(axis=1) & (board_uv[:, 0] >= 0) & (board_uv[:, 0] <= w - 1) \
            & (board_uv[:, 1] >= 0) & (board_uv[:, 1] <= h - 1)
        return _State(K=K, dist=dist, R_ce=R, T_ce=T, alpha_x=K[0, 0], alpha_y=K[1, 1],
                      board_uv=board_uv, cube_uv=cube_uv, in_view=float(inside.mean()), image=canvas)

    # ---- display -----------------------------------------------------------------------
    def png(self) -> bytes:
        """The current drawing as PNG bytes (what the image widget shows)."""
        import cv2

        ok, buf = cv2.imencode(".png", cv2.cvtColor(self.state["image"], cv2.COLOR_RGB2BGR),
                               [cv2.IMWRITE_PNG_COMPRESSION, 1])
        return buf.tobytes()

    def _text(self) -> str:
        s = self.state
        return (f"α_x = f/dX = {s['alpha_x']:.1f} px, α_y = f/dY = {s['alpha_y']:.1f} px, "
                f"u₀ = {self.values['u_0']:.0f}, v₀ = {self.values['v_0']:.0f}; "
                f"{100 * s['in_view']:.0f} % of the corners on the sensor "
                f"(update {1e3 * s['compute_s']:.1f} ms)")

    def _push(self):
        if self._image is None:
            return
        self._image.value = self.png()
        self._label.value = self._text()
        self._syncing = True
        try:
            for k, sl in self._sliders.items():
                lo, hi = self._ranges[k]
                if sl.min > lo:
                    sl.min = lo
                if sl.max < hi:
                    sl.max = hi
                if sl.value != self.values[k]:
                    sl.value = self.values[k]
        finally:
            self._syncing = False

    def _build(self):
        import ipywidgets as W

        layout = W.Layout(width="330px")
        style = {"description_width": "110px"}
        for k, (label, _lo, _hi, step, _d) in _SLIDERS.items():
            lo, hi = self._ranges[k]
            sl = W.FloatSlider(value=self.values[k], min=lo, max=hi, step=step, description=label,
                               continuous_update=True, readout_format=".3g", layout=layout, style=style)
            sl.observe(self._on_slider(k), names="value")
            self._sliders[k] = sl
        # The picture takes the room left beside the sliders and shrinks with it (never under them):
        # at 1280 px with the file browser open the output area is about 850 px wide.
        self._image = W.Image(format="png", layout=W.Layout(flex="1 1 360px", min_width="0", max_width="720px",
                                                            height="auto", object_fit="contain"))
        self._label = W.HTML()
        self._push()
        groups = [W.HTML("<b>内参 · intrinsics</b>"), *[self._sliders[k] for k in PARAMS[:7]],
                  W.HTML("<b>外参 · pose</b>"), *[self._sliders[k] for k in PARAMS[7:]]]
        return W.VBox([W.HBox([W.VBox(groups, layout=W.Layout(flex="0 0 auto")), self._image],
                              layout=W.Layout(flex_flow="row wrap", align_items="flex-start")), self._label])

    def _on_slider(self, name):
        def cb(change):
            if not self._syncing:
                self.update(**{name: change["new"]})
        return cb


def intrinsics_widget(calibration=None, view: int = 0, image=None, **values) -> IntrinsicsApp:
    """The camera-intrinsics widget, displayed unless headless; returns the :class:`IntrinsicsApp`.

    Parameters
    ----------
    calibration : mcsensors.camera.CameraCalibration, optional
        Start from this camera (``f`` is split as ``α_x · dX`` with ``dX`` = 6 µm,
        since a calibration only sees the ratio) and from the pose of view ``view``.
    view : int
        Which view's pose to start from.
    image : path or array, optional
        A real image to overlay (the image of ``view``, for an overlay that fits).
    **values
        Slider values (override the above).

    Examples
    --------
    >>> app = IntrinsicsApp(f_mm=4.0)            # what intrinsics_widget builds, not displayed
    >>> before = app.state["board_uv"].copy()
    >>> _ = app.update(f_mm=8.0)                 # double the focal length ...
    >>> c = app.state["K"][:2, 2]                # ... doubles every offset from the principal point
    >>> np.allclose(app.state["board_uv"] - c, 2 * (before - c))
    True
    """
    kw = {}
    if calibration is not None:
        cal = calibration
        if not 0 <= view < len(cal.rvecs):
            raise ValueError(f"view should be between 0 and {len(cal.rvecs) - 1}")
        dX = 6.0
        kw = {"f_mm": cal.fx * dX * 1e-3, "dX_um": dX, "dY_um": cal.fx * dX / cal.fy,
              "u_0": cal.cx, "v_0": cal.cy, "k1": cal.dist[0], "k2": cal.dist[1]}
        R = camera.rotation_matrix(cal.rvecs[view])
        kw.update(dict(zip(("rx_deg", "ry_deg", "rz_deg"), Rotation.from_matrix(R).as_euler("xyz", degrees=True))))
        board = cal.object_points[view]
        centre = board.mean(axis=0)
        T = R @ centre + cal.tvecs[view]
        kw.update({"tx": T[0], "ty": T[1], "tz": T[2]})
        kw["image_size"] = cal.image_size
        kw["extra_dist"] = cal.dist[2:5]
        # the board layout from its object points: a row is a run of constant Y
        cols = int(np.sum(np.isclose(board[:, 1], board[0, 1])))
        kw["pattern_size"] = (cols, len(board) // cols)
        kw["square_size"] = float(np.ptp(board[:, 0]) / (cols - 1))
    kw.update(values)
    ctor = {k: kw.pop(k) for k in ("image_size", "extra_dist", "pattern_size", "square_size", "margin")
            if k in kw}
    app = IntrinsicsApp(background=image, **ctor, **kw)
    show(app.widget)
    return app
