"""Build student submissions from the release and the solution notebooks.

A submission is the released notebook with some answer cells filled in: with
the solution (markers removed), with a plausible wrong answer from
``wrong/<assignment>.py``, or mangled in one of the hostile ways below.
"""

from __future__ import annotations

import importlib
import shutil
from pathlib import Path

import nbformat

from mcsensors_instructor import course
from mcsensors_instructor.classgen import _insert_after_setup, answer_ids, fill, solution_answers
from mcsensors_instructor.classgen import hostile as hostile_kind

__all__ = ["answer_ids", "fill", "solution_answers", "wrong_answers", "hostile", "read", "course_copy"]

ROOT = Path(__file__).resolve().parents[2]

# the round trip's names for mcsensors_instructor.classgen's hostile kinds (kept: they are the test ids)
_KINDS = {"edits_test_cells": "edits_tests", "endless_loop": "endless_loop",
          "endless_loop_in_answer": "endless_loop_in_answer", "deletes_test_cells": "deletes_tests",
          "deletes_one_test_cell_of_full": "deletes_one_test_of_full", "sys_exit": "sys_exit",
          "sys_exit_in_answer": "sys_exit_in_answer"}


def wrong_answers(assignment):
    """``{name: {cell id: source}}``: plausible wrong answers kept beside these tests."""
    mod = importlib.import_module(f"{__package__}.wrong.a{assignment}")
    return mod.WRONG


def hostile(release_nb, source_nb):
    """``{name: (notebook, expected fraction of the autograded points)}``.

    Each one does something a grader must survive; the honest part (solution
    answers or none) fixes what it may earn, so any extra point is a bug. The
    notebooks come from :func:`mcsensors_instructor.classgen.hostile`, plus a failing import.
    """
    out = {name: hostile_kind(release_nb, source_nb, kind) for name, kind in _KINDS.items()}
    full = fill(release_nb, solution_answers(source_nb))
    out["raises_at_import"] = (_insert_after_setup(full, "import this_module_does_not_exist"), 1.0)
    return out


def read(path):
    return nbformat.read(path, as_version=4)


def course_copy(root, assignments) -> Path:
    """A throwaway course in ``root`` (created) with ``assignments``' sources, released there.

    Grading tests work on such a copy, never on the repository's own gradebook or release.
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    shutil.copy(ROOT / "nbgrader_config.py", root)
    for a in assignments:
        shutil.copytree(ROOT / "solutions" / a, root / "solutions" / a)
    course.release(root, list(assignments))
    return root
