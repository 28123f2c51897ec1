"""Deprecation helpers: old spellings keep working for one release, with a warning.

Every message reads ``"mcsensors: <old> is deprecated and will be removed after this
release; use <new>"``. It starts with ``mcsensors:`` so that the test suite can turn
exactly these warnings into errors (``filterwarnings = "error:mcsensors\\::DeprecationWarning"``),
while the tests of the shims themselves use ``pytest.warns``.

* :func:`renamed`: a keyword argument got a new name.
* :func:`keyword_only`: options that were positional become keyword-only.
* :func:`deprecated_alias`: an attribute got a new name.
* :func:`module_getattr`: a module-level name moved (PEP 562 ``__getattr__``).
"""

from __future__ import annotations

import functools
import inspect
import reprlib
import warnings

__all__ = ["deprecation_message", "warn_deprecated", "renamed", "keyword_only",
           "deprecated_alias", "module_getattr"]


def deprecation_message(old: str, new: str) -> str:
    """The one wording of every mcsensors deprecation.

    Examples
    --------
    >>> deprecation_message("field_norm=", "target_norm=")
    'mcsensors: field_norm= is deprecated and will be removed after this release; use target_norm='
    """
    return f"mcsensors: {old} is deprecated and will be removed after this release; use {new}"


def warn_deprecated(old: str, new: str, stacklevel: int = 3) -> None:
    """Warn with :class:`DeprecationWarning` that ``old`` is now ``new``.

    ``stacklevel=3`` points at the caller of the function that calls this one.
    """
    warnings.warn(deprecation_message(old, new), DeprecationWarning, stacklevel=stacklevel)


def renamed(**old_to_new):
    """Decorator: accept keyword ``old`` as ``new``, with a warning.

    Passing both spellings is an error (which one was meant is unclear).

    Examples
    --------
    >>> @renamed(field_norm="target_norm")
    ... def fit(x, *, target_norm=1.0):
    ...     return target_norm
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     fit(0, field_norm=50.0)
    50.0
    >>> str(w[0].message)
    'mcsensors: fit(field_norm=) is deprecated and will be removed after this release; use fit(target_norm=)'
    """

    def decorate(func):
        # a constructor is named by its class, as the user wrote it
        name = func.__qualname__.removesuffix(".__init__") if func.__name__ == "__init__" else func.__name__

        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            for old, new in old_to_new.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{name}() got both {old}= (deprecated) and {new}=: pass only {new}=")
                    warn_deprecated(f"{name}({old}=)", f"{name}({new}=)")
                    kwargs[new] = kwargs.pop(old)
            return func(*args, **kwargs)

        wrapper.__deprecated_keywords__ = dict(old_to_new)
        return wrapper

    return decorate


_SHORT = reprlib.Repr()
_SHORT.maxstring = _SHORT.maxother = 40


def keyword_only(n: int):
    """Decorator: the first ``n`` positional parameters stay positional, the rest become keyword-only.

    The decorated function declares the new signature (``def f(a, b, *, model=...)``).
    Extra positional arguments are mapped, in the order of the keyword-only
    parameters, to those names, with a warning. For a method, ``n`` counts ``self``.

    Examples
    --------
    >>> @keyword_only(1)
    ... def calibrate(samples, *, model="diagonal", g=9.8):
    ...     return model, g
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     calibrate([], "lecture")
    ('lecture', 9.8)
    >>> str(w[0].message)
    "mcsensors: calibrate(samples, 'lecture') is deprecated and will be removed after this release; use calibrate(samples, model='lecture')"
    """

    def decorate(func):
        sig = inspect.signature(func)
        params = list(sig.parameters.values())
        positional = [p.name for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
        if len(positional) != n:
            raise TypeError(f"keyword_only({n}): {func.__name__} has {len(positional)} positional "
                            f"parameters {positional}; declare exactly {n} before the '*'")
        kwonly = [p.name for p in params if p.kind == p.KEYWORD_ONLY]
        name = func.__name__

        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            if len(args) > n:
                extra = args[n:]
                if len(extra) > len(kwonly):
                    raise TypeError(f"{name}() takes {n} positional arguments and at most "
                                    f"{len(kwonly)} options, but {len(args)} were given")
                moved = dict(zip(kwonly, extra))
                for k in moved:
                    if k in kwargs:
                        raise TypeError(f"{name}() got {k} both by position and by keyword: pass {k}= only")
                # the data stay by name, the values short (an array argument would fill the screen)
                shown = [p for p in positional if p != "self"]
                short = _SHORT.repr
                old = f"{name}(" + ", ".join(shown + [short(v) for v in extra]) + ")"
                new = f"{name}(" + ", ".join(shown + [f"{k}={short(v)}" for k, v in moved.items()]) + ")"
                warn_deprecated(old, new)
                kwargs.update(moved)
                args = args[:n]
            return func(*args, **kwargs)

        return wrapper

    return decorate


def deprecated_alias(old: str, new: str, doc: str | None = None) -> property:
    """A class attribute ``old`` that reads and writes ``new``, with a warning.

    Examples
    --------
    >>> class Calibration:
    ...     names = ("s_x",)
    ...     param_names = deprecated_alias("param_names", "names")
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore", DeprecationWarning)
    ...     Calibration().param_names
    ('s_x',)
    """

    def fget(self):
        warn_deprecated(f"{type(self).__name__}.{old}", f"{type(self).__name__}.{new}", stacklevel=3)
        return getattr(self, new)

    def fset(self, value):
        warn_deprecated(f"{type(self).__name__}.{old}", f"{type(self).__name__}.{new}", stacklevel=3)
        setattr(self, new, value)

    return property(fget, fset, doc=doc or f"Deprecated spelling of ``{new}``.")


def module_getattr(module_name: str, moved: dict):
    """A PEP 562 module ``__getattr__`` for names that moved.

    ``moved`` maps each old name to ``(new spelling, loader)``; ``loader()`` returns
    the value (called on each access, so that heavy data load only when asked for).
    Assign the result to ``__getattr__`` in the module.

    Examples
    --------
    >>> __getattr__ = module_getattr("mcsensors.gyroscope",
    ...     {"IMU_TK_XSENS_OUTPUT": ("mcsensors.gyroscope.reference.imu_tk_xsens_output()", lambda: {"T": 1})})
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore", DeprecationWarning)
    ...     __getattr__("IMU_TK_XSENS_OUTPUT")
    {'T': 1}
    """

    def __getattr__(name):
        try:
            new, loader = moved[name]
        except KeyError:
            raise AttributeError(f"module {module_name!r} has no attribute {name!r}") from None
        warn_deprecated(f"{module_name}.{name}", new, stacklevel=3)
        return loader()

    return __getattr__
