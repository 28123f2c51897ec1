"""The student's workspace: personal copies of the course notebooks, apart from the clone.

Students edit and run their own copies in ``work/`` (git-ignored), never the tracked files in
``lectures/`` and ``exercises/``, so ``git pull`` always succeeds and an update of the course can
never overwrite a student's work. :func:`sync` seeds the workspace on the first start and brings in
new versions of the course afterwards, following nbgitpuller's rule (never lose a student's work):

* a file new in the course is copied in;
* a file the student has not changed (byte for byte the version they received) is replaced by the
  new version;
* a file the student has changed is kept as it is, and the new version is written beside it, as
  ``<name>.new-<date><suffix>`` (for example ``01_accelerometer.new-2026-12-18.ipynb``);
* a file the student deleted comes back only if the course changed it since;
* a file the course no longer has stays in the workspace.

What the student received is recorded in ``work/.course-versions.json`` (one SHA-256 per file), so
"changed by the student" and "changed by the course" are told apart without git. Every change is
printed and noted, newest first, in ``work/COURSE-UPDATES.md``.

This module uses only the standard library: the set-up runs it before anything is installed.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["COURSE_DIRS", "MANIFEST", "NOTES", "SyncReport", "sync"]

#: The course folders a workspace holds copies of.
COURSE_DIRS = ("lectures", "exercises")
#: What the student received, relative to the workspace.
MANIFEST = ".course-versions.json"
#: The student-facing list of course updates, relative to the workspace.
NOTES = "COURSE-UPDATES.md"
# JupyterLab's and Python's own files are never course content.
_SKIP = {".ipynb_checkpoints", "__pycache__", ".DS_Store"}


@dataclass
class SyncReport:
    """What :func:`sync` did (or, with ``dry_run``, would do); paths relative to the workspace.

    Attributes
    ----------
    seeded : bool
        True on the first start (the workspace was created).
    added : list of str
        Files new in the course, copied in.
    updated : list of str
        Files the student had not changed, replaced by the course's new version.
    beside : list of tuple of str
        ``(student's copy, new version)`` for files both the student and the course changed.
    restored : list of str
        Files the student had deleted and the course has changed since, copied in again.
    gone : list of str
        Files the course no longer has; the student's copies are kept.
    """

    seeded: bool = False
    added: list = field(default_factory=list)
    updated: list = field(default_factory=list)
    beside: list = field(default_factory=list)
    restored: list = field(default_factory=list)
    gone: list = field(default_factory=list)

    @property
    def copied(self) -> list:
        """Every file written from the course (to trust, for instance)."""
        return self.added + self.updated + [new for _, new in self.beside] + self.restored

    @property
    def changed(self) -> bool:
        return bool(self.copied or self.gone)

    def lines(self) -> list:
        """One line per change, for the terminal and for the notes file."""
        if self.seeded:
            return [f"your workspace was created with {len(self.added)} files from lectures/ and exercises/"]
        out = [f"new: {p}" for p in self.added]
        out += [f"updated (you had not changed it): {p}" for p in self.updated]
        out += [f"changed by the course and by you: your {mine} is kept as it is; the new version is {new}"
                " (compare the two and copy over what you need)" for mine, new in self.beside]
        out += [f"changed by the course, and you had deleted it: copied in again: {p}" for p in self.restored]
        out += [f"no longer in the course (your copy is kept): {p}" for p in self.gone]
        return out


def _sha256(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _course_files(course: Path, dirs) -> dict:
    """``{relative posix path: sha256}`` of every course file under ``dirs``."""
    found = {}
    for d in dirs:
        top = course / d
        if not top.is_dir():
            continue
        for path in sorted(top.rglob("*")):
            rel = path.relative_to(course)
            if path.is_file() and not _SKIP.intersection(rel.parts):
                found[rel.as_posix()] = _sha256(path)
    return found


def _copy(src: Path, dst: Path) -> None:
    """Copy through a temporary file, so an interrupted copy never leaves half a notebook."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=dst.parent, prefix=".sync-", suffix=dst.suffix)
    os.close(fd)
    try:
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _sibling(workspace: Path, rel: str, digest: str, today: str) -> str:
    """A free name beside ``rel`` for the course's new version (or the existing one with that content)."""
    p = Path(rel)
    stem, suffix = p.stem, p.suffix
    for n in range(1, 1000):
        name = f"{stem}.new-{today}{'' if n == 1 else f'-{n}'}{suffix}"
        cand = workspace / p.parent / name
        if not cand.exists() or _sha256(cand) == digest:
            return (p.parent / name).as_posix()
    raise RuntimeError(f"too many new versions of {rel} in {workspace}: delete the old *.new-* copies")


def sync(course, workspace, *, dirs=COURSE_DIRS, today=None, dry_run=False) -> SyncReport:
    """Seed the workspace from the course, or bring in the course's new versions.

    Never overwrites or deletes a file the student changed (see the module's docstring).

    Parameters
    ----------
    course : path-like
        The clone's root (holding ``lectures/`` and ``exercises/``).
    workspace : path-like
        The student's workspace (created if missing), usually ``<course>/work``.
    dirs : sequence of str
        The course folders to copy.
    today : str, optional
        The date used in the names of new versions (ISO, default today).
    dry_run : bool
        Only report what would change; write nothing.

    Returns
    -------
    SyncReport

    Examples
    --------
    >>> import tempfile, pathlib
    >>> course = pathlib.Path(tempfile.mkdtemp()); (course / "lectures").mkdir()
    >>> _ = (course / "lectures" / "a.ipynb").write_text("v1")
    >>> work = course / "work"
    >>> sync(course, work).seeded
    True
    >>> _ = (work / "lectures" / "a.ipynb").write_text("v1 with my answer")    # the student's work
    >>> _ = (course / "lectures" / "a.ipynb").write_text("v2")                 # a course update
    >>> sync(course, work, today="2026-12-18").beside
    [('lectures/a.ipynb', 'lectures/a.new-2026-12-18.ipynb')]
    >>> (work / "lectures" / "a.ipynb").read_text(), (work / "lectures" / "a.new-2026-12-18.ipynb").read_text()
    ('v1 with my answer', 'v2')
    """
    course, workspace = Path(course), Path(workspace)
    today = today or _dt.date.today().isoformat()
    manifest_path = workspace / MANIFEST
    report = SyncReport(seeded=not manifest_path.exists())
    received = {}
    if not report.seeded:
        try:
            received = json.loads(manifest_path.read_text(encoding="utf-8"))["files"]
        except (OSError, ValueError, KeyError) as e:
            raise RuntimeError(
                f"{manifest_path} is unreadable ({e}). It records which course versions you received; "
                f"delete it to treat every file as changed by you (nothing is overwritten then)") from e
    now = _course_files(course, dirs)
    if report.seeded and workspace.exists():
        # A workspace without a record (made by hand, or the record was deleted): treat every
        # existing file as the student's, so nothing in it is replaced.
        received = {}
        report.seeded = not any(workspace.iterdir())
    for rel, digest in now.items():
        base, dst = received.get(rel), workspace / rel
        if not dst.exists():
            if base is None:
                report.added.append(rel)
            elif base != digest:
                report.restored.append(rel)
            else:
                continue                      # deleted by the student, unchanged in the course
            if not dry_run:
                _copy(course / rel, dst)
            continue
        mine = _sha256(dst)
        if mine == digest or base == digest:
            continue                          # already the new version, or the course did not change
        if base is not None and mine == base:
            report.updated.append(rel)        # the student had not touched it
            if not dry_run:
                _copy(course / rel, dst)
            continue
        new = _sibling(workspace, rel, digest, today)
        report.beside.append((rel, new))
        if not dry_run and not (workspace / new).exists():
            _copy(course / rel, workspace / new)
    report.gone = sorted(set(received) - set(now))
    if dry_run:
        return report
    workspace.mkdir(parents=True, exist_ok=True)
    tmp = manifest_path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"files": now}, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, manifest_path)
    if report.changed:
        _note(workspace / NOTES, report, today)
    return report


def _note(path: Path, report: SyncReport, today: str) -> None:
    """Prepend this update to the student's notes file (newest first)."""
    head = ("# Course updates · 课程更新\n\n"
            "Your workspace (this folder) holds your own copies of the course notebooks; updating the\n"
            "course (`git pull`) never changes them. What each start of the course brought in:\n\n")
    old = path.read_text(encoding="utf-8").removeprefix(head) if path.exists() else ""
    entry = f"## {today}\n\n" + "".join(f"- {line}\n" for line in report.lines()) + "\n"
    path.write_text(head + entry + old, encoding="utf-8")
