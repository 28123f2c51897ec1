"""Accelerometer calibration: speed and statistical efficiency.

Run: ``.venv/bin/python benchmarks/bench_accelerometer.py [--quick]``

1. Fit time for 10³ … 10⁶ static samples: ``mcsensors.accelerometer.calibrate``
   (our Levenberg–Marquardt on the normal equations, analytic Jacobian,
   closed-form start, plus its input checks and 1σ) against a plain scipy
   baseline run in the same process (``least_squares(method="lm")`` on the
   same residual with a finite-difference Jacobian and a naive start), and
   against MINPACK with our analytic Jacobian.
2. Efficiency: the RMS error of every parameter over Monte Carlo runs divided
   by its Cramér–Rao bound (1.00 is the best any unbiased estimator can do).
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.optimize import least_squares

from mcsensors import accelerometer as acc
from mcsensors import triaxial

from timing import best_of

TRUTH = np.array([1.021, 0.987, 1.013, 0.12, -0.08, 0.21])


def baseline(raw, g=acc.G):
    def res(p):
        return np.linalg.norm((raw + p[3:]) * p[:3], axis=1) - g
    return least_squares(res, np.r_[np.ones(3), np.zeros(3)], method="lm").x



def speed(sizes):
    rng = np.random.default_rng(0)
    print("fit time, diagonal model, 24 poses (best of 3)")
    print(f"{'samples':>10} {'mcsensors [s]':>14} {'MINPACK+analytic J [s]':>23} {'baseline [s]':>13} {'speed-up':>9}")
    for n in sizes:
        raw = acc.simulate_static_poses(TRUTH, n_poses=24, samples_per_pose=n // 24, noise_std=0.02, rng=rng)
        ours = best_of(lambda: acc.calibrate(raw), 3)
        mp = best_of(lambda: triaxial.fit_norm(raw, acc.G, solver="minpack"), 3)
        base = best_of(lambda: baseline(raw), 3 if n <= 100_000 else 1)
        print(f"{len(raw):>10} {ours:14.4f} {mp:23.4f} {base:13.4f} {base / ours:8.1f}x")


def efficiency(runs, model):
    rng = np.random.default_rng(1)
    truth = TRUTH if model == "diagonal" else np.r_[0.004, -0.009, 0.02, TRUTH]
    directions = acc.random_directions(12, rng=np.random.default_rng(2))
    per_pose, sigma = 20, 0.05
    crb = acc.cramer_rao_bound(directions, noise_std=sigma, params=truth, model=model, samples_per_pose=per_pose)
    ours, base = [], []
    for _ in range(runs):
        raw = acc.simulate_static_poses(truth, n_poses=12, samples_per_pose=per_pose, noise_std=sigma, model=model,
                                        directions=directions, rng=rng)
        ours.append(acc.calibrate(raw, model=model).params - truth)
        if model == "diagonal":
            base.append(baseline(raw) - truth)
    bound = np.sqrt(np.diag(crb))
    ratio = np.sqrt(np.mean(np.square(ours), axis=0)) / bound
    names = acc.param_names(model)
    print(f"\nefficiency, {model} model, {runs} Monte Carlo runs, 12 poses x {per_pose} samples, "
          f"noise {sigma} m/s^2: RMS error / Cramér–Rao bound")
    print("  " + " ".join(f"{n:>9}" for n in names))
    print("  " + " ".join(f"{r:9.3f}" for r in ratio) + "   mcsensors")
    if base:
        rb = np.sqrt(np.mean(np.square(base), axis=0)) / bound
        print("  " + " ".join(f"{r:9.3f}" for r in rb) + "   baseline")
    print(f"  worst: {ratio.max():.3f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller sizes and fewer runs")
    args = ap.parse_args()
    speed([1_000, 10_000, 100_000] if args.quick else [1_000, 10_000, 100_000, 1_000_000])
    efficiency(50 if args.quick else 1000, "diagonal")
    efficiency(50 if args.quick else 1000, "triangular")


if __name__ == "__main__":
    main()
