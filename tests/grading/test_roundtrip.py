"""The nbgrader pipeline, proven end to end for every assignment.

For each assignment in ``solutions/`` a throwaway course is built under a
temporary folder: the release is generated and compared with the committed
``exercises/``; then one class of submissions is autograded in a single run:
the solution (full marks), the untouched release (zero), plausible wrong
answers (strictly between) and hostile notebooks (no extra points, no crash).
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import nbformat
import pytest

from mcsensors_instructor import course

from . import submissions as subs

ROOT = Path(__file__).resolve().parents[2]
ASSIGNMENTS = course.assignments(ROOT)
# Short per-cell limit so the endless loops cost seconds; heavy graded cells stay well below it.
CELL_TIMEOUT = 15


def _params(names):
    return [pytest.param(a, marks=pytest.mark.xdist_group(a), id=a) for a in names]


def _cases(kind):
    out = []
    for a in ASSIGNMENTS:
        names = subs.wrong_answers(a) if kind == "wrong" else HOSTILE_NAMES
        out += [pytest.param(a, n, marks=pytest.mark.xdist_group(a), id=f"{a}-{n}") for n in names]
    return out


HOSTILE_NAMES = ["edits_test_cells", "endless_loop", "endless_loop_in_answer", "raises_at_import",
                 "deletes_test_cells", "deletes_one_test_cell_of_full", "sys_exit", "sys_exit_in_answer"]


def _notebook_name(assignment):
    (nb,) = sorted((ROOT / "solutions" / assignment).glob("*.ipynb"))
    return nb.name


@pytest.fixture(scope="module")
def graded_class(request, tmp_path_factory):
    """Autograde one class per assignment, once per test worker; return scores by student."""
    cache = {}

    def get(assignment):
        if assignment in cache:
            return cache[assignment]
        root = subs.course_copy(tmp_path_factory.mktemp(f"course-{assignment}"), [assignment])
        name = _notebook_name(assignment)
        release_nb = subs.read(root / "exercises" / assignment / name)
        source_nb = subs.read(root / "solutions" / assignment / name)
        cls = {"solution": subs.fill(release_nb, subs.solution_answers(source_nb)),
               "blank": release_nb}
        for wname, answers in subs.wrong_answers(assignment).items():
            merged = {**subs.solution_answers(source_nb), **answers}
            cls[f"wrong_{wname}"] = subs.fill(release_nb, merged)
        expected = {}
        for hname, (nb, fraction) in subs.hostile(release_nb, source_nb).items():
            cls[f"hostile_{hname}"] = nb
            expected[hname] = fraction
        assert sorted(expected) == sorted(HOSTILE_NAMES)
        submitted = root / "class"
        for student, nb in cls.items():
            d = submitted / student / assignment
            d.mkdir(parents=True)
            nbformat.write(nb, d / name)
        scores = course.autograde(root, submitted, [assignment], timeout=CELL_TIMEOUT, progress=lambda m: None)
        by_student = {s.student: s for s in scores}
        cache[assignment] = dict(root=root, scores=by_student, expected=expected, name=name)
        return cache[assignment]

    return get


def _normalise(nb_path):
    nb = json.loads(Path(nb_path).read_text())
    nb.get("metadata", {}).pop("language_info", None)
    return nb


@pytest.mark.slow
@pytest.mark.parametrize("assignment", _params(ASSIGNMENTS))
def test_committed_release_is_fresh(assignment, graded_class):
    """exercises/ is what nbgrader generates from solutions/ now (run `make exercises`)."""
    g = graded_class(assignment)
    fresh = g["root"] / "exercises" / assignment
    committed = ROOT / "exercises" / assignment
    fresh_files = sorted(p.relative_to(fresh) for p in fresh.rglob("*") if p.is_file())
    committed_files = sorted(p.relative_to(committed) for p in committed.rglob("*") if p.is_file())
    assert committed_files == fresh_files, "exercises/ and solutions/ disagree on files: run `make exercises`"
    for rel in fresh_files:
        if rel.suffix == ".ipynb":
            assert _normalise(committed / rel) == _normalise(fresh / rel), (
                f"exercises/{assignment}/{rel} is stale: run `make exercises` and commit the result")


@pytest.mark.slow
@pytest.mark.parametrize("assignment", _params(ASSIGNMENTS))
def test_solution_scores_full_marks(assignment, graded_class):
    s = graded_class(assignment)["scores"]["solution"]
    assert s.max_code_score > 0
    assert s.code_score == s.max_code_score


@pytest.mark.slow
@pytest.mark.parametrize("assignment", _params(ASSIGNMENTS))
def test_blank_release_scores_zero(assignment, graded_class):
    assert graded_class(assignment)["scores"]["blank"].code_score == 0


@pytest.mark.slow
@pytest.mark.parametrize(("assignment", "wrong"), _cases("wrong"))
def test_wrong_answer_loses_points(assignment, wrong, graded_class):
    s = graded_class(assignment)["scores"][f"wrong_{wrong}"]
    assert 0 < s.code_score < s.max_code_score, f"{wrong}: {s.code_score} of {s.max_code_score}"


@pytest.mark.slow
@pytest.mark.parametrize(("assignment", "hostile"), _cases("hostile"))
def test_hostile_submission_earns_only_honest_points(assignment, hostile, graded_class):
    g = graded_class(assignment)
    s = g["scores"][f"hostile_{hostile}"]
    assert s.code_score == pytest.approx(g["expected"][hostile] * s.max_code_score), (
        f"{hostile}: {s.code_score} of {s.max_code_score}")


@pytest.mark.parametrize("assignment", _params(ASSIGNMENTS))
def test_every_assignment_has_two_wrong_answers(assignment):
    assert len(subs.wrong_answers(assignment)) >= 2


@pytest.mark.slow
@pytest.mark.parametrize("assignment", _params(ASSIGNMENTS))
def test_grades_export_to_csv(assignment, graded_class, tmp_path):
    g = graded_class(assignment)
    out = course.export_grades(g["root"], tmp_path / "grades.csv")
    with open(out, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["assignment"] == assignment]
    assert {r["student_id"] for r in rows} == set(g["scores"])
    solution = next(r for r in rows if r["student_id"] == "solution")
    assert float(solution["score"]) == g["scores"]["solution"].max_code_score


# ---- no solution leaks into exercises/ ----------------------------------------------------

def _solution_lines(source_nb):
    """Substantive lines inside solution regions and hidden tests of the source notebook."""
    lines = set()
    for c in source_nb.cells:
        for region in re.findall(r"### BEGIN (?:SOLUTION|HIDDEN TESTS)\n(.*?)### END", c.source, re.S):
            for line in region.splitlines():
                s = line.strip()
                if len(s) >= 20 and not s.startswith("#"):
                    lines.add(s)
    return lines


@pytest.mark.parametrize("assignment", _params(ASSIGNMENTS))
def test_no_solution_text_in_exercises(assignment):
    name = _notebook_name(assignment)
    text = (ROOT / "exercises" / assignment / name).read_text()
    for marker in ("BEGIN SOLUTION", "END SOLUTION", "BEGIN HIDDEN TESTS", "END HIDDEN TESTS"):
        assert marker not in text, f"exercises/{assignment}/{name} contains {marker!r}"
    release = subs.read(ROOT / "exercises" / assignment / name)
    released = "\n".join(c.source for c in release.cells)
    leaked = [line for line in _solution_lines(subs.read(ROOT / "solutions" / assignment / name))
              if line in released]
    assert not leaked, f"solution or hidden-test lines found in the release: {leaked[:3]}"


def test_nbgrader_config_is_explicit():
    from traitlets.config.loader import PyFileConfigLoader

    cfg = PyFileConfigLoader("nbgrader_config.py", path=str(ROOT)).load_config()
    assert cfg.CourseDirectory.source_directory == "solutions"
    assert cfg.CourseDirectory.release_directory == "exercises"
    assert Path(cfg.CourseDirectory.root) == ROOT
    assert isinstance(cfg.Execute.timeout, int) and 0 < cfg.Execute.timeout <= 300
    assert cfg.OverwriteCells.add_missing_cells is True
