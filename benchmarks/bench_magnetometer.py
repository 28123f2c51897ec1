"""Magnetometer ellipsoid fit: speed and calibrated-norm spread against a plain scipy baseline.

Run: ``.venv/bin/python benchmarks/bench_magnetometer.py [--quick]``

Both fits solve the same problem, ``min Σ_k (‖A (x_k + b')‖ − 1)²`` over an offset
``b'`` and a symmetric 3×3 ``A`` (9 parameters), in the same process:

* **mcsensors**: ``magnetometer.calibrate(model="ellipsoid")``, i.e. a closed-form
  Li–Griffiths start and a sphere stage on a subsample of at most 20 000 readings, the
  ellipsoid stage converged on that subsample and polished on all samples, our
  Levenberg–Marquardt on the normal equations with an analytic Jacobian, plus its
  input checks, covariance, coverage and quality checks;
* **MINPACK + analytic J**: the same staged fit with ``solver="minpack"``;
* **baseline**: ``scipy.optimize.least_squares(method="lm")`` on the same residual with a
  finite-difference Jacobian, started naively (offset = minus the data's mean, ``A = I / mean
  distance``), on all samples, and nothing else.

Data: the real QMC5883L full-sphere recording (22 745 raw counts) and 10⁶ simulated
samples (hard iron, tilted soft iron, noise). Printed: fit time (best of a few runs),
speed-up, and the spread of the calibrated norm (its standard deviation, which a
perfect fit would bring down to the noise), plus the distance to the truth for the
simulated data, in units of the fit's 1σ. With 10⁶ samples the entries of ``A`` sit
several σ from the truth for *every* solver: the norm cost itself is biased by the
noise (``E‖h + n‖ ≈ ‖h‖ + σ²/‖h‖``, a relative 10⁻⁴ here), which then exceeds the
statistical error; the offsets are unbiased.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

# Small BLAS calls thread badly on a shared machine; both fits run with one BLAS thread
# (override by setting OPENBLAS_NUM_THREADS before running).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402

from mcsensors import datasets  # noqa: E402
from mcsensors import magnetometer as mag  # noqa: E402


def baseline(raw):
    """Plain scipy LM: finite-difference Jacobian, naive start."""
    c = raw.mean(axis=0)
    r = np.mean(np.linalg.norm(raw - c, axis=1))

    def res(p):
        A, b = mag.ellipsoid_matrix(p)
        h = (raw + b) @ A.T
        return np.sqrt(np.einsum("ij,ij->i", h, h)) - 1.0

    p0 = mag.ellipsoid_params(np.eye(3) / r, -c)
    sol = least_squares(res, p0, method="lm")
    return sol.x, sol.nfev


def ours(raw, solver="lm"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return mag.calibrate(raw, model="ellipsoid", solver=solver)


def best_of(f, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


def spread(params, raw):
    n = np.linalg.norm(mag.h_c(params, raw, model="ellipsoid"), axis=1)
    return float(np.std(n)), float(np.sqrt(np.mean((n - 1) ** 2)))


def run(name, raw, repeat, truth=None):
    t_ours, cal = best_of(lambda: ours(raw), repeat)
    t_mp, cal_mp = best_of(lambda: ours(raw, "minpack"), repeat)
    t_base, (p_base, nfev_base) = best_of(lambda: baseline(raw), repeat)
    print(f"\n{name}: {len(raw)} samples")
    print(f"  {'fit':24s} {'time [s]':>9} {'vs baseline':>12} {'norm std':>10} {'RMS |h|-1':>10}"
          + ("  max |Θ - truth| / 1σ: A, b'" if truth is not None else ""))
    for label, t, p in (("mcsensors (own LM)", t_ours, cal.params), ("MINPACK + analytic J", t_mp, cal_mp.params),
                        (f"baseline (nfev {nfev_base})", t_base, p_base)):
        s, rms = spread(p, raw)
        z = np.abs(p - truth) / cal.std if truth is not None else None
        extra = f"  {z[:6].max():9.1f} {z[6:].max():5.1f}" if truth is not None else ""
        print(f"  {label:24s} {t:9.3f} {t_base / t:11.1f}x {s:10.6f} {rms:10.6f}{extra}")
    print(f"  mcsensors: radius {cal.radius:.4g}, coverage {cal.coverage:.0%}, "
          f"{'converged' if cal.converged else 'NOT converged'}, {'passed' if cal.passed else 'NOT passed'}, stages "
          + ", ".join(f"{k} {v:.5f}" for k, v in cal.stages.items()))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="10^5 instead of 10^6 simulated samples")
    args = ap.parse_args()
    print(f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, load average "
          + " ".join(f"{v:.1f}" for v in os.getloadavg()) + f" on {os.cpu_count()} cores")
    run("QMC5883L full sphere (real, raw counts)", datasets.load_qmc5883l_full_sphere().mag, 3)
    n = 100_000 if args.quick else 1_000_000
    rng = np.random.default_rng(0)
    S = np.array([[1.12, 0.08, -0.04], [0.08, 0.9, 0.05], [-0.04, 0.05, 1.05]]) * 500.0
    o = np.array([6000.0, -250.0, 3500.0])
    raw = mag.simulate_raw(mag.field_directions(n, rng=rng), hard_iron=o, soft_iron=S, noise_std=5.0, rng=rng)
    run("simulated (hard + tilted soft iron, noise 5 counts)", raw, 1, truth=mag.params_from_distortion(o, soft_iron=S))


if __name__ == "__main__":
    main()
