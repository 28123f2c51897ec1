"""`make figures`: the gallery of lecture figures (tools/figures.py), built here for the overview."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import figures  # noqa: E402


@pytest.mark.slow
def test_gallery_of_one_lecture_has_png_svg_cell_and_caption(tmp_path):
    index, lectures = figures.build(tmp_path, only=["00"])
    (lec,) = lectures
    assert not lec.errors
    assert lec.cells, "the overview draws a figure"
    k, cell = next(iter(lec.cells.items()))
    f = cell["figures"][0]
    png, svg = tmp_path / f.png, tmp_path / f.svg
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert "<svg" in svg.read_text()[:2000]
    page = index.read_text(encoding="utf-8")
    assert f"src='{f.png}'" in page and f"href='{f.svg}'" in page
    assert f"In[{k}]" in page and "fig.tight_layout()" in page   # the cell's code
    assert cell["caption"] and "class='caption'" in page         # the markdown that reads it
    assert not list((ROOT / "lectures").glob("*.png")), "the lecture's working folder stays clean"


def test_unknown_lecture_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="no lecture"):
        figures.build(tmp_path, only=["99"])


@pytest.mark.slow
def test_gallery_flags_a_legend_over_data(tmp_path):
    import nbformat
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

    lectures = tmp_path / "lectures"
    lectures.mkdir()
    bad = ("import numpy as np\nimport matplotlib.pyplot as plt\nfig, ax = plt.subplots()\n"
           "ax.plot(np.linspace(0, 1, 50), np.full(50, 0.5), label='level')\n"
           "ax.set(ylim=(0, 1), title='legend on the line')\nax.legend(loc='center')")
    good = "fig, ax = plt.subplots()\nax.plot([0, 1], [0, 1], label='rising')\nax.legend(loc='upper left')"
    nbformat.write(new_notebook(cells=[new_markdown_cell("# 测试 · Test"), new_code_cell(bad),
                                       new_code_cell(good)]), lectures / "98_test.ipynb")
    index, (lec,) = figures.build(tmp_path / "out", lectures_dir=lectures)
    assert not lec.errors and sorted(lec.cells) == [1, 2]          # both figures rendered
    assert lec.legends == {1: ["legend ['level'] covers data of 'legend on the line'"]}
    assert "covers data of &#x27;legend on the line&#x27;" in index.read_text(encoding="utf-8")
