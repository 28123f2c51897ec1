"""Every lecture and solution notebook runs top to bottom, headless, from a temporary folder.

The lectures run with a legend check after each cell (legends.py): no legend of any figure covers data.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from .legends import legend_problems, with_legend_checks

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted([*ROOT.glob("lectures/*.ipynb"), *ROOT.glob("solutions/*/*.ipynb")])
CELL_TIMEOUT = 120  # seconds per cell


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[str(p.relative_to(ROOT)) for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path, monkeypatch):
    # Headless like CI and grading: widgets stay silent, figures go nowhere.
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("MCSENSORS_HEADLESS", "1")
    # An old spelling of the library (kept for one release with a "mcsensors: ... use ..." warning) is an
    # error here, so no notebook teaches a name that is about to go.
    monkeypatch.setenv("PYTHONWARNINGS", "error:mcsensors:DeprecationWarning")
    nb = nbformat.read(path, as_version=4)
    lecture = path.parent.name == "lectures"
    if lecture:   # one run for both: the execution and the legends of every figure
        nb, checks = with_legend_checks(nb)
    client = NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    if lecture:
        problems = legend_problems(nb, checks)
        assert not problems, f"{path.name}: legends on top of data:\n" + "\n".join(problems)
