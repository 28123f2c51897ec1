"""A check run inside a lecture's kernel after each of its code cells: no legend covers data.

``with_legend_checks(nb)`` returns a copy of the notebook with a check cell after every code cell. The
check walks every open figure (the axes' legends and the figure's own), reports each legend that covers
data of one of the figure's axes (:func:`mcsensors.plotting.legend_report`) on one marked output line,
then closes the figures as Jupyter's inline backend does at the end of a cell, so each figure is checked
once, in the state a student sees. ``legend_problems(nb, cells)`` reads those lines back after execution.
The notebook execution test (test_execute.py) runs the lectures this way, so they execute only once.
"""

from __future__ import annotations

import json

import nbformat

MARK = "@@mcsensors-legend-check@@ "

CHECK_SOURCE = f'''\
def _mcsensors_legend_check():
    import json, sys
    found = []
    if "matplotlib.pyplot" in sys.modules:     # no pyplot, no figures
        import matplotlib.pyplot as plt
        from mcsensors.plotting import legend_report
        found = legend_report()
        plt.close("all")
    print({MARK!r} + json.dumps(found))
_mcsensors_legend_check()
del _mcsensors_legend_check
'''


def with_legend_checks(nb):
    """A copy of ``nb`` with a check cell after every code cell, and where each check belongs.

    Returns
    -------
    (NotebookNode, dict)
        The notebook to execute and ``{index of the check cell: (index of the checked cell in nb,
        its number among the code cells from 1, i.e. In[k] of a fresh run)}``.
    """
    out = nbformat.from_dict(json.loads(json.dumps(nb)))   # deep copy: the original stays as read
    cells, checks, k = [], {}, 0
    for i, cell in enumerate(out.cells):
        cells.append(cell)
        if cell.cell_type == "code":
            k += 1
            check = nbformat.v4.new_code_cell(CHECK_SOURCE)
            check.id = f"legend-check-{i}"
            checks[len(cells)] = (i, k)
            cells.append(check)
    out.cells = cells
    return out, checks


def legend_problems(executed, checks):
    """One line per legend that covers data: notebook cell, In[k], axes title, the legend's first entries."""
    problems = []
    for index, (i, k) in checks.items():
        outputs = executed.cells[index].get("outputs", [])
        text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
        lines = [ln for ln in text.splitlines() if ln.startswith(MARK)]
        if not lines:
            problems.append(f"cell {i} (In[{k}]): the legend check printed nothing: {outputs}")
            continue
        for f in json.loads(lines[-1][len(MARK):]):
            # untitled panels of a titled figure: the figure's title and the panel's y label
            where = f"'{f['axes']}'" if f["axes"] else (
                f"'{f['ylabel']}' of '{f['suptitle'] or 'figure ' + str(f['figure'])}'")
            kind = "figure legend" if f["figure_legend"] else "legend"
            problems.append(f"cell {i} (In[{k}]), axes {where}: {kind} {f['legend']} covers data")
    return problems
