"""Gyroscope calibration and Allan deviation: speed and memory.

Run: ``.venv/bin/python benchmarks/bench_gyroscope.py [--quick]``

1. ``calibrate_imu`` on the imu_tk Xsens recording (real, 51 175 samples),
   configured like imu_tk's demo, split into its two stages. Target: under
   0.5 s in process (imu_tk's C++/Ceres, built here against Debian's Ceres 2.1,
   takes 0.67–0.89 s for both stages on this 2-core machine:
   ``gyroscope.reference.imu_tk_xsens_output()["run"]["seconds"]``).
   Baselines in the same process, on the same intervals and gravity directions:

   * ``scipy-fd``: ``scipy.optimize.least_squares(method="lm")`` on our
     vectorised residual with a finite-difference Jacobian;
   * ``loop``: one residual evaluation written like imu_tk's cost functor,
     a Python loop of RK4 steps per interval pair (its full fit would take
     minutes, so only the per-evaluation time is compared).

2. Memory: ``tracemalloc`` peak of ``calibrate_imu`` on simulated
   recordings 1×, 2×, 5× and 10× as long as the Xsens one (same rate, same
   pose rhythm). imu_tk copies the whole gyro series into every residual
   block, so its memory grows with (length × number of poses): 78 MB peak at
   1× (measured); here it should grow linearly.

3. Allan deviation of 10⁶ samples (one and three axes): ``noise.allan_deviation``
   (with its confidence bounds) against the overlapping estimator as usually
   written (cluster means from a cumulative sum, then differences) on the
   same ``τ`` grid.

Wall-clock times on a shared machine are noisy: each case is the best of
several runs, and the process CPU time is printed beside it.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
from scipy.optimize import least_squares

from mcsensors import datasets, noise, static
from mcsensors import gyroscope as gy
from mcsensors.gyroscope.calibration import _Problem
from mcsensors.gyroscope.quaternions import _qmatrix
from mcsensors.gyroscope.reference import imu_tk_xsens_output


def best_of(f, repeat):
    wall, cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = f()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu, out


def loop_residual(t, gyro_unbiased, scale, bounds, gravity):
    """imu_tk's MultiPosGyroResidual, one pair at a time, one RK4 step at a time (T = I)."""
    r = []
    for p in range(len(bounds) - 1):
        q = np.array([1.0, 0.0, 0.0, 0.0])
        for j in range(bounds[p, 1] - 1, bounds[p + 1, 0] - 1):
            q = gy.quaternion_rk4_step(q, gyro_unbiased[j] * scale, gyro_unbiased[j + 1] * scale, t[j + 1] - t[j])
        R = _qmatrix(q)
        r.append(R.T @ gravity[p] - gravity[p + 1])
    return np.concatenate(r)


def xsens(repeat):
    rec = datasets.load_imu_tk_xsens()
    cfg = gy.IMU_TK_XSENS
    imu_tk_seconds = imu_tk_xsens_output()["run"]["seconds"]
    print("1. calibrate_imu on the Xsens recording (real), imu_tk's demo configuration")
    wall, cpu, res = best_of(lambda: gy.calibrate_imu(rec.t, rec.acc, rec.gyro, **cfg), repeat)
    s_wall, s_cpu, found = best_of(lambda: static.static_intervals(
        rec.t, rec.acc, t_init=cfg["t_init"], g=cfg["g"], model="triangular"), repeat)
    acc_cal = found.calibration.apply(rec.acc)
    g_wall, g_cpu, gcal = best_of(lambda: gy.calibrate(rec.t, rec.gyro, acc_cal, found, scale0=cfg["gyro_scale0"]),
                                  repeat)
    print(f"   whole pipeline        {wall:7.3f} s wall  {cpu:7.3f} s CPU   (target < 0.5 s; imu_tk "
          f"{min(imu_tk_seconds):.2f}–{max(imu_tk_seconds):.2f} s measured)")
    print(f"   static + accelerometer {s_wall:6.3f} s wall  {s_cpu:7.3f} s CPU   ({len(found)} intervals, k = {found.k})")
    print(f"   gyroscope              {g_wall:6.3f} s wall  {g_cpu:7.3f} s CPU   ({gcal.iterations} evaluations, "
          f"{int((found.bounds[1:, 0] - found.bounds[:-1, 1]).sum())} RK4 steps per evaluation)")

    free = np.ones(12, bool)
    free[9:] = False
    prob = _Problem(rec.t, rec.gyro, found.bounds, gcal.gravity, "full", free, gcal.params.copy())
    x0 = np.r_[np.zeros(6), np.full(3, cfg["gyro_scale0"])]
    fd_wall, fd_cpu, fd = best_of(lambda: least_squares(prob.residuals, x0, method="lm", x_scale="jac"),
                                  max(1, repeat // 2))
    print(f"   baseline scipy-fd      {fd_wall:6.3f} s wall  {fd_cpu:7.3f} s CPU   (nfev {fd.nfev} + FD Jacobians): "
          f"{fd_wall / g_wall:.1f}x our gyro stage; same cost: {np.isclose(2 * fd.cost, gcal.cost_after, rtol=1e-6)}")
    unbiased = rec.gyro + gcal.b
    e_wall, _, _ = best_of(lambda: prob.residuals(x0 * (1 + 1e-9 * np.random.rand())), 5)
    l_wall, _, r_loop = best_of(lambda: loop_residual(rec.t, unbiased, cfg["gyro_scale0"], found.bounds,
                                                      gcal.gravity), 1)
    agree = np.abs(r_loop - prob.residuals(x0)).max()
    print(f"   one residual: vectorised {e_wall * 1e3:.1f} ms, loop {l_wall * 1e3:.0f} ms "
          f"({l_wall / e_wall:.0f}x), max difference {agree:.1e}")
    return res


def simulated_recording(scale, rng):
    # The Xsens rhythm: 50 s still, then poses about 12 s apart (38 poses in 51 175 samples).
    n_poses = int(round(38 * scale + (scale - 1) * 50 / 12))
    s = gy.simulate_session(n_poses=n_poses, t_init=50.0, t_still=7.5, t_move=4.5, rng=rng)
    return s


def memory(scales):
    print("\n2. memory of calibrate_imu (tracemalloc peak), simulated recordings at 100 Hz")
    print(f"   {'length':>8} {'samples':>9} {'intervals':>9} {'peak MB':>9} {'bytes/sample':>13} {'time s':>7}")
    rows = []
    for sc in scales:
        s = simulated_recording(sc, np.random.default_rng(int(sc * 10)))
        tracemalloc.start()
        t0 = time.perf_counter()
        res = gy.calibrate_imu(s.t, s.acc_raw, s.gyro_raw, g=9.8, t_init=50.0)
        el = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rows.append((len(s.t), peak))
        print(f"   {sc:>7}x {len(s.t):>9} {len(res.intervals):>9} {peak / 1e6:9.1f} {peak / len(s.t):13.0f} {el:7.2f}")
    (n0, p0), (n1, p1) = rows[0], rows[-1]
    print(f"   peak grows {p1 / p0:.1f}x for {n1 / n0:.1f}x the samples "
          f"(input arrays alone: {7 * 8} bytes/sample)")


def textbook_adev(x, dt, m):
    """Overlapping ADEV as usually written: moving averages from a cumulative sum, then differences."""
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    out = []
    for mi in m:
        avg = (c[mi:] - c[:-mi]) / mi              # every cluster mean of length mi
        d = avg[mi:] - avg[:-mi]
        out.append(np.sqrt(0.5 * np.mean(d ** 2, axis=0)))
    return np.array(out)


def adev(n, repeat):
    print(f"\n3. Allan deviation of {n:.0e} samples")
    rng = np.random.default_rng(0)
    for axes in (1, 3):
        x = noise.simulate(n, 0.01, white=1e-3, bias_instability=1e-4, random_walk=1e-5, rng=rng, axes=axes)
        x = x[:, 0] if axes == 1 else x
        wall, cpu, ad = best_of(lambda: noise.allan_deviation(x, 0.01), repeat)
        m = np.round(ad.taus / 0.01).astype(int)
        b_wall, _, ref = best_of(lambda: textbook_adev(x if axes > 1 else x[:, None], 0.01, m), 1)
        err = np.abs(ref.reshape(ad.adev.shape) / ad.adev - 1).max()
        print(f"   {axes} axis/axes, {len(m)} taus: {wall:.3f} s wall ({cpu:.3f} s CPU); textbook {b_wall:.2f} s "
              f"({b_wall / wall:.0f}x); largest relative difference {err:.1e}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repetitions and smaller memory cases")
    args = ap.parse_args()
    xsens(3 if args.quick else 7)
    memory([1, 2, 5] if args.quick else [1, 2, 5, 10])
    adev(10 ** 6, 2 if args.quick else 5)


if __name__ == "__main__":
    main()
