"""JupyterLab in Debian's Chromium, driven by Playwright, as a student meets it.

The server is started with `make lab` itself (the project's .venv, 127.0.0.1, the student
configuration), with a random free port and token, on a scratch clone of the course: `upstream` (a git
repository holding this checkout's lectures/ and exercises/) and the student's `clone` of it, whose
workspace `clone/work` is what JupyterLab serves. Running cells in the browser never writes into this
repository, and the course can be updated in `upstream` to test `git pull`. Server and browser always
shut down, also on failure; screenshots go to the test's temporary folder.

After every browser test the server log is read: a student's session must log no traceback, no error
and no warning (nbgrader's exchange, the kernel's TCP warning, websocket pings).
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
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

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]


def pytest_collection_modifyitems(config, items):
    if CHROMIUM.exists():
        return
    skip = pytest.mark.skip(reason="Debian's Chromium is not installed (apt-get install chromium); "
                                   "CI installs it, so these tests always run there")
    for item in items:
        if "browser" in item.keywords:
            item.add_marker(skip)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def git(*args, cwd):
    """Run git quietly with a fixed identity; returns its output."""
    env = dict(os.environ, GIT_AUTHOR_NAME="course", GIT_AUTHOR_EMAIL="course@example.org",
               GIT_COMMITTER_NAME="course", GIT_COMMITTER_EMAIL="course@example.org")
    return subprocess.run(["git", *args], cwd=cwd, env=env, check=True, capture_output=True, text=True).stdout


@pytest.fixture(scope="session")
def course(tmp_path_factory):
    """A scratch course: ``{"upstream": repo, "clone": the student's clone}`` (both git repositories)."""
    top = tmp_path_factory.mktemp("course")
    upstream, clone = top / "upstream", top / "clone"
    upstream.mkdir()
    for d in ("lectures", "exercises"):
        shutil.copytree(ROOT / d, upstream / d, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    shutil.copy(ROOT / ".gitignore", upstream / ".gitignore")
    git("init", "-q", "-b", "main", cwd=upstream)
    git("add", "-A", cwd=upstream)
    git("commit", "-q", "-m", "course", cwd=upstream)
    git("clone", "-q", str(upstream), str(clone), cwd=top)
    return {"upstream": upstream, "clone": clone}


@pytest.fixture(scope="session")
def lab(tmp_path_factory, course):
    """A running JupyterLab on the scratch clone's workspace: yields ``(base_url, token, workspace)``."""
    clone = course["clone"]
    root = clone / "work"
    state = tmp_path_factory.mktemp("lab-state")
    # Kernels talk over Unix sockets in the runtime folder, whose paths must stay under ~100 characters.
    runtime = Path(tempfile.mkdtemp(prefix="jr-"))
    port, token = _free_port(), secrets.token_hex(16)
    # Exactly what a student runs, `make lab`, with a port, a token and the scratch clone.
    env = dict(os.environ, JUPYTER_RUNTIME_DIR=str(runtime), HOME=str(state / "home"))
    env.pop("MAKEFLAGS", None)
    log_path = state / "jupyter.log"
    log = open(log_path, "w")
    args = f"--no-browser --port={port} --ServerApp.port_retries=0 --IdentityProvider.token={token}"
    proc = subprocess.Popen(["make", "--no-print-directory", "-C", str(ROOT), "lab", f"LAB_ARGS={args}",
                             f"LAB_COURSE={clone}"],
                            env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    LOG["path"], LOG["home"] = log_path, env["HOME"]
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 60
        while True:
            try:
                urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2)
                break
            except OSError:
                if proc.poll() is not None or time.time() > deadline:
                    raise RuntimeError("JupyterLab did not start:\n" + log_path.read_text())
                time.sleep(0.5)
        yield base, token, root
    finally:
        # make and jupyter share a process group of their own: stop both.
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()
        shutil.rmtree(runtime, ignore_errors=True)
        LOG.pop("path", None)


LOG = {}
# What a student's session must never log (the log's level letters: [W warning, [E error, [C critical).
BAD_LOG = re.compile(r"Traceback|^\[[WEC] |\| WARNING|\| ERROR|without encryption|websocket", re.M | re.I)


# The tests' own probes that the instructor and exchange pages are absent.
PROBES = re.compile(r"\] 404 GET /(formgrader|assignments|courses)\?")


def bad_log_lines(text):
    """The lines of a server log that a student should never cause."""
    return [line for line in text.splitlines() if BAD_LOG.search(line) and not PROBES.search(line)]


@pytest.fixture(autouse=True)
def server_log_stays_clean(request):
    """After each browser test: nothing alarming in the server log (issue 17: a quiet first hour)."""
    yield
    if "browser" in request.keywords and "path" in LOG:
        bad = bad_log_lines(LOG["path"].read_text())
        assert not bad, "the server log shows:\n" + "\n".join(bad[:20])


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def page(browser, tmp_path, request):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    pg = context.new_page()
    pg.set_default_timeout(60_000)
    try:
        yield pg
    finally:
        if "lab" in request.fixturenames:
            _settle(pg, *request.getfixturevalue("lab")[:2])
        failed = getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed
        if failed:
            try:
                pg.screenshot(path=str(tmp_path / "failure.png"), full_page=True)
                print(f"screenshot of the failure: {tmp_path / 'failure.png'}")
            except Exception:
                pass
        context.close()


def _settle(page, base, token, timeout=60):
    """Wait until every kernel is idle and connected before the page closes.

    Closing a tab while its kernel's websocket is still being accepted makes jupyter_server 2.21 log
    an "Uncaught exception" (select_subprotocol runs after on_close has dropped the connection). A
    student does not close a notebook within a second of opening it; the tests would, all the time.
    """
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            kernels = page.request.get(f"{base}/api/kernels?token={token}").json()
        except Exception:
            return
        if all(k["connections"] > 0 and k["execution_state"] == "idle" for k in kernels):
            return
        page.wait_for_timeout(500)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f"rep_{rep.when}", rep)
