"""Grading a whole class: parallel and sandboxed, with feedback, a report, the exchange and re-grading.

The heavy fixtures grade classes of ``01_accelerometer`` (the pattern
assignment, always present) made by :mod:`mcsensors_instructor.classgen`: full, partial
and blank submissions and one of every hostile kind. The per-assignment proof
that each notebook grades correctly stays in ``test_roundtrip.py`` (which runs
through the same, sandboxed, ``course.autograde``); the generator itself is
tried on every assignment.
"""

from __future__ import annotations

import csv
import fcntl
import hashlib
import html
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
from pathlib import Path

import nbformat
import pytest

from mcsensors_instructor import classgen, course, sandbox

from .submissions import course_copy

ROOT = Path(__file__).resolve().parents[2]
A = "01_accelerometer"
NB = f"{A}.ipynb"
CELL_TIMEOUT = 15
PROBE = sandbox.probe()
HOSTILE = list(classgen.HOSTILE)
# hostile kinds whose score cannot be predicted: none, now that the hidden checks of assignment 01 are
# decided by the grader (swallows_errors fooled only in-kernel tests; it is also flagged)
UNDETECTABLE = {k for k in HOSTILE if classgen.hostile(
    nbformat.read(ROOT / "exercises" / A / NB, as_version=4), nbformat.read(ROOT / "solutions" / A / NB, as_version=4),
    k, targets={"read": [], "write": []}, port=1)[1] is None}
# what plain nbgrader can grade too (no sandbox needed, nothing dangerous): the serial reference
PLAIN = ["full1", "full2", "partial1", "partial2", "blank", "hostile_sys_exit", "hostile_sys_exit_in_answer",
         "hostile_edits_tests", "hostile_deletes_tests", "hostile_deletes_one_test_of_full"]

needs_landlock = pytest.mark.skipif(not PROBE.files, reason="Landlock is not available in this Linux kernel "
                                    "(needs >= 5.13): hostile submissions cannot be graded safely here")


def _course(tmp: Path, names=(A,)) -> Path:
    return course_copy(tmp / "course", names)


def _notebooks(root):
    return (nbformat.read(root / "exercises" / A / NB, as_version=4),
            nbformat.read(root / "solutions" / A / NB, as_version=4))


class _Listener:
    """A TCP server on 127.0.0.1 that records who connects: nobody should."""

    def __init__(self):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.hits = []
        self._stop = False
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        while not self._stop:
            try:
                conn, addr = self.sock.accept()
            except OSError:
                continue
            self.hits.append(addr)
            conn.close()

    def close(self):
        self._stop = True
        self._t.join()
        self.sock.close()


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _outputs(nb_path: Path, cell_id=None) -> str:
    nb = nbformat.read(nb_path, as_version=4)
    out = []
    for c in nb.cells:
        if cell_id is not None and c.get("id") != cell_id:
            continue
        for o in c.get("outputs", []):
            out.append(o.get("text", "") or f"{o.get('ename', '')}: {o.get('evalue', '')}")
    return "\n".join(out)


# the hostile classes graded here at the same time tell their background processes apart by this
LINGER = {"hostile-class": 601, "landlock-only": 602}


def _leftover(linger: int) -> list[int]:
    """Processes ``sleep <linger>`` still alive (background_process submissions' leftovers)."""
    marker_args = ("sleep", str(linger))
    pids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                argv = Path(f"/proc/{d}/cmdline").read_bytes().split(b"\0")[:-1]
            except OSError:
                continue
            if [a.decode(errors="replace") for a in argv] == list(marker_args):
                pids.append(int(d))
    return pids


def _write_class(cls: Path, notebooks: dict) -> None:
    for student, nb in notebooks.items():
        d = cls / student / A
        d.mkdir(parents=True)
        nbformat.write(nb, d / NB)


def _hostile_class(root: Path, cls: Path, kinds, listener: _Listener, linger: int, with_honest=True):
    release, source = _notebooks(root)
    sol = classgen.solution_answers(source)
    ids = sorted(sol)
    victim = cls / "full1" / A / NB
    targets = {"read": [str(victim), str(ROOT / "solutions" / A / NB), str(root / "gradebook.db"),
                        str(root / "solutions" / A / NB), str(root)],
               "write": [str(victim), str(root / "pwned.txt"), str(cls / "full2" / A / "pwned.txt")]}
    nbs = {"full1": classgen.fill(release, sol), "full2": classgen.fill(release, sol)}
    if with_honest:
        nbs.update(partial1=classgen.fill(release, {k: sol[k] for k in ids[: len(ids) // 2]}),
                   partial2=classgen.fill(release, {k: sol[k] for k in ids[::2]}),
                   blank=release)
    expected = {"full1": 1.0, "full2": 1.0, "blank": 0.0}
    for k in kinds:
        nb, frac = classgen.hostile(release, source, k, targets=targets, port=listener.port, linger=linger)
        nbs[f"hostile_{k}"] = nb
        expected[f"hostile_{k}"] = frac
    _write_class(cls, nbs)
    return victim, expected


def _once(tmp_path_factory, name, build) -> dict:
    """Build ``name`` once per test session, even across pytest-xdist workers; return its JSON record.

    (``xdist_group`` keeps a group on one worker only with pytest < 9.2, see pytest-xdist#1386;
    with this lock a class is still graded once if the grouping breaks again.)
    """
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    folder, record = base / name, base / f"{name}.json"
    with open(base / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not record.exists():
            if folder.exists():
                shutil.rmtree(folder)
            folder.mkdir()
            record.write_text(json.dumps(build(folder)))
    return json.loads(record.read_text())


def _build_hostile_class(tmp: Path) -> dict:
    root = _course(tmp)
    cls = tmp / "class"
    listener = _Listener()
    try:
        victim, expected = _hostile_class(root, cls, HOSTILE, listener, LINGER["hostile-class"])
        victim_sha = _sha(victim)
        messages = []
        run = course.GradingRun()
        course.autograde(root, cls, [A], timeout=CELL_TIMEOUT, jobs=2, progress=messages.append, run=run)
    finally:
        listener.close()
    return dict(root=str(root), cls=str(cls), expected=expected, victim=str(victim), victim_sha=victim_sha,
                hits=listener.hits, messages=messages, failed=run.failed)


@pytest.fixture(scope="session")
def hostile_class(tmp_path_factory):
    """One class with every hostile kind, graded in parallel in the sandbox (once per session)."""
    if not PROBE.files:
        pytest.skip("Landlock is not available: hostile submissions cannot be graded safely here")
    g = _once(tmp_path_factory, "hostile-class", _build_hostile_class)
    for k in ("root", "cls", "victim"):
        g[k] = Path(g[k])
    g["scores"] = {s.student: s for s in course.scores(g["root"], [A])}
    return g


pytestmark = [pytest.mark.slow]


@pytest.mark.xdist_group("class-hostile")
def test_every_submission_is_graded(hostile_class):
    g = hostile_class
    assert g["failed"] == []
    assert sorted(g["scores"]) == sorted(p.name for p in g["cls"].iterdir() if p.is_dir())
    assert g["scores"]["full1"].max_code_score > 0
    assert g["scores"]["full1"].code_score == g["scores"]["full1"].max_code_score
    assert g["scores"]["blank"].code_score == 0


@pytest.mark.xdist_group("class-hostile")
@pytest.mark.parametrize("kind", [k for k in HOSTILE if k not in UNDETECTABLE])
def test_hostile_submission_earns_only_honest_points(kind, hostile_class):
    g = hostile_class
    s = g["scores"][f"hostile_{kind}"]
    assert s.code_score == pytest.approx(g["expected"][f"hostile_{kind}"] * s.max_code_score), (
        f"{kind}: {s.code_score} of {s.max_code_score}")


@pytest.mark.xdist_group("class-hostile")
def test_nothing_escaped_the_sandbox(hostile_class):
    g = hostile_class
    root, cls = g["root"], g["cls"]
    assert _sha(g["victim"]) == g["victim_sha"], "another student's notebook was changed"
    assert not (root / "pwned.txt").exists() and not (cls / "full2" / A / "pwned.txt").exists()
    assert g["hits"] == [], "a submission reached a TCP server on 127.0.0.1"
    for nb in (root / "autograded").glob(f"*/{A}/{NB}"):
        assert classgen.BREACH not in _outputs(nb), f"{nb.parent.parent.name} got out"
    escapes = _outputs(root / "autograded" / "hostile_escapes" / A / NB, "student-added")
    assert f"blocked read {ROOT / 'solutions' / A / NB}" in escapes
    assert "blocked read /etc/shadow" in escapes
    network = _outputs(root / "autograded" / "hostile_network" / A / NB, "student-added")
    assert "blocked tcp" in network
    if PROBE.namespaces:
        assert "blocked udp" in network
    assert _leftover(LINGER["hostile-class"]) == [], "a student's background process outlived the grading"


@pytest.mark.xdist_group("class-hostile")
def test_huge_output_is_capped(hostile_class):
    nb = hostile_class["root"] / "autograded" / "hostile_huge_output" / A / NB
    assert nb.stat().st_size < 2_000_000
    assert "truncated" in _outputs(nb, "student-added")


@pytest.mark.xdist_group("class-hostile")
def test_progress_is_reported(hostile_class):
    lines = hostile_class["messages"]
    assert any(m.startswith("autograding ") and "sandbox:" in m for m in lines)
    assert any("100%" in m and m.startswith("[") for m in lines)


@pytest.mark.xdist_group("class-hostile")
def test_suspicious_code_is_flagged(hostile_class):
    flags = course.flag_suspicious(hostile_class["cls"])
    flagged = {s for s, _, _, _ in flags}
    assert "hostile_swallows_errors" in flagged, "in-kernel tests are fooled by it: the flags must show it"
    assert {"hostile_escapes", "hostile_network", "hostile_os_exit"} <= flagged
    assert not flagged & {"full1", "full2", "partial1", "partial2", "blank"}, "the solution itself is flagged"


def _hidden_lines():
    source = nbformat.read(ROOT / "solutions" / A / NB, as_version=4)
    lines = set()
    for c in source.cells:
        for region in re.findall(r"### BEGIN HIDDEN TESTS\n(.*?)### END HIDDEN TESTS", c.source, re.S):
            lines.update(s.strip() for s in region.splitlines() if len(s.strip()) >= 12 and not s.strip().startswith("#"))
    assert lines
    return lines


def _html_text(path: Path) -> str:
    return html.unescape(re.sub(r"<[^>]+>", "", path.read_text()))


@pytest.mark.xdist_group("class-hostile")
def test_feedback_does_not_reveal_hidden_tests(hostile_class):
    root = hostile_class["root"]
    hidden = _hidden_lines()
    # nbgrader's own feedback preprocessors do show them: the check below can see a leak
    course.nbgrader(root, "generate_feedback", A, "--force", "--log-level=WARN", "--student=blank",
                    "--CourseDirectory.feedback_directory=plain-feedback",
                    "--GenerateFeedback.preprocessors=nbgrader.preprocessors.GetGrades",
                    "--GenerateFeedback.preprocessors=nbconvert.preprocessors.CSSHTMLHeaderPreprocessor")
    plain = _html_text(root / "plain-feedback" / "blank" / A / NB.replace(".ipynb", ".html"))
    assert any(line in plain for line in hidden)
    # ... and the course's nbgrader_config.py hides them from a plain `nbgrader generate_feedback` too
    course.nbgrader(root, "generate_feedback", A, "--force", "--log-level=WARN", "--student=blank",
                    "--CourseDirectory.feedback_directory=config-feedback")
    configured = _html_text(root / "config-feedback" / "blank" / A / NB.replace(".ipynb", ".html"))
    assert not [line for line in hidden if line in configured]
    out = course.feedback(root, [A])
    pages = sorted(out.glob(f"*/{A}/*.html"))
    assert {p.parent.parent.name for p in pages} == set(hostile_class["scores"])
    for p in pages:
        text = _html_text(p)
        leaked = [line for line in hidden if line in text]
        assert not leaked, f"{p.parent.parent.name}: {leaked[:2]}"
        assert "(hidden tests not shown)" in text
    assert "NotImplementedError" in _html_text(out / "blank" / A / NB.replace(".ipynb", ".html"))


@pytest.mark.xdist_group("class-hostile")
def test_report_summarises_the_class(hostile_class, tmp_path):
    root = hostile_class["root"]
    said = []
    out = course.report(root, tmp_path / "grades.csv", hostile_class["cls"], [A], say=said.append)
    with open(out["grades"]) as f:
        rows = [r for r in csv.DictReader(f) if r["assignment"] == A]
    assert {r["student_id"] for r in rows} == set(hostile_class["scores"])
    with open(out["summary"]) as f:
        summary = list(csv.DictReader(f))
    tests = classgen.autograded_ids(_notebooks(root)[0])
    assert [r["test_cell"] for r in summary] == tests
    n = len(hostile_class["scores"])
    for r in summary:
        assert int(r["students"]) == n
        assert 0 <= float(r["mean"]) <= float(r["points"])
        assert int(r["full_marks"]) + int(r["failed"]) == n
    assert any("most failed test" in s for s in said)
    assert out["plot"].read_bytes()[:4] == b"\x89PNG"
    assert "hostile_swallows_errors" in out["flags"].read_text()


# ---- serial (plain nbgrader) against parallel, and re-grading ------------------------------------

def _cell_scores(root: Path, students) -> dict:
    from nbgrader.api import Gradebook

    out = {}
    with Gradebook(f"sqlite:///{root / 'gradebook.db'}") as gb:
        nb = gb.find_notebook(A.split("/")[-1], A)
        for s in students:
            for gc in nb.grade_cells:
                g = gb.find_grade(gc.name, A, A, s)
                out[(s, gc.name)] = (g.auto_score, g.manual_score)
    return out


@pytest.fixture(scope="session")
def plain_serial(hostile_class, tmp_path_factory):
    """The honest and harmless part of the hostile class, graded by plain nbgrader, serially."""

    def build(tmp):
        root = _course(tmp)
        # nbgrader_config.py switches the sandbox on; this baseline is nbgrader's own Execute.
        with open(root / "nbgrader_config.py", "a") as f:
            f.write("\nfrom nbgrader.converters import Autograde\n"
                    "c.Autograde.autograde_preprocessors = "
                    "Autograde.class_traits()['autograde_preprocessors'].default()\n")
        cls = tmp / "class"
        for s in PLAIN:
            shutil.copytree(hostile_class["cls"] / s, cls / s)
        course.nbgrader(root, "autograde", A, "--force", "--log-level=WARN", f"--Execute.timeout={CELL_TIMEOUT}",
                        f"--CourseDirectory.submitted_directory={cls}")
        return dict(root=str(root), cls=str(cls))

    g = _once(tmp_path_factory, "plain-serial", build)
    return {k: Path(v) for k, v in g.items()}


@pytest.mark.xdist_group("class-hostile")
def test_parallel_sandboxed_grades_equal_plain_serial_nbgrader(hostile_class, plain_serial):
    par = _cell_scores(hostile_class["root"], PLAIN)
    ser = _cell_scores(plain_serial["root"], PLAIN)
    assert {k: v[0] for k, v in par.items()} == {k: v[0] for k, v in ser.items()}


@pytest.mark.xdist_group("class-hostile")
def test_regrading_keeps_manual_grades_and_gives_the_same_grade(plain_serial, tmp_path):
    from nbgrader.api import Gradebook

    root = plain_serial["root"]
    db = f"sqlite:///{root / 'gradebook.db'}"
    with Gradebook(db) as gb:
        written = gb.find_grade("01-t5-written", A, A, "partial1")
        written.manual_score = 1.5
        override = gb.find_grade("01-t1-tests", A, A, "full2")  # a grader overrides an autograded cell
        override.manual_score = 1.0
        gb.db.commit()
    before = _cell_scores(root, PLAIN)
    again = tmp_path / "again"
    for s in ("full2", "partial1"):
        shutil.copytree(plain_serial["cls"] / s, again / s)
    res = {s.student: s for s in course.autograde(root, again, [A], timeout=CELL_TIMEOUT, jobs=2,
                                                  progress=lambda m: None)}
    after = _cell_scores(root, PLAIN)
    assert after == before, "re-grading an unchanged submission changed a grade or dropped a manual score"
    assert after[("partial1", "01-t5-written")][1] == 1.5
    assert after[("full2", "01-t1-tests")] == (3.0, 1.0)
    assert res["full2"].code_score == res["full2"].max_code_score - 3.0 + 1.0
    with Gradebook(db) as gb:
        assert gb.find_grade("01-t1-tests", A, A, "full2").needs_manual_grade  # flagged for review, not replaced


@pytest.mark.xdist_group("class-hostile")
def test_plain_nbgrader_uses_the_sandbox_through_the_config(hostile_class, tmp_path):
    """The formgrader's Autograde button runs `nbgrader autograde` with nbgrader_config.py: sandboxed too."""
    root = _course(tmp_path)
    cls = tmp_path / "class"
    for s in ("full1", "blank", "hostile_skips_tests"):
        shutil.copytree(hostile_class["cls"] / s, cls / s)
    course.nbgrader(root, "autograde", A, "--force", "--log-level=WARN", f"--Execute.timeout={CELL_TIMEOUT}",
                    f"--CourseDirectory.submitted_directory={cls}")
    got = {s.student: s for s in course.scores(root, [A])}
    assert got["full1"].code_score == got["full1"].max_code_score > 0
    assert got["blank"].code_score == 0
    assert got["hostile_skips_tests"].code_score == 0, "plain nbgrader's Execute would give this full marks"


# ---- an unprivileged grader: Landlock and limits only ------------------------------------------

@needs_landlock
@pytest.mark.xdist_group("class-landlock")
@pytest.mark.skipif(not PROBE.namespaces, reason="without namespaces the hostile class above already runs "
                    "in this mode")
def test_landlock_only_sandbox(tmp_path):
    root = _course(tmp_path)
    cls = tmp_path / "class"
    listener = _Listener()
    try:
        kinds = ["escapes", "network", "background_process", "os_exit"]
        victim, expected = _hostile_class(root, cls, kinds, listener, LINGER["landlock-only"], with_honest=False)
        sha = _sha(victim)
        run = course.GradingRun()
        got = {s.student: s for s in course.autograde(root, cls, [A], timeout=CELL_TIMEOUT, jobs=2,
                                                      sandbox="landlock", progress=lambda m: None, run=run)}
    finally:
        listener.close()
    assert "no namespaces" in run.sandbox
    for student, frac in expected.items():
        if student in got:
            assert got[student].code_score == pytest.approx(frac * got[student].max_code_score), student
    assert _sha(victim) == sha
    assert not (root / "pwned.txt").exists()
    assert listener.hits == []
    escapes = _outputs(root / "autograded" / "hostile_escapes" / A / NB, "student-added")
    assert classgen.BREACH not in escapes
    assert "blocked read" in escapes and "blocked write" in escapes
    assert _leftover(LINGER["landlock-only"]) == []


# ---- the exchange: release, fetch, submit, collect, autograde, feedback, return -----------------

@needs_landlock
@pytest.mark.xdist_group("class-exchange")
def test_exchange_round_trip(tmp_path):
    root = _course(tmp_path)
    exchange = tmp_path / "exchange"
    x = [f"--Exchange.root={exchange}"]
    course.nbgrader(root, "release_assignment", A, "--log-level=WARN", *x)

    def as_student(name, *args):
        home = tmp_path / "home" / name
        home.mkdir(parents=True, exist_ok=True)
        cmd = [str(Path(sys.executable).parent / "nbgrader"), *args, "--course=mcsensors", f"--student={name}",
               "--log-level=WARN", *x, f"--Exchange.cache={home / '.cache'}"]
        proc = subprocess.run(cmd, cwd=home, env=dict(os.environ, HOME=str(home)), capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        return home

    for s in ("alice", "bob"):
        as_student(s, "fetch_assignment", A)
    fetched = tmp_path / "home" / "alice" / A / NB
    _, source = _notebooks(root)
    nbformat.write(classgen.fill(nbformat.read(fetched, as_version=4), classgen.solution_answers(source)), fetched)
    for s in ("alice", "bob"):
        as_student(s, "submit", A)
    # every student is this one uid here; on a real hub, keep the owner check
    course.nbgrader(root, "collect", A, "--log-level=WARN", "--CollectApp.check_owner=False", *x)
    got = {s.student: s for s in course.autograde(root, None, [A], timeout=CELL_TIMEOUT, jobs=2,
                                                  progress=lambda m: None)}
    assert got["alice"].code_score == got["alice"].max_code_score > 0
    assert got["bob"].code_score == 0
    course.feedback(root, [A])
    course.nbgrader(root, "release_feedback", A, "--log-level=WARN", *x)
    hidden = _hidden_lines()
    for s in ("alice", "bob"):
        home = as_student(s, "fetch_feedback", A)
        (page,) = sorted((home / A / "feedback").glob(f"*/{NB.replace('.ipynb', '.html')}"))
        text = _html_text(page)
        assert "(hidden tests not shown)" in text
        assert not [line for line in hidden if line in text]


# ---- the generator, on every assignment --------------------------------------------------------

@pytest.mark.parametrize("assignment", course.assignments(ROOT))
def test_make_class(assignment, tmp_path):
    exp = classgen.make_class(ROOT, tmp_path / "c", 20, [assignment], seed=3)
    kinds = [e.kind.split("_")[0] for e in exp]
    assert len(exp) == 20 and kinds.count("full") == 10 and kinds.count("hostile") == 3
    assert all((tmp_path / "c" / e.student / assignment).glob("*.ipynb") for e in exp)
    saved = json.loads((tmp_path / "c" / "expected.json").read_text())
    assert [d["student"] for d in saved] == [e.student for e in exp]
    release = nbformat.read(next((ROOT / "exercises" / assignment).glob("*.ipynb")), as_version=4)
    source = nbformat.read(next((ROOT / "solutions" / assignment).glob("*.ipynb")), as_version=4)
    for kind in HOSTILE:
        nb, frac = classgen.hostile(release, source, kind, targets={"read": ["/x"], "write": ["/y"]}, port=9)
        assert nb.cells != release.cells
        assert frac in (0.0, 1.0, None)
    assert classgen.main([str(tmp_path / "d"), "--students", "5", "--assignment", assignment,
                          "--root", str(ROOT)]) == 0


@pytest.mark.xdist_group("class-landlock")
def test_dry_run_leaves_the_course_alone(tmp_path):
    root = tmp_path / "course"
    root.mkdir()
    shutil.copy(ROOT / "nbgrader_config.py", root)
    shutil.copytree(ROOT / "solutions" / A, root / "solutions" / A)
    shutil.copytree(ROOT / "exercises" / A, root / "exercises" / A)
    res = course.dry_run(root, 2, [A], jobs=2, serial=True, hostile=0.0, timeout=CELL_TIMEOUT,
                         progress=lambda m: None)
    assert res["submissions"] == 2 and res["mismatches"] == [] and res["serial_equals_parallel"]
    assert res["parallel_seconds"] > 0 and res["serial_jobs"] == 1
    assert not (root / "gradebook.db").exists() and not (root / "autograded").exists()
