"""mcsensors.workspace: seeding the student's workspace and bringing in course updates (issue 17).

A course in a temporary folder, a student who edits, and fake course updates: nothing the student
changed is ever overwritten or deleted, and every change is reported.
"""

from __future__ import annotations

import json

import pytest

from mcsensors import workspace

DAY = "2026-12-18"


@pytest.fixture
def course(tmp_path):
    c = tmp_path / "course"
    for rel, text in {"lectures/00_overview.ipynb": "overview v1", "lectures/01_acc.ipynb": "acc v1",
                      "exercises/01_acc/01_acc.ipynb": "ex v1", "exercises/01_acc/.ipynb_checkpoints/x.ipynb": "no"}.items():
        (c / rel).parent.mkdir(parents=True, exist_ok=True)
        (c / rel).write_text(text)
    return c


def _read(ws, rel):
    return (ws / rel).read_text()


def test_first_start_seeds_and_a_second_start_changes_nothing(course):
    ws = course / "work"
    r = workspace.sync(course, ws, today=DAY)
    assert r.seeded and sorted(r.added) == ["exercises/01_acc/01_acc.ipynb", "lectures/00_overview.ipynb",
                                            "lectures/01_acc.ipynb"]
    assert not (ws / "exercises/01_acc/.ipynb_checkpoints").exists()
    assert "created" in r.lines()[0] and (ws / workspace.NOTES).exists()
    again = workspace.sync(course, ws, today=DAY)
    assert not again.seeded and not again.changed and again.lines() == []


def test_update_keeps_the_students_work_and_puts_new_versions_beside_it(course):
    ws = course / "work"
    workspace.sync(course, ws, today=DAY)
    (ws / "lectures/01_acc.ipynb").write_text("acc v1 + my notes")                  # student edits
    (ws / "exercises/01_acc/01_acc.ipynb").write_text("ex v1 + my answer")
    (ws / "lectures/mine.ipynb").write_text("my own notebook")
    # the course is updated: both edited notebooks change, the overview (untouched) changes, one is new
    (course / "lectures/01_acc.ipynb").write_text("acc v2")
    (course / "exercises/01_acc/01_acc.ipynb").write_text("ex v2")
    (course / "lectures/00_overview.ipynb").write_text("overview v2")
    (course / "lectures/02_gyro.ipynb").write_text("gyro v1")
    r = workspace.sync(course, ws, today=DAY)
    assert _read(ws, "lectures/01_acc.ipynb") == "acc v1 + my notes"
    assert _read(ws, "exercises/01_acc/01_acc.ipynb") == "ex v1 + my answer"
    assert _read(ws, "lectures/mine.ipynb") == "my own notebook"
    assert sorted(r.beside) == [("exercises/01_acc/01_acc.ipynb", f"exercises/01_acc/01_acc.new-{DAY}.ipynb"),
                                ("lectures/01_acc.ipynb", f"lectures/01_acc.new-{DAY}.ipynb")]
    assert _read(ws, f"lectures/01_acc.new-{DAY}.ipynb") == "acc v2"
    assert _read(ws, f"exercises/01_acc/01_acc.new-{DAY}.ipynb") == "ex v2"
    assert r.updated == ["lectures/00_overview.ipynb"] and _read(ws, "lectures/00_overview.ipynb") == "overview v2"
    assert r.added == ["lectures/02_gyro.ipynb"]
    notes = (ws / workspace.NOTES).read_text()
    assert f"lectures/01_acc.new-{DAY}.ipynb" in notes and "your lectures/01_acc.ipynb is kept" in notes
    # nothing more happens on the next start; a second update gets a second, distinct name
    assert not workspace.sync(course, ws, today=DAY).changed
    (course / "lectures/01_acc.ipynb").write_text("acc v3")
    r3 = workspace.sync(course, ws, today=DAY)
    assert r3.beside == [("lectures/01_acc.ipynb", f"lectures/01_acc.new-{DAY}-2.ipynb")]
    assert _read(ws, f"lectures/01_acc.new-{DAY}.ipynb") == "acc v2"
    later = (ws / workspace.NOTES).read_text()
    assert later.index(f"new-{DAY}-2.ipynb") < later.index(f"01_acc.new-{DAY}.ipynb "), "newest first"


def test_deleted_and_removed_files(course):
    ws = course / "work"
    workspace.sync(course, ws, today=DAY)
    (ws / "lectures/01_acc.ipynb").unlink()
    (ws / "lectures/00_overview.ipynb").unlink()
    assert not workspace.sync(course, ws, today=DAY).changed        # deleted, unchanged: stays deleted
    (course / "lectures/01_acc.ipynb").write_text("acc v2")         # changed in the course: comes back
    (course / "exercises/01_acc/01_acc.ipynb").unlink()             # gone from the course: copy kept
    r = workspace.sync(course, ws, today=DAY)
    assert r.restored == ["lectures/01_acc.ipynb"] and _read(ws, "lectures/01_acc.ipynb") == "acc v2"
    assert r.gone == ["exercises/01_acc/01_acc.ipynb"] and _read(ws, "exercises/01_acc/01_acc.ipynb") == "ex v1"
    assert not (ws / "lectures/00_overview.ipynb").exists()


def test_a_workspace_without_its_record_loses_nothing(course):
    ws = course / "work"
    (ws / "lectures").mkdir(parents=True)
    (ws / "lectures/01_acc.ipynb").write_text("mine")
    r = workspace.sync(course, ws, today=DAY)
    assert not r.seeded and r.beside == [("lectures/01_acc.ipynb", f"lectures/01_acc.new-{DAY}.ipynb")]
    assert _read(ws, "lectures/01_acc.ipynb") == "mine"


def test_dry_run_writes_nothing_and_a_broken_record_is_a_clear_error(course):
    ws = course / "work"
    assert workspace.sync(course, ws, dry_run=True).seeded and not ws.exists()
    workspace.sync(course, ws, today=DAY)
    (ws / workspace.MANIFEST).write_text("{not json")
    with pytest.raises(RuntimeError, match="delete it"):
        workspace.sync(course, ws)
    (ws / workspace.MANIFEST).write_text(json.dumps({"files": {}}))
    assert not workspace.sync(course, ws, today=DAY).copied   # every file is the student's now, and equal
