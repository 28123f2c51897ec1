"""Instructor tooling: release, autograde and feedback with nbgrader, from the course root.

Used by ``make exercises``, ``make autograde SUBMISSIONS=<dir>`` and
``make feedback``, and by the grading tests, which run the very same code in a
throwaway course. Every nbgrader command runs with the course root as its
working directory (elsewhere nbgrader silently ignores ``nbgrader_config.py``).

Autograding a class runs in two phases:

1. **Execute, in parallel.** The submissions are split into small batches;
   ``jobs`` workers (default: all cores) each run ``nbgrader autograde`` on one
   batch at a time, in a private copy of the gradebook and a private output
   folder, with every kernel in the sandbox of :mod:`mcsensors_instructor.sandbox`. A
   progress line counts the notebooks as they finish.
2. **Record, serially.** One ``nbgrader autograde`` per assignment, in the
   course root, reads the executed notebooks with execution switched off and
   writes the grades into ``gradebook.db`` and the notebooks into
   ``autograded/``. Only nbgrader itself writes the gradebook, one process at a
   time, so the grades are exactly those of a serial run, and a grader's manual
   scores are kept (nbgrader never overwrites them; it flags the cell for
   review instead).

Command line::

    python -m mcsensors_instructor.course autograde SUBMISSIONS [--assignment A ...] [--csv grades.csv]
                                         [--jobs N] [--sandbox auto|require|off] [--timeout S]
    python -m mcsensors_instructor.course feedback [--assignment A ...] [--csv grades.csv]
    python -m mcsensors_instructor.course report [--csv grades.csv] [--submissions DIR]
    python -m mcsensors_instructor.course dryrun [--students 40] [--assignment A ...] [--jobs N] [--serial]
    python -m mcsensors_instructor.course release [--assignment A ...]
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import queue
import re
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Score", "GradingRun", "assignments", "release", "autograde", "scores", "export_grades",
           "feedback", "summarise", "flag_suspicious", "report", "dry_run", "CourseError"]


class CourseError(RuntimeError):
    """Something about the course folder or the submissions is not as nbgrader needs it."""


def _root(root) -> Path:
    root = Path(root).resolve()
    if not (root / "nbgrader_config.py").is_file():
        raise CourseError(
            f"{root} has no nbgrader_config.py: run this from the course root (the repository folder)"
        )
    return root


def assignments(root=".") -> list[str]:
    """Names of the assignments in ``solutions/`` (folders starting with a digit)."""
    src = _root(root) / "solutions"
    return sorted(p.name for p in src.iterdir() if p.is_dir() and p.name[:1].isdigit())


def _env() -> dict:
    env = dict(os.environ)
    bindir = str(Path(sys.executable).parent)
    env["PATH"] = bindir + os.pathsep + env.get("PATH", "")
    return env


def _nbgrader_cmd(*args: str) -> list[str]:
    return [str(Path(sys.executable).parent / "nbgrader"), *args]


def nbgrader(root, *args: str, timeout: float | None = None, check: bool = True) -> subprocess.CompletedProcess:
    """Run ``nbgrader *args`` in the course root with this interpreter's environment."""
    root = _root(root)
    proc = subprocess.run(_nbgrader_cmd(*args), cwd=root, env=_env(), capture_output=True, text=True,
                          timeout=timeout)
    if check and proc.returncode != 0:
        raise CourseError(f"`nbgrader {' '.join(args)}` failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def release(root=".", assignment_names=None, release_dir=None) -> list[Path]:
    """Generate the student version of each assignment (``exercises/`` by default).

    Also records the assignment's graded cells in the gradebook, which
    autograding needs. ``release_dir`` sends the release elsewhere (the tests
    compare such a fresh release with the committed one).
    """
    root = _root(root)
    names = assignment_names or assignments(root)
    extra = [f"--CourseDirectory.release_directory={Path(release_dir).resolve()}"] if release_dir else []
    for a in names:
        nbgrader(root, "generate_assignment", a, "--force", "--log-level=WARN", *extra)
    base = Path(release_dir).resolve() if release_dir else root / "exercises"
    return [base / a for a in names]


def _find_submissions(submissions: Path, known: list[str]) -> dict[str, list[str]]:
    """``{assignment: [students]}`` for a folder laid out ``<student>/<assignment>/*.ipynb``."""
    if not submissions.is_dir():
        raise CourseError(f"submissions folder {submissions} does not exist")
    found: dict[str, list[str]] = {}
    unknown = set()
    for student in sorted(p for p in submissions.iterdir() if p.is_dir() and not p.name.startswith(".")):
        for adir in sorted(p for p in student.iterdir() if p.is_dir()):
            if not any(adir.glob("*.ipynb")):
                continue
            if adir.name not in known:
                unknown.add(adir.name)
                continue
            found.setdefault(adir.name, []).append(student.name)
    if unknown:
        print(f"skipping unknown assignment folder(s): {', '.join(sorted(unknown))} "
              f"(known: {', '.join(known)})", file=sys.stderr)
    if not found:
        raise CourseError(
            f"no submissions found in {submissions}: expected <student>/<assignment>/*.ipynb "
            f"with assignment one of {', '.join(known)}"
        )
    return found


@dataclass
class Score:
    """Autograded result of one student's assignment."""

    student: str
    assignment: str
    code_score: float
    max_code_score: float
    needs_manual_grade: bool


@dataclass
class GradingRun:
    """What :func:`autograde` did, besides the scores (``autograde(..., run=GradingRun())``)."""

    jobs: int = 0
    sandbox: str = ""
    submissions: int = 0
    executed_seconds: float = 0.0   # phase 1: execution, in parallel
    recorded_seconds: float = 0.0   # phase 2: writing the gradebook
    failed: list = field(default_factory=list)   # (student, assignment, reason)
    log: str = ""


# ---- progress ---------------------------------------------------------------------------------

class _Progress:
    """``[#####-----]  12/40  30%  0:42 elapsed, ~1:38 left``: in place on a terminal, else every 10 %."""

    def __init__(self, total: int, say=print, live: bool = False, width: int = 28):
        self.total, self.say, self.live, self.width = total, say, live, width
        self.done = self.failed = 0
        self.t0 = time.monotonic()
        self._step = -1
        self._lock = threading.Lock()

    def _line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * round(frac * self.width) + "-" * (self.width - round(frac * self.width))
        el = time.monotonic() - self.t0
        left = f", ~{_mmss(el / frac - el)} left" if 0 < frac < 1 else ""
        fail = f", {self.failed} failed" if self.failed else ""
        return f"[{bar}] {self.done:4d}/{self.total}  {100 * frac:3.0f}%  {_mmss(el)} elapsed{left}{fail}"

    def advance(self, n: int = 1, failed: int = 0) -> None:
        with self._lock:
            self.done = min(self.total, self.done + n)
            self.failed += failed
            if self.live:
                sys.stderr.write("\r" + self._line())
                sys.stderr.flush()
            else:
                step = int(10 * self.done / max(self.total, 1))
                if step != self._step:
                    self._step = step
                    self.say(self._line())

    def close(self) -> None:
        if self.live:
            sys.stderr.write("\r" + self._line() + "\n")
            sys.stderr.flush()


def _mmss(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 60}:{seconds % 60:02d}"


# ---- autograde --------------------------------------------------------------------------------

def _default_jobs() -> int:
    """All cores; ``MCSENSORS_JOBS`` overrides; under pytest-xdist, a worker's share of them."""
    if os.environ.get("MCSENSORS_JOBS"):
        return max(1, int(os.environ["MCSENSORS_JOBS"]))
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT") or 1)
    return max(1, cores // max(workers, 1))


def _autograde_preprocessors() -> list[str]:
    """nbgrader's autograding preprocessors, with ``Execute`` replaced by the sandboxed one."""
    from nbgrader.converters import Autograde
    from nbgrader.preprocessors import Execute

    out = []
    for pp in Autograde.class_traits()["autograde_preprocessors"].default():
        if isinstance(pp, type) and issubclass(pp, Execute):
            out.append("mcsensors_instructor.sandbox.SandboxedExecute")
        else:
            out.append(pp if isinstance(pp, str) else f"{pp.__module__}.{pp.__name__}")
    return out


def _copy_db(src: Path, dest: Path) -> None:
    if not src.exists():
        return
    with sqlite3.connect(src) as a, sqlite3.connect(dest) as b:
        a.backup(b)
    a.close()
    b.close()


def _batches(found: dict[str, list[str]], jobs: int) -> list[tuple[str, list[str]]]:
    """Submissions in batches of one assignment: about three per worker (so that a slow batch does
    not keep the others waiting), at most 8 (each costs about 3 s to start nbgrader); one worker
    gets one batch per assignment."""
    total = sum(len(s) for s in found.values())
    size = total if jobs == 1 else max(1, min(8, math.ceil(total / (3 * jobs))))
    out = []
    for a, students in sorted(found.items()):
        for i in range(0, len(students), size):
            out.append((a, students[i:i + size]))
    return out


_PROGRESS = re.compile(r"^mcsensors-progress (\S+) (\S+) ")
_FAILED = re.compile(r"There was an error processing assignment '([^']+)' for student '([^']+)'")


def autograde(root=".", submissions=None, assignment_names=None, *, timeout: int | None = None,
              progress=print, jobs: int | None = None, sandbox: str = "auto", limits=None,
              run: GradingRun | None = None) -> list[Score]:
    """Autograde every submission in ``submissions`` (``<student>/<assignment>/*.ipynb``).

    Parameters
    ----------
    root : path
        The course root (holds ``nbgrader_config.py``).
    submissions : path, optional
        Folder of submissions; default: the course's own ``submitted/``.
    assignment_names : list of str, optional
        Only these assignments.
    timeout : int, optional
        Per-cell time limit in seconds, overriding the config's ``Execute.timeout``.
    progress : callable
        Receives progress messages (``print`` by default: an in-place progress
        line when standard error is a terminal).
    jobs : int, optional
        Notebooks executed at the same time; default: the number of cores
        (``MCSENSORS_JOBS`` overrides it).
    sandbox : {"auto", "require", "landlock", "off"}
        ``auto`` confines each kernel as far as this machine allows (see
        :mod:`mcsensors_instructor.sandbox`), ``require`` refuses to grade without Landlock,
        ``landlock`` uses Landlock and the limits only, as an unprivileged grader
        would (no namespaces even as root), ``off`` runs plain kernels (the
        grader-side limits stay).
    limits : mcsensors_instructor.sandbox.Limits, optional
        CPU, memory and file limits per kernel.
    run : GradingRun, optional
        Filled in with timings, the sandbox report and failures.
    """
    from . import sandbox as sb

    root = _root(root)
    known = assignments(root)
    sub = Path(submissions).resolve() if submissions else root / "submitted"
    found = _find_submissions(sub, known)
    if assignment_names:
        found = {a: s for a, s in found.items() if a in assignment_names}
    if sandbox not in ("auto", "require", "landlock", "off"):
        raise CourseError(f"sandbox must be auto, require, landlock or off, not {sandbox!r}")
    lim = limits or sb.Limits()
    if sandbox != "off":
        p = sb.probe()
        if sandbox == "landlock":
            p = sb.Probe(p.landlock_abi, p.root, False, p.capabilities, ["not used (--sandbox=landlock)"])
        if sandbox in ("require", "landlock") and not p.files:
            raise CourseError("the sandbox needs Landlock (Linux >= 5.13), which this kernel lacks: grade in a "
                              "container, or use --sandbox=off to grade unconfined")
        desc = sb.describe(p, lim)
    else:
        desc = "sandbox: off (kernels run with the grader's permissions)"
    with_checks = [a for a in found if (root / "solutions" / a / "checks.py").is_file()]
    if with_checks:
        from .verdicts import MissingSecret, load_secret

        try:
            load_secret()  # before anything runs: without it no hidden check can choose its inputs
        except MissingSecret as e:
            raise CourseError(str(e)) from None
    jobs = max(1, int(jobs or _default_jobs()))
    run = run if run is not None else GradingRun()
    run.jobs, run.sandbox = jobs, desc
    run.submissions = sum(len(s) for s in found.values())

    with tempfile.TemporaryDirectory() as tmp:
        release(root, sorted(found), release_dir=tmp)  # fills the gradebook, leaves exercises/ alone

    # the batches' throwaway gradebooks commit a lot: keep them in memory when we can
    scratch = "/dev/shm" if os.access("/dev/shm", os.W_OK) else None
    with tempfile.TemporaryDirectory(prefix="mcsensors-grading-", dir=scratch) as work:
        work = Path(work)
        t0 = time.monotonic()
        progress(f"autograding {run.submissions} submission(s) of {len(found)} assignment(s) "
                 f"with {jobs} worker(s); {desc}")
        executed = _execute(root, sub, found, work, jobs, timeout, sandbox, lim, progress, run)
        run.executed_seconds = time.monotonic() - t0
        broken = [why for _, _, why in run.failed if "SandboxError" in why]
        if broken and not executed:
            raise CourseError(f"no submission could be graded: {broken[0]}")
        t1 = time.monotonic()
        _record(root, sub, found, executed, work)
        run.recorded_seconds = time.monotonic() - t1
    for student, a, why in run.failed:
        progress(f"NOT GRADED: {student} / {a}: {why}")
    return scores(root, sorted(found))


def _execute(root, sub, found, work, jobs, timeout, sandbox, lim, progress, run) -> dict:
    """Phase 1: run the notebooks; return ``{(student, assignment): executed folder}``."""
    pre = _autograde_preprocessors()
    mode = {"landlock": "require"}.get(sandbox, sandbox)
    common = ["--force", "--log-level=WARN", "--SandboxedExecute.progress=True",
              f"--SandboxedExecute.sandbox={mode}", f"--SandboxedExecute.forbidden_paths={sub}",
              f"--SandboxedExecute.namespaces={sandbox != 'landlock'}",
              f"--SandboxedExecute.cpu_seconds={lim.cpu_seconds}", f"--SandboxedExecute.memory_mb={lim.memory_mb}",
              f"--SandboxedExecute.processes={lim.processes}",
              f"--SandboxedExecute.file_mb={lim.file_mb}", f"--SandboxedExecute.tmp_mb={lim.tmp_mb}"]
    common += [f"--Autograde.autograde_preprocessors={p}" for p in pre]
    if timeout is not None:
        common.append(f"--Execute.timeout={int(timeout)}")
    batches = _batches(found, jobs)
    todo: queue.Queue = queue.Queue()
    for i, b in enumerate(batches):
        todo.put((i, *b))
    bar = _Progress(run.submissions, say=progress, live=progress is print and sys.stderr.isatty())
    logs: list[str] = [""] * len(batches)
    done: dict = {}
    lock = threading.Lock()
    procs: dict[int, subprocess.Popen] = {}

    def worker():
        while True:
            try:
                i, a, students = todo.get_nowait()
            except queue.Empty:
                return
            try:
                batch(i, a, students)
            except Exception as e:  # noqa: BLE001 (report the batch, go on with the others)
                with lock:
                    run.failed.extend((s, a, f"grader error: {type(e).__name__}: {e}") for s in students)
                bar.advance(len(students), failed=len(students))

    def batch(i, a, students):
        """One nbgrader process, in a throwaway gradebook and output folder."""
        d = work / f"batch{i:04d}"
        (d / "submitted").mkdir(parents=True)
        for s in students:
            (d / "submitted" / s).mkdir()
            os.symlink(sub / s / a, d / "submitted" / s / a)
        _copy_db(root / "gradebook.db", d / "gradebook.db")
        cmd = _nbgrader_cmd("autograde", a, *common,
                            f"--CourseDirectory.submitted_directory={d / 'submitted'}",
                            f"--CourseDirectory.autograded_directory={d / 'autograded'}",
                            f"--CourseDirectory.db_url=sqlite:///{d / 'gradebook.db'}")
        proc = subprocess.Popen(cmd, cwd=root, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, errors="replace")
        with lock:
            procs[i] = proc
        seen, failed, lines = set(), set(), []
        for line in proc.stdout:
            m = _PROGRESS.match(line)
            if m:
                seen.add(m.group(1))
                bar.advance()
                continue
            m = _FAILED.search(line)
            if m:
                failed.add(m.group(2))
            if len(lines) < 2000:
                lines.append(line)
        proc.wait()
        with lock:
            procs.pop(i, None)
        logs[i] = "".join(lines)
        for s in students:
            out = d / "autograded" / s / a
            if s not in failed and any(out.glob("*.ipynb")):
                with lock:
                    done[(s, a)] = out
            else:
                why = "nbgrader could not process it" if s in failed else f"nbgrader exited with {proc.returncode}"
                with lock:
                    run.failed.append((s, a, why + f" (log: {_first_error(logs[i])})"))
            if s not in seen:
                bar.advance(failed=1)

    threads = [threading.Thread(target=worker, daemon=True) for _ in range(min(jobs, len(batches)))]
    try:
        for t in threads:
            t.start()
        for t in threads:
            while t.is_alive():
                t.join(0.5)
    except KeyboardInterrupt:
        with lock:
            for proc in procs.values():
                proc.terminate()
        raise
    finally:
        bar.close()
    run.log = "\n".join(x for x in logs if x.strip())
    return done


def _first_error(log: str) -> str:
    for line in log.splitlines():
        if "SandboxError" in line:  # the grader's set-up failed: say so before anything else
            return line.strip()[line.find("SandboxError"):][:400]
    for line in log.splitlines():
        if "ERROR" in line or "Error" in line:
            return line.strip()[:200]
    return log.strip().splitlines()[-1][:200] if log.strip() else "no output"


def _record(root: Path, sub: Path, found: dict, executed: dict, work: Path) -> None:
    """Phase 2: nbgrader reads the executed notebooks (no execution) and writes the gradebook."""
    staged = work / "executed"
    for (s, a), folder in executed.items():
        dest = staged / s / a
        # the submission's other files (timestamp.txt, submission_secret.txt for the exchange, ...)
        # as nbgrader would copy them, then the executed notebooks in place of the submitted ones
        shutil.copytree(sub / s / a, dest, symlinks=True, ignore=shutil.ignore_patterns("*.ipynb"))
        for nb in folder.glob("*.ipynb"):
            shutil.copyfile(nb, dest / nb.name)
    for a in sorted({a for _, a in executed}):
        nbgrader(root, "autograde", a, "--force", "--log-level=ERROR",
                 f"--CourseDirectory.submitted_directory={staged}",
                 "--Execute.enabled=False", "--ClearOutput.enabled=False")


def _graded_assignments(root, assignment_names=None):
    """Yield ``(gradebook, name, assignment)`` for each named assignment the gradebook knows."""
    from nbgrader.api import Gradebook, MissingEntry

    root = _root(root)
    with Gradebook(f"sqlite:///{root / 'gradebook.db'}") as gb:
        for a in assignment_names or assignments(root):
            try:
                assignment = gb.find_assignment(a)
            except MissingEntry:
                continue
            yield gb, a, assignment


def scores(root=".", assignment_names=None) -> list[Score]:
    """Autograded scores in the gradebook, one per student and assignment."""
    return [Score(s.student.id, a, float(s.code_score), float(s.max_code_score), bool(s.needs_manual_grade))
            for _, a, assignment in _graded_assignments(root, assignment_names)
            for s in assignment.submissions]


def export_grades(root=".", csv_path="grades.csv") -> Path:
    """Write all grades in the gradebook to a CSV file (nbgrader's own export)."""
    root = _root(root)
    dest = Path(csv_path).resolve()
    nbgrader(root, "export", f"--to={dest}", "--log-level=WARN")
    return dest


# ---- feedback ---------------------------------------------------------------------------------

def _feedback_preprocessors() -> list[str]:
    """nbgrader's feedback preprocessors with :class:`mcsensors_instructor.sandbox.HideHiddenTests` after GetGrades."""
    from nbgrader.converters import GenerateFeedback

    names = []
    for pp in GenerateFeedback.class_traits()["preprocessors"].default():
        names.append(pp if isinstance(pp, str) else f"{pp.__module__}.{pp.__name__}")
        if names[-1].endswith("GetGrades"):
            names.append("mcsensors_instructor.sandbox.HideHiddenTests")
    if "mcsensors_instructor.sandbox.HideHiddenTests" not in names:
        names.insert(0, "mcsensors_instructor.sandbox.HideHiddenTests")
    return names


def feedback(root=".", assignment_names=None, *, hide_hidden_tests: bool = True) -> Path:
    """HTML feedback for every autograded submission, in ``feedback/<student>/<assignment>/``.

    nbgrader's own feedback shows the hidden tests (and tracebacks quoting
    them); here they are removed (:class:`mcsensors_instructor.sandbox.HideHiddenTests`).
    """
    root = _root(root)
    names = assignment_names or [p.name for p in sorted((root / "autograded").glob("*/*"))]
    # always named on the command line: nbgrader_config.py hides them too, so leaving the list
    # out would not show them when hide_hidden_tests is False
    pre = [p for p in _feedback_preprocessors() if hide_hidden_tests or not p.endswith(".HideHiddenTests")]
    extra = [f"--GenerateFeedback.preprocessors={p}" for p in pre]
    for a in sorted(set(names)):
        nbgrader(root, "generate_feedback", a, "--force", "--log-level=WARN", *extra)
    return root / "feedback"


# ---- the instructor's report --------------------------------------------------------------------

@dataclass
class TaskSummary:
    """Scores of one test cell over the class."""

    assignment: str
    cell: str
    points: float
    n: int
    mean: float
    std: float
    n_full: int
    n_zero: int

    @property
    def failed(self) -> int:
        return self.n - self.n_full


def summarise(root=".", assignment_names=None) -> list[TaskSummary]:
    """Mean, spread and failures of every autograded test cell, from the gradebook."""
    from nbgrader.api import MissingEntry

    out = []
    for gb, a, assignment in _graded_assignments(root, assignment_names):
        for nb in assignment.notebooks:
            for gc in nb.grade_cells:
                if gc.cell_type != "code":
                    continue
                vals = []
                for s in assignment.submissions:
                    try:
                        g = gb.find_grade(gc.name, nb.name, a, s.student.id)
                    except MissingEntry:
                        continue
                    vals.append(float(g.score or 0.0))
                if not vals:
                    continue
                m = sum(vals) / len(vals)
                sd = math.sqrt(sum((v - m) ** 2 for v in vals) / len(vals))
                mx = float(gc.max_score)
                out.append(TaskSummary(a, gc.name, mx, len(vals), m, sd,
                                       sum(v >= mx for v in vals), sum(v <= 0 for v in vals)))
    return out


# Code in an answer that a careful instructor reads before trusting the grade (see
# mcsensors_instructor.codeflags): what it does, read from its syntax tree, and whom it resembles. Not proof of
# cheating; a list to look at.
SIMILARITY_FLAG = 0.8


def _assignment_refs(root, assignment):
    """(similarity references, OpenCV names the assignment forbids) from its source folder."""
    from . import codeflags

    src = Path(root) / "solutions" / assignment if root is not None else None
    nbs = sorted(src.glob("*.ipynb")) if src is not None and src.is_dir() else []
    forbidden = ()
    checks = src / "checks.py" if src is not None else None
    if checks is not None and checks.is_file():
        m = re.search(r"^FORBIDDEN_CV2\s*=\s*(\(.*?\))", checks.read_text(), re.S | re.M)
        if m:
            import ast

            forbidden = tuple(ast.literal_eval(m.group(1)))
    return codeflags.references(nbs[0] if nbs else None), forbidden


def flag_suspicious(submissions, known=None, root=None) -> list[tuple[str, str, str, str]]:
    """``(student, assignment, cell, what)`` for answers an instructor should read.

    Reads each answer cell's syntax tree (:func:`mcsensors_instructor.codeflags.code_flags`) and scores its
    similarity with the library's functions and, given the course ``root``, the model solution
    (flagged from :data:`SIMILARITY_FLAG`, with the match named); also flags extra files.
    """
    import nbformat

    from . import codeflags

    subs = Path(submissions)
    out = []
    for folder in sorted(p for p in subs.glob("*/*") if p.is_dir()):
        if known is not None and folder.name not in known:
            continue
        extra = sorted(str(p.relative_to(folder)) for p in folder.rglob("*")
                       if p.is_file() and p.suffix != ".ipynb" and ".ipynb_checkpoints" not in p.parts
                       and p.name not in ("timestamp.txt", "submission_secret.txt"))
        if extra:  # e.g. a mcsensors/grading.py meant to replace the tests' helpers
            out.append((folder.parent.name, folder.name, "-", "extra files: " + ", ".join(extra[:5])))
    refs: dict = {}
    for nbpath in sorted(subs.glob("*/*/*.ipynb")):
        student, a = nbpath.parent.parent.name, nbpath.parent.name
        if known is not None and a not in known:
            continue
        try:
            nb = nbformat.read(nbpath, as_version=4)
        except Exception as e:  # noqa: BLE001 (a broken file is worth a flag too)
            out.append((student, a, nbpath.name, f"unreadable notebook: {type(e).__name__}"))
            continue
        if a not in refs:
            refs[a] = _assignment_refs(root, a)
        lib_refs, forbidden = refs[a]
        for cell in nb.cells:
            if cell.cell_type != "code":
                continue
            md = cell.get("metadata", {}).get("nbgrader", {})
            if md.get("locked") and not md.get("solution"):
                continue  # a locked cell is replaced by the original when grading
            hits = codeflags.code_flags(cell.source, forbidden)
            near = codeflags.closest(cell.source, lib_refs)
            if near and near[1] >= SIMILARITY_FLAG:
                hits.append(f"similar to {near[0]} ({near[1]:.2f})")
            if hits:
                out.append((student, a, cell.get("id", "?"), ", ".join(hits)))
    return out


def report(root=".", csv_path="grades.csv", submissions=None, assignment_names=None, *, plot: bool = True,
           say=print) -> dict[str, Path]:
    """Grades CSV, per-task summary CSV, a plot and (with ``submissions``) flagged answers.

    Writes ``grades.csv`` (nbgrader's export), ``grades-summary.csv`` and
    ``grades-summary.png`` beside it, and ``grades-flags.csv`` when the
    submissions folder is given; prints the summary through ``say``.
    """
    root = _root(root)
    grades = export_grades(root, csv_path)
    base = grades.with_suffix("")
    out = {"grades": grades}
    rows = summarise(root, assignment_names)
    summary = Path(f"{base}-summary.csv")
    with open(summary, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["assignment", "test_cell", "points", "students", "mean", "std", "full_marks", "zero",
                    "failed"])
        for r in rows:
            w.writerow([r.assignment, r.cell, r.points, r.n, f"{r.mean:.3f}", f"{r.std:.3f}", r.n_full, r.n_zero,
                        r.failed])
    out["summary"] = summary
    for a in sorted({r.assignment for r in rows}):
        mine = [r for r in rows if r.assignment == a]
        worst = max(mine, key=lambda r: (r.failed / max(r.n, 1), -r.mean / max(r.points, 1e-9)))
        say(f"{a}: {mine[0].n} students; most failed test: {worst.cell} "
            f"({worst.failed} of {worst.n} lose points, mean {worst.mean:.2f} / {worst.points:g})")
        for r in mine:
            say(f"    {r.cell:16s} mean {r.mean:5.2f} / {r.points:<4g} sd {r.std:4.2f}   "
                f"full {r.n_full:3d}  zero {r.n_zero:3d}")
    if plot and rows:
        out["plot"] = _plot(rows, scores(root, assignment_names), Path(f"{base}-summary.png"))
    if submissions is not None:
        flags = flag_suspicious(submissions, {r.assignment for r in rows} or None, root=root)
        fpath = Path(f"{base}-flags.csv")
        with open(fpath, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["student", "assignment", "cell", "what"])
            w.writerows(flags)
        out["flags"] = fpath
        if flags:
            say(f"{len({(s, a) for s, a, _, _ in flags})} submission(s) have answer code worth a look "
                f"(processes, files, the grader's internals): see {fpath}")
    return out


def _plot(rows, score_list, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = sorted({r.assignment for r in rows})
    fig, axes = plt.subplots(len(names), 2, figsize=(11, 3.2 * len(names)), squeeze=False,
                             gridspec_kw={"width_ratios": [2, 1]})
    for (ax, hx), a in zip(axes, names):
        mine = [r for r in rows if r.assignment == a]
        frac = [r.mean / r.points for r in mine]
        err = [r.std / r.points for r in mine]
        worst = max(range(len(mine)), key=lambda i: (mine[i].failed / max(mine[i].n, 1), -frac[i]))
        colours = ["tab:red" if i == worst else "tab:blue" for i in range(len(mine))]
        # ±1 sd, clipped to what a score can be (0 .. full marks)
        yerr = [[min(e, f) for e, f in zip(err, frac)], [min(e, 1 - f) for e, f in zip(err, frac)]]
        ax.bar(range(len(mine)), frac, yerr=yerr, color=colours, capsize=3)
        ax.set_xticks(range(len(mine)), [r.cell for r in mine], rotation=30, ha="right", fontsize=8)
        ax.set_ylim(0, 1.1)
        ax.set_ylabel("mean score / points (1 = full marks)")
        ax.set_title(f"{a}: mean per test cell, ±1 sd clipped to [0, 1] (red: most failed)", fontsize=10)
        totals = [s.code_score for s in score_list if s.assignment == a]
        mx = max((s.max_code_score for s in score_list if s.assignment == a), default=1.0)
        hx.hist(totals, bins=min(20, max(5, len(set(totals)))), range=(0, mx), color="tab:gray")
        hx.set_xlabel("autograded score (points)")
        hx.set_ylabel("students")
        hx.set_title(f"{a}: {len(totals)} submissions", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---- dry run ------------------------------------------------------------------------------------

def dry_run(root=".", n: int = 40, assignment_names=None, *, jobs: int | None = None, serial: bool = False,
            seed: int = 0, hostile: float = 0.1, timeout: int | None = None, progress=print) -> dict:
    """Grade a synthetic class in a throwaway copy of the course; the real gradebook is not touched.

    ``n`` submissions per assignment from :func:`mcsensors_instructor.classgen.make_class`;
    with ``serial`` the class is graded a second time with one worker, and the
    grades of the two runs are compared. Returns the wall times, the number of
    submissions, and the submissions that did not score what was expected.
    """
    from . import classgen

    from .verdicts import SECRET_ENV, MissingSecret, load_secret

    root = _root(root)
    names = assignment_names or assignments(root)
    try:
        load_secret()
    except MissingSecret:  # a synthetic class needs no term's secret: a throwaway one, for this process
        os.environ[SECRET_ENV] = "dry-run-" + os.urandom(16).hex()
    rest = 1.0 - hostile
    share = {"full": 0.55 * rest, "partial": 0.35 * rest, "blank": 0.10 * rest, "hostile": hostile}
    out: dict = {"assignments": names, "submissions": n * len(names)}
    with tempfile.TemporaryDirectory(prefix="mcsensors-dryrun-") as tmp:
        tmp = Path(tmp)
        cls = tmp / "class"
        expected = classgen.make_class(root, cls, n, names, seed=seed, share=share)
        runs = [("parallel", jobs)] + ([("serial", 1)] if serial else [])
        grades = {}
        for label, j in runs:
            course_root = tmp / label
            course_root.mkdir()
            shutil.copy(root / "nbgrader_config.py", course_root)
            for a in names:
                shutil.copytree(root / "solutions" / a, course_root / "solutions" / a)
            info = GradingRun()
            t0 = time.monotonic()
            res = autograde(course_root, cls, names, timeout=timeout, jobs=j, progress=progress, run=info)
            out[f"{label}_seconds"] = time.monotonic() - t0
            out[f"{label}_jobs"] = info.jobs
            out[f"{label}_executed_seconds"] = info.executed_seconds
            out[f"{label}_recorded_seconds"] = info.recorded_seconds
            out[f"{label}_failed"] = info.failed
            grades[label] = {(s.student, s.assignment): s for s in res}
        par = grades["parallel"]
        out["mismatches"] = [
            (e.student, e.assignment, e.kind, e.fraction, par[(e.student, e.assignment)].code_score)
            for e in expected if e.fraction is not None and (e.student, e.assignment) in par
            and abs(par[(e.student, e.assignment)].code_score
                    - e.fraction * par[(e.student, e.assignment)].max_code_score) > 1e-9]
        if serial:
            out["serial_equals_parallel"] = {k: v.code_score for k, v in grades["serial"].items()} == {
                k: v.code_score for k, v in par.items()}
    return out


# ---- command line ----------------------------------------------------------------------------

def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m mcsensors_instructor.course", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("autograde", help="autograde a folder <student>/<assignment>/*.ipynb, then export a CSV")
    g.add_argument("submissions")
    g.add_argument("--assignment", action="append")
    g.add_argument("--csv", default="grades.csv")
    g.add_argument("--timeout", type=int, default=None, help="per-cell seconds (default: nbgrader_config.py)")
    g.add_argument("--jobs", type=int, default=None, help="notebooks run at once (default: all cores)")
    g.add_argument("--sandbox", choices=("auto", "require", "landlock", "off"), default="auto",
                   help="confine student code (default: as far as this machine allows; see INSTRUCTORS.md)")
    g.add_argument("--cpu", type=int, default=None, help="CPU seconds per kernel")
    g.add_argument("--memory", type=int, default=None, help="MiB of memory per kernel")
    f = sub.add_parser("feedback", help="HTML feedback for the autograded submissions, grades CSV and summary")
    f.add_argument("--assignment", action="append")
    f.add_argument("--csv", default="grades.csv")
    f.add_argument("--submissions", default=None, help="also flag suspicious answer code in this folder")
    rp = sub.add_parser("report", help="grades CSV, per-task summary and plot from the gradebook")
    rp.add_argument("--csv", default="grades.csv")
    rp.add_argument("--submissions", default=None)
    d = sub.add_parser("dryrun", help="grade a synthetic class in a throwaway copy of the course")
    d.add_argument("--students", type=int, default=40, help="submissions per assignment")
    d.add_argument("--assignment", action="append")
    d.add_argument("--jobs", type=int, default=None)
    d.add_argument("--serial", action="store_true", help="grade it a second time with one worker and compare")
    d.add_argument("--hostile", type=float, default=0.1, help="share of hostile submissions")
    d.add_argument("--timeout", type=int, default=None)
    d.add_argument("--seed", type=int, default=0)
    r = sub.add_parser("release", help="regenerate exercises/ from solutions/")
    r.add_argument("--assignment", action="append")
    args = p.parse_args(argv)
    try:
        if args.cmd == "autograde":
            from .sandbox import Limits

            lim = Limits(**{k: v for k, v in (("cpu_seconds", args.cpu), ("memory_mb", args.memory)) if v})
            info = GradingRun()
            res = autograde(".", args.submissions, args.assignment, timeout=args.timeout, jobs=args.jobs,
                            sandbox=args.sandbox, limits=lim, run=info)
            for s in res:
                flag = "  (needs manual grading)" if s.needs_manual_grade else ""
                print(f"{s.assignment:20s} {s.student:20s} {s.code_score:6.1f} / {s.max_code_score:.1f}{flag}")
            print(f"executed in {info.executed_seconds:.0f} s on {info.jobs} worker(s), "
                  f"recorded in {info.recorded_seconds:.0f} s")
            out = report(".", args.csv, args.submissions, args.assignment, plot=False)
            print(f"grades written to {out['grades']}; per-task summary in {out['summary']}")
            if info.failed:
                print(f"{len(info.failed)} submission(s) could not be graded (see above)", file=sys.stderr)
                return 1
        elif args.cmd == "feedback":
            print(f"feedback written to {feedback('.', args.assignment)}")
            out = report(".", args.csv, args.submissions, args.assignment)
            print("instructor's files: " + ", ".join(str(v) for v in out.values()))
        elif args.cmd == "dryrun":
            res = dry_run(".", args.students, args.assignment, jobs=args.jobs, serial=args.serial, seed=args.seed,
                          hostile=args.hostile, timeout=args.timeout)
            print(f"{res['submissions']} submissions of {', '.join(res['assignments'])}")
            for label in ("parallel", "serial"):
                if f"{label}_seconds" in res:
                    print(f"{label:8s} ({res[label + '_jobs']} worker(s)): {res[label + '_seconds']:.0f} s wall "
                          f"(executing {res[label + '_executed_seconds']:.0f} s, "
                          f"recording {res[label + '_recorded_seconds']:.0f} s)")
            if "serial_equals_parallel" in res:
                print("grades of the serial and the parallel run are "
                      + ("identical" if res["serial_equals_parallel"] else "DIFFERENT"))
            for m in res["mismatches"]:
                print("unexpected score: {} {} {} expected {} of the points, got {}".format(*m))
            return 1 if res["mismatches"] or res.get("serial_equals_parallel") is False else 0
        elif args.cmd == "report":
            out = report(".", args.csv, args.submissions)
            print("instructor's files: " + ", ".join(str(v) for v in out.values()))
        else:
            for d in release(".", args.assignment):
                print(f"released {d}")
    except CourseError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
