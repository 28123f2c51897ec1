"""A student's work survives course updates (issue 17): JupyterLab serves the workspace, not the clone.

Open, edit, run and save a lecture and an assignment in the browser; the clone stays clean; the course
is updated upstream in both notebooks; `git pull` succeeds; the start's update step keeps the
student's edits and puts the new versions beside them, where the browser opens them.
"""

from __future__ import annotations

import datetime as dt
import os
import subprocess
import sys
import uuid

import nbformat
import pytest

from .conftest import LOG, git

pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.xdist_group("browser")]

LECTURE = "lectures/04_ultrasonic.ipynb"   # the one whose Validate used to save into the clone
ASSIGNMENT = "exercises/01_accelerometer/01_accelerometer.ipynb"


def _open(page, base, token, path):
    page.goto(f"{base}/lab/workspaces/{uuid.uuid4().hex}/tree/{path}?token={token}&reset")
    page.wait_for_selector(".jp-NotebookPanel", state="visible")
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=120_000)


def _edit_run_save(page, marker):
    """Add a code cell at the top that prints ``marker``, run it, save the notebook."""
    page.locator(".jp-NotebookPanel:visible .jp-Cell").first.click()
    page.keyboard.press("Escape")
    page.keyboard.press("a")                       # a new cell above the first one
    page.keyboard.press("Enter")
    page.keyboard.type(f"print('{marker}')")
    page.keyboard.press("Shift+Enter")
    # A notebook without a kernel (the overview) asks for one on the first run.
    select = page.locator(".jp-Dialog button", has_text="Select")
    try:
        select.wait_for(timeout=3000)
        select.click()
    except Exception:
        pass
    out = page.locator(".jp-OutputArea-output", has_text=marker).first
    try:
        out.wait_for(timeout=40_000)
    except Exception:
        # A kernel that has just started sometimes drops the first request (as in test_widgets): run
        # the cell again.
        page.locator(".jp-NotebookPanel:visible .jp-Cell").first.locator(".jp-InputArea-editor").click()
        page.keyboard.press("Shift+Enter")
        out.wait_for(timeout=120_000)
    page.keyboard.press("Control+s")
    page.wait_for_function("() => !document.querySelector('.jp-NotebookPanel:not(.lm-mod-hidden) "
                           ".jp-mod-dirty, .lm-TabBar-tab.jp-mod-current.jp-mod-dirty')", timeout=30_000)


def _printed(path, marker):
    nb = nbformat.read(path, as_version=4)
    return any(marker in "".join(o.get("text", "")) for c in nb.cells if c.cell_type == "code"
               for o in c.get("outputs", []))


def _update_upstream(upstream, rel, text):
    nb = nbformat.read(upstream / rel, as_version=4)
    nb.cells.insert(0, nbformat.v4.new_markdown_cell(text))   # on top: JupyterLab renders lazily
    nbformat.write(nb, upstream / rel)


def test_edits_survive_a_course_update(lab, course, page, tmp_path):
    base, token, ws = lab
    upstream, clone = course["upstream"], course["clone"]
    marks = {LECTURE: f"student-lecture-{uuid.uuid4().hex[:6]}", ASSIGNMENT: f"student-answer-{uuid.uuid4().hex[:6]}"}
    for rel, marker in marks.items():
        _open(page, base, token, rel)
        _edit_run_save(page, marker)
        page.screenshot(path=str(tmp_path / (rel.replace("/", "_") + "-edited.png")))
        assert _printed(ws / rel, marker), f"the saved {rel} in the workspace lacks the student's run"
    # The assignment checks itself with the button its last cell shows (mcsensors.check runs the saved
    # copy in a fresh kernel): running the cell only shows it, a click checks.
    page.keyboard.press("Escape")
    page.keyboard.press("b")
    page.keyboard.press("Enter")
    page.keyboard.type("from mcsensors import check; check.button()")
    page.keyboard.press("Shift+Enter")
    button = page.get_by_role("button", name="检查 · Check my work")
    button.wait_for(timeout=60_000)
    button.click()
    summary = page.locator(".jp-OutputArea-output", has_text="not answered yet").first
    summary.wait_for(timeout=300_000)
    assert "0 of 7 tasks pass their visible tests" in summary.inner_text(), summary.inner_text()
    assert "checked at" in page.locator(".widget-html", has_text="checked at").first.inner_text()
    page.screenshot(path=str(tmp_path / "check.png"))
    # Nothing a student did touched a tracked file: `git pull` can never abort.
    assert git("status", "--porcelain", cwd=clone) == ""
    # The course is updated in both notebooks, and the student pulls.
    update = f"Course update {uuid.uuid4().hex[:6]}"
    for rel in marks:
        _update_upstream(upstream, rel, update)
    git("commit", "-qam", "update the overview and assignment 1", cwd=upstream)
    git("pull", "-q", "--ff-only", cwd=clone)
    # The next start brings the update in (--update-only: the same step without starting JupyterLab).
    env = dict(os.environ, HOME=LOG["home"])    # the server's, where the notebooks get trusted
    out = subprocess.run([sys.executable, "-m", "mcsensors.lab", "--no-venv", "--update-only", "--course", str(clone)],
                         capture_output=True, text=True, check=True, timeout=300, env=env).stdout
    today = dt.date.today().isoformat()
    for rel, marker in marks.items():
        assert _printed(ws / rel, marker), f"the update lost the student's work in {rel}"
        stem, _, _ = rel.rpartition(".ipynb")
        new = f"{stem}.new-{today}.ipynb"
        assert update in (ws / new).read_text(encoding="utf-8"), f"{new} is not the new version"
        assert not _printed(ws / new, marker)
        assert rel in out and new in out, out
        assert new in (ws / "COURSE-UPDATES.md").read_text(encoding="utf-8")
    assert git("status", "--porcelain", cwd=clone) == ""
    # The student finds the new version in JupyterLab.
    new_lecture = LECTURE.replace(".ipynb", f".new-{today}.ipynb")
    _open(page, base, token, new_lecture)
    page.locator(".jp-RenderedMarkdown", has_text=update).first.wait_for(timeout=60_000)
    page.screenshot(path=str(tmp_path / "new-version.png"))
