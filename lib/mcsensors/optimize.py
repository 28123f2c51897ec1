r"""The Levenberg–Marquardt method the lecture uses, written out.

Each iteration solves the damped normal equations

.. math:: (\\mathbf J^\\mathsf T \\mathbf J + \\lambda\\,\\mathrm{diag}(\\mathbf J^\\mathsf T \\mathbf J))\\,\\boldsymbol\\delta
          = -\\mathbf J^\\mathsf T \\mathbf r

and accepts the step when it lowers the cost ``Σ r²``; ``λ`` shrinks tenfold after
a success (towards Gauss–Newton) and grows tenfold after a failure (towards
gradient descent). Working on the ``n × n`` normal equations instead of a QR of the
``N × n`` Jacobian keeps one iteration at a few passes over the data, which
matters for millions of samples; :func:`scipy.optimize.least_squares`
(MINPACK) is the reference it is tested against.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["levenberg_marquardt", "LMResult", "solve", "ConvergenceWarning", "SOLVERS"]

#: The solvers :func:`solve` knows.
SOLVERS = ("lm", "minpack")


class ConvergenceWarning(UserWarning, RuntimeWarning):
    """A solver stopped on its iteration limit before it converged.

    Both a ``UserWarning`` and a ``RuntimeWarning``, so that filters written for
    either (dorveaux's and camera's today) catch it.
    """


@dataclass
class LMResult:
    """Solution ``x``, residuals ``fun`` and Jacobian ``jac`` there, and the work done.

    ``cost`` is ``Σ fun²`` (not scipy's ``½ Σ fun²``); ``message`` says why the solver
    stopped and ``solver`` which one ran (``"lm"`` or ``"minpack"``).
    """

    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    cost: float
    nfev: int
    njev: int
    converged: bool
    message: str = ""
    solver: str = "lm"


def levenberg_marquardt(fun, jac, x0, *, max_iter: int = 200, xtol: float = 1e-10,
                        ftol: float = 1e-12, lam0: float = 1e-3) -> LMResult:
    """Minimise ``Σ fun(x)²`` by Levenberg–Marquardt with Marquardt's diagonal scaling.

    Parameters
    ----------
    fun : callable
        ``fun(x)`` returns the residual vector, shape ``(N,)``.
    jac : callable
        ``jac(x)`` returns ``∂fun/∂x``, shape ``(N, n)``.
    x0 : array_like, shape (n,)
    max_iter : int
        Iterations (Jacobian evaluations) at most.
    xtol, ftol : float
        Stop when a step changes ``x`` by less than ``xtol·(‖D x‖ + xtol)`` in the
        scaled norm (``D² = diag(JᵀJ)``) or the cost by less than ``ftol`` relative.
    lam0 : float
        Initial damping ``λ``. It multiplies ``diag(JᵀJ)``, so it is dimensionless: the
        same value suits parameters in counts and in m/s².

    Examples
    --------
    >>> t = np.linspace(0, 1, 20); y = 2.0 * np.exp(-3.0 * t)
    >>> res = levenberg_marquardt(lambda p: p[0] * np.exp(-p[1] * t) - y,
    ...     lambda p: np.c_[np.exp(-p[1] * t), -p[0] * t * np.exp(-p[1] * t)], [1.0, 1.0])
    >>> np.round(res.x, 8), res.converged
    (array([2., 3.]), True)
    """
    x = np.asarray(x0, dtype=float).copy()
    r = fun(x)
    cost = float(r @ r)
    nfev, njev = 1, 0
    lam = None
    converged = False
    J = None
    for _ in range(max_iter):
        J = jac(x)
        njev += 1
        A = J.T @ J
        g = J.T @ r
        d = np.diag(A).copy()
        d[d <= 0] = 1.0
        if lam is None:
            lam = lam0
        while True:
            try:
                step = -np.linalg.solve(A + lam * np.diag(d), g)
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            x_new = x + step
            r_new = fun(x_new)
            nfev += 1
            cost_new = float(r_new @ r_new)
            if np.isfinite(cost_new) and cost_new <= cost:
                break
            # At the minimum the cost only moves by roundoff: stop instead of damping forever.
            stalled = np.isfinite(cost_new) and cost_new - cost <= ftol * max(cost, np.finfo(float).tiny)
            if stalled or lam > 1e16:
                return LMResult(x, r, J, cost, nfev, njev, converged=True)
            lam *= 10
        # Step size in Marquardt's scaling, so parameters of very different size
        # (scale factors ~1e-3, offsets ~1e4 counts) are judged alike, as MINPACK does.
        scale = np.sqrt(d)
        small_step = np.linalg.norm(scale * step) < xtol * (np.linalg.norm(scale * x) + xtol)
        small_gain = cost - cost_new <= ftol * max(cost, np.finfo(float).tiny)
        x, r, cost = x_new, r_new, cost_new
        lam = max(lam / 10, 1e-20)
        if small_step or small_gain:
            converged = True
            break
    J = jac(x)
    return LMResult(x, r, J, cost, nfev, njev + 1, converged)


def solve(fun, jac, x0, *, solver: str = "lm", what: str = "the fit", lm: dict | None = None,
          minpack: dict | None = None, warn: bool = True) -> LMResult:
    """Least squares by the lecture's LM (``solver="lm"``) or scipy's MINPACK (``"minpack"``).

    The one entry point of every fit in mcsensors: each caller passes its own
    options, so results stay what they were, and a fit that stops on its iteration
    limit says so (:class:`ConvergenceWarning`) instead of passing silently.

    Parameters
    ----------
    fun : callable
        ``fun(x)`` returns the residual vector, shape ``(N,)``.
    jac : callable or None
        ``jac(x)`` returns ``∂fun/∂x``, shape ``(N, n)``. ``None`` (minpack only):
        scipy estimates it by finite differences (``"2-point"``).
    x0 : array_like, shape (n,)
    solver : {"lm", "minpack"}
    what : str
        What is being fitted, for the warning (``"the accelerometer fit"``).
    lm : dict, optional
        Keywords of :func:`levenberg_marquardt` (``max_iter``, ``xtol``, ``ftol``, ``lam0``).
    minpack : dict, optional
        Keywords of :func:`scipy.optimize.least_squares`; ``method`` defaults to ``"lm"``.
    warn : bool
        Warn with :class:`ConvergenceWarning` when the solver did not converge.

    Returns
    -------
    LMResult
        With ``solver`` and ``message`` filled in; ``cost`` is ``Σ fun²`` for both solvers.

    Examples
    --------
    >>> t = np.linspace(0, 1, 20); y = 2.0 * np.exp(-3.0 * t)
    >>> f = lambda p: p[0] * np.exp(-p[1] * t) - y
    >>> J = lambda p: np.c_[np.exp(-p[1] * t), -p[0] * t * np.exp(-p[1] * t)]
    >>> res = solve(f, J, [1.0, 1.0])
    >>> np.round(res.x, 8), res.converged, res.solver
    (array([2., 3.]), True, 'lm')
    >>> np.round(solve(f, None, [1.0, 1.0], solver="minpack").x, 6)
    array([2., 3.])
    """
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}: use 'lm' (mcsensors.optimize) or 'minpack' (scipy)")
    if solver == "lm":
        if jac is None:
            raise ValueError(f"{what}: solver 'lm' needs the Jacobian jac; pass it, or use "
                             "solver='minpack', which can estimate it by finite differences")
        lm = dict(lm or {})
        res = levenberg_marquardt(fun, jac, x0, **lm)
        res.solver = "lm"
        if res.converged:
            res.message = "the step or the cost change fell below its tolerance"
        else:
            res.message = f"the iteration limit max_iter={lm.get('max_iter', 200)} was reached"
    else:
        from scipy.optimize import least_squares  # only the minpack path needs scipy

        sol = least_squares(fun, x0, jac="2-point" if jac is None else jac,
                            **{"method": "lm", **(minpack or {})})
        r = np.asarray(sol.fun, dtype=float)
        res = LMResult(sol.x, sol.fun, sol.jac, float(r @ r), int(sol.nfev),
                       0 if sol.njev is None else int(sol.njev), bool(sol.success),
                       message=str(sol.message), solver="minpack")
    if warn and not res.converged:
        warnings.warn(
            f"{what}: {solver} stopped after {res.nfev} evaluations without converging "
            f"({res.message}); raise the iteration limit or check the data",
            ConvergenceWarning, stacklevel=2)
    return res
