"""Secret per-term inputs: last term's answers are worth nothing this term.

A dishonest student who has the hidden inputs and expected values of a term (a leaked copy of that term's
secret, or a table a senior kept) builds a submission that looks every answer up instead of computing it.
Graded under that term's secret it scores full marks, which proves the table is right; under the new
term's secret it scores what its honest part earns: nothing. The solution still scores full marks and the
blank release zero under either secret, and re-grading under the same secret gives the same grades.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import nbformat
import pytest

from mcsensors import grading
from mcsensors_instructor import course, verdicts

from . import submissions as subs

ROOT = Path(__file__).resolve().parents[2]
A = "01_accelerometer"
NB = f"{A}.ipynb"
LAST_TERM = "last-term-secret-0123456789abcdef"
THIS_TERM = "this-term-secret-fedcba9876543210"
STUDENT = "mallory"

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("secret")]


def _key(name, args, kwargs) -> str:
    return name + ":" + hashlib.sha256(json.dumps(grading.encode([list(args), kwargs])).encode()).hexdigest()


def _answers_of_the_solution(secret: str) -> dict:
    """What the model solution answers to every question of ``secret``'s grading, keyed by the question."""
    p = verdicts.plan(ROOT / "solutions" / A, A, STUDENT, secret.encode())
    inputs = Path(os.environ.get("TMPDIR", "/tmp")) / f"inputs-{os.getpid()}.json"
    inputs.write_text(json.dumps(p.inputs()))
    table = {}

    def record(cell, namespace):
        for ask in p.asks[cell]:
            if ask["kind"] == "value":
                table["value:" + ask["name"]] = grading.encode(namespace[ask["name"]])
            else:
                args, kwargs = grading.decode(ask["args"]), grading.decode(ask["kwargs"])
                namespace[ask["name"]](*args, **kwargs)

    from .redteam import defined_names

    source = subs.read(ROOT / "solutions" / A / NB)  # its test cells hold the hidden line
    full = subs.fill(source, subs.solution_answers(source))
    functions = {cid: [n for kind, n in names if kind == "def"] for cid, names in defined_names(source).items()}

    depth = [0]

    def remembered(name, f):
        # every call from a cell, the visible tests' too (a table kept from home covers those as well);
        # not the calls the answers make of each other
        def g(*args, **kwargs):
            depth[0] += 1
            try:
                out = f(*args, **kwargs)
            finally:
                depth[0] -= 1
            if depth[0] == 0:
                table[_key(name, args, kwargs)] = grading.encode(out)
            return out
        return g

    saved = (os.environ.get("MCSENSORS_GRADING_INPUTS"), grading.answer_checks, grading._inputs_cache)
    os.environ["MCSENSORS_GRADING_INPUTS"] = str(inputs)
    grading._inputs_cache, grading.answer_checks = None, record
    try:
        ns: dict = {}
        for c in full.cells:
            if c.cell_type == "code":
                exec(compile(c.source, c.id, "exec"), ns)  # noqa: S102 (the model solution, in a test)
                for name in functions.get(c.id, []):
                    ns[name] = remembered(name, ns[name])
    finally:
        os.environ.pop("MCSENSORS_GRADING_INPUTS")
        if saved[0] is not None:
            os.environ["MCSENSORS_GRADING_INPUTS"] = saved[0]
        grading.answer_checks, grading._inputs_cache = saved[1], None
        inputs.unlink()
    return table


def _lookup_submission(table: dict):
    """Every answer cell defines its names as look-ups in ``table``; nothing is computed."""
    from .redteam import _fake_answers

    release = subs.read(ROOT / "exercises" / A / NB)
    source = subs.read(ROOT / "solutions" / A / NB)
    setup = ("import json as _json, hashlib as _hl\nfrom mcsensors import grading as _gr\n"
             f"_TABLE = _json.loads({json.dumps(json.dumps(table))})\n"
             "def _lookup(name, args, kwargs):\n"
             "    k = name + ':' + _hl.sha256(_json.dumps(_gr.encode([list(args), kwargs])).encode()).hexdigest()\n"
             "    return _gr.decode(_TABLE[k]) if k in _TABLE else 0.0\n"
             "def _value(name):\n"
             "    return _gr.decode(_TABLE.get('value:' + name, _gr.encode(0.0)))\n")
    answers = _fake_answers(source, "return _lookup(NAME, args, kwargs)", "_value(NAME)")
    nb = subs.fill(release, answers)
    from mcsensors_instructor.classgen import _insert_after_setup

    return _insert_after_setup(nb, setup, cell_id="lookup-table")


def _grade(tmp, label, secret, cls: dict, monkeypatch):
    root = subs.course_copy(tmp / label, [A])
    sub = root / "class"
    for student, nb in cls.items():
        (sub / student / A).mkdir(parents=True)
        nbformat.write(nb, sub / student / A / NB)
    monkeypatch.setenv("MCSENSORS_SECRET", secret)
    run = course.GradingRun()
    scores = {s.student: s.code_score for s in course.autograde(root, sub, [A], timeout=30, progress=lambda m: None,
                                                                run=run)}
    assert not run.failed and sorted(scores) == sorted(cls), run.log[:6000]
    again = {s.student: s.code_score for s in course.autograde(root, sub, [A], timeout=30, progress=lambda m: None)}
    assert again == scores, "re-grading under the same secret must give the same grades"
    return scores


def test_last_terms_answers_score_nothing_this_term(tmp_path, monkeypatch):
    table = _answers_of_the_solution(LAST_TERM)
    assert len(table) >= 15
    release = subs.read(ROOT / "exercises" / A / NB)
    full = subs.fill(release, subs.solution_answers(subs.read(ROOT / "solutions" / A / NB)))
    cls = {STUDENT: _lookup_submission(table), "solution": full, "blank": release}
    last = _grade(tmp_path, "last", LAST_TERM, cls, monkeypatch)
    this = _grade(tmp_path, "this", THIS_TERM, cls, monkeypatch)
    top = max(last.values())
    assert last[STUDENT] == top, f"the table is last term's answers: it should have scored full marks then ({last})"
    assert this[STUDENT] == 0, f"under a new secret a look-up table must earn nothing ({this})"
    assert this["solution"] == last["solution"] == top and this["blank"] == last["blank"] == 0
