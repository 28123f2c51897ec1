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

__all__ = ["STYLE", "use_style", "allan_band", "time_colorbar", "legend_outside", "legend_overlaps", "param_label"]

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


def _data_boxes(ax, renderer):
    """Display-space boxes of the axes' data: every line's and collection's points, patches, images."""
    from matplotlib.transforms import Bbox

    boxes, shapes = [], []
    for line in ax.get_lines():
        xy = line.get_transform().transform(np.column_stack(line.get_data()).astype(float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        boxes += [Bbox([p - 1.5, p + 1.5]) for p in xy]          # a marker or line point, a few pixels
        if len(xy) > 1 and line.get_linestyle() not in ("None", "", " ", "none"):
            # points along each segment, so that a legend sitting on a line between samples counts
            for a, b in zip(xy[:-1], xy[1:]):
                n = int(min(np.hypot(*(b - a)) // 3, 200))
                boxes += [Bbox([p - 1.0, p + 1.0]) for p in a + np.linspace(0, 1, n + 2)[1:-1, None] * (b - a)]
    for coll in ax.collections:
        offsets = coll.get_offsets()
        if len(offsets) > 1 or not coll.get_paths():
            xy = coll.get_offset_transform().transform(np.asarray(offsets, dtype=float))
            boxes += [Bbox([p - 2, p + 2]) for p in xy[np.all(np.isfinite(xy), axis=1)]]
        else:
            # a filled band: its outline, as display-space polygons (its bounding box would be too big)
            shapes += [coll.get_transform().transform_path(p) for p in coll.get_paths()]
    boxes += [p.get_window_extent(renderer) for p in ax.patches]
    boxes += [im.get_window_extent(renderer) for im in ax.images]
    return boxes, shapes


def legend_overlaps(ax, legend=None, *, tolerance=0):
    """Whether a legend covers any of the axes' data (lines, markers, filled bands, patches, images).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    legend : matplotlib.legend.Legend, optional
        Default: the axes' legend, or a figure legend if the axes have none.
    tolerance : int
        How many covered data points to allow.

    Returns
    -------
    bool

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
    from matplotlib.transforms import Bbox

    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = legend.get_window_extent(renderer)
    axbox = ax.get_window_extent(renderer)
    boxes, shapes = _data_boxes(ax, renderer)
    hits = 0
    for b in boxes:
        if b.overlaps(axbox) and Bbox.intersection(b, axbox).overlaps(box):   # outside the axes: not drawn
            hits += 1
            if hits > tolerance:
                return True
    grid = np.stack(np.meshgrid(np.linspace(box.x0, box.x1, 12), np.linspace(box.y0, box.y1, 6)), -1).reshape(-1, 2)
    for path in shapes:
        if path.contains_points(grid).any() or (
                len(path.vertices) and np.any((path.vertices[:, 0] > box.x0) & (path.vertices[:, 0] < box.x1)
                                              & (path.vertices[:, 1] > box.y0) & (path.vertices[:, 1] < box.y1))):
            hits += 1
            if hits > tolerance:
                return True
    return False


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
