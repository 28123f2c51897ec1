"""The course's plotting helpers: style, Allan bands, colour bars, legends that leave the data free."""

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mcsensors import noise, plotting  # noqa: E402


@pytest.fixture
def fig_ax():
    fig, ax = plt.subplots()
    yield fig, ax
    plt.close(fig)


@pytest.fixture(scope="module")
def ad3():
    x = noise.simulate(20_000, 0.01, white=1e-3, random_walk=1e-4, rng=np.random.default_rng(7))
    return noise.allan_deviation(x, 0.01)


def test_use_style_sets_the_course_style_and_rejects_unknown_names():
    with plt.rc_context():
        plotting.use_style(**{"figure.dpi": 120})
        assert plt.rcParams["axes.grid"] is True
        assert plt.rcParams["figure.dpi"] == 120
        assert tuple(plt.rcParams["figure.figsize"]) == (8.0, 4.0)
    with pytest.raises(ValueError, match="rcParams"):
        plotting.use_style(**{"figure.dpy": 120})


def test_allan_band_draws_curve_and_band_in_the_curve_colour(fig_ax, ad3):
    _, ax = fig_ax
    line = plotting.allan_band(ax, ad3, 1, scale=1e3, label="y", band_label="68 % band")
    np.testing.assert_allclose(line.get_ydata(), ad3.adev[:, 1] * 1e3)
    band = ax.collections[0]
    assert matplotlib.colors.same_color(band.get_facecolor()[0][:3], line.get_color())
    verts = band.get_paths()[0].vertices
    assert verts[:, 1].min() == pytest.approx(ad3.lower[:, 1].min() * 1e3)
    assert verts[:, 1].max() == pytest.approx(ad3.upper[:, 1].max() * 1e3)
    assert [t.get_text() for t in ax.legend().get_texts()] == ["y", "68 % band"]


def test_allan_band_needs_an_axis_for_several_columns(fig_ax, ad3):
    with pytest.raises(ValueError, match="axis=0, 1 or 2"):
        plotting.allan_band(fig_ax[1], ad3)


def test_legend_outside_does_not_cover_data_where_a_legend_inside_would(fig_ax):
    fig, ax = fig_ax
    t = np.linspace(0, 10, 500)
    for k in range(4):                      # curves filling the whole axes
        ax.plot(t, np.sin(t + k) + 0.3 * k, label=f"curve {k}")
    ax.fill_between(t, -1.5, 2.0, alpha=0.1, label="band")
    inside = ax.legend(loc="upper right")
    assert plotting.legend_overlaps(ax, inside)
    for where in ("right", "below", "above"):
        leg = plotting.legend_outside(ax, where)
        assert not plotting.legend_overlaps(ax, leg), where
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        assert not leg.get_window_extent(r).overlaps(ax.get_window_extent(r)), where
    with pytest.raises(ValueError, match="right"):
        plotting.legend_outside(ax, "left")


def test_legend_overlaps_sees_a_band_under_the_legend(fig_ax):
    _, ax = fig_ax
    x = np.linspace(0, 1, 50)
    ax.fill_between(x, 0.0, 1.0, label="band")     # nothing but a filled area
    ax.set(xlim=(0, 2), ylim=(0, 2))
    assert plotting.legend_overlaps(ax, ax.legend(loc="lower left"))
    assert not plotting.legend_overlaps(ax, ax.legend(loc="upper right"))


def test_time_colorbar_exists_with_its_label_and_range(fig_ax):
    fig, ax = fig_ax
    t = np.linspace(0, 30, 40)
    sc = ax.scatter(t, np.sin(t), c=t, cmap="viridis")
    cb = plotting.time_colorbar(sc, ax, label="time (min)")
    assert cb.ax in fig.axes and len(fig.axes) == 2
    assert cb.ax.get_ylabel() == "time (min)"
    assert (cb.mappable.norm.vmin, cb.mappable.norm.vmax) == (0, 30)
    cb2 = plotting.time_colorbar(("plasma", (1, 12)), ax, label="pose")
    assert cb2.mappable.cmap.name == "plasma" and cb2.mappable.norm.vmax == 12
    with pytest.raises(ValueError, match="pair"):
        plotting.time_colorbar(("plasma", 1, 2), ax)


def test_param_label_gives_symbols_with_units():
    from mcsensors import triaxial

    labels = [plotting.param_label(n, "rad/s") for n in triaxial.param_names("triangular")]
    assert labels[0] == r"$\alpha_{yz}$ (rad)" and labels[3] == "$s_{x}$ (–)" and labels[-1] == "$b_{z}$ (rad/s)"
    assert plotting.param_label("dtheta", sep="\n") == "$\\Delta\\theta$\n(rad)"
    assert not any(re.search(r"alpha_[xyz]|^[sb]_", lab) for lab in labels)   # no raw names left
    with pytest.raises(ValueError, match="param_names"):
        plotting.param_label("gain_x")


def test_legend_outside_clears_axis_labels_and_a_twin_axis(fig_ax):
    fig, ax = fig_ax
    ax.plot([0, 1], [0, 1], label="left")
    ax.set(xlabel="time (s)", title="a title")
    twin = ax.twinx()
    twin.plot([0, 1], [1, 0], "r", label="right")
    twin.set_ylabel("altitude (m)")
    handles = ax.get_lines() + twin.get_lines()
    for where, label in (("below", ax.xaxis.label), ("above", ax.title), ("right", twin.yaxis.label)):
        leg = plotting.legend_outside(ax, where, handles=handles)
        fig.tight_layout()
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        assert not leg.get_window_extent(r).overlaps(label.get_window_extent(r)), where
        leg.remove()


def test_covering_legends_finds_a_legend_over_data_and_over_a_neighbouring_panel():
    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3))
    try:
        t = np.linspace(0, 10, 300)
        a.plot(t, np.sin(t), label="sine")
        a.set_title("left")
        b.bar(np.arange(5), [3, 1, 1, 1, 1], label="bars")      # the tall bar at the left edge
        b.set_title("right")
        a.legend(loc="center")                               # on the sine
        assert [(ax.get_title(), leg) for ax, leg in plotting.covering_legends(fig)] == [("left", a.get_legend())]
        plotting.legend_outside(a)                           # beside the left panel: on top of the bars
        fig.subplots_adjust(wspace=0.05)
        assert [ax.get_title() for ax, _ in plotting.covering_legends(fig)] == ["right"]
        fig.subplots_adjust(wspace=0.8)
        plotting.legend_outside(a)
        b.legend(loc="upper right")                          # above the low bars
        b.set_ylim(0, 6)
        assert plotting.covering_legends(fig) == []
        b.set_ylim(0, 1.05)                                  # now the low bars reach the legend
        assert [ax.get_title() for ax, _ in plotting.covering_legends(fig)] == ["right"]
    finally:
        plt.close(fig)


def test_legend_overlaps_sees_a_segment_crossing_the_legend_between_samples(fig_ax):
    _, ax = fig_ax
    ax.plot([0, 10], [0, 10], label="two samples, a long segment")     # no sample under the legend
    ax.set(xlim=(0, 10), ylim=(0, 10))
    assert plotting.legend_overlaps(ax, ax.legend(loc="center"))
    assert not plotting.legend_overlaps(ax, ax.legend(loc="upper left"))
    ax.lines[0].set_linestyle("none")                                   # only the end points remain,
    ax.lines[0].set_marker("o")                                          # in the corners
    assert not plotting.legend_overlaps(ax, ax.legend(loc="center"))


def test_plain_log_ticks_writes_numbers_and_needs_a_log_axis(fig_ax):
    fig, ax = fig_ax
    ax.plot([1, 2], [0.3, 0.7])
    with pytest.raises(ValueError, match="log scale"):
        plotting.plain_log_ticks(ax.yaxis)
    ax.set_yscale("log")
    ax.set_ylim(0.1, 10)
    plotting.plain_log_ticks(ax.yaxis)
    fig.canvas.draw()
    shown = [t.get_text() for t in ax.get_yticklabels() if 0.1 <= t.get_position()[1] <= 10]
    assert shown == ["0.1", "0.2", "0.5", "1", "2", "5", "10"]
    assert not any(t.get_text() for t in ax.yaxis.get_minorticklabels())
