"""Hidden checks decided outside the student's process, on inputs drawn from a course secret.

Instructors' tooling (not in the students' edition). nbgrader's hidden tests run inside the
student's kernel, where the student's code can patch the tests' helpers, read their expected
values or make a failing cell look like a passing one. Here a hidden check has two halves:

* **in the kernel**, the test cell's hidden part is one call, ``grading.answer_checks(cell,
  globals())``: it evaluates the student's functions on inputs the grader chose, reads the values
  the grader asks for, and prints the results as plain data (:func:`mcsensors.grading.encode`);
* **in the grader** (this module, in nbgrader's own process, where no student code runs), the
  assignment's checks module, ``solutions/<assignment>/checks.py``, draws those inputs from the
  course secret before the notebook runs, and afterwards computes the expected values with the
  reference library and decides each test cell: pass, or fail with one readable line.

A check is a function of a :class:`Checker`, written like an ordinary test::

    @check("01-t1-tests")
    def t1(c):
        r = c.rng("h_a")
        for _ in range(5):
            theta, x = ..., r.normal(0, 9.8, (20, 3))
            got = c.call("h_a", theta, x)
            c.close("h_a(theta, raw)", got, accelerometer.h_a(theta, x, model="lecture"), atol=1e-9)

It runs twice: once before the notebook (``c.call`` and ``c.value`` record what to ask, the
comparisons do nothing) and once after it (they return the student's results, the comparisons
decide). So a check must ask the same questions in the same order whatever the answers are.

The secret is a file outside every repository (default ``~/.config/mcsensors/course-secret``,
``MCSENSORS_SECRET_FILE`` or ``SandboxedExecute.secret_file`` elsewhere) or the environment
variable ``MCSENSORS_SECRET``; ``python -m mcsensors_instructor.verdicts new`` creates one. Inputs and data
sets are derived from it per assignment, student and name (HMAC-SHA256): the same secret gives
the same inputs on re-grading, another term's secret other inputs.

The grade rule applied afterwards (:func:`apply`): a graded test cell scores only if it ran
without an error and without error output *and* its hidden checks passed; an ``execute_result``
(nbgrader's partial-credit route) never turns a failure into a pass.
"""

from __future__ import annotations

import ast
import hashlib
import hmac
import importlib.util
import inspect
import os
import secrets as _secrets
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mcsensors import grading

__all__ = ["MissingSecret", "Checker", "check", "load_secret", "new_secret", "secret_path", "derive",
           "Plan", "plan", "judge", "apply", "stub_library", "CHECKS_FILE"]

SECRET_ENV = "MCSENSORS_SECRET"
SECRET_FILE_ENV = "MCSENSORS_SECRET_FILE"
CHECKS_FILE = "checks.py"


class MissingSecret(RuntimeError):
    """No course secret: hidden checks cannot choose their inputs."""


def secret_path(path=None) -> Path:
    """Where the course secret is read from (``path``, ``MCSENSORS_SECRET_FILE`` or the default)."""
    return Path(path or os.environ.get(SECRET_FILE_ENV) or "~/.config/mcsensors/course-secret").expanduser()


def load_secret(path=None) -> bytes:
    """The course secret: ``MCSENSORS_SECRET`` if set, else the file :func:`secret_path`.

    Raises :class:`MissingSecret`, saying how to create one, when there is none.
    """
    env = os.environ.get(SECRET_ENV, "").strip()
    if env:
        return env.encode()
    p = secret_path(path)
    try:
        text = p.read_text().strip()
    except FileNotFoundError:
        raise MissingSecret(
            f"no course secret: the hidden checks draw their inputs from a secret that is in no repository. "
            f"Create one for this term with `make secret` (or `python -m mcsensors_instructor.verdicts new`), which "
            f"writes {p}; or set {SECRET_ENV}. Keep it: the same secret gives the same grades on re-grading."
        ) from None
    if len(text) < 16:
        raise MissingSecret(f"the course secret in {p} is too short ({len(text)} characters; want >= 16): "
                            f"make a new one with `python -m mcsensors_instructor.verdicts new --force`")
    return text.encode()


def new_secret(path=None, *, force: bool = False) -> Path:
    """Write a fresh random secret (32 bytes, hex) to :func:`secret_path`, readable by its owner only."""
    p = secret_path(path)
    if p.exists() and not force:
        raise FileExistsError(f"{p} exists; a new secret changes every hidden input (and re-graded scores): "
                              f"pass --force to replace it")
    p.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(_secrets.token_hex(32) + "\n")
    return p


def derive(secret: bytes, *parts) -> int:
    """A 63-bit seed from the secret and ``parts`` (HMAC-SHA256; one seed reveals nothing of the secret)."""
    msg = "\x1f".join(str(p) for p in parts).encode()
    return int.from_bytes(hmac.new(secret, msg, hashlib.sha256).digest()[:8], "big") >> 1


# ---- writing checks -----------------------------------------------------------------------------

_REGISTRY: dict[str, dict] = {}


def check(cell: str):
    """Register the decorated function as the hidden check of test cell ``cell``."""
    def deco(fn):
        _REGISTRY.setdefault(fn.__module__, {})[cell] = fn
        return fn
    return deco


class _Pending:
    """What ``c.call`` returns before the notebook ran (comparisons ignore it)."""

    def __repr__(self):
        return "<answer not known yet>"


class Checker:
    """The hidden check's handle: inputs from the secret, questions to the kernel, comparisons."""

    def __init__(self, secret: bytes, assignment: str, student: str, cell: str, memo: dict,
                 answers: list | None = None):
        self._secret, self.assignment, self.student, self.cell = secret, assignment, student, cell
        self._answers = answers
        self.asks: list[dict] = []
        self.memo = memo

    @property
    def judging(self) -> bool:
        """True in the second run, when the answers are known."""
        return self._answers is not None

    def seed(self, name: str) -> int:
        """The seed ``grading.seed(name, ...)`` returns in this student's grading kernel."""
        return derive(self._secret, self.assignment, self.student, "seed", name)

    def rng(self, tag: str = "") -> np.random.Generator:
        """A generator for this cell's hidden inputs."""
        return np.random.default_rng(derive(self._secret, self.assignment, self.student, self.cell, tag))

    def cached(self, key: str, make):
        """``make()`` once per notebook, before and after it ran: data sets and reference results, never
        anything computed from an answer."""
        if key not in self.memo:
            self.memo[key] = make()
        return self.memo[key]

    def _next(self, ask: dict, ref):
        k = len(self.asks)
        self.asks.append(ask)
        if self._answers is None:
            return ref() if ref is not None else _Pending()
        if k >= len(self._answers):
            raise AssertionError("the test cell did not report all its answers")
        res = self._answers[k]
        if "error" in res:
            what = ask["name"] if ask["kind"] == "value" else f"{ask['name']}(...)"
            raise AssertionError(f"{what} raised {res['error']}")
        return grading.decode(res["ok"])

    def call(self, name: str, *args, ref=None, **kwargs):
        """The student's ``name(*args, **kwargs)``; before the notebook ran, ``ref(*args, **kwargs)`` or a
        placeholder (pass ``ref`` when later inputs depend on this answer)."""
        ask = {"kind": "call", "name": name, "args": grading.encode(list(args)), "kwargs": grading.encode(kwargs)}
        return self._next(ask, None if ref is None else (lambda: ref(*args, **kwargs)))

    def raises(self, name: str, *args, exc: str = "ValueError", **kwargs) -> bool:
        """Whether the student's ``name(*args, **kwargs)`` raised ``exc`` (or a subclass of a built-in
        ``exc``, by name); True before the notebook ran."""
        try:
            self.call(name, *args, **kwargs)
        except AssertionError as e:
            if not self.judging:
                raise
            raised = str(e).partition(" raised ")[2].split(":", 1)[0].strip()
            return raised == exc or _is_subclass(raised, exc)
        return not self.judging

    def value(self, name: str, ref=None):
        """The student's variable ``name`` at the end of the test cell."""
        return self._next({"kind": "value", "name": name}, ref)

    # comparisons: nothing before the notebook ran
    def close(self, name, got, want, *, atol: float = 0.0, rtol: float = 1e-6) -> None:
        if self.judging:
            _no_object(name, got)
            grading.assert_close(name, got, want, atol=atol, rtol=rtol)

    def shape(self, name, got, shape) -> np.ndarray | None:
        if self.judging:
            _no_object(name, got)
            return grading.assert_shape(name, got, shape)
        return None

    def require(self, ok, message: str) -> None:
        if self.judging and not ok:
            raise AssertionError(message)


def _is_subclass(raised: str, exc: str) -> bool:
    import builtins

    a, b = getattr(builtins, raised, None), getattr(builtins, exc, None)
    return isinstance(a, type) and isinstance(b, type) and issubclass(a, b)


def _no_object(name, got):
    if isinstance(got, grading._Unreportable):
        raise AssertionError(f"{name} should be numbers or an array, got {got!r}")


def load_checks(path: Path):
    """Import a checks module from its file; returns ``(module, {cell: check})``."""
    path = Path(path)
    modname = f"_mcsensors_checks_{path.parent.name}_{hashlib.sha1(str(path).encode()).hexdigest()[:8]}"
    spec = importlib.util.spec_from_file_location(modname, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[modname] = mod
    spec.loader.exec_module(mod)
    return mod, dict(_REGISTRY.get(modname, {}))


# ---- before and after the notebook ---------------------------------------------------------------

@dataclass
class Plan:
    """The hidden inputs of one student's notebook, and what the verdicts need afterwards."""

    assignment: str
    student: str
    checks: dict
    secret: bytes = field(repr=False)
    seeds: dict
    asks: dict
    forbidden: dict
    forbidden_cv2: tuple = ()
    memo: dict = field(default_factory=dict, repr=False)  # data sets drawn before the notebook ran, reused after

    def inputs(self) -> dict:
        """What the kernel gets (``MCSENSORS_GRADING_INPUTS``): seeds and questions, no expected value."""
        return {"seeds": self.seeds, "asks": self.asks}


def plan(assignment_dir, assignment: str, student: str, secret: bytes) -> Plan | None:
    """Draw the hidden inputs of ``assignment`` for ``student``; None if it has no checks module."""
    path = Path(assignment_dir) / CHECKS_FILE
    if not path.is_file():
        return None
    mod, checks = load_checks(path)
    seeds = {name: derive(secret, assignment, student, "seed", name) for name in getattr(mod, "SEEDS", ())}
    memo: dict = {}
    asks = {}
    for cell, fn in checks.items():
        c = Checker(secret, assignment, student, cell, memo)
        fn(c)
        asks[cell] = c.asks
    return Plan(assignment, student, checks, secret, seeds, asks, dict(getattr(mod, "FORBIDDEN", {})),
                tuple(getattr(mod, "FORBIDDEN_CV2", ())), memo)


def kernel_startup(p: Plan | None) -> str:
    """IPython start-up code for the grading kernel: the OpenCV functions the assignment forbids raise.

    OpenCV is compiled, so it cannot be stubbed like the library. Before any student code runs the
    start-up code (:func:`_guard_cv2`) replaces the functions in ``cv2``, in its native module and in
    the copy of the native module's namespace that CPython keeps for single-phase extensions and puts
    back when a spec loader loads the same file again. An audit hook (which Python code cannot
    remove) then refuses what could bring the originals back: loading OpenCV's binary again under
    another path or a hard link (the ``import`` event of an extension named ``cv2``), every
    ``ctypes`` operation, assigning a function's ``__code__`` (which could silence the hook) and
    opening a process's ``mem`` file. Limits: a student's own compiled extension is not prevented
    (the sandbox's read-only site-packages and the flags of :mod:`mcsensors_instructor.codeflags` are what stand
    in its way); ``cv2.fisheye.projectPoints`` and the like are other models and stay.
    """
    if p is None or not p.forbidden_cv2:
        return ""
    src = inspect.getsource(_guard_cv2)
    return f"{src}\n{_guard_cv2.__name__}({tuple(p.forbidden_cv2)!r})\ndel {_guard_cv2.__name__}\n"


def _guard_cv2(names):  # runs in the grading kernel (see kernel_startup); self-contained on purpose
    import ctypes
    import sys

    import cv2

    def blocked(name):
        def f(*args, **kwargs):
            raise NotImplementedError(f"cv2.{name} is not available while grading: this assignment "
                                      "asks you to write that computation yourself")
        f.__name__ = f.__qualname__ = name
        return f

    stubs = {name: blocked(name) for name in names}
    native = getattr(cv2, "_native", cv2)  # OpenCV's loader package keeps the extension module here
    for mod in (cv2, native):
        for name, f in stubs.items():
            setattr(mod, name, f)
    # PyModuleDef: ob_refcnt, ob_type, m_init, m_index, then m_copy (the namespace saved at first import)
    get_def = ctypes.pythonapi.PyModule_GetDef
    get_def.restype, get_def.argtypes = ctypes.c_void_p, [ctypes.py_object]
    d = get_def(native)
    ptr = ctypes.c_void_p.from_address(d + 4 * ctypes.sizeof(ctypes.c_void_p)).value if d else None
    saved = ctypes.cast(ptr, ctypes.py_object).value if ptr else None
    if not isinstance(saved, dict) or not set(names) <= set(saved):
        raise RuntimeError("mcsensors: OpenCV's saved module namespace was not found, so the forbidden cv2 "
                           "functions could come back through a spec loader; report this OpenCV version")
    saved.update(stubs)

    def audit(event, args):  # no globals and no closure: nothing a student could rebind
        if event.startswith("ctypes."):
            raise RuntimeError("ctypes is not available while this assignment is graded")
        if event == "import" and args[1] is not None and args[0].rpartition(".")[2] == "cv2":
            raise ImportError("OpenCV cannot be loaded again while this assignment is graded")
        if event == "object.__setattr__" and args[1] == "__code__":
            raise RuntimeError("assigning __code__ is not available while this assignment is graded")
        if event == "open" and f"{args[0]}".rpartition("/")[2] == "mem":
            raise PermissionError("a process's memory cannot be opened while this assignment is graded")

    sys.addaudithook(audit)


def judge(p: Plan, reports: dict) -> dict:
    """``{cell: None (passed) or the reason it failed}`` from the kernel's ``{cell: [reports]}``."""
    memo = p.memo  # the same data sets as before the notebook ran (checks draw them deterministically)
    out = {}
    for cell, fn in p.checks.items():
        got = reports.get(cell, [])
        if not got:
            out[cell] = ("the hidden checks of this cell did not run (the cell stopped early, or "
                         "grading.answer_checks was not reached)")
            continue
        if len(got) > 1:
            out[cell] = "this cell reported its answers more than once"
            continue
        results = got[0]
        if not isinstance(results, list) or len(results) != len(p.asks[cell]) or not all(
                isinstance(r, dict) and ("ok" in r or "error" in r) for r in results):
            out[cell] = "the answers this cell reported do not match the questions asked"
            continue
        c = Checker(p.secret, p.assignment, p.student, cell, memo, answers=results)
        try:
            fn(c)
            out[cell] = None
        except AssertionError as e:
            out[cell] = f"AssertionError: {str(e)[:500]}"
        except Exception as e:  # noqa: BLE001 (an answer of the wrong kind breaks the comparison)
            out[cell] = f"{type(e).__name__} while checking the answers: {str(e)[:300]}"
    return out


def _reports(cell_node) -> list:
    """The answers a cell printed, and its outputs without them."""
    reports, kept = [], []
    for o in cell_node.get("outputs", []):
        data = o.get("data", {}) if o.get("output_type") in ("display_data", "execute_result") else {}
        if grading.ANSWERS_MIME in data:
            reports.append(data[grading.ANSWERS_MIME])
        else:
            kept.append(o)
    return reports, kept


def apply(nb, p: Plan | None):
    """Decide every graded test cell of an executed notebook, in place; returns the verdicts.

    Answer reports are taken out of the outputs (only a cell's own reports count, and only once);
    ``execute_result`` outputs of graded cells become ``display_data`` (they never grade); a cell
    whose hidden checks fail gets an error output with the reason, first, so nbgrader scores it zero.
    """
    from nbformat import NotebookNode

    reports: dict = {}
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        found, kept = _reports(cell)
        md = cell.get("metadata", {}).get("nbgrader", {})
        gid = md.get("grade_id")
        for r in found:
            if isinstance(r, dict) and r.get("cell") == gid and gid is not None:
                reports.setdefault(gid, []).append(r.get("results"))
        cell.outputs = kept
    verdicts = judge(p, reports) if p is not None else {}
    for cell in nb.cells:
        md = cell.get("metadata", {}).get("nbgrader", {})
        if cell.cell_type != "code" or not md.get("grade"):
            continue
        outs = []
        for o in cell.outputs:
            if o.get("output_type") == "execute_result":
                o = NotebookNode(output_type="display_data", data=o.get("data", {}), metadata=o.get("metadata", {}))
            outs.append(o)
        failed_here = any(o.get("output_type") == "error" or (o.get("output_type") == "stream"
                          and o.get("name") == "stderr") for o in outs)
        why = verdicts.get(md.get("grade_id"))
        if why and not failed_here:
            ename, _, evalue = why.partition(": ")
            outs.insert(0, NotebookNode(output_type="error", ename=ename or "AssertionError", evalue=evalue,
                                        traceback=[why]))
        cell.outputs = outs
    return verdicts


# ---- a library without the answers -------------------------------------------------------------

class _Refs(ast.NodeVisitor):
    """The names a definition reads: bare names, and ``base.attr`` where ``base`` is a bare name."""

    def __init__(self):
        self.names, self.attrs = set(), set()

    def visit_Name(self, node):
        self.names.add(node.id)

    def visit_Attribute(self, node):
        if isinstance(node.value, ast.Name):
            self.attrs.add((node.value.id, node.attr))
        self.generic_visit(node)


_DEFS = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)


@dataclass
class _Module:
    """One file of the package: its top-level definitions and what its imports bind to."""
    name: str   # dotted, relative to the package: "" (its __init__), "gnss" (gnss/__init__.py), "gnss.fix"
    path: Path
    tree: ast.Module
    defs: dict
    imports: dict = field(default_factory=dict)  # local name -> ("module", mod) or ("name", mod, name)


def _modules(src: Path) -> dict:
    """``{dotted name: _Module}`` for every ``.py`` file under ``src``, with its package-internal imports."""
    mods = {}
    for p in sorted(src.rglob("*.py")):
        rel = p.relative_to(src)
        if "__pycache__" in rel.parts:
            continue
        parts = rel.with_suffix("").parts
        parts = parts[:-1] if parts[-1] == "__init__" else parts
        tree = ast.parse(p.read_text(encoding="utf-8"))
        mods[".".join(parts)] = _Module(".".join(parts), p, tree,
                                        {n.name: n for n in tree.body if isinstance(n, _DEFS)})
    for m in mods.values():
        here = m.name.split(".") if m.name else []
        if m.path.name != "__init__.py":
            here = here[:-1]  # the package this file is in
        for node in ast.walk(m.tree):  # imports inside functions too (several modules import lazily)
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    if node.level - 1 > len(here):
                        continue
                    base = here[:len(here) - (node.level - 1)] + (node.module.split(".") if node.module else [])
                elif node.module == "mcsensors" or (node.module or "").startswith("mcsensors."):
                    base = node.module.split(".")[1:]
                else:
                    continue
                for a in node.names:
                    sub = ".".join(base + [a.name])
                    m.imports[a.asname or a.name] = (("module", sub) if sub in mods
                                                     else ("name", ".".join(base), a.name))
            elif isinstance(node, ast.Import):
                for a in node.names:
                    sub = a.name.split(".")[1:]
                    if a.asname and a.name.startswith("mcsensors.") and ".".join(sub) in mods:
                        m.imports[a.asname] = ("module", ".".join(sub))
    return mods


def _resolve(mods: dict, mod: str, name: str):
    """``(module, name)`` of the definition that ``name`` in ``mod`` is, following re-exports; or None."""
    for _ in range(len(mods) + 1):
        m = mods.get(mod)
        if m is None:
            return None
        if name in m.defs:
            return mod, name
        imp = m.imports.get(name)
        if imp is None or imp[0] != "name":
            return None
        _, mod, name = imp
    return None


def _stub_plan(mods: dict, bad: set) -> set:
    """Every ``(module, name)`` to stub: ``bad``, and the private definitions that only ``bad`` uses.

    "Uses" is read across files: a name that another file imports and uses in code that stays (a
    public function, module-level code) is needed, wherever it is defined, so a private helper that
    another module still calls is kept. Within one top-level module or package (``gnss/*.py`` are
    one), what a forbidden function calls counts as used, as it always has for one file; so a
    module split into a package stubs what it stubbed as one file. A forbidden function of another
    module (``widgets/gps.py`` calling ``gnss.solve_position``) keeps nothing of its module alive.
    """
    def unit(mod):
        return mod.partition(".")[0]

    def refs(mod, node):
        m, v = mods[mod], _Refs()
        v.visit(node)
        out = {_resolve(mods, mod, n) for n in v.names}
        for base, attr in v.attrs:
            imp = m.imports.get(base)
            if imp is not None and imp[0] == "module":
                out.add(_resolve(mods, imp[1], attr))
        return out - {None}

    def closure(start, stop=frozenset()):
        """What ``start`` reaches; a ``stop`` definition reached from another unit is not entered."""
        seen, entered, todo = set(), set(), [(k, True) for k in start]
        while todo:
            key, enter = todo.pop()
            seen.add(key)
            if key in entered or not (enter or key not in stop):
                continue
            entered.add(key)
            todo.extend((k, unit(k[0]) == unit(key[0])) for k in refs(key[0], mods[key[0]].defs[key[1]]))
        return seen

    # what the rest of the package needs stays: module-level code and every public name not forbidden
    roots = set()
    for mod, m in mods.items():
        roots |= {(mod, n) for n in m.defs if not n.startswith("_")}
        for node in m.tree.body:
            if not isinstance(node, _DEFS):
                roots |= refs(mod, node)
    needed = closure(roots - bad, stop=bad)
    return bad | {k for k in closure(bad) if k[1].startswith("_") and k not in needed}


def _stub_source(m: _Module, names: set, label: dict) -> str:
    """``m``'s source with the bodies of the functions ``names`` replaced by a ``raise``."""
    for n in names:
        node = m.defs[n]
        if isinstance(node, ast.ClassDef):
            continue
        msg = (f"{label.get(n, 'mcsensors.' + m.name + '.' + n)} is not available while grading: the "
               f"assignment asks you to write this computation yourself")
        node.body = [ast.Raise(exc=ast.Call(func=ast.Name("NotImplementedError", ast.Load()),
                                            args=[ast.Constant(msg)], keywords=[]), cause=None)]
        node.decorator_list = []
    ast.fix_missing_locations(m.tree)
    return ast.unparse(m.tree)


def stub_library(dest, forbidden: dict, package_dir=None) -> tuple[Path, dict]:
    """Copy the ``mcsensors`` package to ``dest/mcsensors`` with ``forbidden`` functions stubbed.

    ``forbidden`` maps module names to function names. A key may name a module (``"accelerometer"``),
    a package (``"gnss"``: each name is stubbed in the file that defines it, found through the
    ``from .fix import solve_position`` of its ``__init__.py``) or a file of a package
    (``"gnss.fix"``). The private helpers that only stubbed functions use are stubbed too.
    ``package_dir`` is the ``mcsensors`` to copy (default: the installed one). Returns the folder to put first on the kernel's ``sys.path``
    and ``{module: stubbed}``, keyed by the file that was changed (``"gnss.fix"``).
    """
    src = Path(package_dir or importlib.util.find_spec("mcsensors").submodule_search_locations[0])
    out = Path(dest) / "mcsensors"
    if out.exists():
        shutil.rmtree(out)
    mods = _modules(src)
    unknown = set(forbidden) - set(mods)
    if unknown:
        raise ValueError(f"FORBIDDEN names modules that mcsensors does not have: {sorted(unknown)}")
    bad, label = set(), {}
    for mod, names in forbidden.items():
        found = {n: _resolve(mods, mod, n) for n in names}
        missing = {n for n, k in found.items() if k is None}
        if missing:
            raise ValueError(f"FORBIDDEN names {sorted(missing)} are not functions of mcsensors.{mod}")
        for n, k in found.items():
            bad.add(k)
            label.setdefault(k, f"mcsensors.{mod}.{n}")
    plan: dict = {}
    for mod, n in _stub_plan(mods, bad):
        plan.setdefault(mod, set()).add(n)
    shutil.copytree(src, out, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"), copy_function=shutil.copyfile)
    stubbed = {}
    for mod, names in sorted(plan.items()):
        m = mods[mod]
        text = _stub_source(m, names, {n: label[(mod, n)] for n in names if (mod, n) in label})
        (out / m.path.relative_to(src)).write_text(text, encoding="utf-8")
        stubbed[mod] = sorted(names)
    return Path(dest), stubbed


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m mcsensors_instructor.verdicts",
                                 description="the course secret from which hidden checks draw their inputs")
    sub = ap.add_subparsers(dest="cmd", required=True)
    n = sub.add_parser("new", help="create this term's secret")
    n.add_argument("--path", default=None)
    n.add_argument("--force", action="store_true", help="replace an existing secret")
    w = sub.add_parser("where", help="say where the secret is read from, and whether it exists")
    w.add_argument("--path", default=None)
    args = ap.parse_args(argv)
    if args.cmd == "new":
        try:
            p = new_secret(args.path, force=args.force)
        except FileExistsError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        print(f"wrote a new course secret to {p} (mode 600). Keep it outside the repository, and back it up: "
              f"re-grading needs the same secret.")
        return 0
    p = secret_path(args.path)
    print(f"{p}: {'exists' if p.exists() else 'missing'}" + (f"; {SECRET_ENV} is set" if os.environ.get(SECRET_ENV) else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
