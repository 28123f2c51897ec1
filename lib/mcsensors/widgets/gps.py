"""The GPS pseudorange widget (lecture section 7): satellites, clock, noise, ionosphere and the fix.

Simulated data only. A receiver sits at a fixed place on the Earth; up to 12
satellites are spread over its sky (a new random sky per ``sky`` value, turned
by ``rotate_deg``). Pseudoranges are simulated with the model of
:func:`mcsensors.gnss.pseudorange`: true range, receiver clock bias, white noise
and, if switched on, an ionospheric delay (a vertical delay times an obliquity
factor). The widget computes the least-squares fix with
:func:`mcsensors.gnss.solve_position` and shows

* a sky plot (used satellites, those below the elevation mask),
* the range "circles" near the receiver: in a horizontal slice through the
  fix, the points at each satellite's measured range minus the clock bias the
  fix used. The spheres are 20 000 km across, so near the receiver they look
  like straight lines; where they cross is the fix,
* the fix, its error against the truth and the DOP values.

With ``beidou`` ticked, nine simulated BeiDou satellites join the sky (three
GEO at their slots over the equator, three IGSO, three MEO; :func:`bds_sky`),
their pseudoranges longer by an inter-system bias :data:`BDS_ISB_M` that the fix
estimates with the clock (:func:`mcsensors.gnss.solve_position` with ``systems``).

Use :func:`pseudorange_widget`; the returned object is an ipywidgets ``VBox``
with ``.update(**values)`` (set controls programmatically) and ``.state``
(what is shown), so it can be tested without a browser.
"""

from __future__ import annotations

import io
import time
import warnings

import numpy as np

from .. import gnss, validation
from . import show

__all__ = ["PseudorangeWidget", "pseudorange_widget", "simulate_sky", "bds_sky", "BDS_ISB_M"]

_N_MAX = 12
#: Receiver of the simulation: near the GEONET stations of the lecture's data (35.16 N, 139.61 E).
RECEIVER_LLH = (np.radians(35.16), np.radians(139.61), 70.0)


def simulate_sky(seed: int, n: int = _N_MAX):
    """Azimuths and elevations (rad) of ``n`` satellites of the random sky number ``seed``.

    Elevations are spread uniformly in ``sin(el)`` between 5° and 90°, so that a
    raised elevation mask removes some of them.

    Examples
    --------
    >>> az, el = simulate_sky(0)
    >>> az.shape, bool(np.degrees(el).min() >= 5.0)
    ((12,), True)
    """
    r = np.random.default_rng(10_000 + int(seed))
    az = r.uniform(0.0, 2 * np.pi, n)
    el = np.arcsin(r.uniform(np.sin(np.radians(5.0)), 1.0, n))
    return az, el


_N_BDS = 9
#: BeiDou's extra receiver delay against GPS in the simulation (m): the inter-system bias the fix estimates.
BDS_ISB_M = 15.0
#: The simulated BeiDou sky: three GEO satellites at their slots (80°, 110.5°, 144.5° E), three inclined
#: geosynchronous (IGSO) ones over Asia, three MEO (``(lat °, lon °, orbit radius m)``; BeiDou-3 values).
_BDS_SATS = (("C60", 0.0, 80.0, 42_164e3), ("C61", 0.0, 110.5, 42_164e3), ("C59", 0.0, 144.5, 42_164e3),
             ("C38", 35.0, 100.0, 42_164e3), ("C39", -20.0, 120.0, 42_164e3), ("C40", 5.0, 95.0, 42_164e3),
             ("C20", 50.0, 150.0, 27_906e3), ("C21", 10.0, 165.0, 27_906e3), ("C22", 25.0, 120.0, 27_906e3))


def bds_sky(receiver_pos):
    """Simulated BeiDou satellites for the widget: ECEF positions (9, 3), kind (GEO/IGSO/MEO) and names.

    GEO satellites hang over the equator; seen from the receiver they do not move when the
    GPS sky is turned or redrawn.

    Examples
    --------
    >>> rx = gnss.geodetic_to_ecef(RECEIVER_LLH)
    >>> pos, kind, names = bds_sky(rx)
    >>> pos.shape, kind[:4], names[0]
    ((9, 3), ['GEO', 'GEO', 'GEO', 'IGSO'], 'C60')
    """
    pos = np.array([[r * np.cos(np.radians(la)) * np.cos(np.radians(lo)),
                     r * np.cos(np.radians(la)) * np.sin(np.radians(lo)), r * np.sin(np.radians(la))]
                    for _, la, lo, r in _BDS_SATS])
    kind = ["GEO"] * 3 + ["IGSO"] * 3 + ["MEO"] * 3
    return pos, kind, [n for n, *_ in _BDS_SATS]


def _iono_delay(el, vertical_m):
    """A thin-shell obliquity factor times a vertical delay (m) (the shape of Klobuchar's F)."""
    return vertical_m * (1.0 + 16.0 * (0.53 - el / np.pi) ** 3)


# Where a satellite's number may go around its dot (sky-plot units, about 1.4 px each).
_LABEL_OFFSETS = np.array([(4, 4), (-10, 4), (4, -10), (-10, -10), (6, -3), (-13, -3), (-3, 6), (-3, -13)], float)


def _label_positions(x, y, shown):
    """A position for each satellite's number that keeps clear of the other dots and numbers.

    Greedy: each shown number takes the candidate offset farthest from every dot and every number
    already placed (numbers of neighbouring satellites overlapped with one fixed offset).
    """
    pts = np.c_[x, y]
    placed = []
    out = pts + _LABEL_OFFSETS[0]
    for k in np.flatnonzero(shown):
        cand = pts[k] + _LABEL_OFFSETS + np.array([3.0, 3.0])       # the text's middle, roughly
        dots = pts[shown & (np.arange(len(pts)) != k)]
        others = np.vstack([dots, *placed]) if (len(dots) or placed) else np.empty((0, 2))
        best = 0
        if len(others):
            clear = np.min(np.linalg.norm(cand[:, None, :] - others[None, :, :], axis=2), axis=1)
            # clear enough at 12 units: then prefer the first (upper right) candidates
            best = int(np.argmax(np.minimum(clear, 12.0) - 0.01 * np.arange(len(cand))))
        out[k] = pts[k] + _LABEL_OFFSETS[best]
        placed.append(cand[best][None, :])
    return [tuple(p) for p in out]


class PseudorangeWidget:  # replaced below by a VBox subclass when ipywidgets is importable
    pass


def _build_class():
    import ipywidgets as W

    class PseudorangeWidget(W.VBox):
        """The app: controls, a figure (PNG image) and a text panel. See the module docstring."""

        def __init__(self, rng=None, *, n_sats=7, elevation_mask_deg=10.0, sky=0, rotate_deg=0.0,
                     clock_bias_us=50.0, noise_m=3.0, iono=True, iono_model=False, estimate_clock=True,
                     iono_vertical_m=5.0, render=True, beidou=False):
            self._rng = validation.generator(rng if rng is not None else np.random.default_rng(7))
            self._unit_noise = self._rng.standard_normal(_N_MAX)     # one draw, scaled by the slider
            self._unit_noise_bds = self._rng.standard_normal(_N_BDS)  # (drawn after GPS's: those stay the same)
            self.receiver = gnss.geodetic_to_ecef(RECEIVER_LLH)
            self.iono_vertical_m = float(iono_vertical_m)
            self._render_enabled = render
            # Wide enough for the longest description ("pseudorange noise σ (m)") at JupyterLab's font.
            style = {"description_width": "170px"}
            lay = W.Layout(width="430px")
            # Checkboxes sized to their text: ipywidgets' default width cuts long descriptions.
            def box():
                return {"indent": False, "layout": W.Layout(width="auto")}
            self.controls = {
                "n_sats": W.IntSlider(value=n_sats, min=4, max=_N_MAX, description="satellites", style=style,
                                      layout=lay),
                "elevation_mask_deg": W.FloatSlider(value=elevation_mask_deg, min=0.0, max=45.0, step=1.0,
                                                    description="elevation mask (°)", style=style, layout=lay),
                "sky": W.IntSlider(value=sky, min=0, max=49, description="sky (random draw)", style=style,
                                   layout=lay),
                "rotate_deg": W.FloatSlider(value=rotate_deg, min=0.0, max=360.0, step=5.0,
                                            description="turn the sky (°)", style=style, layout=lay),
                "clock_bias_us": W.FloatSlider(value=clock_bias_us, min=-1000.0, max=1000.0, step=1.0,
                                               description="receiver clock δt_r (µs)", style=style, layout=lay),
                "noise_m": W.FloatSlider(value=noise_m, min=0.0, max=30.0, step=0.5,
                                         description="pseudorange noise σ (m)", style=style, layout=lay),
                "iono": W.Checkbox(value=iono, description="ionosphere delays the signals", **box()),
                "iono_model": W.Checkbox(value=iono_model, description="remove it with a model (half is left)",
                                         **box()),
                "estimate_clock": W.Checkbox(value=estimate_clock, description="estimate the receiver clock", **box()),
                "beidou": W.Checkbox(value=beidou, description="add BeiDou 北斗 (GEO, IGSO, MEO)", **box()),
            }
            self.image = W.Image(format="png", layout=W.Layout(width="100%"))
            self.text = W.HTML()
            self.state: dict = {}
            self._suspended = False
            for c in self.controls.values():
                c.observe(self._on_change, names="value")
            # The sliders keep their width (their values stay readable); the boxes and the text take the
            # rest, and go under the sliders when the notebook is narrow (1280 px with the file browser).
            left = W.VBox(list(self.controls.values())[:6], layout=W.Layout(flex="0 0 auto"))
            right = W.VBox([*list(self.controls.values())[6:], self.text],
                           layout=W.Layout(flex="1 1 300px", min_width="300px"))
            super().__init__([W.HBox([left, right], layout=W.Layout(flex_flow="row wrap")), self.image])
            self.refresh()

        # -- the model --------------------------------------------------------------------------
        @property
        def values(self) -> dict:
            return {k: c.value for k, c in self.controls.items()}

        def compute(self, **values) -> dict:
            """The state for the given control values (the current ones by default); no drawing."""
            t0 = time.perf_counter()
            v = {**self.values, **values}
            az, el = simulate_sky(v["sky"])
            az = np.mod(az + np.radians(v["rotate_deg"]), 2 * np.pi)
            visible = el >= np.radians(v["elevation_mask_deg"])
            idx = np.flatnonzero(visible)[: v["n_sats"]]
            sats = gnss.satellites_from_sky(self.receiver, az, el)
            b = v["clock_bias_us"] * 1e-6 * gnss.C
            iono = _iono_delay(el, self.iono_vertical_m) if v["iono"] else np.zeros(_N_MAX)
            rho = (gnss.pseudorange(sats, self.receiver, clock_bias=b, iono=iono)
                   + v["noise_m"] * self._unit_noise)
            if v["iono"] and v["iono_model"]:
                rho = rho - 0.5 * iono        # a broadcast model removes about half
            systems = np.array(["G"] * _N_MAX)
            names = [str(k + 1) for k in range(_N_MAX)]
            if v["beidou"]:                   # GPS + BeiDou: one clock and BeiDou's inter-system bias
                bpos, _, bnames = bds_sky(self.receiver)
                baz, bel = gnss.azimuth_elevation(self.receiver, bpos)
                biono = _iono_delay(bel, self.iono_vertical_m) if v["iono"] else np.zeros(_N_BDS)
                brho = gnss.pseudorange(bpos, self.receiver, clock_bias=b + BDS_ISB_M, iono=biono) \
                    + v["noise_m"] * self._unit_noise_bds
                if v["iono"] and v["iono_model"]:
                    brho = brho - 0.5 * biono
                bvis = bel >= np.radians(v["elevation_mask_deg"])
                idx = np.r_[idx, _N_MAX + np.flatnonzero(bvis)]
                az, el, sats, rho = np.r_[az, baz], np.r_[el, bel], np.vstack([sats, bpos]), np.r_[rho, brho]
                visible = np.r_[visible, bvis]
                systems = np.r_[systems, ["C"] * _N_BDS]
                names = names + bnames
            st = dict(values=v, az=az, el=el, sats=sats, rho=rho, used=idx, visible=visible,
                      clock_bias_true=b, fix=None, clock_bias=None, error_enu=None, error_3d=None, dop=None,
                      systems=systems, names=names, isb=None, isb_true=BDS_ISB_M if v["beidou"] else None)
            if len(idx) < 4:
                st["message"] = (f"only {len(idx)} satellites above the mask: a fix needs 4 "
                                 "(3 position unknowns and the clock)")
            else:
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", gnss.PoorGeometryWarning)
                        fix = gnss.solve_position(sats[idx], rho[idx],
                                                  clock_bias=None if v["estimate_clock"] else 0.0,
                                                  systems=systems[idx] if v["beidou"] else None)
                    st["fix"] = fix.position
                    st["isb"] = fix.isb.get("C")
                    st["clock_bias"] = fix.clock_bias
                    st["dop"] = fix.dop
                    st["error_enu"] = gnss.ecef_to_enu(fix.position, self.receiver)
                    st["error_3d"] = float(np.linalg.norm(st["error_enu"]))
                    st["message"] = ""
                except ValueError as e:
                    st["message"] = str(e)
            st["compute_ms"] = (time.perf_counter() - t0) * 1e3
            st.update(self._texts(st))
            return st

        @staticmethod
        def _texts(st) -> dict:
            n_used = len(st["used"])
            if st["fix"] is None:
                return {"fix_text": "no fix", "error_text": st["message"], "dop_text": "DOP: –",
                        "n_used": n_used}
            e = st["error_enu"]
            clock = ("clock estimated: b̂ = {:.1f} m (true {:.1f} m)".format(st["clock_bias"], st["clock_bias_true"])
                     if st["values"]["estimate_clock"] else
                     "clock NOT estimated: b = 0 (true {:.1f} m)".format(st["clock_bias_true"]))
            d = st["dop"]
            if st.get("isb") is not None:
                n_c = int((st["systems"][st["used"]] == "C").sum())
                clock += "; BeiDou inter-system bias β̂_C = {:.1f} m (true {:.1f} m), {} BeiDou satellites".format(
                    st["isb"], st["isb_true"], n_c)
            return {
                "n_used": n_used,
                "fix_text": f"fix from {n_used} satellites; {clock}",
                "error_text": "error E {:.2f}  N {:.2f}  U {:.2f} m, 3-D {:.2f} m".format(*e, st["error_3d"]),
                "dop_text": "GDOP {:.2f}  PDOP {:.2f}  HDOP {:.2f}  VDOP {:.2f}  TDOP {:.2f}".format(
                    d.gdop, d.pdop, d.hdop, d.vdop, d.tdop),
            }

        # -- the view ---------------------------------------------------------------------------
        def refresh(self):
            self.state = self.compute()
            # One fact a line (the fix, then the clock), so no line wraps in the narrow column.
            fix = "<br>".join(f"<b>{part}</b>" for part in self.state["fix_text"].split("; "))
            self.text.value = "<br>".join([fix, self.state["error_text"],
                                           self.state["dop_text"],
                                           f"<small>(computed in {self.state['compute_ms']:.1f} ms)</small>"])
            if self._render_enabled:
                self.image.value = self.render_png(self.state)
            return self.state

        def update(self, **values):
            """Set controls by name (e.g. ``update(n_sats=5, noise_m=0)``), recompute once, return the state."""
            unknown = set(values) - set(self.controls)
            if unknown:
                raise ValueError(f"unknown control(s) {sorted(unknown)}; the controls are {sorted(self.controls)}")
            self._suspended = True
            try:
                for k, val in values.items():
                    self.controls[k].value = val
            finally:
                self._suspended = False
            return self.refresh()

        def _on_change(self, change):
            if not self._suspended:
                self.refresh()

        def _init_figure(self):
            """One figure for the widget's life; updates move its artists (fast redraws)."""
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            fig = Figure(figsize=(10, 4.4))
            FigureCanvasAgg(fig)
            # sky plot on plain axes: radius = 90° − elevation, azimuth clockwise from north
            ax = fig.add_axes((0.02, 0.08, 0.42, 0.84))
            ax.set_aspect("equal")
            ax.axis("off")
            th = np.linspace(0, 2 * np.pi, 121)
            for r in (30, 60, 90):
                ax.plot(r * np.sin(th), r * np.cos(th), color="0.8", lw=0.8)
                ax.text(2, r - 7, f"{90 - r}°", color="0.5", fontsize=7)
            for lab, (x, y) in {"N": (0, 97), "E": (97, 0), "S": (0, -100), "W": (-100, 0)}.items():
                ax.text(x, y, lab, ha="center", va="center", fontsize=9)
            ax.set_xlim(-105, 105)
            ax.set_ylim(-105, 105)
            a = {"fig": fig, "sky": ax}
            a["mask"], = ax.plot([], [], "r--", lw=1, label="elevation mask")
            a["unused"] = ax.scatter([], [], c="lightgray", edgecolors="gray", s=40, label="not used")
            a["usedpts"] = ax.scatter([], [], c="tab:blue", s=60, label="used", zorder=3)
            a["labels"] = [ax.text(0, 0, str(k + 1), fontsize=8, visible=False) for k in range(_N_MAX + _N_BDS)]
            a["bdspts"] = ax.scatter([], [], c="tab:orange", marker="^", s=60, label="used, BeiDou", zorder=3)
            a["sky_legend"] = dict(loc="lower left", fontsize=8, frameon=False, bbox_to_anchor=(-0.05, -0.08))
            ax.legend(handles=[a["mask"], a["unused"], a["usedpts"]], **a["sky_legend"])
            a["sky_with_bds"] = False
            ax.set_title("sky plot (elevation rings, azimuth from north)", fontsize=10)
            ax2 = fig.add_axes((0.56, 0.12, 0.40, 0.78))
            ax2.set_aspect("equal", adjustable="box")
            ax2.set_xlabel("east of the true position (m)")
            ax2.set_ylabel("north of the true position (m)")
            ax2.set_title("range lines near the receiver (clock removed)", fontsize=10)
            a["lines"] = [ax2.plot([], [], color="tab:blue", lw=1)[0] for _ in range(_N_MAX + _N_BDS)]
            a["truth"], = ax2.plot([0], [0], "k+", ms=14, mew=2, label="truth")
            a["fixpt"], = ax2.plot([], [], "o", color="tab:red", ms=8, label="least-squares fix")
            a["msg"] = ax2.text(0.5, 0.5, "", ha="center", va="center", wrap=True, transform=ax2.transAxes)
            ax2.legend(loc="upper right", fontsize=8)
            a["ax2"] = ax2
            self._artists = a

        def range_lines(self, st=None):
            """For each used satellite: a point and a direction of its range line in the E–N plane (m).

            The locus ``‖R_z p_s − p‖ = ρ_k − b̂`` in the horizontal plane through the
            fix is a circle of about 20 000 km radius: near the receiver it is the
            line through ``point`` along ``direction`` (curvature below 0.1 mm).
            Returns ``{satellite number: (point (2,), direction (2,))}``; satellites
            near the zenith, whose line is not defined in this plane, are left out.
            """
            st = self.state if st is None else st
            out = {}
            if st["fix"] is None:
                return out
            R = gnss.enu_matrix(*RECEIVER_LLH[:2])
            e = st["error_enu"]
            p0 = self.receiver + np.array([e[0], e[1], e[2]]) @ R       # the fix, in ECEF
            for k in st["used"]:
                clock = st["clock_bias"] + (st["isb"] if k >= _N_MAX and st.get("isb") is not None else 0.0)
                sat = gnss.sagnac_rotation(st["sats"][k], (st["rho"][k] - clock) / gnss.C)
                d = p0 - sat
                f0 = np.linalg.norm(d) - (st["rho"][k] - clock)
                g = R @ (d / np.linalg.norm(d))          # gradient in ENU
                gh = g[:2]
                if np.hypot(*gh) < 0.05:                 # satellite within 3° of the zenith
                    continue
                # f(p) ≈ f0 + gh · (p − p0): the zero line
                point = e[:2] - f0 * gh / (gh @ gh)
                out[int(k) + 1] = (point, np.array([-gh[1], gh[0]]) / np.hypot(*gh))
            return out

        def figure(self, st=None):
            """The matplotlib Figure showing ``st`` (sky plot and range lines near the receiver)."""
            st = self.state if st is None else st
            if not hasattr(self, "_artists"):
                self._init_figure()
            a = self._artists
            r = 90.0 - np.degrees(st["el"])
            x, y = r * np.sin(st["az"]), r * np.cos(st["az"])
            n_all = len(st["el"])
            used = np.zeros(n_all, bool)
            used[st["used"]] = True
            bds = np.asarray(st.get("systems", np.array(["G"] * n_all))) == "C"
            shown = np.degrees(st["el"]) > 0          # (a BeiDou satellite may be below the horizon)
            a["usedpts"].set_offsets(np.c_[x[used & ~bds], y[used & ~bds]])
            a["bdspts"].set_offsets(np.c_[x[used & bds], y[used & bds]])
            a["unused"].set_offsets(np.c_[x[~used & shown], y[~used & shown]])
            names = st.get("names", [str(k + 1) for k in range(n_all)])
            where = _label_positions(x, y, used)
            for k, t in enumerate(a["labels"]):
                if k < n_all:
                    t.set_position(where[k])
                    t.set_text(names[k])
                t.set_visible(bool(k < n_all and used[k]))
            if bool(bds.any()) != a["sky_with_bds"]:
                a["sky_with_bds"] = bool(bds.any())
                hs = [a["mask"], a["unused"], a["usedpts"]] + ([a["bdspts"]] if bds.any() else [])
                a["sky"].legend(handles=hs, **a["sky_legend"])
            th = np.linspace(0, 2 * np.pi, 121)
            rm = 90.0 - st["values"]["elevation_mask_deg"]
            a["mask"].set_data(rm * np.sin(th), rm * np.cos(th))
            for ln in a["lines"]:
                ln.set_data([], [])
            ax2 = a["ax2"]
            # The title says what the lines are in this state: the clock is removed only when estimated.
            ax2.set_title("range lines near the receiver (clock removed)" if st["values"]["estimate_clock"]
                          else "range lines near the receiver (clock not removed)", fontsize=10)
            if st["fix"] is None:
                a["msg"].set_text(st["message"])
                a["fixpt"].set_data([], [])
                half = 50.0
            else:
                a["msg"].set_text("")
                e = st["error_enu"]
                half = max(25.0, 1.6 * float(np.hypot(e[0], e[1])))
                for ln, (k, (pt, dr)) in zip(a["lines"], self.range_lines(st).items()):
                    ends = np.array([pt - 4 * half * dr, pt + 4 * half * dr])
                    ln.set_data(ends[:, 0], ends[:, 1])
                    ln.set_color("tab:orange" if k > _N_MAX else "tab:blue")
                a["fixpt"].set_data([e[0]], [e[1]])
            ax2.set_xlim(-half, half)
            ax2.set_ylim(-half, half)
            return a["fig"]

        def render_png(self, st=None) -> bytes:
            """The figure of ``st`` as PNG bytes (what the widget's image shows)."""
            fig = self.figure(st)
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=72)
            return buf.getvalue()

    return PseudorangeWidget


try:
    PseudorangeWidget = _build_class()  # noqa: F811
except ImportError:  # pragma: no cover - ipywidgets is a dependency
    pass


def pseudorange_widget(rng=None, **kwargs):
    """The GPS pseudorange widget, displayed unless headless (see :func:`mcsensors.widgets.show`).

    Parameters
    ----------
    rng : numpy.random.Generator, optional
        For the pseudorange noise (one draw per satellite, scaled by the noise
        slider); default ``np.random.default_rng(7)``.
    **kwargs
        Initial control values: ``n_sats``, ``elevation_mask_deg``, ``sky``,
        ``rotate_deg``, ``clock_bias_us``, ``noise_m``, ``iono``, ``iono_model``,
        ``estimate_clock``, ``beidou`` (add a simulated BeiDou sky: GEO, IGSO and MEO
        satellites, one more unknown, the inter-system bias); and ``render=False`` to skip drawing.

    Returns
    -------
    PseudorangeWidget
        An ipywidgets ``VBox`` with ``.update(**values)`` and ``.state``.

    Examples
    --------
    The object itself (``pseudorange_widget`` also displays it):

    >>> w = PseudorangeWidget(np.random.default_rng(0), noise_m=0.0, iono=False, render=False)
    >>> round(w.state["error_3d"], 6)
    0.0
    >>> w.update(estimate_clock=False)["error_3d"] > 1000.0
    True
    """
    return show(PseudorangeWidget(rng, **kwargs))
