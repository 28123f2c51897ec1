"""Render every lecture figure to PNG and SVG and list them, with their cell and caption, in an HTML gallery.

    python tools/figures.py [OUTDIR] [--only 04 05 ...]      # or: make figures (OUTDIR=build/figures)

Each lecture runs headless in a kernel of its own, as a student's would, but with Matplotlib's inline
backend asked for PNG (at twice the screen resolution, for slides) and SVG of every figure a cell shows.
``OUTDIR/NN_name/cellK-J.png`` and ``.svg`` are figure J of the notebook's K-th code cell (counted from 1,
the ``In[K]`` of a fresh run); ``OUTDIR/index.html`` shows them all, each with its titles, the markdown
cell that reads it (the caption) and, folded, the code that draws it; a legend that covers data
(``mcsensors.plotting.legend_report``) is flagged in red there and in the summary line. The output is
not tracked (``build/`` is git-ignored).
"""

from __future__ import annotations

import argparse
import base64
import html
import json
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LECTURES = ROOT / "lectures"

# Run first, in the lecture's kernel, and not part of the notebook: both formats of every figure, and
# after every cell, before the inline backend shows and closes its figures, a line naming each legend
# that covers data (mcsensors.plotting.legend_report), for the gallery to flag.
_MARK = "@@mcsensors-legends@@ "
_SETUP = f"""\
%config InlineBackend.figure_formats = ['retina', 'svg']
%config InlineBackend.print_figure_kwargs = {{'bbox_inches': 'tight'}}
def _mcsensors_setup():
    import json
    import matplotlib.pyplot as plt
    from matplotlib_inline import backend_inline
    from mcsensors.plotting import legend_report
    plt.switch_backend("module://matplotlib_inline.backend_inline")   # registers its flush_figures now
    def legends():
        found = legend_report()
        if found:
            print({_MARK!r} + json.dumps(found))
    events = get_ipython().events
    try:                                       # ours before the backend's, which closes the figures
        events.unregister("post_execute", backend_inline.flush_figures)
    except ValueError:
        pass
    events.register("post_execute", legends)
    events.register("post_execute", backend_inline.flush_figures)
_mcsensors_setup()
del _mcsensors_setup
"""


@dataclass
class Figure:
    cell: int             # the code cell's number, from 1
    index: int            # the figure's number within the cell, from 1
    png: str              # paths relative to OUTDIR
    svg: str | None
    width: int | None = None   # display width (px): the PNG has twice as many pixels
    titles: list[str] = field(default_factory=list)


@dataclass
class Lecture:
    name: str
    title: str
    seconds: float
    cells: dict[int, dict] = field(default_factory=dict)   # cell number -> {"source", "caption", "figures"}
    errors: list[str] = field(default_factory=list)
    legends: dict[int, list[str]] = field(default_factory=dict)   # cell number -> legends that cover data


def _figure_titles(source: str) -> list[str]:
    """The literal strings of ``title=``, ``set_title(`` and ``suptitle(`` in a cell's code."""
    found = re.findall(r"""(?:set_title|suptitle|title\s*=)\s*\(?\s*f?(["'])(.+?)\1""", source)
    return [t.replace("\\n", " / ") for _, t in found]


def _markdown(text: str) -> str:
    try:
        import mistune
        return mistune.html(text)
    except ImportError:  # mistune comes with nbconvert; plain text if it ever does not
        return f"<pre>{html.escape(text)}</pre>"


def render(path: Path, outdir: Path, timeout: int = 300) -> Lecture:
    """Execute one notebook and write its figures to ``outdir/<notebook name>/``."""
    import nbformat
    from nbclient import NotebookClient
    from nbformat.v4 import new_code_cell

    nb = nbformat.read(path, as_version=4)
    title = next((line.lstrip("# ").strip() for c in nb.cells if c.cell_type == "markdown"
                  for line in c.source.splitlines() if line.startswith("# ")), path.stem)
    lecture = Lecture(path.stem, title, 0.0)
    numbered = [(k, c) for k, c in enumerate(nb.cells)]
    code_number = {}
    n = 0
    for i, c in numbered:
        if c.cell_type == "code":
            n += 1
            code_number[i] = n
    setup = new_code_cell(_SETUP)
    nb.cells.insert(0, setup)
    env = {**os.environ, "MPLBACKEND": "module://matplotlib_inline.backend_inline", "MCSENSORS_HEADLESS": "1"}
    old_env = dict(os.environ)
    os.environ.update(env)  # the kernel inherits the environment of this process
    t0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory() as scratch:   # whatever a lecture writes goes nowhere
            client = NotebookClient(nb, timeout=timeout, kernel_name="python3", allow_errors=True,
                                    resources={"metadata": {"path": scratch}})
            client.execute()
    finally:
        os.environ.clear()
        os.environ.update(old_env)
    lecture.seconds = time.perf_counter() - t0
    nb.cells.pop(0)

    folder = outdir / path.stem
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("cell*"):
        old.unlink()
    for i, c in enumerate(nb.cells):
        if c.cell_type != "code":
            continue
        k = code_number[i]
        for o in c.outputs:
            if o.output_type == "error":
                lecture.errors.append(f"In[{k}]: {o.ename}: {o.evalue}")
            if o.output_type == "stream":
                for line in o.text.splitlines():
                    if line.startswith(_MARK):
                        lecture.legends[k] = [
                            f"{kind} {r['legend']} covers data of '{r['axes'] or r['ylabel']}'"
                            for r in json.loads(line[len(_MARK):])
                            for kind in ["figure legend" if r["figure_legend"] else "legend"]]
        images = [o for o in c.outputs if o.output_type in ("display_data", "execute_result")
                  and "image/png" in o.get("data", {})]
        if not images:
            continue
        caption = next((m.source for m in nb.cells[i + 1:i + 2] if m.cell_type == "markdown"), "")
        figures = []
        for j, o in enumerate(images, start=1):
            stem = f"cell{k:02d}-{j}"
            (folder / f"{stem}.png").write_bytes(base64.b64decode(o.data["image/png"]))
            svg = o.data.get("image/svg+xml")
            if svg:
                (folder / f"{stem}.svg").write_text(svg if isinstance(svg, str) else "".join(svg))
            width = o.get("metadata", {}).get("image/png", {}).get("width")
            figures.append(Figure(k, j, f"{path.stem}/{stem}.png", f"{path.stem}/{stem}.svg" if svg else None, width))
        lecture.cells[k] = {"source": c.source, "caption": caption, "figures": figures,
                            "titles": _figure_titles(c.source), "id": c.get("id", "")}
    return lecture


_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #222; }
h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2.5em; }
.fig { border: 1px solid #ddd; border-radius: 6px; padding: 1em; margin: 1.5em 0; }
.fig img { max-width: 100%; height: auto; display: block; margin: .5em 0; }
.meta { color: #555; font-size: .9em; }
.caption { font-size: .92em; background: #fafafa; border-left: 3px solid #9ab; padding: .1em 1em; }
pre { background: #f4f4f4; padding: .8em; overflow-x: auto; font-size: .85em; }
.error { color: #b00; }
nav a { margin-right: 1em; }
"""


def write_html(lectures: list[Lecture], outdir: Path) -> Path:
    """``outdir/index.html``: every figure with its cell, caption and links to its PNG and SVG."""
    n_fig = sum(len(c["figures"]) for lec in lectures for c in lec.cells.values())
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>mcsensors figures</title>",
             f"<style>{_CSS}</style></head><body>",
             f"<h1>mcsensors lecture figures</h1><p class='meta'>{n_fig} figures from {len(lectures)} "
             f"lectures, rendered {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. "
             "Each figure: PNG (2× resolution) and SVG for slides, the cell that draws it, "
             "and the markdown cell after it.</p><nav>"]
    parts += [f"<a href='#lec-{lec.name}'>{html.escape(lec.name)}</a>" for lec in lectures]
    parts.append("</nav>")
    for lec in lectures:
        parts.append(f"<h2 id='lec-{lec.name}'>{html.escape(lec.name)}: {html.escape(lec.title)}</h2>")
        parts.append(f"<p class='meta'>executed in {lec.seconds:.1f} s, "
                     f"{sum(len(c['figures']) for c in lec.cells.values())} figures</p>")
        parts += [f"<p class='error'>{html.escape(e)}</p>" for e in lec.errors]
        for k, cell in sorted(lec.cells.items()):
            for f in cell["figures"]:
                anchor = f"fig-{lec.name}-{k}-{f.index}"
                links = f"<a href='{f.png}'>PNG</a>" + (f" · <a href='{f.svg}'>SVG</a>" if f.svg else "")
                titles = "; ".join(cell["titles"])
                size = f" width='{f.width}'" if f.width else ""
                parts.append(
                    f"<div class='fig' id='{anchor}'><div class='meta'><b>{html.escape(lec.name)} In[{k}]</b>"
                    f"{f' figure {f.index}' if len(cell['figures']) > 1 else ''} "
                    f"(cell id <code>{html.escape(cell['id'])}</code>) · {links}"
                    f"{' · ' + html.escape(titles) if titles else ''}</div>"
                    + "".join(f"<p class='error'>{html.escape(w)}</p>" for w in lec.legends.get(k, []))
                    + f"<img src='{f.png}'{size} alt='{html.escape(lec.name)} In[{k}]' loading='lazy'>"
                    + (f"<div class='caption'>{_markdown(cell['caption'])}</div>" if cell["caption"] else "")
                    + f"<details><summary>code of In[{k}]</summary><pre>{html.escape(cell['source'])}</pre>"
                    "</details></div>")
    parts.append("</body></html>")
    index = outdir / "index.html"
    index.write_text("\n".join(parts), encoding="utf-8")
    return index


def build(outdir: Path, only: list[str] | None = None, lectures_dir: Path = LECTURES) -> tuple[Path, list[Lecture]]:
    """Render the lectures (those whose name starts with one of ``only``, or all) and write the gallery."""
    paths = sorted(lectures_dir.glob("[0-9][0-9]_*.ipynb"))
    if only:
        paths = [p for p in paths if any(p.stem.startswith(o) for o in only)]
        if not paths:
            raise SystemExit(f"no lecture in {lectures_dir} starts with {' or '.join(only)}")
    outdir.mkdir(parents=True, exist_ok=True)
    done = []
    for p in paths:
        lec = render(p, outdir)
        n = sum(len(c["figures"]) for c in lec.cells.values())
        n_leg = sum(len(v) for v in lec.legends.values())
        print(f"{p.stem}: {n} figures in {lec.seconds:.1f} s" + (f", {len(lec.errors)} errors" if lec.errors else "")
              + (f", {n_leg} legends on data (cells {sorted(lec.legends)})" if n_leg else ""), flush=True)
        done.append(lec)
    return write_html(done, outdir), done


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outdir", nargs="?", default=str(ROOT / "build" / "figures"))
    ap.add_argument("--only", nargs="*", help="lectures whose name starts with these (e.g. 04 05)")
    args = ap.parse_args(argv)
    index, lectures = build(Path(args.outdir), args.only)
    print(f"gallery: {index}")
    return 1 if any(lec.errors for lec in lectures) else 0


if __name__ == "__main__":
    sys.exit(main())
