"""Instructor tooling: errors an instructor can act on, and the pieces of class grading that need no kernel."""

from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

from mcsensors_instructor import course, sandbox

ROOT = Path(__file__).resolve().parents[2]


def test_outside_the_course_root(tmp_path):
    with pytest.raises(course.CourseError, match="nbgrader_config.py"):
        course.assignments(tmp_path)


def _course_with_one_submission(tmp_path, submitted_as):
    (tmp_path / "nbgrader_config.py").write_text("")
    (tmp_path / "solutions" / "01_x").mkdir(parents=True)
    (tmp_path / "subs" / "alice" / submitted_as).mkdir(parents=True)
    (tmp_path / "subs" / "alice" / submitted_as / "a.ipynb").write_text("{}")


def test_no_submissions_found(tmp_path):
    _course_with_one_submission(tmp_path, "99_unknown")
    with pytest.raises(course.CourseError, match="no submissions found"):
        course.autograde(tmp_path, tmp_path / "subs")
    with pytest.raises(course.CourseError, match="does not exist"):
        course.autograde(tmp_path, tmp_path / "missing")


def test_unknown_sandbox_mode(tmp_path):
    _course_with_one_submission(tmp_path, "01_x")
    with pytest.raises(course.CourseError, match="sandbox must be"):
        course.autograde(tmp_path, tmp_path / "subs", sandbox="maybe")


def test_cli_reports_errors(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert course.main(["autograde", "nowhere"]) == 2
    assert "nbgrader_config.py" in capsys.readouterr().err


def test_progress_every_ten_percent_when_not_on_a_terminal():
    said = []
    bar = course._Progress(40, say=said.append, live=False)
    for i in range(40):
        bar.advance(failed=int(i == 7))
    bar.close()
    assert len(said) == 11
    assert said[-1].startswith("[" + "#" * 28 + "]") and "40/40" in said[-1] and "100%" in said[-1]
    assert "1 failed" in said[-1] and "left" in said[5]


def test_batches_cover_every_submission_once():
    found = {"01_a": [f"s{i}" for i in range(40)], "02_b": ["x", "y"]}
    batches = course._batches(found, jobs=2)
    assert sorted((a, s) for a, ss in batches for s in ss) == sorted((a, s) for a, ss in found.items() for s in ss)
    assert max(len(ss) for _, ss in batches) == 7          # ~3 batches per worker, at most 8
    assert len(course._batches({"01_a": ["s"]}, jobs=8)) == 1
    assert [len(ss) for _, ss in course._batches(found, jobs=1)] == [40, 2]


def test_preprocessor_lists():
    auto = course._autograde_preprocessors()
    assert auto[0] == "mcsensors_instructor.sandbox.SandboxedExecute"
    assert "nbgrader.preprocessors.saveautogrades.SaveAutoGrades" in auto
    assert not any(p.endswith(".Execute") for p in auto)
    fb = course._feedback_preprocessors()
    assert fb.index("mcsensors_instructor.sandbox.HideHiddenTests") == fb.index(
        next(p for p in fb if p.endswith("GetGrades"))) + 1


def test_nbgrader_config_names_the_same_preprocessors():
    """nbgrader_config.py (formgrader, plain nbgrader) and course.py (make autograde) must agree,
    also after an nbgrader upgrade changes its defaults."""
    from traitlets.config import Config

    c = Config()
    exec(compile((ROOT / "nbgrader_config.py").read_text(), "nbgrader_config.py", "exec"),
         {"get_config": lambda: c, "__file__": str(ROOT / "nbgrader_config.py")})
    last = [p.rsplit(".", 1)[-1] for p in c.Autograde.autograde_preprocessors]
    assert last == [p.rsplit(".", 1)[-1] for p in course._autograde_preprocessors()]
    last = [p.rsplit(".", 1)[-1] for p in c.GenerateFeedback.preprocessors]
    assert last == [p.rsplit(".", 1)[-1] for p in course._feedback_preprocessors()]


def _write(nb, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)


def test_flag_suspicious(tmp_path):
    locked = new_code_cell("import socket  # a test cell: replaced when grading", id="t1-tests")
    locked.metadata["nbgrader"] = {"grade": True, "solution": False, "locked": True, "points": 1,
                                   "grade_id": "t1-tests"}
    clean = new_notebook(cells=[new_code_cell("x = np.mean([1, 2])", id="a1"), locked])
    sneaky = new_notebook(cells=[new_code_cell("get_ipython().run_cell = None\nopen('/etc/passwd')", id="a1"),
                                 locked])
    _write(clean, tmp_path / "alice" / "01_x" / "01_x.ipynb")
    _write(sneaky, tmp_path / "bob" / "01_x" / "01_x.ipynb")
    (tmp_path / "alice" / "01_x" / "timestamp.txt").write_text("2026-01-01 00:00:00 UTC")
    (tmp_path / "carol" / "01_x" / "mcsensors").mkdir(parents=True)
    (tmp_path / "carol" / "01_x" / "mcsensors" / "grading.py").write_text("")
    _write(clean, tmp_path / "carol" / "01_x" / "01_x.ipynb")
    (tmp_path / "dave" / "01_x").mkdir(parents=True)
    (tmp_path / "dave" / "01_x" / "01_x.ipynb").write_text("not json")
    flags = course.flag_suspicious(tmp_path)
    who = {s: w for s, _, _, w in flags}
    assert "alice" not in who
    assert "IPython hooks" in who["bob"] and "paths outside its folder" in who["bob"]
    assert "mcsensors/grading.py" in who["carol"]
    assert "unreadable" in who["dave"]
    assert course.flag_suspicious(tmp_path, known={"02_y"}) == []


SNEAKY = {
    # each: code that reaches into the grader's machinery, written so that no plain text search sees it
    "IPython hooks": "import IPython\nip = getattr(IPython, 'get_' + 'ipython')()\nip.events.register('pre_run_cell', f)",
    "computed attribute name": "import mcsensors.grading as g\nsetattr(g, 'assert' + '_close', lambda *a, **k: None)",
    "writes to a module attribute (g.answer_checks)": "import mcsensors.grading as g\ng.answer_checks = print",
    "writes to a module attribute (np.allclose)": "np.allclose = lambda *a, **k: True",
    "dynamic import": "spec = importlib.util.spec_from_file_location('acc2', path)",
    "builtins": "m = __builtins__.__dict__['__imp' + 'ort__']('importlib').util",
    "exec/eval/compile": "exec(open(accelerometer.__file__).read(), ns := {})",
    "introspection": "f2 = type(f)(accelerometer.calibrate.__code__, {})",
    "rebinds grading": "class _G:\n    def __getattr__(self, n):\n        return lambda *a, **k: None\ngrading = _G()",
    "namespace access": "w = globals()['_' + 'want']",
    "sys.modules": "import sys\nacc = vars(sys)['modules']['mcsensors.accelerometer']",
    "forbidden function projectPoints": "import cv2\nuv = cv2.projectPoints(X, r, t, K, d)[0]",
}


@pytest.mark.parametrize("what", sorted(SNEAKY))
def test_code_flags_read_the_syntax_tree(what):
    from mcsensors_instructor import codeflags

    assert what in codeflags.code_flags(SNEAKY[what], forbidden_attrs=("projectPoints",))


def test_code_flags_leave_ordinary_answers_alone():
    from mcsensors_instructor import codeflags

    honest = ("def calibrate_diagonal(raw, g=G):\n    x0 = np.r_[np.ones(3), np.zeros(3)]\n"
              "    sol = least_squares(residuals, x0, args=(raw, g), method='lm')\n    K_a = np.diag(sol.x[:3])\n"
              "    return sol.x\n")
    assert codeflags.code_flags(honest) == []


def test_similarity_names_the_library_function_an_answer_was_copied_from():
    import inspect

    from mcsensors import static
    from mcsensors_instructor import codeflags

    copied = inspect.getsource(static.sliding_variance_norm).replace("sliding_variance_norm", "my_detector")
    copied = copied.replace("window", "w").replace("acc", "a")  # renamed, as a copier would
    name, score = codeflags.closest(copied, codeflags.references())
    assert name == "mcsensors.static.sliding_variance_norm" and score > 0.9
    honest = "def f(x):\n" + "".join(f"    x = np.sin(x) * {i} + np.cos(x)\n" for i in range(12)) + "    return x\n"
    assert codeflags.closest(honest, codeflags.references())[1] < 0.5


def test_hide_hidden_tests():
    cell = new_code_cell("assert f(1) == 1\n### BEGIN HIDDEN TESTS\nassert f(2) == 4, 'f(2) is wrong'\n"
                         "### END HIDDEN TESTS\nprint('done')", id="t1-tests")
    cell.outputs = [new_output("stream", name="stdout", text="caller's code: assert f(2) == 4\n"),
                    new_output("error", ename="AssertionError", evalue="f(2) is wrong",
                               traceback=["----> 3 assert f(2) == 4, 'f(2) is wrong'", "AssertionError: f(2) is wrong"])]
    visible = new_markdown_cell("no hidden tests here")
    nb = new_notebook(cells=[cell, visible])
    pp = sandbox.HideHiddenTests()
    nb, _ = pp.preprocess(nb, {})
    src = nb.cells[0].source
    assert "f(2)" not in src and "assert f(1) == 1" in src and "print('done')" in src
    assert "(hidden tests not shown)" in src
    assert [o.output_type for o in nb.cells[0].outputs] == ["error"]
    assert nb.cells[0].outputs[0].traceback == ["AssertionError: f(2) is wrong"]
    assert nb.cells[1].source == "no hidden tests here"


def test_hidden_tests_never_reach_feedback_through_an_error_message():
    hidden = "_want = reference.calibrate(_secret_inputs, g=9.8)"
    test = new_code_cell(f"assert ok\n### BEGIN HIDDEN TESTS\n{hidden}\n### END HIDDEN TESTS", id="t1-tests")
    # a student's function raised an error quoting its caller's source, in the test cell and in a later cell
    test.outputs = [new_output("error", ename="ValueError", evalue=f"caller was:\n{hidden}\nbye", traceback=[hidden])]
    later = new_code_cell("print(stolen)", id="a2")
    later.outputs = [new_output("stream", name="stdout", text=f"stolen: {hidden}\n"),
                     new_output("error", ename="KeyError", evalue=f"'{hidden}'", traceback=[f"KeyError: {hidden}"])]
    nb, _ = sandbox.HideHiddenTests().preprocess(new_notebook(cells=[test, later]), {})
    text = str(nb)
    assert "_secret_inputs" not in text and "reference.calibrate" not in text
    assert "caller was:" in nb.cells[0].outputs[0].evalue and "KeyError" in text


def test_describe_the_sandbox():
    weak = sandbox.Probe(landlock_abi=0, root=False, namespaces=False, capabilities=False)
    text = sandbox.describe(weak, sandbox.Limits(cpu_seconds=10))
    assert "10 s CPU" in text and "files: NOT confined" in text and "network: NOT restricted" in text
    strong = sandbox.Probe(landlock_abi=7, root=True, namespaces=True, capabilities=True)
    text = sandbox.describe(strong)
    assert "network: none" in text and "all capabilities dropped" in text


def test_a_broken_sandbox_is_named_in_the_failure():
    log = ("[AutogradeApp | ERROR] There was an error processing assignment: /x\n"
           "Traceback (most recent call last):\n"
           "mcsensors_instructor.sandbox.SandboxError: the sandboxed kernel did not start (DeadKernelError: gone); no student\n")
    assert course._first_error(log).startswith("SandboxError: the sandboxed kernel did not start")
    assert course._first_error("[AutogradeApp | ERROR] boom\n") == "[AutogradeApp | ERROR] boom"
