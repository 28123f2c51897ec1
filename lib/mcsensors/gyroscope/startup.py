"""Start-up bias as flight stacks estimate it before arming: successive short averages that must agree."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import validation
from .._compat import deprecated_alias
from ..results import ShortRepr

__all__ = ["StartupBias", "startup_bias"]

@dataclass
class StartupBias(ShortRepr):
    """Result of :func:`startup_bias`.

    ``bias``: estimated ``b_ω`` (the reading at rest, unit of the input; the
    lecture's ``b'_g`` is its negative in raw units; a flight stack's gyro offset,
    see :func:`mcsensors.gyroscope.to_px4`); ``converged``;
    ``rounds``: rounds used; ``rejected``: indices of rounds rejected for
    motion; ``round_means`` ``(R, 3)``; ``t_end``: time when it finished (s);
    ``message``: why it stopped (``reason`` until this release).
    """

    bias: np.ndarray
    converged: bool
    rounds: int
    rejected: list
    round_means: np.ndarray
    t_end: float
    message: str

    reason = deprecated_alias("reason", "message")


def startup_bias(t, gyro, acc=None, *, round_duration: float = 0.5, tolerance: float = np.deg2rad(0.1),
                 acc_tolerance: float = 0.2, max_rounds: int = 20) -> StartupBias:
    """Gyro bias at power-up: successive short averages that must agree, motion rejected.

    What flight stacks do before arming (ArduPilot's ``_init_gyro`` works this
    way): average the gyro over a short round (``round_duration``), then over
    the next; when two successive averages agree within ``tolerance``, their
    mean is the bias. A round during which the accelerometer moved (its mean
    over the round's two halves differs by more than ``acc_tolerance``), or
    whose mean differs by that much from the previous round's (a slow, steady
    turn, which a gyro average alone cannot see), is rejected and breaks the
    chain, so picking the vehicle up does not end up in the bias. After ``max_rounds`` without agreement the best pair so far is
    returned with ``converged=False`` (a flight stack would refuse to arm).

    Parameters
    ----------
    t : array_like, shape (N,)
    gyro : array_like, shape (N, 3)
        Gyro readings in rad/s (or any unit, with ``tolerance`` in it).
    acc : array_like, shape (N, 3), optional
        Accelerometer on the same stamps (m/s²) for the motion test.
    round_duration : float, default 0.5 s
    tolerance : float, default 0.1 °/s in rad/s
    acc_tolerance : float, default 0.2 m/s² (about 1° of tilt)
    max_rounds : int, default 20

    Examples
    --------
    >>> from mcsensors import noise
    >>> rng = np.random.default_rng(0)
    >>> t = np.arange(2000) * 0.005
    >>> gyro = [0.01, -0.02, 0.005] + noise.white_noise(2000, 2e-4, 0.005, rng=rng)
    >>> b = startup_bias(t, gyro)
    >>> b.converged, np.round(b.bias, 3)
    (True, array([ 0.01 , -0.02 ,  0.005]))
    """
    w = validation.samples(gyro, "gyro")
    tt = validation.times(t, len(w), what="gyro", regular=False)         # averages do not mind a dropped sample
    if acc is not None:
        a = validation.samples(acc, "acc")
        if len(a) != len(w):
            raise ValueError(f"acc has {len(a)} rows but gyro has {len(w)}")
    if not (np.isfinite(round_duration) and round_duration > 0):
        raise ValueError(f"round_duration must be a positive duration in seconds, got {round_duration!r}")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be positive, got {tolerance!r}")
    dt = float(np.median(np.diff(tt)))
    n = int(round(round_duration / dt))
    if n < 2:
        raise ValueError(f"round_duration = {round_duration} s is fewer than two samples at {1 / dt:.4g} Hz")
    rounds = min(max_rounds, len(w) // n)
    if rounds < 2:
        raise ValueError(f"the record holds {len(w) // n} round(s) of {round_duration} s; at least two are needed")
    means, rejected = [], []
    best, best_diff, prev, prev_acc = None, np.inf, None, None
    for i in range(rounds):
        sl = slice(i * n, (i + 1) * n)
        m = w[sl].mean(axis=0)
        means.append(m)
        if acc is not None:
            ar = a[sl]
            am = ar.mean(axis=0)
            # Moved within the round (first half against second), or since the round it is paired with.
            if np.linalg.norm(ar[: n // 2].mean(axis=0) - ar[n // 2:].mean(axis=0)) > acc_tolerance:
                rejected.append(i)                      # moved within the round
                prev = prev_acc = None
                continue
            if prev_acc is not None and np.linalg.norm(am - prev_acc) > acc_tolerance:
                rejected.append(i)                      # turned since the previous round: a new chain
                prev, prev_acc = m, am
                continue
            prev_acc = am
        if prev is not None:
            diff = float(np.linalg.norm(m - prev))
            avg = 0.5 * (m + prev)
            if diff < tolerance:
                return StartupBias(bias=avg, converged=True, rounds=i + 1, rejected=rejected,
                                   round_means=np.array(means), t_end=float(tt[min((i + 1) * n, len(tt) - 1)]),
                                   message=f"two successive {round_duration} s averages agree within "
                                          f"{diff:.3g} < {tolerance:.3g}")
            if diff < best_diff:
                best, best_diff = avg, diff
        prev = m
    if best is None:
        best = np.full(3, np.nan)
    return StartupBias(bias=best, converged=False, rounds=rounds, rejected=rejected, round_means=np.array(means),
                       t_end=float(tt[min(rounds * n, len(tt) - 1)]),
                       message=f"no two successive averages agreed within {tolerance:.3g} in {rounds} rounds "
                              f"({len(rejected)} rejected for motion); best difference {best_diff:.3g}")

