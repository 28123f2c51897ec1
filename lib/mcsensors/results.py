"""The shape every calibration result shares (issue 20).

:class:`FitResult` is the base of the results of a fit: ``params`` in the order of
``names``, their 1σ ``std`` and ``covariance``, the ``residuals`` at the solution,
whether the solver ``converged``, the acceptance ``checks`` and, derived from those,
``rms``, ``passed`` and ``correlation``. :class:`ShortRepr` gives every result and
container a ``repr`` of at most 300 characters (shapes instead of arrays), so that
printing a calibration of a million samples in a notebook shows one line.

Writing a subclass
------------------
* Decorate it with ``@dataclass``. The base fields are keyword-only, so the
  subclass keeps its own positional fields (``ThermalModel(coeffs, 25.0, 10.0, 50.0)``).
* A subclass that re-declares a base field must keep it keyword-only,
  ``residuals: np.ndarray | None = field(default=None, kw_only=True)``: a
  re-declared field keeps the base's place in ``__init__``, and a positional
  field with a default there would come before the subclass's required ones
  (``TypeError: non-default argument ... follows default argument``).
* The short ``repr`` survives ``@dataclass`` (its generated ``__repr__`` is not
  installed over it); define ``__repr__`` in the class to replace it.
* Do not declare ``rms``, ``passed``, ``correlation`` or ``condition`` as fields:
  the base derives them (a ``TypeError`` says so).
* List the fields that define the model (what :meth:`FitResult.to_dict` must
  save so that :meth:`FitResult.from_dict` rebuilds it) in ``_saved``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, is_dataclass
from typing import ClassVar

import numpy as np

__all__ = ["ShortRepr", "FitResult", "parameter_table", "normalised_singular_values",
           "free_covariance", "MAX_REPR"]

#: Longest ``repr`` of a result or container, in characters.
MAX_REPR = 300

_REGISTRY: dict[str, type] = {}
_DERIVED = ("rms", "passed", "correlation", "condition")


def _cut(text: str, limit: int = MAX_REPR) -> str:
    """``text``, or its start and ``…)`` when it is longer than ``limit``."""
    return text if len(text) <= limit else text[: limit - 2] + "…)"


def _brief(value) -> str | None:
    """A few characters for ``value``: scalars as such, arrays and containers by their size."""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    if isinstance(value, str):
        return repr(value) if len(value) <= 40 else repr(value[:37] + "...")
    if value is None:
        return "None"
    if isinstance(value, np.ndarray):
        return f"<array {value.shape}>"
    if isinstance(value, (list, tuple, dict, set)):
        return f"<{type(value).__name__} of {len(value)}>"
    return f"<{type(value).__name__}>"


class ShortRepr:
    """Mixin: a ``repr`` of at most :data:`MAX_REPR` characters.

    It shows the class name and the public fields in order (the dataclass fields
    with ``repr=True``, else the instance attributes): scalars and short strings by
    value, arrays by their shape, containers by their length. Fields that do not
    fit are left out, and ``…`` says so.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class Intervals(ShortRepr):
    ...     window_samples: int
    ...     mask: np.ndarray
    >>> Intervals(51, np.zeros(6000, bool))
    Intervals(window_samples=51, mask=<array (6000,)>)
    """

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # @dataclass (repr=True by default) installs its __repr__ only where the class
        # defines none itself, so pinning the inherited short one here keeps it.
        if "__repr__" not in cls.__dict__:
            cls.__repr__ = cls.__repr__

    def _repr_items(self):
        if is_dataclass(self):
            names = [f.name for f in fields(self) if f.repr]
        else:
            names = [n for n in vars(self) if not n.startswith("_")]
        for n in names:
            yield n, _brief(getattr(self, n, None))

    def __repr__(self) -> str:
        head = f"{type(self).__name__}("
        parts: list[str] = []
        for name, text in self._repr_items():
            item = f"{name}={text}"
            if len(head) + len(", ".join(parts + [item])) + 1 > MAX_REPR - 3:
                parts.append("…")
                break
            parts.append(item)
        return _cut(head + ", ".join(parts) + ")")


def parameter_table(names, values, std) -> str:
    """Parameters with their 1σ, one per line (the ``as_table`` of every fit result).

    Examples
    --------
    >>> print(parameter_table(["s_x", "b'_x"], [1.002, -0.031], [1e-4, 2e-3]))
       param         value     1 sigma
         s_x         1.002      0.0001
        b'_x        -0.031       0.002
    """
    rows = [f"{'param':>8}  {'value':>12}  {'1 sigma':>10}"]
    for n, v, s in zip(names, values, std):
        rows.append(f"{n:>8}  {v:12.6g}  {s:10.3g}")
    return "\n".join(rows)


def normalised_singular_values(JtJ):
    """Singular values and numerical rank (relative tolerance 1e-6) of the column-normalised Jacobian.

    Normalising the columns judges parameters of very different size (scales ~1e-3 per
    count, offsets ~3e4 counts) alike. ``JtJ`` is ``JᵀJ``, so the Jacobian itself
    (millions of rows) is never decomposed.

    Examples
    --------
    >>> sv, rank = normalised_singular_values(np.diag([1e6, 1e-6]))
    >>> sv.round(6).tolist(), rank
    ([1.0, 1.0], 2)
    """
    JtJ = np.asarray(JtJ, dtype=float)
    d = np.sqrt(np.diag(JtJ)).copy()
    d[d == 0] = 1.0
    sv = np.sqrt(np.clip(np.linalg.eigvalsh(JtJ / np.outer(d, d)), 0, None))[::-1]
    return sv, int(np.sum(sv > sv[0] * 1e-6))


def free_covariance(JtJ, r, free, n_samples):
    """1σ and covariance of a least-squares fit whose parameters ``~free`` were held fixed.

    ``σ² = ‖r‖² / (n_samples − n_free)`` times the inverse of the free block of ``JᵀJ``;
    fixed parameters get ``std = inf`` and ``NaN`` covariance, as does every
    parameter when that block is singular.

    Examples
    --------
    >>> JtJ = np.diag([4.0, 1.0])
    >>> r = np.array([0.1, -0.1, 0.2, 0.0])
    >>> std, cov = free_covariance(JtJ, r, np.array([True, False]), n_samples=4)
    >>> np.round(std, 4)
    array([0.0707,    inf])
    """
    n = len(free)
    std = np.full(n, np.inf)
    covariance = np.full((n, n), np.nan)
    sigma2 = float(r @ r) / max(n_samples - int(np.sum(free)), 1)
    try:
        cov = np.linalg.inv(JtJ[np.ix_(free, free)]) * sigma2
    except np.linalg.LinAlgError:
        return std, covariance
    covariance[np.ix_(free, free)] = cov
    std[free] = np.sqrt(np.clip(np.diag(cov), 0, None))
    return std, covariance


def _json(value):
    """``value`` as plain JSON data (lists, floats, str, None)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, (tuple, list)):
        return [_json(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _json(v) for k, v in value.items()}
    return value


@dataclass(repr=False, kw_only=True)
class FitResult(ShortRepr):
    """Base of every fit result: parameters, their uncertainty, residuals and success.

    Attributes
    ----------
    params : ndarray, shape (n,)
        The estimate, in the order of ``names``.
    names : tuple of str
    std : ndarray, shape (n,)
        1σ of every parameter (``inf`` where the data do not determine it).
    covariance : ndarray, shape (n, n)
        Their covariance (NaN in the rows and columns of undetermined parameters).
    residuals : ndarray
        At the solution; one row per sample, pair or point (each class says which).
    converged : bool
        The solver stopped on its tolerance, not on its iteration limit.
    message : str
        Why the result did not pass, in words the user can act on (``''`` when it passed).
    checks : dict of str to bool
        Acceptance tests beyond convergence (coverage, χ², ...).
    iterations : int
        Function evaluations the solver used.

    Subclasses set the class attributes ``_saved`` (fields that :meth:`to_dict`
    saves besides the parameters), ``_rms_unit`` (shown in the ``repr``) and
    ``_version`` (of their saved form).

    Examples
    --------
    >>> r = FitResult(params=np.array([1.002, -0.031]), names=("s_x", "b_x"),
    ...               std=np.array([1e-4, 2e-3]), residuals=np.array([0.01, -0.01]))
    >>> r.rms, r.passed
    (0.01, True)
    >>> r
    FitResult(2 params, rms=0.01, converged, passed; s_x=1.002±0.0001, b_x=-0.031±0.002)
    >>> FitResult.from_dict(r.to_dict()).params.tolist()
    [1.002, -0.031]
    """

    params: np.ndarray = field(default_factory=lambda: np.zeros(0))
    names: tuple = ()
    std: np.ndarray = field(default_factory=lambda: np.zeros(0))
    covariance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    converged: bool = True
    message: str = ""
    checks: dict = field(default_factory=dict)
    iterations: int = 0

    _saved: ClassVar[tuple] = ()
    _rms_unit: ClassVar[str] = ""
    _version: ClassVar[int] = 1

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # A field named like a derived property would take the property object as its
        # default (dataclasses read class attributes as defaults) and shadow it.
        clash = sorted(set(cls.__dict__.get("__annotations__", {})) & set(_DERIVED))
        if clash:
            raise TypeError(
                f"{cls.__name__} declares the field(s) {clash}, which FitResult derives "
                "(rms from residuals, passed from converged and checks, correlation from covariance, "
                "condition from singular_values): drop the field, or give it another name")
        # Saved dicts name their class; from_dict on the base finds it here (the latest
        # definition wins, so a reloaded module replaces its classes).
        _REGISTRY[cls.__name__] = cls

    # -- derived ---------------------------------------------------------------------------
    @property
    def rms(self) -> float:
        """``sqrt(mean_k ‖r_k‖²)`` over the rows of ``residuals`` (NaN without residuals).

        For 1-D residuals this is the usual RMS. Rows that hold NaN stand for samples
        without a residual (no reference there, a satellite left out) and are left out.
        """
        r = self.residuals
        if r is None:
            return float("nan")
        r = np.asarray(r, dtype=float)
        if r.size == 0:
            return float("nan")
        r = r.reshape(len(r), -1) if r.ndim > 0 else r.reshape(1, 1)
        r = r[~np.isnan(r).any(axis=1)]
        if r.size == 0:
            return float("nan")
        return float(np.sqrt(np.mean(np.sum(r ** 2, axis=1))))

    @property
    def passed(self) -> bool:
        """``converged`` and every acceptance check passed."""
        return bool(self.converged) and all(bool(v) for v in self.checks.values())

    @property
    def correlation(self) -> np.ndarray:
        """Correlation matrix of the parameters (NaN for undetermined ones)."""
        std = np.asarray(self.std, dtype=float)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.asarray(self.covariance, dtype=float) / np.outer(std, std)

    @property
    def condition(self) -> float:
        """``s[0]/s[-1]`` of ``singular_values`` (``inf`` if rank deficient).

        Only for results that have ``singular_values`` (those of the column-normalised Jacobian).
        """
        s = getattr(self, "singular_values", None)
        if s is None:
            raise AttributeError(f"{type(self).__name__} has no singular_values, so no condition")
        s = np.asarray(s, dtype=float)
        if s.size == 0 or not np.isfinite(s).all():
            return float("nan")
        return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")

    def as_table(self) -> str:
        """The parameters with their 1σ, one per line, for printing."""
        return parameter_table(self.names, self.params, self.std)

    # -- saving ----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """A JSON-safe summary: type, parameters by name, their 1σ, fit quality, ``_saved`` fields."""
        std = [None if not np.isfinite(v) else float(v) for v in np.asarray(self.std, dtype=float)]
        if len(std) != len(self.names):
            std = [None] * len(self.names)
        d = {
            "type": type(self).__name__,
            "version": self._version,
            "params": dict(zip(self.names, map(float, self.params))),
            "std": dict(zip(self.names, std)),
            "rms": None if math.isnan(self.rms) else self.rms,
            "converged": bool(self.converged),
            "message": self.message,
        }
        for name in self._saved:
            d[name] = _json(getattr(self, name))
        return d

    @classmethod
    def from_dict(cls, d: dict):
        """Rebuild a result from :meth:`to_dict` output (fit diagnostics are not kept).

        The residuals come back empty and the covariance NaN. On the base class the
        ``"type"`` key picks the subclass.
        """
        if not isinstance(d, dict) or "params" not in d:
            raise ValueError("from_dict needs a dict with a 'params' entry, as to_dict() writes it")
        kind = d.get("type")
        target = cls
        if kind is not None and kind != cls.__name__:
            sub = _REGISTRY.get(kind)
            if sub is None or not issubclass(sub, cls):
                raise ValueError(
                    f"this dict holds a {kind!r}, not a {cls.__name__}: load it with {kind}.from_dict"
                )
            target = sub
            # a subclass that knows how to rebuild itself (its matrices, its model) does it
            if target.from_dict.__func__ is not FitResult.from_dict.__func__:
                return target.from_dict(d)
        version = d.get("version", 1)
        if version > target._version:
            raise ValueError(
                f"this {target.__name__} was saved by a newer mcsensors (version {version}, this one "
                f"reads up to {target._version}): update mcsensors"
            )
        names = tuple(d["params"])
        params = np.array([float(d["params"][n]) for n in names])
        std_in = d.get("std") or {}
        std = np.array([np.inf if std_in.get(n) is None else float(std_in[n]) for n in names])
        n = len(names)
        kwargs = {name: d[name] for name in target._saved if name in d}
        return target(params=params, names=names, std=std, covariance=np.full((n, n), np.nan),
                      residuals=np.zeros(0), converged=bool(d.get("converged", True)),
                      message=str(d.get("message", "")), **kwargs)

    # -- printing --------------------------------------------------------------------------
    def __repr__(self) -> str:
        parts = []
        model = getattr(self, "model", None)
        if isinstance(model, str):
            parts.append(f"model={model!r}")
        parts.append(f"{len(self.names)} params")
        rms = self.rms
        if not math.isnan(rms):
            parts.append(f"rms={rms:.4g}" + (f" {self._rms_unit}" if self._rms_unit else ""))
        parts.append("converged" if self.converged else "NOT converged")
        parts.append("passed" if self.passed else "NOT passed")
        head = f"{type(self).__name__}(" + ", ".join(parts)
        shown = []
        std = np.asarray(self.std, dtype=float)
        for i, (name, value) in enumerate(zip(self.names[:3], self.params[:3])):
            s = f"±{std[i]:.2g}" if i < std.size and np.isfinite(std[i]) else ""
            shown.append(f"{name}={value:.6g}{s}")
        text = head + ("; " + ", ".join(shown) if shown else "")
        if len(self.names) > 3:
            text += ", …; .as_table() for all"
        return _cut(text + ")")
