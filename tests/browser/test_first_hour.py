"""A new student's first minutes: JupyterLab opens on the overview, and it is made for students."""

from __future__ import annotations

import re
import uuid
from pathlib import Path
from urllib.parse import unquote, urlparse

import nbformat
import pytest

pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.xdist_group("browser")]


def _open(page, base, token, path):
    page.goto(f"{base}/lab/workspaces/{uuid.uuid4().hex}/tree/{path}?token={token}&reset")
    page.wait_for_selector(".jp-NotebookPanel", state="visible")
    # Let the kernel finish starting: a tab closed while its kernel's websocket is still being set up
    # makes jupyter_server log a traceback (its select_subprotocol after on_close), which is not the
    # student's first hour.
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=120_000)


def test_overview_renders_and_its_links_resolve(lab, page, tmp_path):
    base, token, root = lab
    _open(page, base, token, "lectures/00_overview.ipynb")
    h1 = page.locator(".jp-RenderedMarkdown h1").first
    h1.wait_for()
    assert "传感器的校正及测量模型" in h1.inner_text()
    assert "Sensor calibration" in h1.inner_text()
    page.screenshot(path=str(tmp_path / "overview.png"))
    # JupyterLab renders long notebooks lazily, so read the links from the notebook itself.
    nb = nbformat.read(root / "lectures" / "00_overview.ipynb", as_version=4)
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    local = [h for h in re.findall(r"\]\(([^)\s]+)\)", text) if not re.match(r"^[a-z]+:", h) and not h.startswith("#")]
    assert local, "the overview links no notebook"
    for h in local:
        target = (root / "lectures" / unquote(urlparse(h).path)).resolve()
        assert target.exists(), f"the overview links {h}, which does not exist"
    # every lecture notebook and assignment in the repository is linked from the overview
    linked = {Path(unquote(urlparse(h).path)).name for h in local}
    present = [p.name for p in sorted((root / "lectures").glob("[0-9][0-9]_*.ipynb")) if p.name != "00_overview.ipynb"]
    present += [p.name for p in sorted((root / "exercises").glob("*/*.ipynb"))]
    missing = [n for n in present if n not in linked]
    assert not missing, f"the overview does not link {missing}"


def test_student_view_hides_instructor_tools(lab, page, tmp_path):
    base, token, root = lab
    nb = next(iter(sorted((root / "exercises").glob("*/*.ipynb"))))
    _open(page, base, token, str(nb.relative_to(root)))
    page.wait_for_timeout(2000)
    text = page.locator("body").inner_text()
    assert "Formgrader" not in text
    assert "Create Assignment" not in text
    # students keep validation
    assert page.locator("button:has-text('Validate'), .validate-button, [data-command*='validate']").count() > 0
    # no first-run news prompt
    assert "Jupyter news" not in text
    # the formgrader server extension is off for students
    resp = page.request.get(f"{base}/formgrader?token={token}")
    assert resp.status == 404
    # and so is the assignment list (it needs nbgrader's exchange, which only JupyterHub has): no
    # "Error fetching courses!", no exchange traceback in the log (checked after every browser test)
    assert "Assignment List" not in text
    page.locator("#jp-MainMenu").get_by_text("Nbgrader", exact=True).first.click() if page.locator(
        "#jp-MainMenu").get_by_text("Nbgrader", exact=True).count() else None
    page.wait_for_timeout(500)
    page.screenshot(path=str(tmp_path / "nbgrader-menu.png"))
    assert "Assignment List" not in page.locator("body").inner_text()
    page.keyboard.press("Escape")
    for url in ("assignments", "courses"):
        assert page.request.get(f"{base}/{url}?course_id=mcsensors&token={token}").status == 404, url
