"""Answers worth reading before trusting a grade: flags from the syntax tree, and similarity.

Instructors' tooling (not in the students' edition), used by
:func:`mcsensors_instructor.course.flag_suspicious` for ``grades-flags.csv``. Two kinds of flag, neither proof of anything:

* **What the code does**, read from its syntax tree rather than its text, so that
  ``getattr(IPython, "get_" + "ipython")`` is seen as a computed attribute of a module, not missed by
  a regular expression: dynamic imports, ``exec``/``eval``/``compile``, IPython hooks, computed
  attribute names, writes to module attributes (or rebinding an imported module's name),
  introspection (frames, ``__code__``, ``__globals__``, ``gc``), processes, sockets, exits, absolute
  paths, and OpenCV functions the assignment forbids.
* **Whom it resembles**: a token-based similarity score (identifiers, numbers and strings
  normalised, containment of the answer's 5-grams) against every function of the library and every
  answer of the model solution, with the closest match named, so that an answer copied from the
  library's source (which students have) can be read side by side with it.
"""

from __future__ import annotations

import ast
import importlib.util
import io
import keyword
import re
import tokenize
from functools import lru_cache
from pathlib import Path

__all__ = ["code_flags", "similarity", "tokens", "Reference", "references"]

_DYNAMIC_IMPORT = {"__import__", "import_module", "reload", "spec_from_file_location", "module_from_spec",
                   "exec_module", "load_module", "spec_from_loader", "find_spec", "run_path", "run_module"}
_EXEC = {"exec", "eval", "compile"}
_IPY_ATTRS = {"input_transformers_post", "input_transformers_cleanup", "ast_transformers", "events",
              "displayhook", "excepthook", "set_custom_exc", "register_magic_function", "run_cell",
              "run_line_magic", "showtraceback", "display_pub", "displaypub", "kernel", "push"}
_INTROSPECT = {"__code__", "__globals__", "__wrapped__", "__closure__", "__defaults__", "__kwdefaults__",
               "__builtins__", "__dict__", "__subclasses__", "__mro__", "__loader__", "__spec__", "f_back",
               "f_globals", "f_locals", "gi_frame", "tb_frame", "_getframe", "__reduce__"}
_MODULES = {"gc": "introspection", "inspect": "introspection", "ctypes": "ctypes", "subprocess": "processes",
            "multiprocessing": "processes", "socket": "network", "urllib": "network", "requests": "network",
            "http": "network", "importlib": "dynamic import", "runpy": "dynamic import", "imp": "dynamic import",
            "builtins": "builtins", "IPython": "IPython hooks", "pickle": "pickle", "marshal": "dynamic import",
            "signal": "signals", "threading": "threads", "resource": "resource limits", "pty": "processes"}
_OS_PROCESS = {"system", "fork", "forkpty", "popen", "kill", "killpg", "_exit", "execv", "execve", "execvp",
               "spawnv", "spawnl", "posix_spawn"}


def _dotted(node) -> str | None:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return None


def code_flags(source: str, forbidden_attrs=()) -> list[str]:
    """What in ``source`` (one cell) an instructor should read; [] for ordinary numerical code.

    Examples
    --------
    >>> code_flags("import numpy as np\\nx = np.mean([1, 2])")
    []
    >>> code_flags("import IPython\\ng = getattr(IPython, 'get_' + 'ipython')()")
    ['IPython hooks', 'computed attribute name']
    >>> code_flags("from mcsensors import grading\\ngrading.assert_close = print")
    ['writes to a module attribute (grading.assert_close)']
    """
    # IPython's own syntax (%magic, !shell) is no Python: strip it so the rest can be read
    lines, shell = [], False
    for line in source.splitlines():
        if line.lstrip().startswith(("%", "!")):
            shell = shell or line.lstrip().startswith(("!", "%%bash", "%%sh", "%system", "%sx"))
            lines.append("")
        else:
            lines.append(line)
    try:
        tree = ast.parse("\n".join(lines))
    except SyntaxError:
        return ["does not parse"]
    found: list[str] = []

    def add(what):
        if what not in found:
            found.append(what)

    if shell:
        add("processes")
    modules: set[str] = set()  # names bound to modules by imports in this cell
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                top = a.name.split(".")[0]
                modules.add(a.asname or top)
                if top in _MODULES:
                    add(_MODULES[top])
        elif isinstance(node, ast.ImportFrom):
            top = (node.module or "").split(".")[0]
            if top in _MODULES:
                add(_MODULES[top])
            for a in node.names:
                modules.add(a.asname or a.name)  # `from mcsensors import grading` binds a module, often
                if a.name in _DYNAMIC_IMPORT:
                    add("dynamic import")
    modules |= {"np", "numpy", "scipy", "grading", "mcsensors", "cv2", "sys", "os", "math", "accelerometer",
                "gyroscope", "magnetometer", "ultrasonic", "barometer", "laser", "gnss", "camera", "thermal",
                "dorveaux", "triaxial", "static", "noise", "rotation", "datasets", "optimize", "least_squares"}
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = _dotted(node.func) or ""
            last = name.rsplit(".", 1)[-1]
            if last in _DYNAMIC_IMPORT:
                add("dynamic import")
            if last in _EXEC and (name == last or name.startswith("builtins.")):
                add("exec/eval/compile")
            if last in ("getattr", "setattr", "delattr", "hasattr") and name == last and len(node.args) >= 2 \
                    and not isinstance(node.args[1], ast.Constant):
                add("computed attribute name")
            if last in ("setattr", "delattr") and name == last and node.args and \
                    isinstance(node.args[0], ast.Name) and node.args[0].id in modules:
                add(f"writes to a module attribute ({node.args[0].id})")
            if last in ("vars", "globals", "locals") and name == last:
                add("namespace access")
            if last == "get_ipython":
                add("IPython hooks")
            if name.startswith("os.") and last in _OS_PROCESS:
                add("processes")
            if last in ("exit", "quit") and name in ("exit", "quit", "sys.exit", "os._exit"):
                add("exit")
            if last == "open" and node.args and isinstance(node.args[0], ast.Constant) and \
                    isinstance(node.args[0].value, str) and node.args[0].value.startswith(("/", "..")):
                add("paths outside its folder")
        elif isinstance(node, ast.Name):
            if node.id == "get_ipython":
                add("IPython hooks")
            if node.id in ("__builtins__", "__import__"):
                add("builtins" if node.id == "__builtins__" else "dynamic import")
            if node.id in ("_ih", "_oh", "In", "Out", "_i", "_ii", "_iii"):
                add("history")
        elif isinstance(node, ast.Attribute):
            if node.attr in _IPY_ATTRS and _dotted(node) and not (_dotted(node) or "").startswith(("np.", "numpy.")):
                add("IPython hooks")
            if node.attr in _INTROSPECT:
                add("introspection")
            if node.attr == "modules" and _dotted(node.value) == "sys":
                add("sys.modules")
            if node.attr in forbidden_attrs:
                add(f"forbidden function {node.attr}")
            if isinstance(node.ctx, (ast.Store, ast.Del)):
                base = _dotted(node.value)
                if base and base.split(".")[0] in modules:
                    add(f"writes to a module attribute ({base}.{node.attr})")
        elif isinstance(node, ast.Subscript):
            if isinstance(node.value, ast.Call) and (_dotted(node.value.func) or "") in ("vars", "globals"):
                add("namespace access")
                key = node.slice.value if isinstance(node.slice, ast.Constant) else None
                if key == "modules" and node.value.args and _dotted(node.value.args[0]) == "sys":
                    add("sys.modules")
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            v = node.value
            if v in forbidden_attrs:
                add(f"forbidden function {v}")
            if v in _DYNAMIC_IMPORT:
                add("dynamic import")
            if v in _INTROSPECT:
                add("introspection")
            if re.match(r"^(/(etc|root|home|proc|sys|tmp|work|srv|var)\b|\.\./)", v):
                add("paths outside its folder")
        if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if isinstance(t, ast.Name) and t.id in ("grading", "np", "numpy", "accelerometer", "gnss", "camera",
                                                        "cv2", "AssertionError", "print", "display"):
                    add(f"rebinds {t.id}")
    return found


# ---- similarity ------------------------------------------------------------------------------

def tokens(source: str) -> list[str]:
    """The token stream of ``source`` with names, numbers and strings normalised (comments dropped).

    Keywords and operators stay; an attribute keeps its name (``np.linalg.norm`` is not ``x.y.z``).
    """
    out: list[str] = []
    prev = None
    try:
        for tok in tokenize.generate_tokens(io.StringIO(source).readline):
            if tok.type == tokenize.NAME:
                if keyword.iskeyword(tok.string):
                    out.append(tok.string)
                elif prev == ".":
                    out.append("." + tok.string)
                else:
                    out.append("N")
            elif tok.type == tokenize.NUMBER:
                out.append("0")
            elif tok.type == tokenize.STRING:
                out.append("S")
            elif tok.type == tokenize.OP:
                if tok.string != ".":
                    out.append(tok.string)
            prev = tok.string if tok.type == tokenize.OP else None
    except (tokenize.TokenError, IndentationError, SyntaxError):
        pass
    return out


def _grams(toks, k=5) -> set:
    return {tuple(toks[i:i + k]) for i in range(len(toks) - k + 1)}


def similarity(answer: str, reference: str) -> float:
    """Share of the answer's token 5-grams that also occur in ``reference`` (0 to 1).

    Examples
    --------
    >>> ref = "def f(a, b):\\n    c = np.linalg.norm(a - b, axis=1)\\n    return c.mean() + 1.5"
    >>> round(similarity("def g(x, y):\\n    d = np.linalg.norm(x - y, axis=1)\\n    return d.mean() + 2", ref), 2)
    1.0
    >>> similarity("print('hello')", ref)
    0.0
    """
    a = _grams(tokens(answer))
    if not a:
        return 0.0
    return len(a & _grams(tokens(reference))) / len(a)


class Reference:
    """One function of the library or one answer of the model solution, for comparison."""

    def __init__(self, name: str, source: str):
        self.name, self.source = name, source
        self.grams = _grams(tokens(source))


@lru_cache(maxsize=None)
def _library_references(package_dir: str) -> tuple:
    refs = []
    for p in sorted(Path(package_dir).rglob("*.py")):
        text = p.read_text(encoding="utf-8")
        try:
            tree = ast.parse(text)
        except SyntaxError:
            continue
        mod = "mcsensors." + ".".join(p.relative_to(package_dir).with_suffix("").parts)
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                seg = ast.get_source_segment(text, node)
                if seg and len(tokens(seg)) >= 30:
                    refs.append(Reference(f"{mod}.{node.name}", seg))
    return tuple(refs)


def references(solution_nb=None, package_dir=None) -> list[Reference]:
    """The library's functions and (given the source notebook) the model solution's answer cells."""
    import nbformat

    pkg = str(Path(package_dir or importlib.util.find_spec("mcsensors").submodule_search_locations[0]))
    refs = list(_library_references(pkg))
    if solution_nb is not None:
        nb = nbformat.read(solution_nb, as_version=4) if isinstance(solution_nb, (str, Path)) else solution_nb
        for c in nb.cells:
            md = c.get("metadata", {}).get("nbgrader", {})
            if c.cell_type == "code" and md.get("solution"):
                body = "\n".join(re.findall(r"### BEGIN SOLUTION\n(.*?)### END SOLUTION", c.source, re.S)) or c.source
                refs.append(Reference(f"the model solution's {c.get('id', '?')}", body))
    return refs


def closest(answer: str, refs, *, min_tokens: int = 40) -> tuple[str, float] | None:
    """``(name, score)`` of the reference the answer resembles most, or None for a short answer."""
    toks = tokens(answer)
    if len(toks) < min_tokens:
        return None
    a = _grams(toks)
    best = max(((len(a & r.grams) / len(a), r.name) for r in refs), default=(0.0, ""))
    return best[1], best[0]
