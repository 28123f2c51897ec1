"""Height sensors (ultrasonic, barometer, laser): speed and accuracy against simple baselines.

Run: ``.venv/bin/python benchmarks/bench_height.py [--quick]``

1. Speed, each against a plain baseline run in the same process:
   ``ultrasonic.valid_readings`` (vectorised windowed median) against a Python
   loop over the samples; ``laser.robust_height`` (sorted consensus, O(n log n))
   against the O(n²) count of agreeing rays; ``barometer.estimate_bias`` (the
   scalar Kalman filter) per sample.
2. Accuracy on simulated data with a known truth: the RMS height error of
   ``ultrasonic.recover_height`` against the unfiltered, tilt-corrected ranges;
   of ``laser.robust_height`` against the lecture's average and a median of the
   per-ray heights over scenes with boxes; of the online bias estimate against
   the latest raw difference.
"""

from __future__ import annotations

import argparse

import numpy as np

from mcsensors import barometer, laser, ultrasonic

from timing import best_of



def loop_valid(d, min_range, max_range, max_jump, window_samples=9, min_support=0.5):
    ok = (d > min_range) & (d < max_range)
    half = window_samples // 2
    out = ok.copy()
    for i in range(len(d)):
        sl = slice(max(i - half, 0), i + half + 1)
        w = d[sl][ok[sl]]
        out[i] = ok[i] and len(w) >= min_support * len(d[sl]) and abs(d[i] - np.median(w)) <= max_jump
    return out


def quadratic_consensus(h, threshold=0.05):
    h = np.sort(h[np.isfinite(h)])
    count = (np.abs(h[:, None] - h[None, :]) <= threshold).sum(axis=1)
    best = np.flatnonzero(count >= 0.9 * count.max())[-1]
    return float(np.mean(h[np.abs(h - h[best]) <= threshold]))


def speed(quick):
    rng = np.random.default_rng(0)
    print("speed (best of 3)")
    print(f"{'what':44s}{'size':>9s}{'mcsensors [s]':>15s}{'baseline [s]':>14s}{'speed-up':>10s}")
    for n in ((2_000,) if quick else (2_000, 20_000)):
        tr = ultrasonic.simulate_trajectory(n / 20, 20.0, max_tilt_deg=30.0, rng=rng)
        log = ultrasonic.simulate_sonar(tr.t, tr.height, tr.theta, tr.phi, surface="grass", beam_half_angle=0.0,
                                        max_range=6.0, spike_prob=0.05, rng=rng)
        ours = best_of(lambda: ultrasonic.valid_readings(log.d, min_range=0.2, max_range=6.0, max_jump=0.3,
                                                         window_samples=9))
        base = best_of(lambda: loop_valid(log.d, 0.2, 6.0, 0.3), 1)
        same = np.array_equal(ultrasonic.valid_readings(log.d, min_range=0.2, max_range=6.0, max_jump=0.3),
                              loop_valid(log.d, 0.2, 6.0, 0.3))
        print(f"{'valid_readings vs Python loop' + (' (same mask)' if same else ' (MASKS DIFFER)'):44s}"
              f"{n:9d}{ours:15.5f}{base:14.5f}{base / ours:9.1f}x")
    for n in ((200,) if quick else (200, 2000)):
        a = laser.scan_angles(np.deg2rad(40), n)
        s = laser.simulate_scan(3.0, 0.1, 0.05, a, obstacles=laser.random_boxes(3.0, rng=rng), noise_std=0.01, rng=rng)
        h_i = laser.ray_heights(s.rho, a, 0.1, 0.05)
        ours = best_of(lambda: laser.robust_height(s.rho, a, 0.1, 0.05))
        base = best_of(lambda: quadratic_consensus(h_i))
        print(f"{'robust_height vs O(n²) consensus':44s}{n:9d}{ours:15.5f}{base:14.5f}{base / ours:9.1f}x")
    n = 12_000
    t = np.arange(n) * 0.05
    m = barometer.measure(np.full(n, -5.0), 0.05, rng=rng)
    ours = best_of(lambda: barometer.estimate_bias(t, m.d_baro, np.full(n, 5.0), noise_std=0.12, bias_density=0.01))
    print(f"{'estimate_bias (Kalman, per sample)':44s}{n:9d}{ours:15.5f}{'':>14s}{1e6 * ours / n:8.2f}µs")


def accuracy(quick):
    runs = 10 if quick else 50
    rng = np.random.default_rng(1)
    rms = lambda x, y: float(np.sqrt(np.mean((x - y) ** 2)))  # noqa: E731
    us_f, us_raw = [], []
    for _ in range(runs):
        tr = ultrasonic.simulate_trajectory(30.0, 20.0, max_tilt_deg=30.0, rng=rng)
        log = ultrasonic.simulate_sonar(tr.t, tr.height, tr.theta, tr.phi, surface="grass", beam_half_angle=0.0,
                                        max_range=6.0, noise_std=0.01, spike_prob=0.05, rng=rng)
        est = ultrasonic.recover_height(tr.t, log.d, tr.theta, tr.phi, min_range=0.2, max_range=6.0)
        us_f.append(rms(est.height, tr.height))
        us_raw.append(rms(log.d * np.cos(tr.theta) * np.cos(tr.phi), tr.height))
    print(f"\naccuracy over {runs} simulated runs (median RMS error [m], worst in brackets)")
    print(f"sonar height: recover_height {np.median(us_f):.4f} ({max(us_f):.4f}), "
          f"unfiltered {np.median(us_raw):.3f} ({max(us_raw):.3f}); ratio {np.median(us_raw) / np.median(us_f):.0f}x")
    a = laser.scan_angles(np.deg2rad(40), 81)
    e_rob, e_mean, e_med = [], [], []
    for _ in range(runs * 4):
        h = rng.uniform(1, 6)
        th, ph = rng.uniform(-0.25, 0.25, 2)
        s = laser.simulate_scan(h, th, ph, a, obstacles=laser.random_boxes(h, rng=rng), noise_std=0.01, rng=rng)
        e_rob.append(laser.robust_height(s.rho, a, th, ph) - h)
        e_mean.append(laser.height_from_scan(s.rho, a, th, ph) - h)
        e_med.append(np.median(laser.ray_heights(s.rho, a, th, ph)) - h)
    for name, e in (("robust_height", e_rob), ("lecture's average", e_mean), ("median of ray heights", e_med)):
        e = np.abs(e)
        print(f"laser height, {name:22s} median {np.median(e):.4f} m, worst {e.max():.4f} m")
    b_kf, b_last = [], []
    for _ in range(runs):
        t = np.arange(0, 300, 0.05)
        hgt = 6.5 - 6 * np.cos(2 * np.pi * t / 100)
        m = barometer.measure(-hgt, 0.05, noise_std=0.3, bias_density=0.05, bias0=rng.uniform(-100, 100), rng=rng)
        ref = np.where(hgt < 8, hgt + 0.05 * rng.standard_normal(len(t)), np.nan)
        kf = barometer.estimate_bias(t, m.d_baro, ref, noise_std=0.3, bias_density=0.05, ref_std=0.05).bias
        diff = m.d_baro - ref
        last = np.maximum.accumulate(np.where(np.isfinite(diff), np.arange(len(t)), 0))
        b_kf.append(rms(kf[t > 10], m.bias[t > 10]))
        b_last.append(rms(diff[last][t > 10], m.bias[t > 10]))
    print(f"baro bias: Kalman {np.median(b_kf):.3f} m, latest raw difference {np.median(b_last):.3f} m; "
          f"ratio {np.median(b_last) / np.median(b_kf):.1f}x")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="small sizes, few runs")
    args = p.parse_args()
    speed(args.quick)
    accuracy(args.quick)


if __name__ == "__main__":
    main()
