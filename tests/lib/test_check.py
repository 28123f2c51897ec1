"""mcsensors.check: "k of n tasks pass" and one readable line per task (issue 17)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from mcsensors import check

ROOT = Path(__file__).resolve().parents[2]


def _test(src, gid, points=1):
    return nbformat.v4.new_code_cell(src, metadata={"nbgrader": {"grade": True, "solution": False,
                                                                 "grade_id": gid, "points": points}})


def _answer(src, gid):
    return nbformat.v4.new_code_cell(src, metadata={"nbgrader": {"grade": False, "solution": True,
                                                                 "grade_id": gid}})


@pytest.fixture
def notebook(tmp_path):
    def make(cells):
        nb = nbformat.v4.new_notebook()
        nb.cells = cells
        path = tmp_path / "nb.ipynb"
        nbformat.write(nb, path)
        return path
    return make


def test_each_kind_of_failure_gets_one_readable_line(notebook):
    md = nbformat.v4.new_markdown_cell
    path = notebook([
        md("## Task 1: unanswered (2 points)"), _answer("# YOUR CODE HERE\nraise NotImplementedError()", "a1"),
        _test("assert f(1) == 2", "t1", 2),
        md("## Task 2: bare assert"), _answer("def g(x):\n    return x", "a2"),
        _test("y = g(2)\nassert y == 3", "t2"),
        md("## Task 3: passes"), _test("assert g(2) == 2", "t3"),
        md("## Task 4: long message"), _test("raise ValueError('first line\\nsecond line')", "t4"),
        md("## Task 5: written (1 point)"),
        nbformat.v4.new_markdown_cell("YOUR ANSWER HERE", metadata={"nbgrader": {
            "grade": True, "solution": True, "grade_id": "w5", "points": 1}}),
    ])
    r = check.check_notebook(path)
    assert (r.passed, r.total) == (1, 4)
    by = {t.grade_id: t for t in r.tasks}
    assert by["t1"].name == "Task 1: unanswered" and "not answered yet" in by["t1"].message
    assert by["t2"].message == "AssertionError at `assert y == 3`"
    assert by["t3"].passed and by["t3"].message == "passes its visible test"
    assert by["t4"].message == "ValueError: first line …"
    assert by["w5"].passed is None and by["w5"].message == "not written yet"
    text = str(r)
    assert text.splitlines()[0].startswith("nb.ipynb: 1 of 4 tasks pass")
    assert "Traceback" not in text and "\x1b[" not in text and len(text.splitlines()) == 6
    assert "1 written answer graded by hand" in r.summary()
    assert "**✘" in r._repr_markdown_()


def test_an_endless_loop_is_stopped_and_reported(notebook):
    path = notebook([_test("while True:\n    pass", "t1"), _test("assert True", "t2")])
    r = check.check_notebook(path, timeout=3)
    assert [t.passed for t in r.tasks] == [False, True]
    assert r.tasks[0].message.startswith("TimeoutError: the cell ran longer than 3 s")


def test_a_notebook_that_checks_itself_does_not_recurse(notebook):
    path = notebook([nbformat.v4.new_code_cell("from mcsensors import check\nr = check.this_notebook()\n"
                                               "assert r is None"), _test("assert True", "t1")])
    r = check.check_notebook(path)
    assert r.ok and not r.notes, str(r)


def test_this_notebook_outside_jupyter_says_what_to_do(monkeypatch):
    monkeypatch.delenv("JPY_SESSION_NAME", raising=False)
    monkeypatch.delenv(check._GUARD, raising=False)
    with pytest.raises(RuntimeError, match="check_notebook"):
        check.this_notebook()


def test_the_check_button_runs_the_check_when_clicked(monkeypatch, tmp_path):
    for k in (check._GUARD, "NBGRADER_EXECUTION", "MCSENSORS_SANDBOXED"):
        monkeypatch.delenv(k, raising=False)
    calls = []
    result = check.CheckResult(tmp_path / "a.ipynb", [check.Task("Task 1", "t1", 2, True, "passes")])
    monkeypatch.setattr(check, "this_notebook", lambda **kw: calls.append(kw) or result)
    box = check.button(timeout=5)
    b, status = box.children[0].children
    assert calls == [] and "Ctrl+S" in status.value, "showing the button must not run the check"
    b.click()
    assert calls == [{"timeout": 5}] and status.value.startswith("✔ 检查完成 · checked at") and not b.disabled
    monkeypatch.setattr(check, "this_notebook", lambda **kw: (_ for _ in ()).throw(RuntimeError("no session")))
    b.click()
    assert status.value == "✘ RuntimeError: no session"


def test_the_check_button_is_absent_under_validate_and_grading(monkeypatch):
    for k in ("NBGRADER_EXECUTION", "MCSENSORS_SANDBOXED", check._GUARD):
        monkeypatch.setenv(k, "1")
        assert check.button() is None
        monkeypatch.delenv(k)


def test_missing_notebook_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        check.check_notebook(tmp_path / "nope.ipynb")


@pytest.mark.slow
def test_command_line_on_the_released_assignment(tmp_path):
    """The release: every task is unanswered, said in one line each, exit status 1."""
    nb = ROOT / "exercises" / "01_accelerometer" / "01_accelerometer.ipynb"
    out = subprocess.run([sys.executable, "-m", "mcsensors.check", str(nb)], capture_output=True, text=True,
                         cwd=tmp_path, timeout=600)
    assert out.returncode == 1, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("01_accelerometer.ipynb: 0 of 7 tasks pass their visible tests")
    assert sum("not answered yet" in line for line in lines) == 7
    assert "Traceback" not in out.stdout + out.stderr
    assert "without encryption" not in out.stderr
