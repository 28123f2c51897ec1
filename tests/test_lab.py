"""The students' entry point `python lab.py` / `python -m mcsensors.lab` (issue 17), run directly.

Its set-up and dry-run paths, without starting JupyterLab: the browser tests start it for real.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import pytest

import nbformat
from nbformat.sign import NotebookNotary

from mcsensors import lab, workspace

ROOT = Path(__file__).resolve().parents[1]


def _course(tmp_path):
    c = tmp_path / "course"
    (c / "lectures").mkdir(parents=True)
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("1 + 1", outputs=[nbformat.v4.new_output(
        "display_data", data={"text/html": "<b>2</b>"})])]
    nbformat.write(nb, c / "lectures" / "00_overview.ipynb")
    return c


def test_dry_run_with_the_standard_library_only_changes_nothing(tmp_path):
    course = _course(tmp_path)
    # -S: no site-packages, as on a fresh machine before the set-up
    out = subprocess.run([sys.executable, "-S", str(ROOT / "lab.py"), "--dry-run", "--course", str(course)],
                         capture_output=True, text=True, check=True, timeout=120)
    assert "your workspace was created with 1 files" in out.stdout
    assert f"--ServerApp.root_dir={course / 'work'}" in out.stdout
    assert not (course / "work").exists(), "a dry run wrote the workspace"


def test_update_only_seeds_and_trusts_the_workspace(tmp_path):
    course = _course(tmp_path)
    env = dict(os.environ, JUPYTER_DATA_DIR=str(tmp_path / "data"))
    cmd = [sys.executable, "-m", "mcsensors.lab", "--no-venv", "--update-only", "--course", str(course)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True, timeout=120, env=env)
    assert "created with 1 files" in out.stdout
    ws = course / "work"
    nb = nbformat.read(ws / "lectures" / "00_overview.ipynb", as_version=4)
    notary = NotebookNotary(data_dir=str(tmp_path / "data"))
    assert notary.check_signature(nb), "the course's notebook copied into the workspace is not trusted"
    assert (ws / workspace.MANIFEST).exists()
    again = subprocess.run(cmd, capture_output=True, text=True, check=True, timeout=120, env=env)
    assert "Course updates" not in again.stdout, "an unchanged course reported updates"


def test_plan_installs_once_and_a_test_install_serves_the_lab(tmp_path):
    root = tmp_path / "repo"
    (root / "jupyter-config").mkdir(parents=True)
    for name in (*lab.LOCKS.values(), "pyproject.toml", "jupyter-config/overrides.json"):
        shutil.copy(ROOT / name, root / name)
    p = lab.plan(root, profile="runtime", use_venv=True)
    assert p.install == "runtime" and p.venv == root / ".venv"
    # pretend `make test` set the venv up
    lab.venv_python(p.venv).parent.mkdir(parents=True)
    lab.venv_python(p.venv).write_text("")
    (p.venv / lab.STAMP).write_text(json.dumps({"test": lab._fingerprint(root, "test")}))
    assert lab.plan(root, profile="runtime", use_venv=True).install is None
    assert lab.plan(root, profile="test", use_venv=True).install is None
    (root / "requirements-test.lock").write_text((ROOT / "requirements-test.lock").read_text() + "\n# changed\n")
    assert lab.plan(root, profile="test", use_venv=True).install == "test"


def test_student_and_instructor_command_lines(tmp_path):
    p = lab.plan(course=_course(tmp_path), use_venv=False)
    cmd, env = lab.jupyter_command(p, ["--no-browser"])
    config = env["JUPYTER_CONFIG_PATH"].split(os.pathsep)
    assert config[:2] == [str(ROOT / "jupyter-config" / "student"), str(ROOT / "jupyter-config" / "common")]
    assert f"--ServerApp.root_dir={p.workspace}" in cmd and cmd[-1] == "--no-browser"
    assert "PYTHONPATH" not in env
    if os.name != "nt":
        assert "--KernelManager.transport=ipc" in cmd
    p = lab.plan(course=p.course, use_venv=False, instructor=True)
    cmd, env = lab.jupyter_command(p)
    assert str(ROOT / "jupyter-config" / "student") not in env["JUPYTER_CONFIG_PATH"]
    assert f"--ServerApp.root_dir={p.course}" in cmd


def test_make_and_the_entry_point_pin_the_same_uv():
    make = re.search(r"^UV_VERSION := (\S+)", (ROOT / "Makefile").read_text(), re.M).group(1)
    assert make == lab.UV_VERSION


@pytest.mark.slow
def test_instructor_mode_serves_the_formgrader(tmp_path):
    """`make lab INSTRUCTOR=1` (`--instructor`) keeps nbgrader's instructor panels; students do not get them."""
    course = _course(tmp_path)
    shutil.copy(ROOT / "nbgrader_config.py", course / "nbgrader_config.py")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    runtime = Path(tempfile.mkdtemp(prefix="jr-"))
    env = dict(os.environ, JUPYTER_RUNTIME_DIR=str(runtime), HOME=str(tmp_path / "home"))
    log = open(tmp_path / "server.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "mcsensors.lab", "--no-venv", "--instructor", "--course", str(course),
                             "--no-browser", f"--port={port}", "--ServerApp.port_retries=0",
                             "--IdentityProvider.token=t0k"], env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        deadline = time.time() + 120
        while True:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/api/status?token=t0k", timeout=2)
                break
            except OSError:
                assert proc.poll() is None and time.time() < deadline, (tmp_path / "server.log").read_text()
                time.sleep(0.5)
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/formgrader?token=t0k", timeout=30) as r:
            assert r.status == 200
        page = urllib.request.urlopen(f"http://127.0.0.1:{port}/lab?token=t0k", timeout=30).read().decode()
        assert "@jupyter/nbgrader:create-assignment" not in re.findall(r'"disabledExtensions":\s*\[[^\]]*\]', page)[0]
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
        log.close()
        shutil.rmtree(runtime, ignore_errors=True)
    assert not (course / "work").exists(), "instructor mode made a student workspace"


def test_an_activated_conda_environment_is_used_as_it_is(monkeypatch, tmp_path):
    """The README's conda route: no .venv, the same student configuration."""
    monkeypatch.setenv("CONDA_PREFIX", sys.prefix)
    assert lab.in_conda()
    p = lab.plan(course=_course(tmp_path))
    assert p.venv is None and p.install is None and p.python == Path(sys.executable)
    cmd, env = lab.jupyter_command(p)
    assert env["JUPYTER_CONFIG_PATH"].split(os.pathsep)[0] == str(ROOT / "jupyter-config" / "student")
    # a conda base without the course's packages gets the course's .venv instead
    monkeypatch.setattr("importlib.util.find_spec", lambda name: None)
    assert not lab.in_conda()
