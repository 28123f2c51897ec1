"""Equal-area sectors of the sphere and the coverage of a calibration dance.

A flight stack accepts a compass calibration only when the field directions it
saw fill most of the sphere; :func:`coverage` counts the share of Leopardi's
equal-area sectors (:func:`sphere_sectors`) that hold samples.
"""

from __future__ import annotations

import numpy as np

from .. import validation
from .._compat import keyword_only
from .model import _old_options

__all__ = ["sphere_sectors", "sector_index", "sector_counts", "coverage"]


@_old_options("n", n=0)
def sphere_sectors(*, n: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Leopardi's recursive zonal equal-area partition of the sphere into ``n`` sectors.

    Two polar caps and collars between them; collar ``i`` is cut into
    ``counts[i]`` sectors of equal longitude. Every sector has area ``4π/n``
    exactly: the collar edges are placed where the area above them is a whole
    number of sectors (Archimedes: the area above ``z`` is ``2π(1 − z)``).

    Returns
    -------
    z_edges : ndarray, shape (n_zones + 1,)
        ``z = cos(colatitude)`` of the zone edges, from 1 (north pole) to −1.
    counts : ndarray of int, shape (n_zones,)
        Sectors per zone (1 for each cap); ``counts.sum() == n``.

    Examples
    --------
    >>> z, counts = sphere_sectors(n=100)
    >>> counts.tolist(), int(counts.sum())
    ([1, 6, 11, 15, 17, 17, 15, 11, 6, 1], 100)
    >>> np.allclose(2 * np.pi * -np.diff(z) / counts, 4 * np.pi / 100)   # equal areas
    True
    """
    n = int(n)
    if n < 2:
        raise ValueError(f"a partition needs at least 2 sectors, got {n}")
    if n == 2:
        return np.array([1.0, 0.0, -1.0]), np.array([1, 1])
    area = 4 * np.pi / n
    theta_c = 2 * np.arcsin(np.sqrt(1.0 / n))          # polar cap of one sector's area
    n_collars = max(1, int(round((np.pi - 2 * theta_c) / np.sqrt(area))))
    delta = (np.pi - 2 * theta_c) / n_collars
    ideal = [(2 * np.pi * (np.cos(theta_c + i * delta) - np.cos(theta_c + (i + 1) * delta))) / area
             for i in range(n_collars)]
    counts, carry = [], 0.0
    for y in ideal:                                     # round, carrying the remainder along
        m = int(round(y + carry))
        carry += y - m
        counts.append(m)
    counts = np.array([1, *counts, 1])
    counts[-2] += n - counts.sum()                      # guard: the total is exactly n
    z_edges = 1 - 2 * np.r_[0, np.cumsum(counts)] / n   # area above = (sectors so far) × area
    return z_edges, counts


@keyword_only(1)
def sector_index(directions, *, n: int = 100) -> np.ndarray:
    """Index (0 … n−1) of the equal-area sector (:func:`sphere_sectors`) each direction falls in.

    Examples
    --------
    >>> sector_index([[0, 0, 1], [0, 0, -1], [1, 0, 0]], n=100).tolist()
    [0, 99, 50]
    """
    u = validation.samples(directions, "directions")
    norms = np.linalg.norm(u, axis=1)
    if np.any(norms == 0):
        raise ValueError("a direction of length zero has no sector")
    u = u / norms[:, None]
    z_edges, counts = sphere_sectors(n=n)
    zone = np.searchsorted(-z_edges[1:-1], -u[:, 2], side="right")
    lon = np.mod(np.arctan2(u[:, 1], u[:, 0]), 2 * np.pi)
    k = np.minimum((lon / (2 * np.pi) * counts[zone]).astype(int), counts[zone] - 1)
    return np.r_[0, np.cumsum(counts)][zone] + k


@keyword_only(1)
def sector_counts(directions, *, n: int = 100) -> np.ndarray:
    """Number of directions in each of the ``n`` equal-area sectors, shape ``(n,)``."""
    return np.bincount(sector_index(directions, n=n), minlength=n)


@keyword_only(1)
def coverage(directions, *, n: int = 100, min_count: int = 1) -> float:
    """Share of the ``n`` equal-area sphere sectors holding at least ``min_count`` directions.

    Use it on *calibrated* readings (or raw readings minus the fitted centre):
    raw counts all point one way.

    Examples
    --------
    >>> from mcsensors.magnetometer import field_directions
    >>> rng = np.random.default_rng(0)
    >>> round(coverage(field_directions(5000, rng=rng)), 2)
    1.0
    >>> round(coverage(field_directions(5000, rng=rng, kind="hemisphere")), 2)
    0.5
    """
    return float(np.mean(sector_counts(directions, n=n) >= min_count))
