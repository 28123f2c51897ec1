"""The students' edition (tools/student_edition.py): complete on its own, and nothing secret in it.

Built into a temporary folder, updated once, and read as a student who clones it would: every file
and every blob of its git history is searched for the solutions' answers, hidden checks, rubrics,
wrong answers and grading tools.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.xdist_group("student-edition")


def _tool():
    spec = importlib.util.spec_from_file_location("student_edition", ROOT / "tools" / "student_edition.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _instructor_copy(dest: Path) -> Path:
    """The parts of the instructors' edition the build reads (so a test can change them)."""
    for name in ["lectures", "exercises", "data", "lib", "jupyter-config", "tests", "tools", "solutions",
                 "pyproject.toml", "requirements.lock", "environment.yml", "LICENSE", ".gitignore", "Makefile",
                 "README.md", "nbgrader_config.py"]:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(src, dest / name)
    return dest


@pytest.fixture(scope="module")
def edition(tmp_path_factory):
    """(instructors' copy, edition folder, a student's clone made before an update, first commit)."""
    tool = _tool()
    src = _instructor_copy(tmp_path_factory.mktemp("instructors"))
    dest = tmp_path_factory.mktemp("edition") / "mcsensors-students"
    first = tool.build(dest, root=src)
    clone = tmp_path_factory.mktemp("student") / "clone"
    subprocess.run(["git", "clone", "-q", str(dest), str(clone)], check=True)
    # a course update: a lecture changes, an exercise gains a line
    lec = src / "lectures" / "00_overview.ipynb"
    nb = nbformat.read(lec, as_version=4)
    nb.cells[0].source += "\n\nUpdate test: this line was added after the first release."
    nbformat.write(nb, lec)
    return tool, src, dest, clone, first


def _git(where, *args) -> str:
    return subprocess.run(["git", "-C", str(where), *args], check=True, capture_output=True, text=True).stdout


def _secret_lines() -> dict[str, str]:
    """Lines that must never reach students, with where each comes from.

    Only lines that do not also appear in what students get anyway (the library, the lectures and
    the release): the library implements what the assignments ask, and ships (see INSTRUCTORS.md).
    """
    tool = _tool()
    files = [p for d in (tool.LIBRARY, "lectures", "exercises", "tests/lib", "tests/notebooks")
             for p in (ROOT / d).rglob("*")]
    files += list((ROOT / "tests").glob("*.py"))
    shipped = "\n".join(p.read_text(errors="replace") for p in files if p.is_file() and p.suffix in (".py", ".ipynb"))
    shipped_lines = {line.strip() for line in shipped.replace("\\n", "\n").splitlines()}
    out = {}

    def add(text, where, min_len):
        for line in text.splitlines():
            s = line.strip()
            if len(s) >= min_len and not s.startswith("#") and s not in shipped_lines:
                out.setdefault(s, where)

    for nbpath in sorted((ROOT / "solutions").glob("*/*.ipynb")):
        nb = nbformat.read(nbpath, as_version=4)
        for c in nb.cells:
            for region in re.findall(r"### BEGIN (?:SOLUTION|HIDDEN TESTS)\n(.*?)### END", c.source, re.S):
                add(region, f"{nbpath.name}: {c.id}", 20)
            md = c.metadata.get("nbgrader", {})
            if c.cell_type == "markdown" and md.get("solution"):  # model answers and rubrics
                add(c.source, f"{nbpath.name}: {c.id}", 30)
    instructors = [p for d in ("tests/grading", "tests/instructor", "lib/mcsensors_instructor")
                   for p in (ROOT / d).rglob("*.py")]
    for p in sorted((ROOT / "solutions").glob("*/checks.py")) + sorted(instructors):
        add(p.read_text(), str(p.relative_to(ROOT)), 40)
    return out


def test_the_edition_holds_what_students_need_and_no_instructor_file(edition):
    _, _, dest, _, _ = edition
    for need in ("README.md", "Makefile", "nbgrader_config.py", "pyproject.toml", "requirements.lock",
                 "lectures/00_overview.ipynb", "exercises/01_accelerometer/01_accelerometer.ipynb",
                 "lib/mcsensors/accelerometer.py", "lib/mcsensors/grading.py", "data/SHA256SUMS",
                 "tests/lib/test_accelerometer.py"):
        assert (dest / need).is_file(), need
    files = {str(p.relative_to(dest)) for p in dest.rglob("*") if p.is_file() and ".git" not in p.parts}
    bad = [f for f in files if f.startswith(("solutions/", "tests/grading/", "tests/instructor/", "tools/",
                                             "lib/mcsensors_instructor/"))
           or Path(f).name in ("checks.py", "course.py", "sandbox.py", "classgen.py", "verdicts.py", "codeflags.py",
                               "INSTRUCTORS.md", "test_course.py", "test_verdicts.py")]
    assert not bad, f"instructor files in the students' edition: {bad[:5]}"
    make = (dest / "Makefile").read_text()
    assert "autograde" not in make and "solutions" not in make and "lab:" in make and "test:" in make
    readme = (dest / "README.md").read_text()
    assert "students' edition" in readme and "## Data provenance" in readme


def test_no_answer_hidden_check_or_rubric_anywhere_in_its_history(edition):
    tool, src, dest, _, _ = edition
    assert tool.build(dest, root=src) is not None  # the update: history now has two commits
    secret = _secret_lines()
    assert len(secret) > 200, "the search should have plenty of solution lines to look for"
    objects = _git(dest, "rev-list", "--objects", "--all").split()
    blobs = subprocess.run(["git", "-C", str(dest), "cat-file", "--batch-check=%(objectname) %(objecttype)"],
                           input="\n".join(objects), capture_output=True, text=True, check=True).stdout
    shas = [line.split()[0] for line in blobs.splitlines() if line.endswith(" blob")]
    text = subprocess.run(["git", "-C", str(dest), "cat-file", "--batch"], input="\n".join(shas).encode(),
                          capture_output=True, check=True).stdout.decode("utf-8", "replace")
    text = text.replace("\\n", "\n").replace('\\"', '"')  # notebook JSON strings, as lines
    have = {line.strip() for line in text.splitlines()}
    leaked = [(line, where) for line, where in secret.items() if line in have]
    assert not leaked, f"{len(leaked)} secret lines in the students' history, e.g. {leaked[:3]}"
    for nbpath in dest.rglob("*.ipynb"):
        body = nbpath.read_text()
        for marker in ("BEGIN SOLUTION", "BEGIN HIDDEN TESTS", "**Rubric", "Model answer"):
            assert marker not in body, f"{marker!r} in {nbpath.relative_to(dest)}"


def test_an_update_is_one_new_commit_that_a_student_pulls(edition):
    tool, src, dest, clone, first = edition
    assert tool.build(dest, root=src) is None  # unchanged: nothing new (the update was built above)
    log = _git(dest, "log", "--format=%H %P").splitlines()
    assert len(log) == 2 and log[0].split()[1] == first, "an update must be a child of the last release"
    subprocess.run(["git", "-C", str(clone), "pull", "-q", "--ff-only"], check=True,
                   env={**os.environ, "GIT_TERMINAL_PROMPT": "0"})
    assert "this line was added after the first release" in (clone / "lectures" / "00_overview.ipynb").read_text()


@pytest.mark.slow
def test_the_edition_works_on_its_own(edition, tmp_path):
    """Its library (without the instructors' modules), tests and Validate, in the edition's folder."""
    _, _, dest, _, _ = edition
    env = {**os.environ, "PYTHONPATH": str(dest / "lib"), "MCSENSORS_DATA": str(dest / "data")}
    env.pop("MCSENSORS_SECRET", None)
    py = sys.executable
    probe = subprocess.run([py, "-c", "import mcsensors, mcsensors.accelerometer, mcsensors.widgets; "
                            "print(mcsensors.__file__)"], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert probe.returncode == 0 and str(dest) in probe.stdout, probe.stderr
    # a sample of the edition's own suite (all of it passed when built by hand: 700 tests)
    tests = subprocess.run([py, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist",
                            "tests/lib/test_accelerometer.py", "tests/lib/test_grading.py", "tests/test_data.py",
                            "lib/mcsensors/accelerometer.py", "lib/mcsensors/grading.py"],
                           env=env, cwd=dest, capture_output=True, text=True)
    assert tests.returncode == 0, tests.stdout[-2000:]
    # Validate, as the toolbar button does it: runs the visible tests, reports the unanswered tasks
    nbgrader = str(Path(py).parent / "nbgrader")
    val = subprocess.run([nbgrader, "validate", "exercises/04_ultrasonic/04_ultrasonic.ipynb"], env=env, cwd=dest,
                         capture_output=True, text=True, timeout=600)
    assert "NotImplementedError" in val.stdout + val.stderr and "Traceback (most recent call last)" not in val.stderr
    dry = subprocess.run(["make", "-n", "lab"], cwd=dest, capture_output=True, text=True)
    assert dry.returncode == 0 and "lab.py" in dry.stdout
