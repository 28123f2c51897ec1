"""The lecture widgets in JupyterLab 4 / ipywidgets 8, as students meet them.

For each lecture notebook that shows a widget: run all cells in the browser, move a slider with the
keyboard, and check that what the widget shows (its text and its picture) changed. A screenshot of
each widget is saved in the test's temporary folder.
"""

from __future__ import annotations

import uuid

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.xdist_group("browser")]

WIDGET_NOTEBOOKS = {
    # notebook: a description shown on one of its sliders
    "lectures/07_gps.ipynb": "satellites",
    "lectures/08_camera.ipynb": "f",
}


def _run_all(page, base, token, path):
    # A workspace of its own, so the panels of an earlier test are not restored behind this one.
    page.goto(f"{base}/lab/workspaces/{uuid.uuid4().hex}/tree/{path}?token={token}&reset")
    page.wait_for_selector(".jp-NotebookPanel", state="visible")
    # Wait for the kernel, then run everything (a fresh kernel sometimes ignores the first request).
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=120_000)
    for attempt in range(2):
        # a kernel that died while a loaded machine ran the lecture leaves JupyterLab's "Select Kernel"
        # dialog over the page: accept it (a fresh kernel) and run again; the test still needs the widget
        dialog = page.locator("dialog.jp-Dialog")
        if dialog.count() and dialog.first.is_visible():
            print("accepted a JupyterLab dialog:", dialog.first.inner_text().replace("\n", " | "))
            dialog.first.locator(".jp-mod-accept").first.click()
            page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=120_000)
        page.locator(".jp-NotebookPanel:visible .jp-Notebook").first.click()
        page.keyboard.press("Escape")
        page.locator("#jp-MainMenu >> text=Run").first.click()
        page.locator(".lm-Menu-itemLabel", has_text="Run All Cells").first.click()
        try:
            page.wait_for_selector(".widget-slider", timeout=120_000)
            break
        except Exception:
            if attempt:
                raise
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=180_000)


def _widget_box(page, label):
    slider = page.locator(".widget-slider", has=page.locator(".widget-label", has_text=label)).first
    slider.scroll_into_view_if_needed()
    box = page.locator(".jp-OutputArea-output", has=slider).first
    return slider, box


def _snapshot(box):
    return {
        "text": box.inner_text(),
        "images": box.locator("img").evaluate_all("els => els.map(e => e.src.length + ':' + e.src.slice(-64))"),
    }


@pytest.mark.parametrize("path", sorted(WIDGET_NOTEBOOKS))
def test_widget_responds_to_its_slider(lab, page, path, tmp_path):
    base, token, root = lab
    if not (root / path).exists():
        pytest.fail(f"{path} is missing")
    _run_all(page, base, token, path)
    slider, box = _widget_box(page, WIDGET_NOTEBOOKS[path])
    page.wait_for_timeout(1000)
    before = _snapshot(box)
    assert before["images"], f"the widget in {path} shows no picture"
    box.screenshot(path=str(tmp_path / (path.replace("/", "_") + "-before.png")))
    handle = slider.locator(".noUi-handle, .ui-slider-handle, [role='slider']").first
    handle.focus()
    for _ in range(3):
        page.keyboard.press("ArrowRight")
    page.wait_for_function(
        "([el, before]) => el.innerText !== before", arg=[box.element_handle(), before["text"]], timeout=30_000)
    page.wait_for_timeout(1500)
    after = _snapshot(box)
    box.screenshot(path=str(tmp_path / (path.replace("/", "_") + "-after.png")))
    # At 1280 × 800 with the file browser open (the page's size): nothing of the widget hidden.
    assert page.locator(".jp-FileBrowser").first.is_visible(), "the file browser should be open"
    page.screenshot(path=str(tmp_path / (path.replace("/", "_") + "-page.png")))
    # Every value, label and box visible: what the browser shows at its centre is the element itself
    # (not the picture or the next column drawn over it), and nothing runs past the notebook cell.
    overlaps = box.evaluate("""box => {
        const bad = [];
        const cell = box.closest('.jp-Cell').getBoundingClientRect();
        for (const el of box.querySelectorAll('.widget-readout, .widget-label, .widget-checkbox, img')) {
            const a = el.getBoundingClientRect();
            if (a.width === 0 || a.bottom < 0 || a.top > window.innerHeight) continue;
            if (a.right > cell.right + 1) bad.push((el.innerText || el.tagName).trim() + ' runs past the cell');
            if (el.tagName === 'IMG') continue;
            const hit = document.elementFromPoint((a.left + a.right) / 2, (a.top + a.bottom) / 2);
            if (hit && !el.contains(hit) && !hit.contains(el)) bad.push((el.innerText || el.className).trim() + ' is covered');
        }
        return bad;
    }""")
    assert not overlaps, f"covered by the picture or cut off at 1280 × 800: {overlaps}"
    truncated = box.evaluate("""box => [...box.querySelectorAll('.widget-label, .widget-label-basic, label')]
        .filter(e => e.scrollWidth > e.clientWidth + 1).map(e => e.innerText)""")
    assert not truncated, f"truncated labels at 1280 × 800: {truncated}"
    assert after["text"] != before["text"], "the widget's text did not change"
    assert after["images"] != before["images"], "the widget's picture did not change"
    errors = page.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']")
    assert "Traceback" not in " ".join(errors.all_inner_texts())
