"""The legend check that test_execute.py runs after each lecture cell finds a legend over data."""

from __future__ import annotations

import nbformat
import pytest
from nbclient import NotebookClient
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from .legends import legend_problems, with_legend_checks

BAD = """\
import numpy as np
import matplotlib.pyplot as plt
t = np.linspace(0, 10, 200)
fig, ax = plt.subplots()
ax.plot(t, np.full_like(t, 0.5), label="level")
ax.set(ylim=(0, 1), title="a legend on the line")
ax.legend(loc="center left")
"""

GOOD = """\
from mcsensors import plotting
fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3))
a.plot(t, np.sin(t), label="sine")
a.set_title("outside, beside")
plotting.legend_outside(a)
b.plot(t, np.cos(t))
b.set_title("no legend")
fig.tight_layout()
"""

# A figure legend at the centre of a two-panel figure lands on the left panel's curve.
FIG_LEGEND = """\
fig, (a, b) = plt.subplots(1, 2)
a.plot(t, np.full_like(t, 0.5), label="flat")
a.set(ylim=(0, 1), ylabel="level (m)")
fig.suptitle("two panels")
b.plot(t, t)
fig.legend(loc="center left", bbox_to_anchor=(0.12, 0.5))
"""


@pytest.mark.slow
def test_legend_check_reports_cell_and_axes_of_a_legend_over_data(tmp_path, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = new_notebook(cells=[new_markdown_cell("# test"), new_code_cell(BAD), new_code_cell(GOOD),
                             new_code_cell("print('no figure')"), new_code_cell(FIG_LEGEND)])
    run, checks = with_legend_checks(nb)
    assert len(run.cells) == 2 * len(nb.cells) - 1 and len(nb.cells) == 5   # the original is untouched
    NotebookClient(run, timeout=120, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    problems = legend_problems(run, checks)
    assert len(problems) == 2, problems
    assert problems[0].startswith("cell 1 (In[1]), axes 'a legend on the line': legend ['level']")
    assert problems[1].startswith("cell 4 (In[4]), axes 'level (m)' of 'two panels': figure legend ['flat']")
    # figures are closed after each check, as Jupyter's inline backend does: each is checked once
    assert not any("In[2]" in p or "In[3]" in p for p in problems)


def test_legend_problems_notices_a_check_that_did_not_run():
    nb = new_notebook(cells=[new_code_cell("x = 1")])
    run, checks = with_legend_checks(nb)
    (problem,) = legend_problems(run, checks)          # never executed: no output at all
    assert "printed nothing" in problem
