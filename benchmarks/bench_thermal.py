"""Summary section: Dorveaux's iteration against LM, and the thermal fit and simulator.

Run: ``.venv/bin/python benchmarks/bench_thermal.py [--quick]``

1. Dorveaux et al. (2009), :func:`mcsensors.dorveaux.calibrate`, against the
   lecture's Levenberg–Marquardt (:func:`mcsensors.accelerometer.calibrate`,
   triangular model) on the same simulated static poses: time, iterations, and
   the largest parameter difference. Ratios > 1 mean Dorveaux is slower.
2. Dorveaux's fast form (one QR of the raw samples, then one small solve per
   iteration) against the paper's loop written literally
   (:func:`mcsensors.dorveaux.iterate_composed`, a least-squares fit on the
   current samples every iteration), for the same number of iterations.
3. :func:`mcsensors.thermal.fit` (cubic, three axes, scaled Vandermonde)
   against ``numpy.polyfit`` per axis, and :func:`mcsensors.thermal.simulate_warmup`.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from mcsensors import accelerometer as acc
from mcsensors import dorveaux, thermal

from timing import best_of

TRUTH = np.array([0.004, -0.009, 0.02, 1.02, 0.98, 1.01, 0.12, -0.2, 0.05])


def dorveaux_vs_lm(sizes):
    rng = np.random.default_rng(0)
    print("1. Dorveaux against LM (triangular model, 30 poses, best of 3)")
    print(f"{'samples':>9} {'Dorveaux [s]':>13} {'iter':>5} {'LM [s]':>9} {'nfev':>5} {'ratio':>7} {'max |dΘ|':>9}")
    for n in sizes:
        raw = acc.simulate_static_poses(TRUTH, n_poses=30, samples_per_pose=n // 30, noise_std=0.02,
                                        model="triangular", rng=rng)
        d = dorveaux.calibrate(raw, target_norm=acc.G, tol=1e-14)
        lm = acc.calibrate(raw, g=acc.G, model="triangular")
        td = best_of(lambda: dorveaux.calibrate(raw, target_norm=acc.G, tol=1e-14), 3)
        tl = best_of(lambda: acc.calibrate(raw, g=acc.G, model="triangular"), 3)
        print(f"{len(raw):>9} {td:13.4f} {d.iterations:5d} {tl:9.4f} {lm.iterations:5d} {td / tl:6.1f}x "
              f"{np.abs(d.params - lm.params).max():9.1e}")


def fast_vs_literal(n, iters):
    rng = np.random.default_rng(1)
    raw = acc.simulate_static_poses(TRUTH, n_poses=30, samples_per_pose=n // 30, noise_std=0.02,
                                    model="triangular", rng=rng, g=1.0)

    def fast():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", dorveaux.ConvergenceWarning)
            return dorveaux.calibrate(raw, target_norm=1.0, x0="identity", max_iter=iters, tol=0.0)

    tf = best_of(fast, 3)
    tl = best_of(lambda: dorveaux.iterate_composed(raw, 1.0, iters), 3)
    A, B, _ = dorveaux.iterate_composed(raw, 1.0, iters)
    same = np.allclose(fast().A_composed, A, atol=1e-9) and np.allclose(fast().B_composed, B, atol=1e-9)
    print(f"\n2. Dorveaux, {iters} iterations on {len(raw)} samples: fast form {tf:.4f} s, "
          f"literal loop {tl:.4f} s, speed-up {tl / tf:.1f}x, same iterates: {same}")


def thermal_fit(n):
    s = thermal.simulate_warmup(n / 50.0, rng=np.random.default_rng(2))
    tf = best_of(lambda: thermal.fit(s.temp_c, s.gyro, order=3, t_ref_c=25.0), 5)

    def polyfit():
        return np.array([np.polyfit(s.temp_c - 25.0, s.gyro[:, i], 3)[::-1] for i in range(3)]).T

    tp = best_of(polyfit, 5)
    diff = np.abs(thermal.fit(s.temp_c, s.gyro, order=3, t_ref_c=25.0).bias_coeffs - polyfit()).max()
    ts = best_of(lambda: thermal.simulate_warmup(n / 50.0, heater=thermal.Heater(), rng=np.random.default_rng(3)), 3)
    print(f"\n3. thermal.fit (cubic, {n} samples): {tf * 1e3:.1f} ms, numpy.polyfit per axis {tp * 1e3:.1f} ms "
          f"(ratio {tf / tp:.1f}x, largest coefficient difference {diff:.1e}); "
          f"simulate_warmup with heater: {ts * 1e3:.0f} ms ({n / ts / 1e6:.2f} M samples/s)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    dorveaux_vs_lm([1_500, 15_000] if a.quick else [1_500, 15_000, 150_000])
    fast_vs_literal(3_000 if a.quick else 30_000, 50)
    thermal_fit(45_000)
