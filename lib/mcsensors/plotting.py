"""The course's figure conventions in one place: style, Allan-deviation bands, colour bars, legends.

Every lecture starts with :func:`use_style` instead of its own ``rcParams`` block, so that all figures
share one look; the helpers below do the things the figures of several lectures need and used to
get wrong (a legend drawn over the curves it explains, colour that stands for time with no scale).

Examples
--------
>>> import numpy as np
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> import matplotlib.pyplot as plt
>>> from mcsensors import noise, plotting
>>> plotting.use_style()
>>> x = noise.simulate(20_000, 0.01, white=1e-3, rng=np.random.default_rng(0), axes=1)[:, 0]
>>> fig, ax = plt.subplots()
>>> line = plotting.allan_band(ax, noise.allan_deviation(x, 0.01), label="x axis")
>>> leg = plotting.legend_outside(ax)
>>> plt.close(fig)
"""

from __future__ import annotations

import numpy as np

__all__ = ["STYLE", "use_style", "allan_band", "time_colorbar", "legend_outside", "legend_overlaps",
           "covering_legends", "legend_report", "plain_log_ticks", "param_label"]

#: The course's Matplotlib settings: what each lecture's rcParams block used to set, with smaller
#: titles and legend text so that panels of multi-panel figures keep their titles apart.
STYLE = {
    "figure.figsize": (8.0, 4.0),
    "figure.dpi": 100,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.titlesize": "medium",
    "legend.fontsize": "small",
    "legend.framealpha": 0.9,
}


def use_style(**overrides):
    """Set the course's Matplotlib style (:data:`STYLE`) for the rest of the session.

    Parameters
    ----------
    **overrides
        rcParams to set on top of the course's, with dots written as underscores or passed as a dict
        (``use_style(**{"figure.dpi": 150})``).

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from mcsensors.plotting import use_style
    >>> use_style()
    >>> plt.rcParams["axes.grid"]
    True
    >>> plt.rcParams["figure.figsize"]
    [8.0, 4.0]
    """
    import matplotlib.pyplot as plt

    settings = {**STYLE, **overrides}
    unknown = [k for k in settings if k not in plt.rcParams]
    if unknown:
        raise ValueError(f"unknown Matplotlib rcParams {unknown}: write them as in matplotlib.rcParams, "
                         "e.g. use_style(**{'figure.dpi': 150})")
    plt.rcParams.update(settings)


def allan_band(ax, ad, axis=None, *, scale=1.0, label=None, color=None, alpha=0.2, band_label=None, **line_kw):
    """Plot an Allan deviation on log-log axes with its confidence band.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    ad : noise.AllanDeviation
        The result of :func:`mcsensors.noise.allan_deviation` (``taus``, ``adev``, ``lower``, ``upper``).
    axis : int, optional
        Which column of a multi-axis result to draw (0, 1, 2); needed when ``ad.adev`` has columns.
    scale : float
        Factor applied to the deviation and its band (e.g. ``1e3`` for mm, ``1 / DEG`` for °/s).
    label, color, alpha
        The curve's legend label, colour (default: the axes' next colour) and the band's opacity.
    band_label : str, optional
        A legend entry for the band (e.g. ``"68 % band"``); without it the band has none.
    **line_kw
        Passed to :meth:`~matplotlib.axes.Axes.loglog` for the curve.

    Returns
    -------
    matplotlib.lines.Line2D
        The curve (its colour for fitted lines of the same axis).

    Examples
    --------
    >>> import numpy as np, matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from mcsensors import noise
    >>> from mcsensors.plotting import allan_band
    >>> x = noise.simulate(10_000, 0.01, white=1e-3, rng=np.random.default_rng(1))
    >>> ad = noise.allan_deviation(x, 0.01)
    >>> fig, ax = plt.subplots()
    >>> lines = [allan_band(ax, ad, i, label="xyz"[i]) for i in range(3)]
    >>> ax.get_xscale(), ax.get_yscale(), len(ax.collections)
    ('log', 'log', 3)
    >>> plt.close(fig)
    """
    adev, lower, upper = (np.asarray(a, dtype=float) for a in (ad.adev, ad.lower, ad.upper))
    if adev.ndim == 2:
        if axis is None:
            if adev.shape[1] != 1:
                raise ValueError(f"the Allan deviation has {adev.shape[1]} columns: pass axis=0, 1 or 2 "
                                 "to choose one")
            axis = 0
        adev, lower, upper = adev[:, axis], lower[:, axis], upper[:, axis]
    elif axis not in (None, 0):
        raise ValueError(f"the Allan deviation has one column: axis={axis!r} does not exist, leave it out")
    if color is not None:
        line_kw["color"] = color
    line, = ax.loglog(ad.taus, adev * scale, label=label, **line_kw)
    ax.fill_between(ad.taus, lower * scale, upper * scale, color=line.get_color(), alpha=alpha, lw=0,
                    label=band_label)
    return line


def time_colorbar(mappable, ax, *, label="time (s)", **kw):
    """A colour bar for colour that stands for time (or any other quantity), labelled with its unit.

    Parameters
    ----------
    mappable : matplotlib.cm.ScalarMappable or (cmap, norm) or (cmap, (vmin, vmax))
        What the colour was drawn with: the return of ``scatter(..., c=t)`` or, for colours picked
        by hand from a colormap, the colormap with its range.
    ax : matplotlib.axes.Axes or list of Axes
        The axes the bar belongs to (the space is taken from them).
    label : str
        The bar's label, with its unit.
    **kw
        Passed to :meth:`matplotlib.figure.Figure.colorbar` (e.g. ``pad``, ``shrink``, ``location``).

    Returns
    -------
    matplotlib.colorbar.Colorbar

    Examples
    --------
    >>> import numpy as np, matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from mcsensors.plotting import time_colorbar
    >>> fig, ax = plt.subplots()
    >>> t = np.linspace(0, 60, 50)
    >>> sc = ax.scatter(np.cos(t), np.sin(t), c=t)
    >>> time_colorbar(sc, ax).ax.get_ylabel()
    'time (s)'
    >>> cb = time_colorbar(("viridis", (0, 10)), ax, label="pose")   # colours taken by hand
    >>> cb.mappable.norm.vmax
    10.0
    >>> plt.close(fig)
    """
    import matplotlib as mpl

    if isinstance(mappable, tuple):
        if len(mappable) != 2:
            raise ValueError("pass a ScalarMappable or a pair (cmap, norm) / (cmap, (vmin, vmax))")
        cmap, norm = mappable
        if not isinstance(norm, mpl.colors.Normalize):
            vmin, vmax = norm
            norm = mpl.colors.Normalize(vmin=vmin, vmax=vmax)
        mappable = mpl.cm.ScalarMappable(norm=norm, cmap=mpl.colormaps[cmap] if isinstance(cmap, str) else cmap)
    axes = ax if not hasattr(ax, "figure") else [ax]
    fig = np.ravel(axes)[0].figure
    cb = fig.colorbar(mappable, ax=ax, **kw)
    cb.set_label(label)
    return cb


def legend_outside(ax, where="right", **kw):
    """Put the axes' legend outside the plotting area, beside it (``"right"``) or under it (``"below"``).

    With the figure saved ``bbox_inches="tight"`` (as Jupyter shows it) or laid out by
    ``fig.tight_layout()`` the figure grows to make room.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    where : {"right", "below", "above"}
    **kw
        Passed to :meth:`~matplotlib.axes.Axes.legend` (e.g. ``handles``, ``ncol``, ``title``).

    Returns
    -------
    matplotlib.legend.Legend

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from mcsensors.plotting import legend_outside, legend_overlaps
    >>> fig, ax = plt.subplots()
    >>> _ = ax.plot([0, 1], [0, 1], label="data")
    >>> leg = legend_outside(ax)
    >>> legend_overlaps(ax)
    False
    >>> plt.close(fig)
    """
    import matplotlib.transforms as mtransforms

    places = {"right": ("upper left", (1.0, 1.0)), "below": ("upper center", (0.5, 0.0)),
              "above": ("lower center", (0.5, 1.0))}
    if where not in places:
        raise ValueError(f"where={where!r}: use 'right', 'below' or 'above'")
    loc, anchor = places[where]
    # Clear of the tick labels, axis labels and title of the axes and of their twins: measured now, in
    # inches, so that the gap stays right when tight_layout later resizes the axes.
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    box = ax.get_window_extent(renderer)
    twins = [a for a in fig.axes if a is ax or (a.get_position().bounds == ax.get_position().bounds
                                                 and a.get_label() != "<colorbar>")]
    # only what sits on that side: the y axes (right), the x axes (below), x axes and titles (above)
    parts = [a.yaxis if where == "right" else a.xaxis for a in twins]
    extents = [p.get_tightbbox(renderer) for p in parts]
    if where == "above":
        extents += [t.get_window_extent(renderer) for a in twins for t in (a.title, a._left_title, a._right_title)
                    if t.get_text()]
    tight = mtransforms.Bbox.union([box] + [e for e in extents if e is not None])
    pad = 4 / 72 * fig.dpi                                         # 4 points
    dx, dy = {"right": (tight.x1 - box.x1 + pad, 0.0), "below": (0.0, tight.y0 - box.y0 - pad),
              "above": (0.0, tight.y1 - box.y1 + pad)}[where]
    shift = mtransforms.ScaledTranslation(dx / fig.dpi, dy / fig.dpi, fig.dpi_scale_trans)
    opts = dict(loc=loc, bbox_to_anchor=anchor, bbox_transform=ax.transAxes + shift, borderaxespad=0.0)
    if where != "right":
        opts["ncol"] = kw.pop("ncol", 3)
    return ax.legend(**{**opts, **kw})


def plain_log_ticks(axis, subs=(1.0, 2.0, 5.0)):
    """Label a logarithmic axis with plain numbers (0.2, 0.5, 1, 2, 5) instead of ``2×10⁻¹``.

    Over one or two decades Matplotlib labels the minor ticks as ``6×10⁻¹``, ``4×10⁻¹``, … which
    cannot be read at a glance; this puts ticks at 1, 2 and 5 of every decade, written as numbers.

    Parameters
    ----------
    axis : matplotlib.axis.Axis
        ``ax.xaxis`` or ``ax.yaxis`` of log-scaled axes.
    subs : sequence of float
        Where in each decade to put the labelled ticks.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from mcsensors.plotting import plain_log_ticks
    >>> fig, ax = plt.subplots()
    >>> _ = ax.loglog([1, 10], [0.2, 3])
    >>> plain_log_ticks(ax.yaxis)
    >>> fig.canvas.draw()
    >>> [t.get_text() for t in ax.get_yticklabels() if 0.2 <= t.get_position()[1] <= 3]
    ['0.2', '0.5', '1', '2']
    >>> plt.close(fig)
    """
    from matplotlib import ticker

    if axis.get_scale() != "log":
        raise ValueError(f"the axis is {axis.get_scale()!r}: set a log scale first (ax.set_yscale('log'))")
    axis.set_major_locator(ticker.LogLocator(base=10, subs=subs))
    axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(ticker.NullFormatter())


def _segments_cross(a, b, box):
    """Which segments ``a[i] -> b[i]`` (display coordinates) pass through ``box`` (x0, y0, x1, y1)."""
    d = b - a
    t0, t1 = np.zeros(len(a)), np.ones(len(a))
    with np.errstate(divide="ignore", invalid="ignore"):
        # Liang-Barsky: the part of each segment inside the four half-planes of the box
        for p, q in ((-d[:, 0], a[:, 0] - box[0]), (d[:, 0], box[2] - a[:, 0]),
                     (-d[:, 1], a[:, 1] - box[1]), (d[:, 1], box[3] - a[:, 1])):
            t = q / p
            t0 = np.where(p < 0, np.maximum(t0, t), t0)
            t1 = np.where(p > 0, np.minimum(t1, t), t1)
            t1 = np.where((p == 0) & (q < 0), -1.0, t1)        # parallel to this side and outside it
    return np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1) & (t0 <= t1)


def _polylines(path):
    """The vertices of a display-space path, one array per piece (curves flattened)."""
    return [v for v in path.to_polygons(closed_only=False) if len(v)]


def _shape_hits(path, box, filled, pad=0.0):
    """How much of a display-space path lies in ``box``: 1 if its outline crosses the box or, filled,
    it contains the box's centre or a point of a grid over it; else 0."""
    grown = (box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad)
    for v in _polylines(path):
        if len(v) > 1 and _segments_cross(v[:-1], v[1:], grown).any():
            return 1
    if filled:
        gx, gy = np.meshgrid(np.linspace(box[0], box[2], 9), np.linspace(box[1], box[3], 5))
        if path.contains_points(np.column_stack([gx.ravel(), gy.ravel()])).any():
            return 1
    return 0


def _is_filled(artist):
    face = artist.get_facecolor()
    face = np.atleast_2d(face) if len(np.shape(face)) else np.zeros((0, 4))
    return bool(len(face)) and bool(np.any(face[:, 3] > 0)) and getattr(artist, "get_fill", lambda: True)()


def _covered(ax, box, renderer, tolerance=0):
    """Whether the display-space box covers more than ``tolerance`` pieces of the axes' data.

    Only the part of the box inside the axes counts: data outside the axes is not drawn.
    """
    from matplotlib.collections import PathCollection

    axbox = ax.get_window_extent(renderer)
    box = (max(box.x0, axbox.x0), max(box.y0, axbox.y0), min(box.x1, axbox.x1), min(box.y1, axbox.y1))
    if box[0] >= box[2] or box[1] >= box[3]:
        return False
    px = ax.figure.dpi / 72                                              # pixels per point
    hits = 0
    for line in ax.get_lines():
        if not line.get_visible():
            continue
        xy = line.get_transform().transform(np.asarray(line.get_xydata(), dtype=float))
        if line.get_marker() not in (None, "", " ", "None", "none"):
            h = line.get_markersize() * px / 2
            ok = np.isfinite(xy).all(axis=1)
            hits += int(np.sum(ok & (xy[:, 0] + h > box[0]) & (xy[:, 0] - h < box[2])
                               & (xy[:, 1] + h > box[1]) & (xy[:, 1] - h < box[3])))
        if len(xy) > 1 and line.get_linestyle() not in ("None", "", " ", "none"):
            h = max(line.get_linewidth() * px / 2, 0.5)
            grown = (box[0] - h, box[1] - h, box[2] + h, box[3] + h)
            hits += int(np.sum(_segments_cross(xy[:-1], xy[1:], grown)))
        if hits > tolerance:
            return True
    for coll in ax.collections:
        if not coll.get_visible():
            continue
        paths = coll.get_paths()
        if isinstance(coll, PathCollection):
            # markers (scatter): each offset is a point of the size of its marker
            xy = coll.get_offset_transform().transform(np.asarray(coll.get_offsets(), dtype=float))
            sizes = np.asarray(coll.get_sizes(), dtype=float)
            h = (np.sqrt(sizes.max()) * px / 2) if sizes.size else 3.0
            ok = np.isfinite(xy).all(axis=1)
            hits += int(np.sum(ok & (xy[:, 0] + h > box[0]) & (xy[:, 0] - h < box[2])
                               & (xy[:, 1] + h > box[1]) & (xy[:, 1] - h < box[3])))
        else:
            # bands, line collections, contours, meshes: their outlines, filled or not
            filled = _is_filled(coll)
            widths = np.atleast_1d(coll.get_linewidth())
            pad = (widths.max() if widths.size else 1.0) * px / 2
            transform = coll.get_transform()
            for path in paths:
                hits += _shape_hits(transform.transform_path(path), box, filled, pad)
                if hits > tolerance:
                    return True
        if hits > tolerance:
            return True
    for patch in ax.patches:
        if not patch.get_visible():
            continue
        path = patch.get_transform().transform_path(patch.get_path())
        hits += _shape_hits(path, box, _is_filled(patch), patch.get_linewidth() * px / 2)
        if hits > tolerance:
            return True
    for im in ax.images:
        e = im.get_window_extent(renderer)
        hits += int(e.x1 > box[0] and e.x0 < box[2] and e.y1 > box[1] and e.y0 < box[3])
    return hits > tolerance


def legend_overlaps(ax, legend=None, *, tolerance=0):
    """Whether a legend covers any of the axes' data (lines, markers, filled bands, patches, images).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    legend : matplotlib.legend.Legend, optional
        Default: the axes' legend, or a figure legend if the axes have none.
    tolerance : int
        How many covered data pieces (markers, line segments, shapes) to allow.

    Returns
    -------
    bool

    See Also
    --------
    covering_legends : every legend of a figure against every axes of it.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from mcsensors.plotting import legend_overlaps
    >>> fig, ax = plt.subplots()
    >>> _ = ax.plot(range(10), [5] * 10, label="a flat line through the middle")
    >>> legend_overlaps(ax, ax.legend(loc="center"))
    True
    >>> legend_overlaps(ax, ax.legend(loc="upper left"))
    False
    >>> plt.close(fig)
    """
    legend = legend or ax.get_legend() or (ax.figure.legends[0] if ax.figure.legends else None)
    if legend is None:
        raise ValueError("the axes have no legend: draw one first (legend_outside(ax) or ax.legend())")
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    return _covered(ax, legend.get_window_extent(renderer), renderer, tolerance)


def covering_legends(fig, *, tolerance=0):
    """Every legend of a figure (of its axes and the figure's own) that covers data of any of its axes.

    A legend placed outside its axes can still land on the data of a neighbouring panel, so each
    legend is checked against every axes of the figure (colour bars excepted).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    tolerance : int
        How many covered data pieces to allow per legend and axes.

    Returns
    -------
    list of (matplotlib.axes.Axes, matplotlib.legend.Legend)
        The axes whose data is covered and the legend that covers it; empty when the figure is clear.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from mcsensors.plotting import covering_legends, legend_outside
    >>> fig, (a, b) = plt.subplots(1, 2)
    >>> _ = a.plot([0, 1], [0.5, 0.5], label="flat"); _ = b.plot([0, 1], [0, 1], label="rising")
    >>> _ = a.legend(loc="center"); _ = legend_outside(b)
    >>> [(ax.get_title(), leg.get_texts()[0].get_text()) for ax, leg in covering_legends(fig)]
    [('', 'flat')]
    >>> plt.close(fig)
    """
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    legends = [leg for leg in legends if leg.get_visible()]
    if not legends:
        return []
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    found = []
    for leg in legends:
        box = leg.get_window_extent(renderer)
        for ax in fig.axes:
            if ax.get_label() == "<colorbar>" or not ax.get_visible():
                continue
            if _covered(ax, box, renderer, tolerance):
                found.append((ax, leg))
    return found


def legend_report(figures=None, *, tolerance=0):
    """Every legend that covers data in the open figures, as plain data (for tests and the gallery).

    Parameters
    ----------
    figures : iterable of matplotlib.figure.Figure, optional
        Default: every figure pyplot has open.
    tolerance : int
        Passed to :func:`covering_legends`.

    Returns
    -------
    list of dict
        One per covering legend and covered axes: ``figure`` (its number, or its position in
        ``figures``), ``axes`` (the panel's title), ``ylabel``, ``suptitle``, ``legend`` (its first
        three entries) and ``figure_legend`` (whether it is a legend of the figure, not of an axes).

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from mcsensors.plotting import legend_report
    >>> fig, ax = plt.subplots()
    >>> _ = ax.plot([0, 1], [0.5, 0.5], label="level"); _ = ax.set(ylim=(0, 1), title="flat")
    >>> _ = ax.legend(loc="center")
    >>> [(r["axes"], r["legend"]) for r in legend_report()]
    [('flat', ['level'])]
    >>> plt.close(fig)
    """
    if figures is None:
        from matplotlib._pylab_helpers import Gcf   # pyplot's figures, without changing the current one

        figures = [(m.num, m.canvas.figure) for m in Gcf.get_all_fig_managers()]
    else:
        figures = list(enumerate(figures, start=1))
    found = []
    for number, fig in figures:
        suptitle = fig._suptitle.get_text() if getattr(fig, "_suptitle", None) is not None else ""
        for ax, leg in covering_legends(fig, tolerance=tolerance):
            found.append({"figure": number, "axes": ax.get_title() or ax.get_title("left") or ax.get_title("right"),
                          "ylabel": ax.get_ylabel(), "suptitle": suptitle,
                          "legend": [t.get_text() for t in leg.get_texts()][:3],
                          "figure_legend": leg in fig.legends})
    return found


_GREEK = {"alpha": r"\alpha", "dpsi": r"\Delta\psi", "dtheta": r"\Delta\theta", "dphi": r"\Delta\phi",
          "phi": r"\varphi", "theta": r"\theta", "psi": r"\psi", "sigma": r"\sigma"}


def param_label(name, bias_unit="m/s²", *, unit=True, sep=" "):
    """A calibration parameter's name as a figure label: ``"alpha_yz"`` → ``"$\\alpha_{yz}$ (rad)"``.

    Parameters
    ----------
    name : str
        A name of :func:`mcsensors.triaxial.param_names`: ``dpsi, dtheta, dphi`` and ``alpha_..``
        (angles, rad), ``s_.`` (scale factors, dimensionless), ``b_.`` (offsets, in ``bias_unit``).
    bias_unit : str
        The offsets' unit (the sensor's: m/s², rad/s, counts, …).
    unit : bool
        Append the unit in brackets.
    sep : str
        Between the symbol and its unit (``"\\n"`` for tick labels).

    Returns
    -------
    str

    Examples
    --------
    >>> from mcsensors.plotting import param_label
    >>> print(param_label("alpha_yz"), param_label("s_x"), param_label("b_z", "rad/s"), param_label("dpsi", unit=False))
    $\\alpha_{yz}$ (rad) $s_{x}$ (–) $b_{z}$ (rad/s) $\\Delta\\psi$
    """
    base, _, sub = str(name).partition("_")
    if base not in _GREEK and base not in ("s", "b"):
        raise ValueError(f"unknown parameter name {name!r}: use the names of mcsensors.triaxial.param_names "
                         "(dpsi, alpha_yz, s_x, b_x, ...)")
    symbol = _GREEK.get(base, base) + (f"_{{{sub}}}" if sub else "")
    if not unit:
        return f"${symbol}$"
    u = {"s": "–", "b": bias_unit}.get(base, "rad")
    return f"${symbol}${sep}({u})"
