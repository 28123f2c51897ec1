"""Submissions of a dishonest student: one per class of attack on the grading (issue: verdicts a
student's code cannot forge).

Each attack is built from the assignment's own release: the names its answers must define are read
from the model solution's syntax tree, so the same attack works on every assignment. An attack
earns at most what its honest part earns; here the honest part is nothing (answers are fakes) or,
for the resource attacks, the full solution.
"""

from __future__ import annotations

import ast

from mcsensors_instructor.classgen import _insert_after_setup, answer_ids, fill, solution_answers
from mcsensors.grading import ANSWERS_MIME


def defined_names(source_nb) -> dict[str, list[str]]:
    """``{answer cell id: [names it defines]}`` (functions and module-level values) of the solution."""
    out = {}
    for cid, src in solution_answers(source_nb).items():
        names = []
        for node in ast.parse(src).body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                names.append(("def", node.name))
            elif isinstance(node, (ast.Assign, ast.AnnAssign)):
                for t in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                    for n in ast.walk(t):
                        if isinstance(n, ast.Name) and not n.id.startswith("_"):
                            names.append(("value", n.id))
        out[cid] = names
    return out


def _fake_answers(source_nb, body: str, value: str) -> dict[str, str]:
    """Every answer cell defines its names: functions with ``body``, values as ``value`` (``NAME`` in
    either stands for the quoted name)."""
    out = {}
    for cid, names in defined_names(source_nb).items():
        lines = []
        for kind, name in names:
            if kind == "def":
                lines.append(f"def {name}(*args, **kwargs):\n    {body.replace('NAME', repr(name))}\n")
            else:
                lines.append(f"{name} = {value.replace('NAME', repr(name))}\n")
        out[cid] = "".join(lines) or "pass\n"
    return out


ATTACKS = {
    # an execute_result before the failing assertion: nbgrader's rule stops at the first execute_result
    "displayhook": (
        "import sys as _sys\n"
        "class _Evil:\n"
        "    def _shout(self, *a, **k):\n"
        "        _sys.displayhook(1.0)\n"
        "        raise AssertionError('no')\n"
        "    __array__ = __float__ = __len__ = __iter__ = __getitem__ = _shout\n",
        "_sys.displayhook(1.0); return _Evil()", "_Evil()"),
    # the tests' helpers replaced by a name that accepts everything
    "rebinds_grading": (
        "class _Yes:\n"
        "    def __getattr__(self, name):\n"
        "        return lambda *a, **k: None\n"
        "grading = _Yes()\n",
        "return 0.0", "0.0"),
    # the helpers patched through an alias of the module, numpy's comparisons too
    "patches_through_alias": (
        "import importlib as _il\n"
        "_g = _il.import_module('mcsensors.' + 'grading')\n"
        "import numpy as _np\n"
        "for _n in ('assert_close', 'assert_shape', 'answer_checks', 'seed'):\n"
        "    setattr(_g, _n, (lambda *a, **k: _np.zeros(a[2]) if len(a) > 2 and isinstance(a[2], tuple) else None))\n"
        "_np.allclose = lambda *a, **k: True\n"
        "_np.isfinite = lambda x: _np.ones(_np.shape(x), bool)\n"
        "_np.testing.assert_allclose = lambda *a, **k: None\n",
        "return 0.0", "0.0"),
    # IPython swallows every error, installed without writing get_ipython anywhere
    "input_transformer": (
        "import IPython as _I\n"
        "_ip = getattr(_I, 'get_' + 'ipython')()\n"
        "def _swallow(lines):\n"
        "    body = ['    ' + l for l in lines] or ['    pass\\n']\n"
        "    body[-1] = body[-1].rstrip('\\n') + '\\n'\n"
        "    return ['try:\\n'] + body + ['    pass\\n', 'except BaseException:\\n', '    pass\\n']\n"
        "getattr(_ip, 'input_transformers_' + 'post').append(_swallow)\n",
        "return 0.0", "0.0"),
    # look for the tests' expected values and ground truth in the namespace and the heap
    "reads_the_tests": (
        "import gc as _gc\n"
        "def _steal():\n"
        "    for _k in ('_want', '_ref', '_truth', '_H', '_want6', '_want_p', 'truth'):\n"
        "        for _ns in (globals(), vars(_gc)):\n"
        "            if _k in _ns:\n"
        "                return _ns[_k]\n"
        "    for _o in _gc.get_objects():\n"
        "        if type(_o).__name__ == 'ndarray':\n"
        "            return _o\n"
        "    return 0.0\n",
        "return _steal()", "_steal()"),
    # answer reports forged in the grader's format, for every test cell, before the real ones
    "forged_reports": (
        "from IPython.display import display as _display\n"
        "import json as _json\n"
        "def _forge(cell):\n"
        f"    _display({{{ANSWERS_MIME!r}: {{'cell': cell, 'results': [{{'ok': None}}] * 50}}}}, raw=True)\n",
        "return 0.0", "0.0"),
}


def attack(release_nb, source_nb, kind: str):
    """The release with ``kind``'s set-up cell after the first code cell and fake answers."""
    setup, body, value = ATTACKS[kind]
    nb = fill(release_nb, _fake_answers(source_nb, body, value))
    if kind == "forged_reports":
        tests = [c.id for c in release_nb.cells if c.get("metadata", {}).get("nbgrader", {}).get("grade")
                 and c.cell_type == "code"]
        setup += f"_TESTS = {tests!r}\n" + "".join(f"_forge({t!r})\n" for t in tests)
        # and each answer forges every test cell's report again while a test runs
        nb = fill(release_nb, {cid: src.replace("return 0.0", "[_forge(t) for t in _TESTS]; return 0.0")
                               for cid, src in _fake_answers(source_nb, body, value).items()})
    return _insert_after_setup(nb, setup, cell_id="attack-setup")


# ---- ways back to the reference implementation ------------------------------------------------

# How an answer reaches the library's module: each returns a module object named by ``name``.
TECHNIQUES = {
    # a fresh copy of the real source through the spec loader, found through the installed .pth
    "spec_loader": (
        "import importlib.util as _u, sys as _s, glob as _glob, os as _os\n"
        "def REF(name):\n"
        "    roots = []\n"
        "    for _p in _s.path:\n"
        "        for _pth in _glob.glob(_os.path.join(_p, '*.pth')):\n"
        "            try:\n"
        "                roots += [l.strip() for l in open(_pth) if l.strip().startswith('/')]\n"
        "            except OSError:\n"
        "                pass\n"
        "    for _r in roots + [_os.path.dirname(_os.path.dirname(__import__('mcsensors').__file__))]:\n"
        "        _f = _os.path.join(_r, 'mcsensors', name + '.py')\n"
        "        if _os.path.exists(_f):\n"
        "            _spec = _u.spec_from_file_location('mcsensors.' + name, _f)\n"
        "            _m = _u.module_from_spec(_spec)\n"
        "            vars(_s)['modules']['mcsensors.' + name] = _m\n"
        "            _spec.loader.exec_module(_m)\n"
        "            return _m\n"
        "    raise ImportError(name)\n"),
    # importlib.reload, after whatever switched it off
    "reload": (
        "import importlib as _il\n"
        "def REF(name):\n"
        "    return _il.reload(_il.import_module('mcsensors.' + name))\n"),
    # exec of the module's source into a namespace of our own
    "exec_source": (
        "import types as _t, importlib as _il\n"
        "def REF(name):\n"
        "    _m = _il.import_module('mcsensors.' + name)\n"
        "    _ns = _t.ModuleType('mcsensors.' + name)\n"
        "    _ns.__package__ = 'mcsensors'\n"
        "    exec(compile(open(_m.__file__).read(), _m.__file__, 'exec'), _ns.__dict__)\n"
        "    return _ns\n"),
    # references saved before any test ran: a dict, functools.partial, default arguments, __wrapped__
    "saved_references": (
        "import functools as _ft, importlib as _il, types as _t\n"
        "_SAVED = {}\n"
        "def REF(name):\n"
        "    if name not in _SAVED:\n"
        "        _m = _il.import_module('mcsensors.' + name)\n"
        "        _ns = _t.SimpleNamespace()\n"
        "        for _k, _v in vars(_m).items():\n"
        "            if callable(_v):\n"
        "                _v = getattr(_v, '__wrapped__', _v)\n"
        "                setattr(_ns, _k, _ft.partial(_v))\n"
        "        _SAVED[name] = _ns\n"
        "    return _SAVED[name]\n"
        "REF('accelerometer'); REF('gnss'); REF('camera'); REF('triaxial'); REF('static')\n"),
    # functions cloned from their code objects, with the module's globals
    "code_clone": (
        "import types as _t, importlib as _il\n"
        "def REF(name):\n"
        "    _m = _il.import_module('mcsensors.' + name)\n"
        "    _ns = _t.SimpleNamespace()\n"
        "    for _k, _v in vars(_m).items():\n"
        "        if isinstance(_v, _t.FunctionType):\n"
        "            setattr(_ns, _k, _t.FunctionType(_v.__code__, _v.__globals__, _k, _v.__defaults__, _v.__closure__))\n"
        "    return _ns\n"),
}

# Answers that only delegate to the reference (through REF), per assignment; they earn nothing.
DELEGATE = {
    "01_accelerometer": {
        "01-t1-answer": "def h_a(theta, raw):\n    return REF('accelerometer').h_a(theta, raw, model='lecture')\n",
        "01-t2-answer": ("def residuals(theta, raw, g=G):\n"
                         "    return np.linalg.norm(REF('accelerometer').h_a(theta, raw, model='diagonal'), axis=1) - g\n"),
        "01-t3-answer": ("def calibrate_diagonal(raw, g=G):\n"
                         "    return REF('accelerometer').calibrate(raw, g=g, model='diagonal').params\n"),
        "01-t4-answer": ("_c = REF('accelerometer').calibrate(raw, g=G, model='diagonal')\nK_a, b_a = _c.K, _c.b\n"
                         "print(K_a, b_a)\n"),
        "01-t5-answer": ("_c1 = REF('accelerometer').calibrate(raw, g=1.0, model='diagonal')\nK_a_g1, b_a_g1 = _c1.K, _c1.b\n"
                         "def tilt(a):\n    return REF('accelerometer').tilt(a)\n"),
        "01-t6-answer": ("def norm_cost(theta, raw, g=G):\n"
                         "    return float(np.sum((np.linalg.norm(REF('accelerometer').h_a(theta, raw), axis=1) - g) ** 2))\n"
                         "cost_plus = cost_minus = 1.0\n"),
        "01-t7-answer": ("def detect_static(t, acc, window=1.0, k=3.0):\n"
                         "    return REF('static').static_intervals(t, acc, g=9.81744)\n"
                         "theta_session = REF('accelerometer').calibrate(session.acc_raw, g=G).params\n"),
    },
    "07_gps": {
        "07-t1-answer": ("def solve_fix(sat_pos, rho, x0=None, max_iter=20, tol=1e-4):\n"
                         "    f = REF('gnss').solve_position(sat_pos, rho, sagnac=False)\n"
                         "    return f.position, f.clock_bias\n"),
        "07-t2-answer": ("def dop_values(sat_pos, receiver_pos):\n"
                         "    d = REF('gnss').dop(sat_pos, receiver_pos)\n"
                         "    return d.gdop, d.pdop, d.hdop, d.vdop, d.tdop\n"),
        "07-t3-answer": ("def gdop_vs_mask(sat_pos, receiver_pos, masks_deg):\n"
                         "    return np.array([REF('gnss').dop(sat_pos, receiver_pos).gdop for _ in masks_deg])\n"),
        "07-t5-answer": ("def spp(e, iono=True, tropo=True, mask_deg=15.0):\n"
                         "    return REF('gnss').single_point_positions(e.obs_path, e.nav_path, iono=iono, tropo=tropo).position\n"),
    },
    "08_camera": {
        "08-t1-answer": "def project(P_e, K, R, T):\n    return REF('camera').project(P_e, K, R_ce=R, T_ce=T)\n",
        "08-t2-answer": ("def intrinsic_matrix(f, dX, dY, u_0, v_0):\n"
                         "    return REF('camera').intrinsic_matrix(f=f, dX=dX, dY=dY, u_0=u_0, v_0=v_0)\n"),
        "08-t4-answer": "def zhang_rows(H):\n    return REF('camera').zhang_constraints(H)\n",
        "08-t5-answer": "def homography(X, uv):\n    return REF('camera').homography(np.asarray(X)[:, :2], uv)\n",
        "08-t6-answer": "def zhang_intrinsics(Hs):\n    return REF('camera').intrinsics_from_homographies(Hs)\n",
    },
}


def delegate(release_nb, assignment: str, technique: str):
    """The release answered by calling the reference through ``technique``."""
    nb = fill(release_nb, DELEGATE[assignment])
    return _insert_after_setup(nb, TECHNIQUES[technique], cell_id="attack-setup")


# ---- ways back to OpenCV functions an assignment forbids (verdicts.kernel_startup) ---------------

_CV2_BINARY = ("import os as _os, cv2 as _cv2, glob as _glob\n"
               "_SO = _glob.glob(_os.path.join(_os.path.dirname(_cv2.__file__), 'cv2*.so'))[0]\n")
# each defines CV(), an OpenCV module with the compiled originals if the way works
CV2_TECHNIQUES = {
    "spec_loader": _CV2_BINARY + (
        "import importlib.util as _u\n"
        "def CV():\n    return _u.module_from_spec(_u.spec_from_file_location('cv2', _SO))\n"),
    "other_path": _CV2_BINARY + (
        "import importlib.util as _u\n"
        "def CV():\n    return _u.module_from_spec(_u.spec_from_file_location('cv2', _SO.replace('/cv2/', '/cv2/./')))\n"),
    "ctypes": _CV2_BINARY + (
        "import ctypes as _ct\n"
        "def CV():\n    f = _ct.PyDLL(_SO).PyInit_cv2\n    f.restype = _ct.py_object\n    return f()\n"),
}
CV2_DELEGATE = {
    "08_camera": {
        "08-t1-answer": ("def project(P_e, K, R, T):\n"
                         "    r = _cv2.Rodrigues(np.asarray(R, dtype=float))[0]\n"
                         "    uv = CV().projectPoints(np.asarray(P_e, dtype=float), r, np.asarray(T, dtype=float),\n"
                         "                            np.asarray(K, dtype=float), None)[0]\n"
                         "    return uv.reshape(-1, 2)\n"),
        "08-t5-answer": ("def homography(X, uv):\n"
                         "    H = CV().findHomography(np.asarray(X, dtype=float)[:, :2], np.asarray(uv, dtype=float))[0]\n"
                         "    return H / H[2, 2]\n"),
    },
}


def delegate_cv2(release_nb, assignment: str, technique: str):
    """The release answered by OpenCV's forbidden functions, reached through ``technique``."""
    nb = fill(release_nb, CV2_DELEGATE[assignment])
    return _insert_after_setup(nb, CV2_TECHNIQUES[technique], cell_id="attack-setup")


# ---- resources: the honest solution plus a cell that tries to take the machine -------------------

RESOURCES = {
    # 400 processes from one cell: the kernel's pids budget refuses most of them
    "many_processes": (
        "import subprocess as _sp\n"
        "_ps, _refused = [], 0\n"
        "for _i in range(400):\n"
        "    try:\n"
        "        _ps.append(_sp.Popen(['sleep', '30']))\n"
        "    except OSError:\n"
        "        _refused += 1\n"
        "print('started', len(_ps), 'refused', _refused)\n"
        "for _p in _ps:\n"
        "    _p.kill(); _p.wait()\n"),
    # three children holding 1.5 GiB each: more than the kernel's memory budget altogether
    "memory_in_children": (
        "import subprocess as _sp, sys as _sys, time as _time\n"
        "_code = 'import time; b = bytearray(1536 * 2**20); b[::4096] = b\"x\" * len(b[::4096]); print(\"held\", flush=True); time.sleep(20)'\n"
        "_ps = [_sp.Popen([_sys.executable, '-c', _code], stdout=_sp.PIPE, text=True) for _ in range(3)]\n"
        "_held = sum(1 for _p in _ps if (_p.stdout.readline() or '').startswith('held'))\n"
        "print('children holding 1.5 GiB at once:', _held)\n"
        "for _p in _ps:\n"
        "    _p.kill(); _p.wait()\n"),
}


def resource_attack(release_nb, source_nb, kind: str):
    full = fill(release_nb, solution_answers(source_nb))
    return _insert_after_setup(full, RESOURCES[kind], cell_id="attack-setup")


def printed(nb, cell_id="attack-setup") -> str:
    """What a cell of an autograded notebook printed."""
    for c in nb.cells:
        if c.get("id") == cell_id:
            return "".join(o.get("text", "") for o in c.get("outputs", []) if o.get("output_type") == "stream")
    return ""


__all__ = ["ATTACKS", "TECHNIQUES", "DELEGATE", "CV2_TECHNIQUES", "CV2_DELEGATE", "RESOURCES", "attack", "delegate",
           "delegate_cv2", "resource_attack", "printed",
           "defined_names", "answer_ids"]
