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


RELEASES = sorted(ROOT.glob("exercises/*/*.ipynb"))
_ASKS = re.compile(r"[?？]|\b(explain|compare|why|how|what|which|describe|discuss|write|state|pose|solve)\b|"
                   r"解释|比较|为什么|如何|怎样|哪|说明|讨论|写", re.I)


def _task(gid):
    m = re.match(r"(\d+-t\d+)", gid or "")
    return m.group(1) if m else None


@pytest.mark.parametrize("path", RELEASES, ids=ids(RELEASES))
def test_every_written_answer_has_its_question_above_it(path):
    """A student sees the question of every manually graded answer: a locked markdown cell of the
    same task, between the previous graded cell and the answer, that asks something."""
    nb = nbformat.read(path, as_version=4)
    missing = []
    for i, c in enumerate(nb.cells):
        m = c.metadata.get("nbgrader", {})
        if not (m.get("grade") and m.get("solution") and c.cell_type == "markdown"):
            continue
        task = _task(m.get("grade_id"))
        asked = False
        for prev in reversed(nb.cells[:i]):
            pm = prev.metadata.get("nbgrader", {})
            if pm.get("grade") and pm.get("solution"):
                break  # the previous answer's question does not count
            if prev.cell_type == "markdown" and pm.get("locked") and _task(pm.get("grade_id")) == task \
                    and _ASKS.search(prev.source):
                asked = True
                break
        if not asked:
            missing.append(m.get("grade_id"))
    assert not missing, f"{path.name}: written answers without a visible question above them: {missing}"


@pytest.mark.parametrize("path", SOURCES, ids=ids(SOURCES))
def test_the_introduction_states_the_gradebooks_points(path):
    nb = nbformat.read(path, as_version=4)
    graded = [c for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade")]
    auto = sum(c.metadata.nbgrader["points"] for c in graded if c.cell_type == "code")
    hand = sum(c.metadata.nbgrader["points"] for c in graded if c.cell_type == "markdown")
    m = re.search(r"\*\*分值 · Points:\*\* (\d+) in all: (\d+) autograded, (\d+) for written answers", nb.cells[0].source)
    assert m, f"{path.name}: the introduction should state '**分值 · Points:** N in all: A autograded, M for written answers'"
    assert tuple(map(int, m.groups())) == (auto + hand, auto, hand), (
        f"{path.name}: the introduction says {m.group(0)!r}, the gradebook has {auto + hand} ({auto} autograded)")
    stale = re.findall(r"\b\d+ points:\s+\d+\s+autograded", nb.cells[0].source)
    assert not stale, f"{path.name}: a second, older statement of the points: {stale}"


@pytest.mark.parametrize("path", SOURCES, ids=ids(SOURCES))
def test_every_test_cell_is_decided_by_the_grader(path):
    """Each graded test cell's hidden part is the one line that reports answers, and checks.py has its check."""
    nb = nbformat.read(path, as_version=4)
    checks = (path.parent / "checks.py").read_text() if (path.parent / "checks.py").is_file() else ""
    for c in nb.cells:
        m = c.metadata.get("nbgrader", {})
        if c.cell_type != "code" or not m.get("grade"):
            continue
        hidden = re.findall(r"### BEGIN HIDDEN TESTS\n(.*?)### END HIDDEN TESTS", c.source, re.S)
        assert len(hidden) == 1 and f"grading.answer_checks({c.id!r}, globals())" in hidden[0], (
            f"{c.id}: the hidden part should end with grading.answer_checks({c.id!r}, globals())")
        assert f'@check("{c.id}")' in checks, f"{path.parent.name}/checks.py has no @check({c.id!r})"
