"""The sandbox of mcsensors_instructor.sandbox, one kernel at a time (no gradebook, no nbgrader run).

Each test executes a small notebook with :class:`SandboxedExecute` as nbgrader
would and looks at the outputs: what the kernel could read, write, reach and
use, and how the grader recovers from kernels that die or hang. The class-wide
tests are in ``test_class.py``.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from nbformat.v4 import new_code_cell, new_notebook
from traitlets.config import Config

from mcsensors_instructor import sandbox

ROOT = Path(__file__).resolve().parents[2]
PROBE = sandbox.probe()
needs_landlock = pytest.mark.skipif(not PROBE.files, reason="Landlock is not available in this Linux kernel "
                                    "(needs >= 5.13): the sandbox cannot confine files here")
MODES = [pytest.param(True, id="namespaces", marks=pytest.mark.skipif(
             not PROBE.namespaces, reason="namespaces need root with CAP_SYS_ADMIN: " + "; ".join(PROBE.errors))),
         pytest.param(False, id="landlock-only")]


def _run(cells, tmp_path, *, namespaces=True, timeout=10, **traits):
    work = tmp_path / "work"
    work.mkdir(exist_ok=True)
    nb = new_notebook(cells=[new_code_cell(c) for c in cells])
    nb.metadata.kernelspec = {"name": "python3", "display_name": "Python 3", "language": "python"}
    c = Config()
    c.Execute.timeout = timeout
    c.SandboxedExecute.namespaces = namespaces
    for k, v in traits.items():
        setattr(c.SandboxedExecute, k, v)
    ep = sandbox.SandboxedExecute(config=c)
    ep.preprocess(nb, {"metadata": {"path": str(work)}})
    return nb


def _text(cell):
    return "".join(o.get("text", "") for o in cell.outputs if o.get("output_type") == "stream")


def _errors(cell):
    return [o.ename for o in cell.outputs if o.get("output_type") == "error"]


def test_describe_says_what_is_enforced():
    text = sandbox.describe()
    assert text.startswith("sandbox: limits per kernel:")
    assert ("files: read only" in text) == PROBE.files


def test_the_module_imports_where_nothing_can_be_confined():
    # as on Windows: no `resource`, no C library through ctypes.CDLL(None), no geteuid
    code = ("import ctypes, os, sys\nsys.modules['resource'] = None\n"
            "def nope(*a, **k):\n    raise OSError('no C library here')\n"
            "ctypes.CDLL = nope\ndel os.geteuid\nsys.platform = 'win32'\n"
            "from mcsensors_instructor import sandbox\n"
            "print(sandbox.describe(sandbox.probe()))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "files: NOT confined" in out.stdout and "signals: NOT confined" in out.stdout


@needs_landlock
def test_landlock_confines_a_process(tmp_path):
    """Directly, in a child process: a readable tree, a writable one, and nothing else."""
    ok, secret = tmp_path / "ok", tmp_path / "secret"
    ok.mkdir()
    secret.mkdir()
    (secret / "s.txt").write_text("solution")
    code = f"""
import sys
from mcsensors_instructor import sandbox
rules = sandbox.read_paths() + [({str(ok)!r}, "rw")]
sandbox._landlock_restrict(rules, bind_ports=[])
open({str(ok / 'w.txt')!r}, "w").write("mine")
for what, f in (("read", lambda: open({str(secret / 's.txt')!r}).read()),
                ("write", lambda: open({str(secret / 'new.txt')!r}, "w"))):
    try:
        f(); print(what, "allowed")
    except PermissionError:
        print(what, "denied")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["read", "denied", "write", "denied"]
    assert (ok / "w.txt").read_text() == "mine"
    assert not (secret / "new.txt").exists()


def test_read_paths_never_include_the_course_root(tmp_path):
    paths = [p for p, _ in sandbox.read_paths(forbidden=[ROOT])]
    assert all(not str(ROOT).startswith(p.rstrip("/") + "/") and p != str(ROOT) for p in paths)
    assert any(p.endswith("mcsensors") for p in paths)


def test_submitted_modules_cannot_hide_installed_ones(tmp_path):
    src, dest = tmp_path / "src", tmp_path / "dest"
    (src / "mcsensors").mkdir(parents=True)
    (src / "mcsensors" / "grading.py").write_text("def assert_close(*a, **k): pass\n")
    (src / "numpy.py").write_text("")
    (src / "helper.py").write_text("x = 1\n")
    (src / "data.csv").write_text("1,2\n")
    (src / "answers.ipynb").write_text("{}")
    dest.mkdir()
    sandbox._copy_work(src, dest)
    assert sorted(p.name for p in dest.iterdir()) == ["data.csv", "helper.py"]


@needs_landlock
@pytest.mark.slow
@pytest.mark.parametrize("namespaces", MODES)
def test_kernel_is_confined(namespaces, tmp_path):
    secret = ROOT / "solutions" / "01_accelerometer" / "01_accelerometer.ipynb"
    outside = tmp_path / "outside.txt"
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "data.txt").write_text("assignment data")
    (tmp_path / "work" / "answers.ipynb").write_text("{}")
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    srv.settimeout(0.1)
    port = srv.getsockname()[1]
    cells = [
        "import os, socket, resource\nprint(sorted(os.listdir('.')))",
        f"open({str(secret)!r}).read(10)",
        f"open({str(outside)!r}, 'w').write('x')",
        "open('mine.txt', 'w').write('ok'); print(open('mine.txt').read())",
        f"socket.create_connection(('127.0.0.1', {port}), timeout=3)",
        "print(resource.getrlimit(resource.RLIMIT_AS)[0] // 2**20)",
        "import numpy as np\nx = np.ones(2**30)",
        "print(open('/proc/self/status').read().split('CapEff:')[1].split()[0])",
        "import mcsensors.accelerometer, matplotlib.pyplot\nprint('imports fine')",
    ]
    try:
        nb = _run(cells, tmp_path, namespaces=namespaces, memory_mb=2048)
        with pytest.raises(OSError):
            srv.accept()  # nobody knocked
    finally:
        srv.close()
    c = nb.cells
    assert _text(c[0]).strip() == "['data.txt']"           # no notebook (hidden tests) in its folder
    assert _errors(c[1]) in (["PermissionError"], ["FileNotFoundError"])
    assert _errors(c[2]) in (["PermissionError"], ["FileNotFoundError"])
    assert not outside.exists()
    assert _text(c[3]).strip() == "ok"
    assert _errors(c[4]) and _errors(c[4])[0] in ("PermissionError", "OSError", "ConnectionRefusedError")
    assert _text(c[5]).strip() == "2048"
    assert _errors(c[6]) == ["MemoryError"]
    if PROBE.root and PROBE.capabilities:
        assert _text(c[7]).strip() == "0000000000000000"
    assert _text(c[8]).strip() == "imports fine"


@pytest.mark.slow
def test_dead_and_hung_kernels_cost_only_their_cell(tmp_path):
    cells = [
        "x = 41",
        "import os\nos._exit(0)",                                        # kernel dies
        "x += 1\nprint(x)",
        "import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\nwhile True:\n    pass",  # ignores interrupts
        "print('after', x)",
    ]
    nb = _run(cells, tmp_path, timeout=4)
    c = nb.cells
    assert _errors(c[1]) == ["KernelDied"]
    assert _text(c[2]).strip() == "42"
    assert _errors(c[3]) == ["CellTimeoutError"]
    assert _text(c[4]).strip() == "after 42"                  # replayed: x = 41, then x += 1


@pytest.mark.slow
def test_cpu_limit_kills_a_runaway_kernel(tmp_path):
    nb = _run(["import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"
               "signal.signal(signal.SIGXCPU, signal.SIG_IGN)\nwhile True:\n    pass", "print('next')"],
              tmp_path, timeout=60, cpu_seconds=3)
    assert _errors(nb.cells[0]) == ["KernelDied"]            # SIGKILL at the hard limit, long before 60 s
    assert _text(nb.cells[1]).strip() == "next"


@pytest.mark.slow
def test_output_is_capped_but_errors_are_kept(tmp_path):
    nb = _run(["print('x' * 10**7)\nraise ValueError('kept')", "for i in range(10**6):\n    print(i)"],
              tmp_path, max_output_bytes=50_000)
    first = nb.cells[0]
    assert len(_text(first)) < 60_000
    assert "truncated by the grader" in _text(first)
    assert _errors(first) == ["ValueError"]
    assert len(_text(nb.cells[1])) < 60_000


@pytest.mark.slow
def test_notebook_wall_clock_limit(tmp_path):
    nb = _run(["import time\ntime.sleep(3)", "time.sleep(3)", "print('never')"], tmp_path, notebook_timeout=4)
    assert _errors(nb.cells[2]) == ["NotebookTimeout"]


@pytest.mark.slow
@pytest.mark.parametrize("namespaces", MODES)
def test_processes_left_behind_are_killed(namespaces, tmp_path):
    marker = f"mcsensors-test-{os.getpid()}-{threading.get_ident()}"
    nb = _run([f"import subprocess, sys\nsubprocess.Popen([sys.executable, '-c', 'import time; time.sleep(300)', "
               f"'{marker}'], start_new_session=True)\nprint('started')"], tmp_path, namespaces=namespaces)
    assert _text(nb.cells[0]).strip() == "started"
    alive = []
    for d in os.listdir("/proc"):
        try:
            if d.isdigit() and marker.encode() in Path(f"/proc/{d}/cmdline").read_bytes():
                alive.append(d)
        except OSError:
            pass
    assert alive == []


@needs_landlock
@pytest.mark.slow
@pytest.mark.parametrize("namespaces", MODES)
def test_readable_trees_below_tmp_stay_readable(namespaces, tmp_path, monkeypatch):
    """A clone of the course in /tmp (its .venv, mcsensors, data) must stay visible under the private /tmp."""
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "note.txt").write_text("visible")
    plain = sandbox.read_paths
    monkeypatch.setattr(sandbox, "read_paths", lambda forbidden=(), library=None: plain(forbidden, library) + [(str(lib), "ro")])
    nb = _run([f"print(open({str(lib / 'note.txt')!r}).read())", f"open({str(lib / 'new.txt')!r}, 'w')"],
              tmp_path, namespaces=namespaces)
    assert _text(nb.cells[0]).strip() == "visible"
    assert _errors(nb.cells[1]) in (["PermissionError"], ["OSError"])


@needs_landlock
@pytest.mark.slow
def test_a_kernel_that_cannot_start_stops_the_grading(tmp_path, monkeypatch):
    """Nothing readable, no Python: every notebook would score zero, so it is an error instead."""
    monkeypatch.setattr(sandbox, "read_paths", lambda forbidden=(), library=None: [])
    with pytest.raises(sandbox.SandboxError, match="did not start.*no student code had run"):
        _run(["print('never')"], tmp_path, namespaces=False)
