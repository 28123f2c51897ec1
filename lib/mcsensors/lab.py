"""Set up the course and open JupyterLab on the student's workspace, on Linux, macOS and Windows.

``make lab`` calls this; without ``make`` (Windows), from the repository root::

    python lab.py              # Windows: py lab.py
    python lab.py --dry-run    # show what would be done, change nothing

and inside a set-up environment (the course's ``.venv`` or the conda environment of
``environment.yml``) also ``python -m mcsensors.lab``. It

1. creates ``.venv`` and installs the pinned runtime packages of ``requirements.lock`` (only when the
   lock, ``pyproject.toml`` or the JupyterLab settings changed; ``--test`` installs
   ``requirements-test.lock``, the runtime plus the test tools, for ``make test``); in a conda
   environment it uses that environment as it is;
2. seeds or updates the student's workspace ``work/`` from ``lectures/`` and ``exercises/``
   (:mod:`mcsensors.workspace`: never overwrites the student's work) and trusts the notebooks it copied;
3. starts JupyterLab on ``work/`` with the students' configuration (``jupyter-config/student``: no
   instructor panels, no assignment list), kernels over IPC where the platform has it. ``--instructor``
   serves the repository itself with nbgrader's instructor panels.

Stage 1 (the set-up) runs on any Python >= 3.11 with the standard library only, then hands over to the
environment's Python for stages 2 and 3. Paths go through :mod:`pathlib`; nothing needs a shell.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

__all__ = ["Plan", "main", "plan"]

UV_VERSION = "0.13.8"
REQUIRES = (3, 11)
#: Which lock file each install profile syncs; "test" is a superset of "runtime".
LOCKS = {"runtime": "requirements.lock", "test": "requirements-test.lock"}
# What a change of triggers a reinstall (besides the lock itself).
_INPUTS = ("pyproject.toml", "jupyter-config/overrides.json")
STAMP = ".installed"


def repo_root() -> Path:
    """The clone this file belongs to (``lib/mcsensors/lab.py`` -> the repository root)."""
    return Path(__file__).resolve().parents[2]


def venv_python(venv: Path) -> Path:
    """The interpreter of a virtual environment, on Windows and elsewhere.

    Examples
    --------
    >>> venv_python(Path(".venv")).name in ("python", "python.exe")
    True
    """
    return venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def in_conda() -> bool:
    """True in an activated conda environment that has the course's packages (the README's conda route).

    Use it as it is then, and make no venv. An activated conda ``base`` without JupyterLab and nbgrader
    (common on students' laptops) gets the course's ``.venv`` like any other Python.
    """
    import importlib.util

    prefix = os.environ.get("CONDA_PREFIX")
    if not prefix or Path(prefix).resolve() != Path(sys.prefix).resolve():
        return False
    return all(importlib.util.find_spec(m) is not None for m in ("jupyterlab", "nbgrader", "nbclient"))


def _fingerprint(root: Path, profile: str) -> str:
    h = hashlib.sha256(profile.encode())
    for name in (LOCKS[profile], *_INPUTS):
        h.update(name.encode() + b"\0" + (root / name).read_bytes())
    return h.hexdigest()


def _installed(venv: Path) -> dict:
    try:
        return json.loads((venv / STAMP).read_text())
    except (OSError, ValueError):
        return {}


class Plan:
    """What :func:`main` will do; printed by ``--dry-run``.

    Attributes
    ----------
    root, course, workspace : Path
        The repository (code, ``.venv``), the course (``lectures/``, ``exercises/``) and the folder served.
    python : Path
        The interpreter that runs JupyterLab.
    install : str or None
        The profile to install ("runtime" or "test"), or None when the environment is up to date.
    instructor : bool
        Serve the repository with nbgrader's instructor panels.
    """

    def __init__(self, root, course, workspace, python, install, instructor, venv, profile):
        self.root, self.course, self.workspace = root, course, workspace
        self.python, self.install, self.instructor = python, install, instructor
        self.venv, self.profile = venv, profile

    def describe(self) -> list:
        env = f"conda environment {sys.prefix}" if self.venv is None else f"virtual environment {self.venv}"
        out = [f"environment: {env}",
               (f"install: {LOCKS[self.install]} (profile {self.install!r})" if self.install
                else "install: nothing, the environment is up to date")]
        if self.instructor:
            out.append(f"serve: {self.course} (instructor: nbgrader's Formgrader and Create Assignment)")
        else:
            out.append(f"serve: {self.workspace} (your workspace, seeded from lectures/ and exercises/)")
        return out


def plan(root=None, course=None, *, profile="runtime", instructor=False, use_venv=None) -> Plan:
    """Work out the set-up without changing anything.

    Parameters
    ----------
    root : path-like, optional
        The repository (default: the one this module is in).
    course : path-like, optional
        The clone whose ``lectures/`` and ``exercises/`` are served (default ``root``).
    profile : {"runtime", "test"}
        What to install: the runtime packages, or these and the test tools.
    instructor : bool
        Serve the course itself with the instructor panels instead of the workspace.
    use_venv : bool, optional
        Force (True) or skip (False) the course's ``.venv``; default: skip it in conda.

    Returns
    -------
    Plan

    Examples
    --------
    >>> p = plan(use_venv=True)
    >>> p.workspace.name, p.venv.name
    ('work', '.venv')
    >>> p.install in (None, "runtime")       # nothing to do if set up already
    True
    """
    root = Path(root).resolve() if root else repo_root()
    course = Path(course).resolve() if course else root
    if profile not in LOCKS:
        raise ValueError(f"profile must be one of {sorted(LOCKS)}, not {profile!r}")
    if use_venv is None:
        use_venv = not in_conda()
    if not use_venv:
        return Plan(root, course, course / "work", Path(sys.executable), None, instructor, None, profile)
    venv = root / ".venv"
    python = venv_python(venv)
    have = _installed(venv)
    # A venv set up for the tests also serves the lab (it has everything); "runtime" does not serve tests.
    ok = python.exists() and any(have.get(p) == _fingerprint(root, p)
                                 for p in ((profile,) if profile == "test" else ("runtime", "test")))
    return Plan(root, course, course / "work", python, None if ok else profile, instructor, venv, profile)


def _run(cmd, **kw):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, **kw)


def setup(p: Plan) -> None:
    """Stage 1: create ``.venv`` and install the pinned packages (standard library only)."""
    if sys.version_info < REQUIRES:
        sys.exit(f"mcsensors needs Python >= {'.'.join(map(str, REQUIRES))} (nbgrader 0.9 does); "
                 f"found {sys.version.split()[0]}. Install a newer Python and run this again with it.")
    if p.install is None:
        return
    if not p.python.exists():
        _run([sys.executable, "-m", "venv", p.venv])
    (p.venv / STAMP).unlink(missing_ok=True)   # a failed install must not look finished
    _run([p.python, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", f"uv=={UV_VERSION}"])
    uv = p.python.parent / ("uv.exe" if os.name == "nt" else "uv")
    # sync removes what the lock does not list: after `make test`, `make lab` alone would drop the
    # test tools again, so plan() accepts a test install for the lab and never comes here for it.
    _run([uv, "pip", "sync", "--python", p.python, "--compile-bytecode", p.root / LOCKS[p.install]])
    _run([uv, "pip", "install", "--python", p.python, "--no-deps", "--compile-bytecode", "-e", p.root])
    (p.venv / STAMP).write_text(json.dumps({p.install: _fingerprint(p.root, p.install)}) + "\n")


# ---- stages 2 and 3: inside the course's environment ----------------------------------------

def _settings(root: Path) -> None:
    """JupyterLab's settings overrides (no news prompt) in the running environment."""
    src = root / "jupyter-config" / "overrides.json"
    dst = Path(sys.prefix) / "share" / "jupyter" / "lab" / "settings" / "overrides.json"
    if not dst.exists() or dst.read_bytes() != src.read_bytes():
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dst)


def _trust(paths) -> None:
    """Sign the course's notebooks, so JupyterLab shows their outputs without "not trusted"."""
    from nbformat import read
    from nbformat.sign import NotebookNotary

    notary = NotebookNotary()
    for path in paths:
        if path.suffix == ".ipynb":
            notary.sign(read(path, as_version=4))


def prepare(p: Plan, *, dry_run=False):
    """Stage 2: the workspace and the settings; returns the workspace's :class:`SyncReport`."""
    from mcsensors import workspace

    if p.instructor:
        # Instructors open the course's own notebooks: trust those (the sources included).
        if not dry_run:
            _settings(p.root)
            _trust(nb for d in ("lectures", "exercises", "solutions") for nb in (p.course / d).rglob("*.ipynb")
                   if ".ipynb_checkpoints" not in nb.parts)
        return None
    report = workspace.sync(p.course, p.workspace, dry_run=dry_run)
    lines = report.lines()
    if lines:
        print(f"Course updates in {p.workspace} (also noted in {workspace.NOTES}):")
        for line in lines:
            print("  " + line)
    if not dry_run:
        _settings(p.root)
        _trust(p.workspace / rel for rel in report.copied)
    return report


def jupyter_command(p: Plan, extra=()) -> tuple:
    """Stage 3: the command line and environment that start JupyterLab.

    Parameters
    ----------
    p : Plan
        From :func:`plan`.
    extra : sequence of str
        More options for JupyterLab (``--no-browser``, ``--port=…``).

    Returns
    -------
    (list of str, dict)
        The command and its environment (the students' configuration on ``JUPYTER_CONFIG_PATH``).

    Examples
    --------
    >>> cmd, env = jupyter_command(plan(use_venv=False), ["--no-browser"])
    >>> cmd[1:3], cmd[-1], "jupyter-config" in env["JUPYTER_CONFIG_PATH"]
    (['-m', 'jupyterlab'], '--no-browser', True)
    """
    env = dict(os.environ)
    # A PYTHONPATH set to run this file from a clean clone must not reach the kernels.
    env.pop("PYTHONPATH", None)
    # JupyterLab's terminals then find the course's python, jupyter and nbgrader first (as `make` does).
    env["PATH"] = os.pathsep.join([str(p.python.parent), env.get("PATH", "")])
    args = [str(p.python), "-m", "jupyterlab", "--ip=127.0.0.1",
            "--LabApp.default_url=/lab/tree/lectures/00_overview.ipynb"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        args.append("--allow-root")        # CI and some containers run as root
    # common/ for everybody (the websocket pings), student/ for students only (no instructor panels).
    configs = [p.root / "jupyter-config" / "common"]
    if p.instructor:
        args.append(f"--ServerApp.root_dir={p.course}")
    else:
        configs.insert(0, p.root / "jupyter-config" / "student")
        args.append(f"--ServerApp.root_dir={p.workspace}")
    env["JUPYTER_CONFIG_PATH"] = os.pathsep.join([*map(str, configs), *filter(None, [env.get("JUPYTER_CONFIG_PATH")])])
    if _has_ipc():
        # Kernels over Unix sockets in the runtime folder: nothing listens on TCP, so ipykernel has
        # no reason for its "running over TCP without encryption" warning.
        args.append("--KernelManager.transport=ipc")
    return args + list(extra), env


def _has_ipc() -> bool:
    if os.name == "nt":
        return False   # zmq's ipc on Windows depends on the build; TCP on 127.0.0.1 there
    try:
        import zmq
    except ImportError:
        return False
    return bool(zmq.has("ipc"))


def _parser():
    ap = argparse.ArgumentParser(prog="python -m mcsensors.lab", description=__doc__.split("\n\n")[0],
                                 epilog="Other options go to JupyterLab, e.g. --no-browser --port=8899.")
    ap.add_argument("--dry-run", action="store_true", help="print what would be done, change nothing")
    ap.add_argument("--setup-only", action="store_true", help="set up the environment, start nothing")
    ap.add_argument("--update-only", action="store_true",
                    help="bring the course's new versions into the workspace, start nothing")
    ap.add_argument("--test", action="store_true", help="also install the test tools (make test)")
    ap.add_argument("--instructor", action="store_true",
                    help="serve the repository with nbgrader's instructor panels (make lab INSTRUCTOR=1)")
    ap.add_argument("--course", help="the clone whose notebooks are served (default: this repository)")
    ap.add_argument("--no-venv", action="store_true", help="use the running Python's packages as they are")
    ap.add_argument("--stage", choices=["setup", "run"], default="setup", help=argparse.SUPPRESS)
    return ap


def _call(cmd, env) -> int:
    """Run a child to its end (Windows has no exec); Ctrl+C stops JupyterLab, not with a traceback here."""
    try:
        return subprocess.call(cmd, env=env)
    except KeyboardInterrupt:
        return 130


def main(argv=None) -> int:
    """Run the command line (see the module's docstring); returns the exit status."""
    args, extra = _parser().parse_known_args(argv)
    p = plan(course=args.course, profile="test" if args.test else "runtime", instructor=args.instructor,
             use_venv=False if args.no_venv else None)
    if args.dry_run:
        for line in p.describe():
            print(line)
    if args.stage == "setup" and not args.dry_run:
        try:
            setup(p)
        except subprocess.CalledProcessError as e:
            # Mostly the network (the package index unreachable, a proxy): say so, and what to do.
            sys.exit(f"\nThe set-up failed while running:\n  {' '.join(map(str, e.cmd))}\n"
                     "Check that this computer reaches the package index (a proxy? PIP_INDEX_URL?), then run "
                     "the same command again: it starts over where it failed. Your workspace work/ is not "
                     "touched by the set-up.")
    if args.setup_only:
        return 0
    # Compare prefixes, not interpreters: a venv's python is a link to the Python that made it.
    inside = p.venv is None or Path(sys.prefix).resolve() == p.venv.resolve()
    if args.stage == "setup" and not args.dry_run and not inside:
        # Hand over to the environment's Python, which has nbformat, zmq and JupyterLab.
        cmd = [str(p.python), "-m", "mcsensors.lab", "--stage=run", *(argv if argv is not None else sys.argv[1:])]
        env = dict(os.environ, PYTHONPATH=str(p.root / "lib"))
        if os.name == "nt":
            return _call(cmd, env)
        os.execve(cmd[0], cmd, env)
    prepare(p, dry_run=args.dry_run)
    if args.update_only:
        return 0
    cmd, env = jupyter_command(p, extra)
    if args.dry_run:
        print("start:", " ".join(cmd))
        return 0
    # nbgrader's formgrader reads nbgrader_config.py from the folder it is started in: the course root.
    os.chdir(p.course if p.instructor else p.workspace)
    print(f"Opening JupyterLab on {p.course if p.instructor else p.workspace} "
          "(open the URL printed below if no browser window appears; Ctrl+C stops it).", flush=True)
    if os.name == "nt":
        return _call(cmd, env)
    os.execve(cmd[0], cmd, env)   # JupyterLab gets the signals directly (Ctrl+C, a test's SIGTERM)


if __name__ == "__main__":
    sys.exit(main())
