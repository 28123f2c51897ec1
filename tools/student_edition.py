"""Build the students' edition of the course from this repository (the instructors' edition).

    python tools/student_edition.py DEST        # or: make student-edition DEST=<dir>

The students' edition is a git repository of its own, with a fresh history, so that no commit of it
ever held a solution: lectures, the released exercises, the library without the instructors' tooling,
the data, a students' README, ``make lab`` and the library's own tests. Nothing of ``solutions/``
(answers, hidden checks, rubrics), the wrong-answer files, the instructors' tooling
(``lib/mcsensors_instructor``: grading, the sandbox, the class generator, the hidden checks' engine),
the grading secret or the grading tests (``tests/grading``, ``tests/instructor``) goes in.

Rebuilt into the same DEST after the instructors' edition changed, it becomes one ordinary new commit
on top of the last one, which students get with ``git pull``. An unchanged rebuild commits nothing.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# what students get, as it is
COPY = ["lectures", "exercises", "data", "jupyter-config", "lab.py", "pyproject.toml", "requirements.lock",
        "requirements-test.lock", "environment.yml", "LICENSE", ".gitignore"]
# the library, whole; the instructors' tooling (lib/mcsensors_instructor) stays behind
LIBRARY = "lib/mcsensors"
# the library's own tests (and the notebooks' hygiene and execution); not the grading tests
TESTS = ["tests/__init__.py", "tests/conftest.py", "tests/test_data.py", "tests/test_environment.py", "tests/test_lab.py",
         "tests/lib", "tests/notebooks"]
_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", ".ipynb_checkpoints", "*.egg-info", ".pytest_cache")

NBGRADER_CONFIG = '''"""nbgrader settings of the students' edition: Validate runs the visible tests of exercises/."""
import os

c = get_config()  # noqa: F821 (provided by traitlets when it loads this file)

here = os.path.dirname(os.path.abspath(__file__))
c.CourseDirectory.course_id = "mcsensors"
c.CourseDirectory.root = here
c.CourseDirectory.release_directory = "exercises"
# the same per-cell time limit as grading
c.Execute.timeout = 60
c.Execute.interrupt_on_timeout = True
'''


def _students_makefile(root: Path) -> str:
    """The course Makefile without its instructors' part."""
    text = (root / "Makefile").read_text()
    head, sep, _ = text.partition("# ---- instructors")
    if not sep:
        raise SystemExit("Makefile has no '# ---- instructors' section: cannot cut the students' part")
    keep, skipping = [], False
    for line in head.splitlines():
        if line.startswith("\t@echo \"make "):
            skipping = bool(re.search(r"instructors|make (exercises|secret|autograde|feedback|dryrun|student-edition)\b",
                                      line))
        elif not line.startswith("\t@echo \"   "):  # a help line's continuation goes with it
            skipping = False
        if skipping or ("INSTRUCTOR=1" in line and line.lstrip().startswith("@echo")):
            continue
        keep.append(line.replace(", a few more for instructors", ""))
    out = "\n".join(keep).rstrip() + "\n"
    out = re.sub(r"^\.PHONY:.*$", ".PHONY: help lab test setup lock clean", out, flags=re.M)
    out += ("\nclean:\n\trm -rf $(VENV) .pytest_cache\n\tfind . -name __pycache__ -prune -exec rm -rf {} +\n")
    return out


def _section(markdown: str, title: str) -> str:
    """One ``## title`` section of the instructors' README, with its heading."""
    m = re.search(rf"^## {re.escape(title)}\n.*?(?=^## |\Z)", markdown, flags=re.S | re.M)
    return m.group(0).rstrip() + "\n" if m else ""


def _students_readme(root: Path) -> str:
    readme = (root / "README.md").read_text()
    parts = [(root / "tools" / "STUDENTS-README.md").read_text().rstrip() + "\n"]
    for title in ("Conda and Windows", "Data provenance"):
        parts.append(_section(readme, title))
    return "\n".join(p for p in parts if p)


def build_tree(dest: Path, root: Path = ROOT) -> None:
    """Write the students' files of the instructors' edition ``root`` into ``dest``."""
    for name in COPY:
        src = root / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=_IGNORE)
        elif src.exists():
            shutil.copy2(src, dest / name)
    for rel in [LIBRARY, *TESTS]:
        src = root / rel
        if src.is_dir():
            shutil.copytree(src, dest / rel, ignore=_IGNORE)
        else:
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    (dest / "Makefile").write_text(_students_makefile(root))
    (dest / "nbgrader_config.py").write_text(NBGRADER_CONFIG)
    (dest / "README.md").write_text(_students_readme(root))


def _git(dest: Path, *args: str) -> str:
    cmd = ["git", "-C", str(dest), "-c", "user.name=mcsensors course", "-c", "user.email=course@mcsensors.invalid",
           "-c", "commit.gpgsign=false", *args]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out.stdout


def _source_version(root: Path) -> str:
    try:
        return subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty"], check=True,
                              capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def build(dest, message: str | None = None, root=ROOT) -> str | None:
    """Build or update the students' edition in ``dest``; returns the new commit, or None if unchanged."""
    dest, root = Path(dest).resolve(), Path(root).resolve()
    if dest == root or root in dest.parents:
        raise SystemExit(f"DEST must be outside the instructors' repository ({root}), not {dest}")
    if dest.exists() and any(dest.iterdir()) and not (dest / ".git").is_dir():
        raise SystemExit(f"{dest} exists and is not a students' edition (no .git): choose an empty or new folder")
    fresh = not (dest / ".git").is_dir()
    dest.mkdir(parents=True, exist_ok=True)
    if fresh:
        _git(dest, "init", "-q", "-b", "main")
    else:
        for p in dest.iterdir():  # everything is rebuilt: what the new version dropped must go too
            if p.name == ".git":
                continue
            shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
    build_tree(dest, root)
    _git(dest, "add", "-A")
    if not fresh and not _git(dest, "status", "--porcelain").strip():
        return None
    when = _dt.date.today().isoformat()
    msg = message or (f"Course {'release' if fresh else 'update'} {when} "
                      f"(instructors' edition {_source_version(root)})")
    _git(dest, "commit", "-q", "-m", msg)
    return _git(dest, "rev-parse", "HEAD").strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dest", help="folder of the students' edition (created, or updated with a new commit)")
    ap.add_argument("-m", "--message", default=None, help="commit message")
    args = ap.parse_args(argv)
    commit = build(args.dest, args.message)
    if commit is None:
        print(f"{args.dest}: unchanged, nothing committed")
    else:
        print(f"{args.dest}: committed {commit[:12]}. Push it to the repository students clone "
              f"(e.g. `git -C {args.dest} push <students-remote> main`).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
