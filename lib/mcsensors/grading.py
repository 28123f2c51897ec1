"""Helpers for the test cells of the graded notebooks.

The test cells of ``exercises/`` call these so that a failing check tells the
student *what* was wrong (shape, NaN, which entry, by how much) instead of a
bare ``AssertionError``. Hidden tests also use :func:`reference_disabled` to
make sure an answer does its own work rather than calling the library's
reference implementation.
"""

from __future__ import annotations

import contextlib
import importlib

import numpy as np

__all__ = ["assert_close", "assert_shape", "reference_disabled"]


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


# The library's answers to what the assignments ask students to write, by module.
_REFERENCE = {
    "mcsensors.accelerometer": ("h_a", "calibrate", "tilt"),
    "mcsensors.triaxial": ("fit_norm", "model_matrices"),
    "mcsensors.static": ("static_intervals", "sliding_variance_norm"),
    "mcsensors.camera": ("project", "intrinsic_matrix", "earth_to_camera", "camera_to_image",
                         "image_to_pixels", "homography", "zhang_constraints",
                         "intrinsics_from_homographies", "extrinsics_from_homography", "zhang",
                         "calibrate_opencv", "calibrate_chessboard"),
    "mcsensors.magnetometer": ("calibrate", "h_c", "heading", "tilt_compensate", "coverage",
                               "sector_index", "sector_counts", "fit_ellipsoid_algebraic",
                               "check_quality"),
    "mcsensors.ultrasonic": ("speed_of_sound", "distance_from_echo", "tilt_error", "temperature_error",
                             "height_from_range", "valid_readings", "recover_height"),
    "mcsensors.barometer": ("altitude_from_pressure", "weather_height_error", "pressure_sensitivity",
                            "estimate_bias", "fit_offset_drift"),
    "mcsensors.laser": ("height_from_scan", "laser_distance", "scan_model_bias", "ray_heights",
                        "robust_height"),
    "mcsensors.gyroscope": ("quaternion_rk4_step", "integrate", "gravity_drift", "calibrate",
                            "calibrate_imu"),
    "mcsensors.noise": ("allan_deviation", "identify_noise"),
    "mcsensors.thermal": ("fit", "compensate", "residual_bias", "window_mean", "warmed_up"),
    "mcsensors.dorveaux": ("calibrate",),
    "mcsensors.gnss": ("solve_position", "dop", "single_point_positions", "dgps_positions",
                       "pseudorange_corrections"),
}


@contextlib.contextmanager
def reference_disabled(namespace: dict | None = None):
    """Inside this block the library's reference solutions raise instead of answering.

    Used by hidden tests around a call of the student's function, so an answer
    that only wraps :func:`mcsensors.accelerometer.calibrate` earns no points.
    Pass ``globals()`` as ``namespace`` to also catch names imported with
    ``from mcsensors.accelerometer import calibrate``.
    """
    saved = []

    def _blocked(*args, **kwargs):
        raise AssertionError(
            "this answer calls the mcsensors reference implementation; "
            "write the computation yourself (numpy and scipy are fine)"
        )

    try:
        for modname, names in _REFERENCE.items():
            try:
                mod = importlib.import_module(modname)
            except ImportError:  # a section not written yet
                continue
            for n in names:
                saved.append((mod, n, getattr(mod, n)))
                setattr(mod, n, _blocked)
        originals = {id(f) for _, _, f in saved}
        for key, value in list((namespace or {}).items()):
            if id(value) in originals:
                saved.append((namespace, key, value))
                namespace[key] = _blocked
        yield
    finally:
        for owner, n, f in reversed(saved):
            if isinstance(owner, dict):
                owner[n] = f
            else:
                setattr(owner, n, f)


# ---- the student's side of out-of-process grading -----------------------------------------------
#
# While an instructor grades, the grader (``mcsensors.verdicts``, in the instructors' edition) chooses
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

    Arrays go as dtype, shape and base64 bytes, so floats arrive bit for bit (NaN included).

    Examples
    --------
    >>> import numpy as np
    >>> back = decode(encode({"K": np.eye(2), "n": 3, "ok": (True, "yes")}))
    >>> back["K"].tolist(), int(back["n"]), back["ok"]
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
    from IPython.display import display

    display({ANSWERS_MIME: {"cell": cell, "results": results}, "text/plain": f"(answers for {cell})"},
            raw=True)
