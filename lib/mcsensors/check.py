"""Check an assignment while working on it: "k of n tasks pass", one readable line per task.

Runs the saved notebook from the top in a fresh kernel (as grading does, so hidden state of the
student's running kernel cannot make a test pass) and reads nbgrader's marks of the test cells
(``grade: true`` and ``points`` in the cell metadata). A test passes when its cell runs without an
error; a failing test is summarised by the last line of its traceback (``AssertionError: ...``) and,
for an assert without a message, the line that failed. The hidden tests are not in a student's
copy, so a pass here means the visible tests pass; grading checks more.

From a terminal, in the course's environment::

    python -m mcsensors.check work/exercises/01_accelerometer/01_accelerometer.ipynb

From a cell of the notebook itself (save it first: the check runs the saved file)::

    from mcsensors import check
    check.this_notebook()

Every assignment ends with ``check.button()``: a button that runs the same check when clicked, so
that "Run all" does not run the notebook a second time.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["CheckResult", "Task", "check_notebook", "this_notebook", "button", "main"]

#: Per-cell limit in seconds, the course's (nbgrader_config.py): an endless loop stops here.
TIMEOUT = 60
# Set in the kernel that runs a check, so a notebook calling this_notebook() does not check itself again.
_GUARD = "MCSENSORS_CHECK_RUNNING"
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


@dataclass
class Task:
    """One graded cell of the notebook.

    Attributes
    ----------
    name : str
        The task's heading (the markdown title above the cell), else its nbgrader id.
    grade_id : str
        nbgrader's id of the cell.
    points : float
        What the cell is worth.
    passed : bool or None
        True or False for a test cell; None for an answer graded by hand.
    message : str
        One line: why it failed, or what it means that it passed.
    """

    name: str
    grade_id: str
    points: float
    passed: bool | None
    message: str

    def line(self) -> str:
        mark = {True: "✔ pass", False: "✘ FAIL", None: "✎ by hand"}[self.passed]
        return f"{mark}  {self.name} [{_pts(self.points)}]: {self.message}"


@dataclass
class CheckResult:
    """The outcome of :func:`check_notebook`.

    Attributes
    ----------
    path : Path
        The notebook checked.
    tasks : list of Task
        Every graded cell, in notebook order.
    notes : list of str
        Problems outside the graded cells (a failing import, a kernel that died, a timeout).
    """

    path: Path
    tasks: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    @property
    def tests(self) -> list:
        """The automatically checked tasks."""
        return [t for t in self.tasks if t.passed is not None]

    @property
    def passed(self) -> int:
        """How many tests pass."""
        return sum(t.passed for t in self.tests)

    @property
    def total(self) -> int:
        return len(self.tests)

    @property
    def ok(self) -> bool:
        """True when every visible test passes."""
        return self.total > 0 and self.passed == self.total and not self.notes

    def summary(self) -> str:
        got = sum(t.points for t in self.tests if t.passed)
        out = (f"{self.passed} of {self.total} tasks pass their visible tests "
               f"({got:g} of {sum(t.points for t in self.tests):g} autograded points; "
               "grading adds hidden tests)")
        manual = [t for t in self.tasks if t.passed is None]
        if manual:
            out += f"; {len(manual)} written answer{'s' * (len(manual) > 1)} graded by hand"
        return out

    def __str__(self) -> str:
        lines = [f"{self.path.name}: {self.summary()}"]
        lines += ["  " + t.line() for t in self.tasks]
        lines += ["  ! " + n for n in self.notes]
        return "\n".join(lines)

    def _repr_markdown_(self) -> str:
        icon = "✔" if self.ok else "✘"
        rows = "\n".join(f"- {t.line()}" for t in self.tasks)
        notes = "".join(f"\n- **!** {n}" for n in self.notes)
        return f"**{icon} {self.summary()}**\n\n{rows}{notes}\n"


def _pts(x) -> str:
    x = float(x)
    return f"{x:g} point{'s' * (x != 1)}"


def _last_line(content: dict, source: str) -> str:
    """One readable line for a cell's error reply: the traceback's last line, and the failed line."""
    ename, evalue = content.get("ename", "Error"), (content.get("evalue") or "").strip()
    first = evalue.splitlines()[0] if evalue else ""
    if ename == "NotImplementedError":
        return "not answered yet (the cell still raises NotImplementedError: replace it with your code)"
    if first:
        return f"{ename}: {first}" + (" …" if len(evalue.splitlines()) > 1 else "")
    # An assert without a message: name the line that failed (IPython marks it with an arrow).
    for frame in reversed(content.get("traceback") or []):
        for line in _ANSI.sub("", frame).splitlines():
            m = re.match(r"\s*-+>\s*\d+\s+(.*)", line)
            if m:
                return f"{ename} at `{m.group(1).strip()}`"
    first_src = next((s for s in source.splitlines() if s.strip() and not s.lstrip().startswith("#")), "")
    return f"{ename} (in the cell starting `{first_src.strip()}`)"


def _heading(source: str) -> str | None:
    for line in source.splitlines():
        m = re.match(r"\s*#{1,6}\s+(.*)", line)
        if m:
            return re.sub(r"\s*\(\s*[\d.+ ]+points?\s*\)\s*$", "", m.group(1)).strip()
    return None


def check_notebook(path, *, timeout=TIMEOUT, kernel_name="python3") -> CheckResult:
    """Run a notebook from the top in a fresh kernel and summarise its graded cells.

    Parameters
    ----------
    path : path-like
        The notebook (``.ipynb``), run in its own folder.
    timeout : float
        Per-cell limit in seconds; a longer cell is interrupted and reported.
    kernel_name : str
        The Jupyter kernel to run it with.

    Returns
    -------
    CheckResult
        ``passed``, ``total``, ``tasks`` and ``notes``; ``print`` it for one line per task.

    Examples
    --------
    >>> import nbformat, tempfile, pathlib
    >>> nb = nbformat.v4.new_notebook()
    >>> def test(src, gid, points):
    ...     return nbformat.v4.new_code_cell(src, metadata={"nbgrader": {
    ...         "grade": True, "solution": False, "grade_id": gid, "points": points}})
    >>> nb.cells = [nbformat.v4.new_markdown_cell("## Task 1: add (1 point)"),
    ...             nbformat.v4.new_code_cell("def add(a, b):\\n    return a + b"),
    ...             test("assert add(1, 2) == 3", "t1", 1),
    ...             nbformat.v4.new_markdown_cell("## Task 2: halve (2 points)"),
    ...             nbformat.v4.new_code_cell("def half(x):\\n    return x // 2"),
    ...             test("assert half(3) == 1.5, 'half(3) should be 1.5'", "t2", 2)]
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "demo.ipynb"
    >>> nbformat.write(nb, path)
    >>> result = check_notebook(path)
    >>> result.passed, result.total
    (1, 2)
    >>> print(result)                                      # doctest: +NORMALIZE_WHITESPACE
    demo.ipynb: 1 of 2 tasks pass their visible tests (1 of 3 autograded points; grading adds hidden tests)
      ✔ pass  Task 1: add [1 point]: passes its visible test
      ✘ FAIL  Task 2: halve [2 points]: AssertionError: half(3) should be 1.5
    """
    import tempfile

    import nbformat
    import zmq
    from jupyter_client import AsyncKernelManager
    from nbclient import NotebookClient
    from nbclient.exceptions import DeadKernelError

    path = Path(path).resolve()
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: give the path of a notebook (.ipynb) to check")
    nb = nbformat.read(path, as_version=4)
    replies = {}

    def on_cell_executed(cell, cell_index, execute_reply, **_):
        replies[cell_index] = execute_reply.get("content", {}) if execute_reply else {}

    sockets = tempfile.TemporaryDirectory(prefix="mcs-check-")
    km = AsyncKernelManager(kernel_name=kernel_name)   # nbclient awaits it: a sync one cannot be interrupted
    if os.name != "nt" and zmq.has("ipc"):
        # Unix sockets in a private folder, as `python lab.py` starts kernels: nothing listens on
        # TCP, so the kernel has no "running over TCP without encryption" warning to print.
        km.transport, km.ip = "ipc", str(Path(sockets.name) / "k")
    client = NotebookClient(
        nb, km=km, timeout=timeout, kernel_name=kernel_name, allow_errors=True, interrupt_on_timeout=True,
        error_on_timeout={"ename": "TimeoutError", "evalue": f"the cell ran longer than {timeout:g} s "
                          "and was stopped (an endless loop, or a much too slow answer?)", "traceback": []},
        resources={"metadata": {"path": str(path.parent)}}, on_cell_executed=on_cell_executed)
    result = CheckResult(path)
    try:
        client.execute(env={**os.environ, _GUARD: "1"})
    except DeadKernelError:
        result.notes.append("the kernel died (out of memory, or the notebook exits Python): "
                            "the tasks after that point did not run")
    except Exception as e:  # a kernel that does not start, a broken notebook: say it in one line
        result.notes.append(f"the notebook could not be run: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}")
    finally:
        sockets.cleanup()

    heading, answer_error = None, None
    for i, cell in enumerate(nb.cells):
        meta = cell.metadata.get("nbgrader", {})
        if cell.cell_type == "markdown" and _heading(cell.source) and not meta.get("grade"):
            heading = _heading(cell.source)
        if cell.cell_type != "code" and not meta.get("grade"):
            continue
        reply = replies.get(i)
        failed = reply is not None and reply.get("status") == "error"
        if meta.get("grade") and meta.get("solution"):
            blank = cell.source.strip() in ("", "YOUR ANSWER HERE")
            result.tasks.append(Task(heading or meta.get("grade_id", f"cell {i + 1}"), meta.get("grade_id", ""),
                                     meta.get("points", 0), None,
                                     "not written yet" if blank else "a written answer, graded by hand"))
            continue
        if not meta.get("grade"):
            if failed:
                line = _last_line(reply, cell.source)
                if meta.get("solution"):
                    answer_error = line
                else:
                    result.notes.append(f"cell {i + 1} (not graded) fails: {line}")
            continue
        name = heading or meta.get("grade_id", f"cell {i + 1}")
        if reply is None:
            task = Task(name, meta.get("grade_id", ""), meta.get("points", 0), False, "did not run")
        elif failed:
            msg = _last_line(reply, cell.source)
            if answer_error and "NotImplementedError" in answer_error:
                msg = answer_error
            task = Task(name, meta.get("grade_id", ""), meta.get("points", 0), False, msg)
        else:
            task = Task(name, meta.get("grade_id", ""), meta.get("points", 0), True, "passes its visible test")
        result.tasks.append(task)
        answer_error = None
    return result


def this_notebook(**kwargs):
    """Check the notebook this is called from (its saved version), from one of its cells.

    Returns the :class:`CheckResult` (shown as a list in the notebook), or None inside a running
    check, where the cell calling it does nothing (a check does not check itself again).
    """
    if os.environ.get(_GUARD):
        return None
    if os.environ.get("NBGRADER_EXECUTION") or os.environ.get("MCSENSORS_SANDBOXED"):
        return None  # nbgrader's Validate or grading runs the notebook itself: a check inside it adds nothing
    session = os.environ.get("JPY_SESSION_NAME")
    if not session:
        raise RuntimeError("this_notebook() works in a notebook opened in JupyterLab; elsewhere call "
                           "check_notebook('path/to/notebook.ipynb')")
    path = Path(session)
    if not path.is_file():   # older servers give the path relative to the server's root
        path = Path.cwd() / path.name
    return check_notebook(path, **kwargs)


def _quiet() -> bool:
    """Inside a check, nbgrader's Validate or grading: they run the notebook themselves."""
    return any(os.environ.get(k) for k in (_GUARD, "NBGRADER_EXECUTION", "MCSENSORS_SANDBOXED"))


def button(**kwargs):
    """A "check my work" button for the end of an assignment.

    Running the cell only shows the button, so "Run all" does not run the notebook twice; a click
    runs :func:`this_notebook` (the saved notebook, from the top, in a fresh kernel) and shows its
    result under the button. Returns None (shows nothing) inside a check, Validate or grading.
    """
    if _quiet():
        return None
    import ipywidgets as w
    from IPython.display import display

    hint = "保存（Ctrl+S）后点击 · save (Ctrl+S), then click: the saved notebook runs from the top in a fresh kernel"
    b = w.Button(description="检查 · Check my work", icon="check", button_style="primary",
                 layout=w.Layout(width="max-content", min_width="max-content"))
    status = w.HTML(hint)
    out = w.Output()

    def run(_):
        b.disabled = True
        status.value = "正在检查… · checking: a fresh kernel runs the saved notebook (as long as Run all takes)…"
        out.clear_output()
        t0 = time.monotonic()
        try:
            r = this_notebook(**kwargs)
            with out:
                display(r)
            # the result itself is below; the status says when it was made, so an old result is not mistaken
            status.value = (f"{'✔' if r.ok else '✘'} 检查完成 · checked at {time.strftime('%H:%M:%S')} "
                            f"({time.monotonic() - t0:.0f} s); save and click again after a change") if r else hint
        except Exception as e:  # shown, not raised: a button's callback has nowhere else to report
            status.value = f"✘ {type(e).__name__}: {e}"
        finally:
            b.disabled = False

    b.on_click(run)
    return w.VBox([w.HBox([b, status]), out])


def main(argv=None) -> int:
    """``python -m mcsensors.check NOTEBOOK...``: exit status 0 when every visible test passes."""
    ap = argparse.ArgumentParser(prog="python -m mcsensors.check", description=__doc__.split("\n\n")[0])
    ap.add_argument("notebooks", nargs="+", type=Path, help="notebooks to check (.ipynb)")
    ap.add_argument("--timeout", type=float, default=TIMEOUT, help="per-cell limit in seconds (default %(default)s)")
    args = ap.parse_args(argv)
    status = 0
    for nb in args.notebooks:
        try:
            result = check_notebook(nb, timeout=args.timeout)
        except FileNotFoundError as e:
            print(e, file=sys.stderr)
            status = 2
            continue
        print(result)
        status = max(status, 0 if result.ok else 1)
    return status


if __name__ == "__main__":
    sys.exit(main())
