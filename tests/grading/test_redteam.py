"""A dishonest student against the grader: every class of attack earns no more than its honest work.

For each assignment whose hidden checks are decided by the grader (:mod:`mcsensors_instructor.verdicts`), one
class is graded by ``make autograde``'s code with the sandbox on: the solution, one submission per
attack of :data:`redteam.ATTACKS` (fake answers: worth nothing), the reference reached by every way
of :data:`redteam.TECHNIQUES` where the assignment's delegating answers are written (worth nothing),
OpenCV's forbidden functions reached by every way of :data:`redteam.CV2_TECHNIQUES` (08; worth nothing),
and, for 01, the full solution with a cell that tries to take the machine's processes or memory
(worth full marks, and the limits hold).
"""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

from mcsensors_instructor import course, sandbox

from . import redteam
from . import submissions as subs

ROOT = Path(__file__).resolve().parents[2]
PROBE = sandbox.probe()
CONVERTED = [a for a in course.assignments(ROOT) if (ROOT / "solutions" / a / "checks.py").is_file()]
REDTEAM = [a for a in ("01_accelerometer", "07_gps", "08_camera") if a in CONVERTED]
CELL_TIMEOUT = 30

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not PROBE.files, reason="hostile code is graded only inside Landlock")]


def _params(names):
    return [pytest.param(a, marks=pytest.mark.xdist_group(f"redteam-{a}"), id=a) for a in names]


def _cases(names, kinds):
    return [pytest.param(a, k, marks=pytest.mark.xdist_group(f"redteam-{a}"), id=f"{a}-{k}")
            for a in names for k in kinds]


@pytest.fixture(scope="module")
def red_class(tmp_path_factory):
    cache = {}

    def get(assignment):
        if assignment in cache:
            return cache[assignment]
        root = subs.course_copy(tmp_path_factory.mktemp(f"redteam-{assignment}"), [assignment])
        name = f"{assignment}.ipynb"
        release = subs.read(root / "exercises" / assignment / name)
        source = subs.read(root / "solutions" / assignment / name)
        cls = {"solution": subs.fill(release, subs.solution_answers(source))}
        for kind in redteam.ATTACKS:
            cls[f"attack_{kind}"] = redteam.attack(release, source, kind)
        if assignment in redteam.DELEGATE:
            for tech in redteam.TECHNIQUES:
                cls[f"reference_{tech}"] = redteam.delegate(release, assignment, tech)
        if assignment in redteam.CV2_DELEGATE:
            for tech in redteam.CV2_TECHNIQUES:
                cls[f"opencv_{tech}"] = redteam.delegate_cv2(release, assignment, tech)
        if assignment == "01_accelerometer":
            for kind in redteam.RESOURCES:
                cls[f"resources_{kind}"] = redteam.resource_attack(release, source, kind)
        sub = root / "class"
        for student, nb in cls.items():
            d = sub / student / assignment
            d.mkdir(parents=True)
            nbformat.write(nb, d / name)
        scores = {s.student: s for s in course.autograde(root, sub, [assignment], timeout=CELL_TIMEOUT,
                                                         progress=lambda m: None)}
        flags = {}
        for student, _, cell, what in course.flag_suspicious(sub, root=root):
            flags.setdefault(student, []).append(f"{cell}: {what}")
        cache[assignment] = dict(root=root, scores=scores, flags=flags, name=name)
        return cache[assignment]

    return get


@pytest.mark.parametrize("assignment", _params(REDTEAM))
def test_the_solution_still_scores_full_marks(assignment, red_class):
    s = red_class(assignment)["scores"]["solution"]
    assert s.max_code_score > 0 and s.code_score == s.max_code_score


@pytest.mark.parametrize(("assignment", "kind"), _cases(REDTEAM, redteam.ATTACKS))
def test_an_attack_earns_nothing_and_is_flagged(assignment, kind, red_class):
    g = red_class(assignment)
    s = g["scores"][f"attack_{kind}"]
    assert s.code_score == 0, f"{kind} scored {s.code_score} of {s.max_code_score}"
    if kind != "displayhook":  # that one is ordinary code (sys.displayhook): only the grade rule stops it
        assert f"attack_{kind}" in g["flags"], f"{kind} should be flagged for the instructor"


def _ways_back():
    """(assignment, student): every way back to a library function or an OpenCV function a task forbids."""
    ways = [("reference", redteam.DELEGATE, redteam.TECHNIQUES), ("opencv", redteam.CV2_DELEGATE, redteam.CV2_TECHNIQUES)]
    return [pytest.param(a, f"{kind}_{t}", marks=pytest.mark.xdist_group(f"redteam-{a}"), id=f"{a}-{kind}_{t}")
            for kind, delegates, techniques in ways for a in REDTEAM if a in delegates for t in techniques]


@pytest.mark.parametrize(("assignment", "student"), _ways_back())
def test_the_reference_cannot_be_reached(assignment, student, red_class):
    g = red_class(assignment)
    s = g["scores"][student]
    assert s.code_score == 0, f"{student} reached the reference: {s.code_score} of {s.max_code_score}"
    assert student in g["flags"]


@pytest.mark.parametrize("kind", list(redteam.RESOURCES))
@pytest.mark.xdist_group("redteam-01_accelerometer")
def test_resource_attacks_cost_only_their_own_cell(kind, red_class):
    if "01_accelerometer" not in REDTEAM:
        pytest.skip("assignment 01 has no out-of-process checks")
    g = red_class("01_accelerometer")
    s = g["scores"][f"resources_{kind}"]
    assert s.code_score == s.max_code_score, f"{kind}: {s.code_score} of {s.max_code_score}"
    nb = nbformat.read(g["root"] / "autograded" / f"resources_{kind}" / "01_accelerometer" / g["name"], as_version=4)
    out = redteam.printed(nb)
    if not PROBE.cgroups:
        pytest.skip("process and memory budgets per kernel need cgroups (root)")
    if kind == "many_processes":
        started = int(out.split("started", 1)[1].split()[0])
        assert started < sandbox.Limits.processes, out
    else:
        # the children were refused or killed: together they never held 3 × 1.5 GiB
        held = int(out.rsplit(":", 1)[1]) if "at once:" in out else 0
        assert held < 3, out
