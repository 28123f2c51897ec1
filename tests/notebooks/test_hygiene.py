"""Notebooks are stored clean: no outputs, stable ids, graded cells with points."""

from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[2]
ALL = sorted([*ROOT.glob("lectures/*.ipynb"), *ROOT.glob("solutions/*/*.ipynb"),
              *ROOT.glob("exercises/*/*.ipynb")])
SOURCES = sorted(ROOT.glob("solutions/*/*.ipynb"))
ids = lambda paths: [str(p.relative_to(ROOT)) for p in paths]  # noqa: E731


def test_there_are_notebooks():
    assert (ROOT / "lectures" / "00_overview.ipynb") in ALL
    assert SOURCES or not (ROOT / "solutions").exists()  # the students' edition has none


@pytest.mark.parametrize("path", ALL, ids=ids(ALL))
def test_no_outputs_and_valid(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    dirty = [c.id for c in nb.cells if c.cell_type == "code" and (c.outputs or c.execution_count)]
    assert not dirty, f"{path.name}: cells with stored outputs or execution counts: {dirty} (clear them)"


@pytest.mark.parametrize("path", ALL, ids=ids(ALL))
def test_headings_in_both_languages(path):
    nb = nbformat.read(path, as_version=4)
    headings = [line for c in nb.cells if c.cell_type == "markdown"
                for line in c.source.splitlines() if re.match(r"#{1,3} ", line)]
    assert headings, f"{path.name} has no headings"
    cjk = re.compile(r"[\u4e00-\u9fff]")
    latin = re.compile(r"[A-Za-z]{3,}")
    one_language = [h for h in headings if not (cjk.search(h) and latin.search(h))]
    assert not one_language, f"{path.name}: headings need Chinese and English: {one_language}"


@pytest.mark.parametrize("path", SOURCES, ids=ids(SOURCES))
def test_graded_cells_have_points_and_stable_ids(path):
    nb = nbformat.read(path, as_version=4)
    nn = path.parent.name[:2]
    graded = [c for c in nb.cells if "nbgrader" in c.metadata]
    assert any(c.metadata.nbgrader.get("grade") for c in graded), "no graded cells"
    seen = set()
    for c in graded:
        m = c.metadata.nbgrader
        gid = m.get("grade_id")
        assert gid == c.id, f"cell id {c.id!r} differs from its grade_id {gid!r}"
        assert gid.startswith(f"{nn}-"), f"grade_id {gid!r} should start with {nn}-"
        assert gid not in seen, f"duplicate grade_id {gid!r}"
        seen.add(gid)
        if m.get("grade"):
            assert m.get("points", 0) > 0, f"graded cell {gid!r} has no points"
            assert re.fullmatch(rf"{nn}-t\d+-(answer|tests|written)(-[a-z0-9]+)?", gid), (
                f"graded cell id {gid!r} should look like {nn}-tK-answer / {nn}-tK-tests")
        if m.get("solution") and c.cell_type == "code":
            assert "### BEGIN SOLUTION" in c.source, f"answer cell {gid!r} has no solution region"
