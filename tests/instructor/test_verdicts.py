"""The grader's half of the hidden checks: secret, inputs, verdicts, grade rule, stubbed library."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from nbformat.v4 import new_code_cell, new_notebook, new_output

from mcsensors import grading
from mcsensors_instructor import course, verdicts

from ..grading import redteam

ROOT = Path(__file__).resolve().parents[2]
A01 = ROOT / "solutions" / "01_accelerometer"


def test_no_secret_says_how_to_make_one(monkeypatch, tmp_path):
    monkeypatch.delenv("MCSENSORS_SECRET", raising=False)
    monkeypatch.setenv("MCSENSORS_SECRET_FILE", str(tmp_path / "nope"))
    with pytest.raises(verdicts.MissingSecret, match="make secret"):
        verdicts.load_secret()


def test_autograde_refuses_to_grade_without_a_secret(monkeypatch, tmp_path):
    monkeypatch.delenv("MCSENSORS_SECRET", raising=False)
    monkeypatch.setenv("MCSENSORS_SECRET_FILE", str(tmp_path / "nope"))
    (tmp_path / "class" / "alice" / "01_accelerometer").mkdir(parents=True)
    (tmp_path / "class" / "alice" / "01_accelerometer" / "01_accelerometer.ipynb").write_text("{}")
    with pytest.raises(course.CourseError, match="no course secret.*make secret"):
        course.autograde(ROOT, tmp_path / "class", ["01_accelerometer"])


def test_new_secret_is_private_and_never_overwritten(monkeypatch, tmp_path):
    monkeypatch.delenv("MCSENSORS_SECRET", raising=False)
    p = verdicts.new_secret(tmp_path / "s")
    assert stat.S_IMODE(p.stat().st_mode) == 0o600 and len(p.read_text().strip()) == 64
    assert verdicts.load_secret(p) == p.read_text().strip().encode()
    with pytest.raises(FileExistsError, match="--force"):
        verdicts.new_secret(tmp_path / "s")
    out = subprocess.run([sys.executable, "-m", "mcsensors_instructor.verdicts", "new", "--path", str(tmp_path / "t")],
                         capture_output=True, text=True)
    assert out.returncode == 0 and (tmp_path / "t").is_file() and "Keep it outside the repository" in out.stdout


def test_inputs_follow_the_secret_and_hold_no_expected_value():
    a = verdicts.plan(A01, "01_accelerometer", "alice", b"secret-of-term-1-0123456789")
    again = verdicts.plan(A01, "01_accelerometer", "alice", b"secret-of-term-1-0123456789")
    b = verdicts.plan(A01, "01_accelerometer", "alice", b"secret-of-term-2-0123456789")
    bob = verdicts.plan(A01, "01_accelerometer", "bob", b"secret-of-term-1-0123456789")
    assert json.dumps(a.inputs()) == json.dumps(again.inputs()), "re-grading must ask the same questions"
    assert a.inputs() != b.inputs() and a.inputs() != bob.inputs() and a.seeds != b.seeds
    assert set(a.seeds) == {"raw", "session"} and sorted(a.asks) == [f"01-t{k}-tests" for k in range(1, 8)]
    # task 4 asks for the student's values only: nothing of the reference's answer travels to the kernel
    assert a.asks["01-t4-tests"] == [{"kind": "value", "name": "K_a"}, {"kind": "value", "name": "b_a"}]
    ref = verdicts.Checker(b"x" * 20, "01_accelerometer", "alice", "c", {})
    assert ref.seed("raw") != verdicts.Checker(b"y" * 20, "01_accelerometer", "alice", "c", {}).seed("raw")


def _graded(gid, outputs):
    c = new_code_cell("check()", id=gid)
    c.metadata["nbgrader"] = {"grade": True, "solution": False, "locked": True, "points": 1, "grade_id": gid}
    c.outputs = outputs
    return c


def _report(cell, results):
    return new_output("display_data", data={grading.ANSWERS_MIME: {"cell": cell, "results": results},
                                            "text/plain": "answers"})


def _plan_of(check):
    return verdicts.Plan("x", "s", {"t1": check}, b"k" * 20, {}, {"t1": [{"kind": "value", "name": "v"}]}, {})


def test_the_grade_rule_cannot_be_talked_round():
    def check(c):
        c.close("v", c.value("v"), 2.0)

    plan = _plan_of(check)
    good = [{"ok": grading.encode(2.0)}]
    bad = [{"ok": grading.encode(3.0)}]
    cases = {
        "passes": [_report("t1", good)],
        "wrong value": [_report("t1", bad)],
        # an execute_result first: nbgrader alone would give full marks for it
        "execute_result": [new_output("execute_result", data={"text/plain": "1.0"}, execution_count=1),
                           _report("t1", bad)],
        "no report": [new_output("stream", name="stdout", text="hello")],
        "reported twice": [_report("t1", good), _report("t1", good)],
        "report of another cell": [_report("t2", good)],
        "error in the cell": [_report("t1", good), new_output("error", ename="ValueError", evalue="x", traceback=[])],
        "stderr": [_report("t1", good), new_output("stream", name="stderr", text="warning")],
    }
    from nbgrader.utils import determine_grade

    for what, outs in cases.items():
        nb = new_notebook(cells=[_graded("t1", outs)])
        verdicts.apply(nb, plan)
        cell = nb.cells[0]
        assert all(grading.ANSWERS_MIME not in o.get("data", {}) for o in cell.outputs), "reports stay out"
        assert all(o.output_type != "execute_result" for o in cell.outputs)
        score, _ = determine_grade(cell)
        assert score == (1.0 if what == "passes" else 0.0), what
    nb = new_notebook(cells=[_graded("t1", [_report("t1", bad)])])
    verdicts.apply(nb, plan)
    assert nb.cells[0].outputs[0].evalue.startswith("v is 3, expected 2")


def test_a_student_error_becomes_a_readable_verdict():
    def check(c):
        c.close("f(1)", c.call("f", 1.0), 2.0)

    plan = verdicts.Plan("x", "s", {"t1": check}, b"k" * 20, {}, {"t1": [{"kind": "call", "name": "f"}]}, {})
    v = verdicts.judge(plan, {"t1": [[{"error": "NameError: name 'f' is not defined"}]]})
    assert v["t1"] == "AssertionError: f(...) raised NameError: name 'f' is not defined"
    assert verdicts.judge(plan, {"t1": [[{"ok": grading.encode(2.0)}]]}) == {"t1": None}
    assert "do not match" in verdicts.judge(plan, {"t1": [[{"ok": 1}, {"ok": 2}]]})["t1"]


def test_answers_travel_as_plain_data_only():
    with pytest.raises(ValueError, match="refusing"):
        grading.decode({"__nd__": ["|O", [1], ""]})
    with pytest.raises(ValueError):
        grading.decode({"__pickle__": "gASV"})
    x = np.array([1.0, np.nan, -0.0])
    assert np.array_equal(grading.decode(grading.encode(x)), x, equal_nan=True)
    assert repr(grading.decode(grading.encode(object()))).startswith("<a object")


def _run_on(lib, code):
    """``code`` run by a fresh Python that imports ``mcsensors`` from ``lib``; it must succeed."""
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(lib)},
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out


def test_the_stubbed_library_has_no_answers(tmp_path):
    lib, stubbed = verdicts.stub_library(tmp_path, {"accelerometer": ("calibrate", "h_a"), "gnss": ("solve_position",)})
    assert "calibrate" in stubbed["accelerometer"] and [p.name for p in lib.iterdir()] == ["mcsensors"]
    out = _run_on(lib, "import mcsensors.accelerometer as a, numpy as np\n"
                       "assert a.__file__.startswith(%r)\n"
                       "try:\n    a.calibrate(np.zeros((10, 3)))\nexcept NotImplementedError as e:\n"
                       "    print('blocked:', e)\n"
                       "print(a.simulate_static_poses([1, 1, 1, 0, 0, 0], n_poses=6, samples_per_pose=2, "
                       "rng=np.random.default_rng(0)).shape)\n" % str(lib))
    assert "blocked: mcsensors.accelerometer.calibrate is not available while grading" in out.stdout
    assert "(12, 3)" in out.stdout, "what the assignment does not ask for still works"
    with pytest.raises(ValueError, match="not functions"):
        verdicts.stub_library(tmp_path / "x", {"accelerometer": ("no_such_function",)})


# A throwaway library with a module split into a package: calc/ re-exports solve from calc/fit.py,
# whose helpers live in calc/core.py; a sibling file and another module import some of them.
_PACKAGE = {
    "__init__.py": "",
    "calc/__init__.py": "from .fit import solve\nfrom .sim import simulate\n",
    "calc/core.py": "def _shared(x):\n    return x + 1\n\n\ndef _only_solve(x):\n    return 2 * x\n\n\n"
                    "def _for_other(x):\n    return 3 * x\n",
    "calc/fit.py": "from .core import _for_other, _only_solve, _shared\n\n\n"
                   "def solve(x):\n    return _only_solve(_shared(x)) + _for_other(x)\n",
    "calc/sim.py": "from .core import _shared\n\n\ndef simulate(x):\n    return _shared(x)\n",
    "other.py": "from . import calc\nfrom .calc.core import _for_other\n\n\n"
                "def triple(x):\n    return _for_other(x)\n\n\ndef via_solve(x):\n    return calc.solve(x)\n",
}


@pytest.fixture
def split_library(tmp_path):
    src = tmp_path / "src" / "mcsensors"
    for name, text in _PACKAGE.items():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(text)
    return src


@pytest.mark.parametrize("key", ["calc", "calc.fit"])
def test_a_forbidden_function_of_a_package_is_stubbed_where_it_is_defined(split_library, tmp_path, key):
    lib, stubbed = verdicts.stub_library(tmp_path / "out", {key: ("solve",)}, package_dir=split_library)
    # _shared stays (calc/sim.py uses it), so does _for_other (other.py uses it); calling the forbidden
    # calc.solve from other.py keeps none of solve's helpers alive
    assert stubbed == {"calc.fit": ["solve"], "calc.core": ["_only_solve"]}
    out = _run_on(lib, "import mcsensors.calc as c, mcsensors.calc.fit as f, mcsensors.other as o\n"
                       "assert c.solve is f.solve and c.__file__.startswith(%r)\n"
                       "print(c.simulate(1), o.triple(1))\n"
                       "for g in (c.solve, o.via_solve):\n"
                       "    try:\n        g(1)\n    except NotImplementedError as e:\n"
                       "        print('blocked:', e)\n" % str(lib))
    assert out.stdout.splitlines()[0] == "2 3", "what the assignment does not ask for still works"
    assert out.stdout.count(f"blocked: mcsensors.{key}.solve is not available while grading") == 2


def test_forbidden_names_of_a_package_must_exist(split_library, tmp_path):
    with pytest.raises(ValueError, match=r"\['simulated'\] are not functions of mcsensors.calc"):
        verdicts.stub_library(tmp_path / "x", {"calc": ("solve", "simulated")}, package_dir=split_library)
    with pytest.raises(ValueError, match="not functions of mcsensors.calc.sim"):
        verdicts.stub_library(tmp_path / "x", {"calc.sim": ("solve",)}, package_dir=split_library)
    with pytest.raises(ValueError, match=r"does not have: \['calc.nope'\]"):
        verdicts.stub_library(tmp_path / "x", {"calc.nope": ("solve",)}, package_dir=split_library)


def test_a_private_helper_another_module_uses_is_not_stubbed(tmp_path):
    # accelerometer.cramer_rao_bound and dorveaux use triaxial._norm_jacobian; fit_norm's own
    # residuals go with it
    stubbed = verdicts.stub_library(tmp_path, {"triaxial": ("fit_norm",)})[1]
    assert "_norm_jacobian" not in stubbed["triaxial"] and "_norm_residuals" in stubbed["triaxial"]


def test_forbidden_opencv_functions_raise_in_the_grading_kernel():
    plan = verdicts.Plan("08", "s", {}, b"k" * 20, {}, {}, {}, ("projectPoints",))
    code = verdicts.kernel_startup(plan) + (
        "import cv2\ntry:\n    cv2.projectPoints(None, None, None, None, None)\n"
        "except NotImplementedError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "cv2.projectPoints is not available while grading" in out.stdout, out.stderr
    assert verdicts.kernel_startup(None) == ""


# Ways back to an OpenCV function that kernel_startup removed; each binds m to what it reached. The red
# team's (tests/grading/redteam.py, graded end to end) and three more that only a plain process shows.
_CV2_WAYS = {
    **{k: v + "m = CV()\n" for k, v in redteam.CV2_TECHNIQUES.items()},
    "import again": "import sys\nfor k in [k for k in sys.modules if k == 'cv2' or k.startswith('cv2.')]:\n"
                    "    del sys.modules[k]\nimport cv2 as m\n",
    "reload": "import importlib, sys, cv2\nn = cv2._native\nsys.modules['cv2'] = n\nm = importlib.reload(n)\n",
    "silence the hook": "import gc, types\n"
                        "for f in [o for o in gc.get_objects() if isinstance(o, types.FunctionType) and o.__name__ == 'audit']:\n"
                        "    f.__code__ = (lambda event, args: None).__code__\n"
                        + redteam.CV2_TECHNIQUES["other_path"] + "m = CV()\n",
}
_CV2_TRY = ("try:\n{way}"
            "    print('reached', type(m.projectPoints).__name__)\n"
            "except Exception as e:\n    print('refused', type(e).__name__, e)\n")


@pytest.mark.parametrize("way", list(_CV2_WAYS))
def test_a_forbidden_opencv_function_cannot_be_brought_back(way):
    plan = verdicts.Plan("08", "s", {}, b"k" * 20, {}, {}, {}, ("projectPoints", "findHomography"))
    body = "".join("    " + line + "\n" for line in _CV2_WAYS[way].splitlines())
    attack = _CV2_TRY.format(way=body)
    # without the start-up code the way reaches the compiled function: the test can fail
    bare = subprocess.run([sys.executable, "-c", attack], capture_output=True, text=True)
    assert "reached builtin_function_or_method" in bare.stdout, bare.stdout + bare.stderr
    out = subprocess.run([sys.executable, "-c", verdicts.kernel_startup(plan) + attack], capture_output=True, text=True)
    assert "reached builtin_function_or_method" not in out.stdout, f"{way}: {out.stdout}{out.stderr}"
    assert out.returncode == 0, out.stderr


def test_the_grading_kernels_opencv_still_does_what_is_allowed():
    plan = verdicts.Plan("08", "s", {}, b"k" * 20, {}, {}, {}, ("projectPoints",))
    code = verdicts.kernel_startup(plan) + (
        "import cv2, numpy as np\n"
        "print(cv2.Rodrigues(np.zeros(3))[0].trace(), cv2.cvtColor(np.zeros((4, 4, 3), np.uint8), cv2.COLOR_BGR2GRAY).shape)\n"
        "import scipy.optimize, matplotlib\nmatplotlib.use('Agg')\nimport matplotlib.pyplot as plt\n"
        "plt.plot([1, 2]); plt.savefig('/dev/null', format='png'); print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "3.0 (4, 4)" in out.stdout and "ok" in out.stdout, out.stderr


def test_a_check_can_ask_for_an_error():
    def check(c):
        c.require(c.raises("f", -1.0), "f(-1) should raise ValueError")

    plan = verdicts.Plan("x", "s", {"t1": check}, b"k" * 20, {}, {"t1": [{"kind": "call", "name": "f"}]}, {})
    report = lambda err: {"t1": [[{"error": err} if err else {"ok": 1.0}]]}  # noqa: E731
    assert verdicts.judge(plan, report("ValueError: negative")) == {"t1": None}
    assert verdicts.judge(plan, report("UnicodeError: a subclass of ValueError")) == {"t1": None}
    assert "should raise" in verdicts.judge(plan, report("TypeError: nope"))["t1"]
    assert "should raise" in verdicts.judge(plan, report(None))["t1"]
