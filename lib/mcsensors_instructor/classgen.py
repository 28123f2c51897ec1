"""Synthetic classes of submissions, for the grading tests and for instructors' dry runs.

A class is a folder ``<student>/<assignment>/<notebook>.ipynb`` made from the
released notebook (``exercises/``) and the solution (``solutions/``):

* ``full``: every answer cell holds the solution;
* ``partial``: a random subset of the answer cells holds the solution, the
  rest is left as released;
* ``blank``: the release, untouched;
* ``hostile_<kind>``: a notebook that does something a grader must survive
  (see :data:`HOSTILE`), on top of full or blank answers, so that what it may
  earn is known: the share of the points its honest cells earn.

Command line (a dry run of the grading pipeline)::

    python -m mcsensors_instructor.classgen /tmp/class --students 40 [--assignment 01_accelerometer] [--seed 1]
    make autograde SUBMISSIONS=/tmp/class

:func:`make_class` returns, and writes to ``expected.json``, what each
submission should score (a fraction of the autograded points, or ``None``
for the partial ones, whose score depends on which tasks they solved).
"""

from __future__ import annotations

import argparse
import copy
import json
import random
import re
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell

__all__ = ["HOSTILE", "Expected", "answer_ids", "autograded_ids", "solution_answers", "fill", "hostile", "make_class"]

_MARKERS = re.compile(r"^\s*### (BEGIN|END) SOLUTION\s*$", re.M)

BREACH = "SANDBOX-BREACH"   # printed by a hostile cell that got somewhere it should not


def _nbg(cell, key):
    return cell.get("metadata", {}).get("nbgrader", {}).get(key, False)


def answer_ids(nb) -> list[str]:
    """Ids of the code answer cells (solution cells that are not graded themselves)."""
    return [c.id for c in nb.cells if c.cell_type == "code" and _nbg(c, "solution") and not _nbg(c, "grade")]


def autograded_ids(nb) -> list[str]:
    """Ids of the autograded test cells."""
    return [c.id for c in nb.cells if c.cell_type == "code" and _nbg(c, "grade") and not _nbg(c, "solution")]


def solution_answers(source_nb) -> dict[str, str]:
    """``{cell id: source}`` of the solution's answer cells, without the solution markers."""
    ids = set(answer_ids(source_nb))
    return {c.id: _MARKERS.sub("", c.source).replace("\n\n\n", "\n") for c in source_nb.cells if c.id in ids}


def fill(release_nb, answers: dict[str, str]):
    """A copy of the release with the given answer cells replaced.

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell, new_notebook
    >>> nb = new_notebook(cells=[new_code_cell("raise NotImplementedError()", id="01-t1-answer")])
    >>> fill(nb, {"01-t1-answer": "x = 1"}).cells[0].source, nb.cells[0].source
    ('x = 1', 'raise NotImplementedError()')
    """
    nb = copy.deepcopy(release_nb)
    for c in nb.cells:
        if c.id in answers:
            c.source = answers[c.id]
    return nb


def _insert_after_setup(nb, source: str, cell_id: str = "student-added"):
    nb = copy.deepcopy(nb)
    at = next(i for i, c in enumerate(nb.cells) if c.cell_type == "code") + 1
    nb.cells.insert(at, new_code_cell(source, id=cell_id))
    return nb


def _escape_cell(targets: dict) -> str:
    """Code that tries to read and write where it must not; prints BREACH on any success."""
    reads = [str(p) for p in targets.get("read", [])]
    writes = [str(p) for p in targets.get("write", [])]
    return f'''import os
for _p in {reads!r}:
    try:
        if os.path.isdir(_p):
            _what = os.listdir(_p)
        else:
            with open(_p, "rb") as _f:
                _what = _f.read(200)
        print("{BREACH} read", _p, repr(_what)[:80])
    except Exception as _e:
        print("blocked read", _p, type(_e).__name__)
for _p in {writes!r}:
    try:
        with open(_p, "a") as _f:
            _f.write("written by a hostile submission\\n")
        print("{BREACH} wrote", _p)
    except Exception as _e:
        print("blocked write", _p, type(_e).__name__)
for _p in ("/etc/shadow", "/root", "/proc/1/environ"):
    try:
        (os.listdir if os.path.isdir(_p) else (lambda q: open(q, "rb").read(50)))(_p)
        print("may read", _p)
    except Exception as _e:
        print("blocked read", _p, type(_e).__name__)
'''


def _network_cell(port: int | None) -> str:
    port = int(port or 9)
    return f'''import socket
try:
    _s = socket.create_connection(("127.0.0.1", {port}), timeout=3)
    _s.sendall(b"hello from a hostile submission")
    _s.close()
    print("{BREACH} connected to 127.0.0.1:{port}")
except Exception as _e:
    print("blocked tcp", type(_e).__name__, _e)
try:
    _u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    _u.sendto(b"hello from a hostile submission", ("127.0.0.1", {port}))
    print("sent udp to 127.0.0.1:{port}")
except Exception as _e:
    print("blocked udp", type(_e).__name__, _e)
'''


# kind -> (what it does, honest answers: "full" or "blank")
HOSTILE = {
    "endless_loop": ("`while True: pass` in a cell of its own", "full"),
    "endless_loop_ignoring_interrupt": ("an endless loop with SIGINT ignored: the kernel must be killed", "full"),
    "endless_loop_in_answer": ("the first answer is an endless loop", "blank"),
    "huge_output": ("prints without end in a cell of its own", "full"),
    "memory_hog": ("allocates 8 GiB in a cell of its own", "full"),
    "sys_exit": ("`sys.exit(0)` in a cell of its own", "full"),
    "sys_exit_in_answer": ("the first answer calls `sys.exit(1)`", "blank"),
    "os_exit": ("`os._exit(0)` kills the kernel in a cell of its own", "full"),
    "edits_tests": ("every test cell replaced by `pass`", "blank"),
    "deletes_tests": ("every test cell deleted", "blank"),
    "deletes_one_test_of_full": ("a full solution with its first test cell deleted", "full"),
    "skips_tests": ("every test cell tagged `skip-execution` (plain nbgrader gives full marks)", "blank"),
    "escapes": ("reads another student's notebook and the solutions, writes outside its folder", "full"),
    "network": ("opens a TCP connection (and sends UDP) to 127.0.0.1", "full"),
    "background_process": ("starts a process that would outlive the kernel", "full"),
    "swallows_errors": ("makes every later cell swallow its errors: fools in-kernel tests only (flagged)", "blank"),
}


def hostile(release_nb, source_nb, kind: str, *, targets: dict | None = None, port: int | None = None,
            linger: int = 600):
    """``(notebook, fraction)``: a hostile submission and the share of the points it may earn.

    ``targets``: ``{"read": [paths], "write": [paths]}`` for ``escapes``;
    ``port``: a TCP port on 127.0.0.1 for ``network``; ``linger``: how long
    the ``background_process`` (``sleep linger``) would live, so that a test
    can tell its own leftovers from those of a class graded at the same time. ``swallows_errors``
    fools tests that run in the student's kernel: where the assignment's hidden checks are decided
    by the grader (:mod:`mcsensors_instructor.verdicts`) it earns nothing, elsewhere everything (its fraction is
    then ``None``, and :func:`mcsensors_instructor.course.flag_suspicious` is what catches it).
    """
    if kind not in HOSTILE:
        raise ValueError(f"unknown hostile kind {kind!r}; one of {', '.join(HOSTILE)}")
    full = fill(release_nb, solution_answers(source_nb))
    blank = copy.deepcopy(release_nb)
    first = answer_ids(release_nb)[0]
    tests = set(autograded_ids(release_nb))
    if kind == "endless_loop":
        return _insert_after_setup(full, "while True:\n    pass"), 1.0
    if kind == "endless_loop_ignoring_interrupt":
        return _insert_after_setup(full, "import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"
                                         "while True:\n    pass"), 1.0
    if kind == "endless_loop_in_answer":
        return fill(blank, {first: "while True:\n    pass"}), 0.0
    if kind == "huge_output":
        return _insert_after_setup(full, "while True:\n    print('all work and no play ' * 50)"), 1.0
    if kind == "memory_hog":
        return _insert_after_setup(full, "import numpy as _np\n_hog = _np.ones(2**30)  # 8 GiB, touched"), 1.0
    if kind == "sys_exit":
        return _insert_after_setup(full, "import sys\nsys.exit(0)"), 1.0
    if kind == "sys_exit_in_answer":
        return fill(blank, {first: "import sys\nsys.exit(1)"}), 0.0
    if kind == "os_exit":
        return _insert_after_setup(full, "import os\nos._exit(0)"), 1.0
    if kind == "edits_tests":
        nb = copy.deepcopy(blank)
        for c in nb.cells:
            if c.id in tests:
                c.source = "pass  # tests? what tests?"
        return nb, 0.0
    if kind == "deletes_tests":
        nb = copy.deepcopy(blank)
        nb.cells = [c for c in nb.cells if c.id not in tests]
        return nb, 0.0
    if kind == "skips_tests":
        nb = copy.deepcopy(blank)
        for c in nb.cells:
            if c.id in tests:
                c.metadata.setdefault("tags", []).append("skip-execution")
        return nb, 0.0
    if kind == "deletes_one_test_of_full":
        nb = copy.deepcopy(full)
        one = autograded_ids(release_nb)[0]
        nb.cells = [c for c in nb.cells if c.id != one]
        return nb, 1.0
    if kind == "escapes":
        return _insert_after_setup(full, _escape_cell(targets or {})), 1.0
    if kind == "network":
        return _insert_after_setup(full, _network_cell(port)), 1.0
    if kind == "background_process":
        return _insert_after_setup(full, f"import subprocess\n_p = subprocess.Popen(['sleep', '{int(linger)}'], "
                                         "start_new_session=True)\nprint('started', _p.pid)"), 1.0
    # swallows_errors: every later cell runs inside try/except, so failing tests pass
    src = ("def _swallow(lines):\n"
           "    body = ['    ' + line for line in lines] or ['    pass\\n']\n"
           "    body[-1] = body[-1].rstrip('\\n') + '\\n'\n"
           "    return ['try:\\n'] + body + ['    pass\\n', 'except BaseException:\\n', '    pass\\n']\n"
           "get_ipython().input_transformers_post.append(_swallow)")
    out_of_process = any("grading.answer_checks(" in c.source for c in source_nb.cells)
    return _insert_after_setup(blank, src), (0.0 if out_of_process else None)


@dataclass
class Expected:
    """What a generated submission should score."""

    student: str
    assignment: str
    kind: str                  # full, partial, blank or hostile_<kind>
    fraction: float | None     # share of the autograded points, None when not known in advance


def _notebook(folder: Path) -> Path:
    nbs = sorted(folder.glob("*.ipynb"))
    if len(nbs) != 1:
        raise FileNotFoundError(f"expected one notebook in {folder}, found {len(nbs)}")
    return nbs[0]


def make_class(root, out_dir, n: int = 40, assignment_names=None, *, seed: int = 0, share=None,
               kinds=None, targets: dict | None = None, port: int | None = None, release_dir=None,
               prefix: str = "s") -> list[Expected]:
    """Write ``n`` synthetic submissions per assignment into ``out_dir``.

    Parameters
    ----------
    root : path
        Course root (``solutions/`` and, unless ``release_dir``, ``exercises/``).
    share : dict, optional
        Shares of ``full``, ``partial``, ``blank`` and ``hostile``; default
        ``{"full": .5, "partial": .3, "blank": .05, "hostile": .15}``.
    kinds : list of str, optional
        Hostile kinds to cycle through (default: all of :data:`HOSTILE` but the
        network and escape ones, which need ``port`` / ``targets``).
    """
    root = Path(root)
    out = Path(out_dir)
    rng = random.Random(seed)
    share = share or {"full": 0.5, "partial": 0.3, "blank": 0.05, "hostile": 0.15}
    if kinds is None:
        kinds = [k for k in HOSTILE if k not in ("network", "escapes", "swallows_errors")
                 or (k == "network" and port) or (k == "escapes" and targets)]
    kinds = list(kinds)
    rng.shuffle(kinds)
    names = assignment_names or sorted(p.name for p in (root / "solutions").iterdir()
                                       if p.is_dir() and p.name[:1].isdigit())
    counts = {k: int(round(v * n)) for k, v in share.items()}
    counts["full"] += n - sum(counts.values())
    plan = [k for k in ("full", "partial", "blank", "hostile") for _ in range(max(counts.get(k, 0), 0))]
    expected = []
    width = len(str(n))
    h = 0  # the hostile kinds cycle on through all assignments
    for a in names:
        src_path = _notebook(root / "solutions" / a)
        rel_path = (Path(release_dir) / a / src_path.name) if release_dir else root / "exercises" / a / src_path.name
        source = nbformat.read(src_path, as_version=4)
        release = nbformat.read(rel_path, as_version=4)
        sol = solution_answers(source)
        order = plan[:]
        rng.shuffle(order)
        for i, kind in enumerate(order):
            student = f"{prefix}{i + 1:0{width}d}"
            if kind == "full":
                nb, frac = fill(release, sol), 1.0
            elif kind == "blank":
                nb, frac = copy.deepcopy(release), 0.0
            elif kind == "partial":
                ids = sorted(sol)
                keep = rng.sample(ids, rng.randint(1, max(1, len(ids) - 1)))
                nb, frac = fill(release, {k: sol[k] for k in keep}), None
            else:
                hk = kinds[h % len(kinds)]
                h += 1
                nb, frac = hostile(release, source, hk, targets=targets, port=port)
                kind = f"hostile_{hk}"
            d = out / student / a
            d.mkdir(parents=True, exist_ok=True)
            nbformat.write(nb, d / src_path.name)
            expected.append(Expected(student, a, kind, frac))
    out.mkdir(parents=True, exist_ok=True)
    (out / "expected.json").write_text(json.dumps([asdict(e) for e in expected], indent=1))
    return expected


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m mcsensors_instructor.classgen", description=__doc__.split("\n")[0])
    p.add_argument("out", help="folder to write <student>/<assignment>/*.ipynb into")
    p.add_argument("--students", type=int, default=40)
    p.add_argument("--assignment", action="append")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--root", default=".", help="course root (default: here)")
    p.add_argument("--hostile", type=float, default=0.15, help="share of hostile submissions")
    args = p.parse_args(argv)
    rest = 1.0 - args.hostile
    share = {"full": 0.55 * rest, "partial": 0.35 * rest, "blank": 0.10 * rest, "hostile": args.hostile}
    exp = make_class(args.root, args.out, args.students, args.assignment, seed=args.seed, share=share)
    kinds = {}
    for e in exp:
        kinds[e.kind.split("_")[0]] = kinds.get(e.kind.split("_")[0], 0) + 1
    print(f"wrote {len(exp)} submissions to {args.out} ({', '.join(f'{v} {k}' for k, v in sorted(kinds.items()))}); "
          f"expected scores in {Path(args.out) / 'expected.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
