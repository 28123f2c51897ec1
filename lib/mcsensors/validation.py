"""Input checks shared by every module: return clean arrays or raise a ``ValueError`` that says what to do.

Each check takes the caller's ``name`` (and where useful ``what``), so that a
message names the argument the user passed. The wordings are those of the
module-level checks they replace (``triaxial.check_samples``, ``static.check_times``,
``thermal._check_temp``, the inline ``rng`` checks, ...), so callers can switch to
these functions without their messages changing.

Examples
--------
>>> x = samples([[0.0, 0.0, -9.8]], "acc")
>>> t = times([0.0, 0.01], n=2, what="acc")
>>> rng = generator(np.random.default_rng(0))
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["samples", "vector", "trailing3", "series", "same_length", "times", "generator",
           "positive", "count", "temperatures_c", "window_samples", "span", "choice", "file",
           "PLAUSIBLE_C", "MAX_JITTER"]

#: Temperatures (°C) outside this interval are refused as implausible for a sensor die.
PLAUSIBLE_C = (-100.0, 200.0)

#: Largest accepted deviation of one sampling interval from the median one, as a fraction
#: of the median (0.5: every interval lies between 0.5 and 1.5 of it).
MAX_JITTER = 0.5

_RNG_MESSAGE = "rng must be a numpy.random.Generator, e.g. np.random.default_rng(0)"


def _floats(x, name: str) -> np.ndarray:
    """``x`` as a float array, or a ``ValueError`` naming ``name`` (instead of numpy's message)."""
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers, got {type(x).__name__}") from None


def samples(x, name: str = "samples", *, cols: int = 3, min_rows: int = 1) -> np.ndarray:
    """``x`` as a finite float array of shape ``(N, cols)``, one sample per row.

    Parameters
    ----------
    x : array_like, shape (N, cols)
    name : str
        The argument's name, for the message.
    cols : int
        Columns of a sample (3 for a triad, 2 for image or scan points).
    min_rows : int
        Fewest rows accepted.

    Returns
    -------
    ndarray, shape (N, cols)

    Raises
    ------
    ValueError
        Another shape (with a hint when it looks transposed), NaN or inf in a
        row, or fewer than ``min_rows`` rows.

    Examples
    --------
    >>> samples([[0, 0, -9.8], [0, 0.1, -9.8]], "acc").shape
    (2, 3)
    >>> samples(np.zeros((3, 5)), "acc")
    Traceback (most recent call last):
    ...
    ValueError: acc must have shape (N, 3), one sample per row; got shape (3, 5) (did you pass the transpose? samples are rows)
    """
    a = _floats(x, name)
    if a.ndim != 2 or a.shape[1] != cols:
        hint = (" (did you pass the transpose? samples are rows)"
                if a.ndim == 2 and a.shape[0] == cols else "")
        raise ValueError(f"{name} must have shape (N, {cols}), one sample per row; got shape {a.shape}{hint}")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        rows = np.flatnonzero(bad)
        raise ValueError(
            f"{name} contains NaN or inf in {bad.sum()} row(s), first at row {rows[0]}: "
            "drop those rows (e.g. x[np.isfinite(x).all(axis=1)]) before calibrating"
        )
    if len(a) < min_rows:
        raise ValueError(f"{name} has {len(a)} rows, at least {min_rows} are needed")
    return a


def vector(x, name: str, *, size: int = 3, what: str = "a vector") -> np.ndarray:
    """``x`` as one finite float vector of shape ``(size,)``.

    ``what`` says what the vector is (``"one ECEF position"``).

    Examples
    --------
    >>> vector([1, 2, 3], "r").tolist()
    [1.0, 2.0, 3.0]
    >>> vector([[1, 2, 3]], "x_ref", what="one ECEF position")
    Traceback (most recent call last):
    ...
    ValueError: x_ref must be one ECEF position of shape (3,), got (1, 3)
    """
    a = _floats(x, name)
    if a.shape != (size,):
        raise ValueError(f"{name} must be {what} of shape ({size},), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or inf")
    return a


def trailing3(x, name: str) -> np.ndarray:
    """``x`` as a float array whose last axis has length 3: one vector ``(3,)`` or rows ``(N, 3)``.

    Examples
    --------
    >>> trailing3([1, 2, 3], "v").shape, trailing3(np.zeros((4, 3)), "v").shape
    ((3,), (4, 3))
    >>> trailing3([1, 2], "v")
    Traceback (most recent call last):
    ...
    ValueError: v must have shape (3,) or (N, 3), got (2,)
    """
    a = _floats(x, name)
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name} must have shape (3,) or (N, 3), got {a.shape}")
    return a


def series(x, name: str, *, allow_nan: bool = False, min_len: int = 1, scalar: bool = False) -> np.ndarray:
    """``x`` as a 1-D float series (one value per sample), finite unless ``allow_nan``.

    Parameters
    ----------
    x : array_like, shape (N,)
    name : str
        The argument, with its unit where it helps (``"h (m)"``).
    allow_nan : bool
        Accept NaN (missing samples); inf is refused anyway.
    min_len : int
        Fewest values accepted.
    scalar : bool
        Also accept a single number (returned 0-d), for functions that broadcast.

    Examples
    --------
    >>> series([1.0, np.nan, 3.0], "d (m)", allow_nan=True).shape
    (3,)
    >>> series([1.0, np.inf], "d (m)")
    Traceback (most recent call last):
    ...
    ValueError: d (m) contains NaN or inf (first at index 1)
    """
    a = _floats(x, name)
    if a.ndim != 1 and not (scalar and a.ndim == 0):
        raise ValueError(f"{name} must be a 1-D array, one value per sample; got shape {a.shape}")
    bad = np.isinf(a) if allow_nan else ~np.isfinite(a)
    if bad.any():
        kind = "inf" if allow_nan else "NaN or inf"
        raise ValueError(f"{name} contains {kind} (first at index {np.flatnonzero(bad.ravel())[0]})")
    if a.ndim == 1 and len(a) < min_len:
        raise ValueError(f"{name} has {len(a)} values, at least {min_len} are needed")
    return a


def same_length(**arrays) -> tuple:
    """The common (broadcast) shape of the keyword arrays, or a ``ValueError`` listing their shapes.

    Scalars broadcast, so ``same_length(d=d, theta=0.0)`` passes.

    Examples
    --------
    >>> same_length(d=np.zeros(5), theta=np.zeros(5), phi=0.0)
    (5,)
    >>> same_length(d=np.zeros(5), theta=np.zeros(4))
    Traceback (most recent call last):
    ...
    ValueError: array lengths do not match: d (5,), theta (4,); pass one value per sample (or a scalar)
    """
    arrs = {k: np.asarray(v) for k, v in arrays.items()}
    try:
        return np.broadcast_shapes(*(a.shape for a in arrs.values()))
    except ValueError:
        desc = ", ".join(f"{k} {a.shape}" for k, a in arrs.items())
        raise ValueError(f"array lengths do not match: {desc}; pass one value per sample "
                         "(or a scalar)") from None


def times(t, n: int | None = None, *, what: str = "samples", regular: bool = True,
          min_samples: int = 2) -> np.ndarray:
    """Time stamps ``t`` (s) as a float array, or a ``ValueError`` saying what to fix.

    Checks a 1-D shape, one stamp per row of ``what`` (``n`` rows; ``None``: any
    number), no NaN, at least ``min_samples`` stamps, strictly increasing, and
    (``regular=True``) no sampling interval more than :data:`MAX_JITTER` (50 %)
    away from the median: a gap breaks windows and integration.

    Examples
    --------
    >>> times([0.0, 0.01, 0.02], 3).tolist()
    [0.0, 0.01, 0.02]
    >>> times([0.0, 0.02, 0.01], 3, what="acc")
    Traceback (most recent call last):
    ...
    ValueError: t must be strictly increasing, but t[2] = 0.01 follows t[1] = 0.02: sort the samples by time and drop duplicated stamps
    """
    tt = _floats(t, "t")
    if tt.ndim != 1:
        raise ValueError(f"t must be a 1-D array of time stamps in seconds, got shape {tt.shape}")
    if n is None:
        n = len(tt)
    if len(tt) != n:
        raise ValueError(f"t has {len(tt)} time stamps but {what} has {n} rows: they must match")
    if not np.isfinite(tt).all():
        i = int(np.flatnonzero(~np.isfinite(tt))[0])
        raise ValueError(f"t contains NaN or inf (first at index {i}): drop those samples first")
    if n < min_samples:
        raise ValueError(f"{n} sample(s): at least {min_samples} are needed")
    dt = np.diff(tt)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        raise ValueError(
            f"t must be strictly increasing, but t[{i + 1}] = {float(tt[i + 1])!r} follows t[{i}] = {float(tt[i])!r}: "
            "sort the samples by time and drop duplicated stamps")
    if len(dt) == 0:
        return tt
    med = float(np.median(dt))
    jitter = np.abs(dt - med) / med
    if regular and jitter.max() > MAX_JITTER:
        bad = np.flatnonzero(jitter > MAX_JITTER)
        raise ValueError(
            f"the sampling is irregular: sampling intervals range from {dt.min():.4g} s to {dt.max():.4g} s "
            f"around a median of {med:.4g} s, and {len(bad)} of them differ from the median by more than "
            f"{MAX_JITTER:.0%} (the first between t = {tt[bad[0]]:.4g} s and {tt[bad[0] + 1]:.4g} s); "
            "resample to a uniform rate or split the record at the gaps")
    return tt


def generator(rng, *, needed: bool = True):
    """``rng`` if it is a :class:`numpy.random.Generator`; otherwise a ``ValueError`` (when ``needed``).

    ``needed=False`` (e.g. ``needed=noise_std > 0``) lets a noise-free call pass
    without one; ``rng`` is then returned as given.

    Examples
    --------
    >>> rng = generator(np.random.default_rng(0))
    >>> generator(None, needed=False) is None
    True
    >>> generator(0)
    Traceback (most recent call last):
    ...
    ValueError: rng must be a numpy.random.Generator, e.g. np.random.default_rng(0)
    """
    if needed and not isinstance(rng, np.random.Generator):
        raise ValueError(_RNG_MESSAGE)
    return rng


def positive(value, name: str) -> float:
    """``value`` as a finite float greater than zero.

    Examples
    --------
    >>> positive(9.8, "g")
    9.8
    >>> positive(-1.0, "field_norm")
    Traceback (most recent call last):
    ...
    ValueError: field_norm must be a positive number, got -1.0
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return v


def count(n, name: str) -> int:
    """``n`` as a positive ``int`` (booleans and floats are refused).

    Examples
    --------
    >>> count(np.int64(5), "n_poses")
    5
    >>> count(2.5, "the number of samples n")
    Traceback (most recent call last):
    ...
    ValueError: the number of samples n must be a positive integer, got 2.5
    """
    if not isinstance(n, (int, np.integer)) or isinstance(n, (bool, np.bool_)) or n < 1:
        raise ValueError(f"{name} must be a positive integer, got {n!r}")
    return int(n)


def temperatures_c(temp_c, name: str = "temp_c", n: int | None = None) -> np.ndarray:
    """Temperatures as a finite 1-D float array in a plausible range of °C (:data:`PLAUSIBLE_C`).

    A single number becomes one temperature; ``n`` (if given) is the number of
    samples they must match. Values that look like kelvin get a hint.

    Examples
    --------
    >>> temperatures_c(25.0).tolist()
    [25.0]
    >>> temperatures_c([298.15, 303.15])
    Traceback (most recent call last):
    ...
    ValueError: temp_c spans 298.1 … 303.1, outside -100 … 200 °C (this looks like kelvin: subtract 273.15)
    """
    T = _floats(temp_c, name)
    if T.ndim == 0:
        T = T[None]
    if T.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array of temperatures in °C, one per sample; got shape {T.shape}")
    if n is not None and len(T) != n:
        raise ValueError(f"{name} has {len(T)} temperatures but there are {n} samples: give one per sample")
    if not np.isfinite(T).all():
        bad = np.flatnonzero(~np.isfinite(T))
        raise ValueError(f"{name} contains NaN or inf at {len(bad)} sample(s), first at {bad[0]}: drop them")
    lo, hi = PLAUSIBLE_C
    if len(T) and (T.min() < lo or T.max() > hi):
        hint = (" (this looks like kelvin: subtract 273.15)" if T.min() > 200.0 else "")
        raise ValueError(f"{name} spans {T.min():.1f} … {T.max():.1f}, outside {lo:.0f} … {hi:.0f} °C{hint}")
    return T


def window_samples(window, t) -> int:
    """A window given in seconds, as an odd number of samples (at least 3) at the rate of ``t``.

    The nearest odd count, rounding up (``round(window / dt)`` made odd), with
    ``dt`` the median sampling interval; it must fit in the record.

    Parameters
    ----------
    window : float
        Duration (s).
    t : array_like, shape (N,)
        Time stamps (s), increasing (see :func:`times`).

    Examples
    --------
    >>> window_samples(1.01, np.arange(1000) / 100.0)      # 101 samples at 100 Hz
    101
    >>> window_samples(0.01, np.arange(1000) / 100.0)
    Traceback (most recent call last):
    ...
    ValueError: window = 0.01 s is only 1 sample(s) at 100 Hz; use at least 0.03 s
    """
    tt = _floats(t, "t")
    try:
        ok = bool(np.isfinite(window) and window > 0)
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(f"window must be a positive duration in seconds, got {window!r}")
    if tt.ndim != 1 or len(tt) < 2:
        raise ValueError(f"t must be a 1-D array of at least 2 time stamps in seconds, got shape {tt.shape}")
    dt_med = float(np.median(np.diff(tt)))
    w = int(round(window / dt_med))
    w += 1 - w % 2                                            # nearest odd, rounding up
    if w < 3:
        raise ValueError(
            f"window = {window} s is only {w} sample(s) at {1 / dt_med:.4g} Hz; use at least {3 * dt_med:.3g} s"
        )
    if w > len(tt):
        raise ValueError(
            f"window = {window} s ({w} samples) is longer than the record ({len(tt)} samples, "
            f"{tt[-1] - tt[0]:.4g} s): use a shorter window"
        )
    return w


def span(span, t, *, name: str = "span") -> np.ndarray:
    """Boolean mask of the samples with ``span[0] ≤ t < span[1]`` (a half-open span of time, s).

    ``name`` is the caller's word for it in the messages (``"window"`` in thermal today).

    Examples
    --------
    >>> span((1.0, 3.0), [0.0, 1.0, 2.0, 3.0]).tolist()
    [False, True, True, False]
    >>> span((5.0, 6.0), [0.0, 1.0, 2.0], name="window")
    Traceback (most recent call last):
    ...
    ValueError: no sample lies in the window 5.0 … 6.0 s (the record spans 0.0 … 2.0 s)
    """
    tt = _floats(t, "t")
    try:
        t0, t1 = (float(v) for v in span)
    except (TypeError, ValueError):
        raise ValueError(f"a {name} must be a pair (start, stop) in seconds, got {span!r}") from None
    if not t0 < t1:
        raise ValueError(f"a {name} must have start < stop, got {span}")
    sel = (tt >= t0) & (tt < t1)
    if not sel.any():
        raise ValueError(f"no sample lies in the {name} {t0} … {t1} s (the record spans {tt[0]} … {tt[-1]} s)")
    return sel


def choice(value, allowed, name: str):
    """``value`` if it is one of ``allowed``; otherwise ``ValueError("unknown <name> ...: choose one of ...")``.

    Examples
    --------
    >>> choice("diagonal", ("lecture", "triangular", "diagonal"), "model")
    'diagonal'
    >>> choice("full", ("lecture", "diagonal"), "model")
    Traceback (most recent call last):
    ...
    ValueError: unknown model 'full': choose one of 'lecture', 'diagonal'
    """
    allowed = tuple(allowed)
    # Compare within a type only: an array would compare elementwise, and True == 1.
    ok = any(isinstance(value, type(a)) and value == a for a in allowed
             if not isinstance(value, np.ndarray))
    if not ok:
        raise ValueError(f"unknown {name} {value!r}: choose one of {', '.join(map(repr, allowed))}")
    return value


def file(path, what: str | None = None) -> Path:
    """``path`` as a :class:`~pathlib.Path` to an existing file, or ``FileNotFoundError``.

    ``what`` says what file was expected (``"a MAVLink .tlog"``).

    Examples
    --------
    >>> file("no/such.tlog", "a MAVLink .tlog")
    Traceback (most recent call last):
    ...
    FileNotFoundError: no/such.tlog does not exist (expected a MAVLink .tlog)
    """
    p = Path(path)
    if p.is_dir():
        raise FileNotFoundError(f"{p} is a directory, not a file" + (f" (expected {what})" if what else ""))
    if not p.is_file():
        raise FileNotFoundError(f"{p} does not exist" + (f" (expected {what})" if what else ""))
    return p
