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
