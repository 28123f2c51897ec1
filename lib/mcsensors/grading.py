"""Helpers for the test cells of the graded notebooks.

The visible test cells of ``exercises/`` call :func:`assert_close` and
:func:`assert_shape` so that a failing check tells the student *what* was wrong
(shape, NaN, which entry, by how much) instead of a bare ``AssertionError``.
The rest is the student's side of grading (:func:`seed`, :func:`answer_checks`):
the verdicts themselves are decided by the grader, in its own process.
"""

from __future__ import annotations

import numpy as np

__all__ = ["assert_close", "assert_shape", "seed", "answer_checks", "encode", "decode", "ANSWERS_MIME"]


def assert_shape(name: str, value, shape: tuple) -> np.ndarray:
    """Check that ``value`` is a finite array of ``shape`` and return it as one."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise AssertionError(f"{name} should be an array of numbers, got {type(value).__name__}") from None
    if arr.shape != tuple(shape):
        raise AssertionError(f"{name} should have shape {tuple(shape)}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise AssertionError(f"{name} contains NaN or inf")
    return arr


def assert_close(name: str, got, want, *, atol: float = 0.0, rtol: float = 1e-6) -> None:
    """Check ``got`` against ``want`` entry by entry, with a message a student can act on.

    Examples
    --------
    >>> assert_close("K_a", [1.0, 2.0], [1.0, 2.0 + 1e-9])
    >>> assert_close("K_a", [1.0, 2.0], [1.0, 2.5], rtol=1e-3)
    Traceback (most recent call last):
    ...
    AssertionError: K_a[1] is 2, expected 2.5 (difference 0.5, tolerance 0.0025)
    """
    want = np.asarray(want, dtype=float)
    arr = assert_shape(name, got, want.shape)
    tol = atol + rtol * np.abs(want)
    err = np.abs(arr - want)
    if (err > tol).any():
        i = np.unravel_index(np.argmax(err - tol), err.shape) if err.ndim else ()
        where = f"{name}[{', '.join(map(str, i))}]" if i else name
        raise AssertionError(
            f"{where} is {arr[i]:.6g}, expected {want[i]:.6g} "
            f"(difference {err[i]:.3g}, tolerance {np.broadcast_to(tol, err.shape)[i]:.3g})"
        )


# ---- the student's side of out-of-process grading -----------------------------------------------
#
# While an instructor grades, the grader (``mcsensors_instructor.verdicts``, in the instructors' edition) chooses
# the inputs of the hidden checks from the course's secret and hands them to the kernel in a file
# named by ``MCSENSORS_GRADING_INPUTS``. The kernel only *evaluates* the student's functions and
# values on them and prints the results as plain data (numbers and arrays, no pickles); the grader,
# in its own process, computes the expected values with the reference library and decides. Nothing
# here knows an expected value, so nothing here is worth patching: a forged result is only a claim
# of what the student's code returned.

ANSWERS_MIME = "application/vnd.mcsensors.answers+json"
_INPUTS_ENV = "MCSENSORS_GRADING_INPUTS"
_MAX_RESULT_BYTES = 4_000_000
_inputs_cache: dict | None = None


def _grading_inputs() -> dict:
    global _inputs_cache
    if _inputs_cache is None:
        import json
        import os

        path = os.environ.get(_INPUTS_ENV)
        _inputs_cache = {}
        if path:
            with open(path, encoding="utf-8") as f:
                _inputs_cache = json.load(f)
    return _inputs_cache


def seed(name: str, default: int) -> int:
    """The seed of the data set ``name``: ``default`` for students, a secret one while grading.

    Assignments draw their data sets with ``np.random.default_rng(grading.seed("raw", 20160421))``:
    a student always sees the data of ``default``; the grader draws other data, from the course's
    secret, so that an answer has to be computed rather than copied.

    Examples
    --------
    >>> seed("raw", 20160421)
    20160421
    """
    value = _grading_inputs().get("seeds", {}).get(name)
    return int(default if value is None else value)


def encode(value, _budget=None):
    """Plain, JSON-able form of numbers, arrays, strings and (nested) tuples, lists and dicts.

    Arrays go as dtype, shape and base64 bytes, so floats arrive bit for bit (NaN included); numbers
    as numbers.

    Examples
    --------
    >>> import numpy as np
    >>> back = decode(encode({"K": np.eye(2), "n": 3, "ok": (True, "yes")}))
    >>> back["K"].tolist(), back["n"], back["ok"]
    ([[1.0, 0.0], [0.0, 1.0]], 3, [True, 'yes'])
    """
    import base64

    budget = [_MAX_RESULT_BYTES] if _budget is None else _budget
    if value is None or isinstance(value, (bool, str)):
        if isinstance(value, str):
            budget[0] -= len(value)
            if budget[0] < 0:
                raise ValueError("the result is too large to report")
        return value
    if isinstance(value, (int, float)) or (isinstance(value, np.generic) and value.dtype.kind in "iuf"):
        # numbers as JSON numbers: exact (floats go by their repr), and arriving as int or float
        value = value.item() if isinstance(value, np.generic) else value
        return value if isinstance(value, int) or np.isfinite(value) else {"__float__": repr(float(value))}
    if isinstance(value, dict):
        return {"__dict__": [[str(k), encode(v, budget)] for k, v in value.items()]}
    if isinstance(value, (list, tuple)):
        return {"__seq__": [encode(v, budget) for v in value]}
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return {"__type__": type(value).__name__}
    arr = arr.copy(order="C")  # (ascontiguousarray would make a 0-d array 1-d)
    budget[0] -= arr.nbytes
    if budget[0] < 0:
        raise ValueError(f"the result is too large to report ({arr.nbytes} bytes)")
    return {"__nd__": [arr.dtype.str, list(arr.shape), base64.b64encode(arr.tobytes()).decode("ascii")]}


def decode(value):
    """Inverse of :func:`encode`; refuses anything that is not plain data."""
    import base64

    if value is None or isinstance(value, (bool, str, int, float)):
        return value
    if isinstance(value, dict) and len(value) == 1:
        (kind, body), = value.items()
        if kind == "__nd__":
            dtype, shape, data = body
            dt = np.dtype(str(dtype))
            if dt.kind not in "biuf" or dt.hasobject:
                raise ValueError(f"refusing an array of dtype {dtype!r}")
            shape = tuple(int(s) for s in shape)
            raw = base64.b64decode(data)
            if len(raw) != dt.itemsize * int(np.prod(shape, dtype=np.int64)):
                raise ValueError("array data do not match their shape")
            return np.frombuffer(raw, dtype=dt).reshape(shape).copy()
        if kind == "__seq__":
            return [decode(v) for v in body]
        if kind == "__dict__":
            return {str(k): decode(v) for k, v in body}
        if kind == "__type__":
            return _Unreportable(str(body))
        if kind == "__float__" and body in ("nan", "inf", "-inf"):
            return float(body)
    raise ValueError("not a value made by mcsensors.grading.encode")


class _Unreportable:
    """What a result that is not numbers or arrays becomes (it fails every comparison)."""

    def __init__(self, type_name):
        self.type_name = type_name

    def __repr__(self):
        return f"<a {self.type_name}, not numbers>"


def answer_checks(cell: str, namespace: dict) -> None:
    """Evaluate the answers the grader asks about for test cell ``cell``; report them as data.

    Does nothing outside grading. The hidden part of every test cell is this one call.
    """
    asks = _grading_inputs().get("asks", {}).get(cell)
    if asks is None:
        return
    results = []
    budget = [_MAX_RESULT_BYTES]
    _evaluate(asks, namespace, results, budget)
    from IPython.display import display

    display({ANSWERS_MIME: {"cell": cell, "results": results}, "text/plain": f"(answers for {cell})"},
            raw=True)


def _evaluate(asks, namespace, results, budget):
    for ask in asks:
        name = ask["name"]
        try:
            if ask["kind"] == "value":
                if name not in namespace:
                    raise NameError(f"name {name!r} is not defined")
                out = namespace[name]
            else:
                fn = namespace.get(name)
                if fn is None:
                    raise NameError(f"name {name!r} is not defined")
                args = decode(ask["args"])
                kwargs = decode(ask["kwargs"])
                out = fn(*args, **kwargs)
            results.append({"ok": encode(out, budget)})
        except Exception as e:  # noqa: BLE001 (the grader turns it into the cell's verdict)
            results.append({"error": f"{type(e).__name__}: {str(e)[:300]}"})
