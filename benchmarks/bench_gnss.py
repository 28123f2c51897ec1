"""Speed of the GPS fix: single-point positioning of a whole RINEX file, and one fix at a time.

Run ``python benchmarks/bench_gnss.py`` (``--multi-gnss``: only the RINEX 3 comparison at the end).
Every row is compared with a baseline measured in the same process:

* ``single_point_positions`` (all epochs solved together, vectorised) against a
  plain per-epoch loop doing the same computation epoch by epoch (satellite
  orbits and clocks, Klobuchar, Saastamoinen, elevation mask, weighted
  Gauss-Newton); both start from files already read. The loop's fixes are checked to agree with the batch.
* ``solve_position`` against ``scipy.optimize.least_squares`` (Levenberg-Marquardt,
  analytic Jacobian) on the same 8-satellite problem.
* the widget's update computation (the target is under 50 ms).

For scale, when RTKLIB's ``rnx2rtkp`` is on the PATH (Debian: ``apt-get install rtklib``),
the same file solved by it as a whole process, reading included, with the option file
shipped in ``data/gnss/geonet_2005/rtklib/``; and ours with reading included, to compare.

Multi-GNSS (RINEX 3): one hour of IGS station TLSE (GPS + Galileo + BeiDou, 120 epochs, the
gzip observation file and the day's 8.5 MB mixed navigation file in its zip), solved with
``systems="GEC"``: epochs per second once read and with reading included (in this process);
then both programs as whole processes on the same files with the same options,
``python -m mcsensors.gnss spp OBS NAV --systems GEC --weights ura --mask 15 -o FILE`` (a fresh
interpreter: start-up, imports, reading, the fix, writing the fixes) against ``rnx2rtkp -k
data/gnss/tlse_2022_multignss/rtklib/spp_GEC.conf -o FILE OBS NAV``, 7 runs each, alternating:
wall time and CPU time (user + system, children included: rnx2rtkp uncompresses with gzip
child processes), best and median, the ratio rnx2rtkp / ours (> 1: ours ahead), and how far
apart the two programs' fixes are. Once on the shipped compressed files, once on the same
files uncompressed (where rnx2rtkp starts no child processes); then where our start-up time
goes (Python, numpy's import with one BLAS thread as the program sets it and with OpenBLAS'
default, the library's import).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "lib"))

from mcsensors import datasets, gnss  # noqa: E402
from mcsensors.gnss import _rinex  # noqa: E402
from mcsensors.gnss.ephemeris import _kepler, _select_ephemeris  # noqa: E402
from mcsensors.gnss.fix import _gn_single  # noqa: E402
from mcsensors.gnss.measurement import _geometric_range  # noqa: E402


def best_rate(fn, n_items, repeat=5, min_time=0.3):
    """Items per second of ``fn`` (best of ``repeat`` timings of enough calls to last ``min_time``)."""
    fn()
    calls = 1
    while True:
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        dt = time.perf_counter() - t
        if dt > min_time:
            break
        calls *= 2
    best = dt
    for _ in range(repeat - 1):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, time.perf_counter() - t)
    return n_items * calls / best


def per_epoch_loop(obs, nav, mask_deg=15.0):
    """The straightforward way: one epoch at a time, a plain numpy Gauss-Newton per epoch.

    Same models and steps as :func:`mcsensors.gnss.single_point_positions`; uses the
    library's lean single-epoch solver (no input checks, no chi-square, no DOP).
    """
    rho_all = obs["C1"]
    out = np.full((len(obs.tow), 3), np.nan)
    for m, t_rx in enumerate(obs.tow):
        ok = np.isfinite(rho_all[m])
        prn, rho = obs.prns[ok], rho_all[m, ok]
        t_tx = t_rx - rho / gnss.C
        k = _select_ephemeris(nav, prn, t_rx)
        good = k >= 0
        k, t_tx, rho = k[good], t_tx[good], rho[good]
        _, dts = _kepler(nav, k, t_tx, tgd=True)
        pos, dts = _kepler(nav, k, t_tx - dts, tgd=True)
        pr = rho + gnss.C * dts
        x, *_ = _gn_single(pos, pr, np.ones(len(pr)), np.zeros(4), sagnac=True, fixed=False,
                                max_iter=20, tol=1e-3)
        rot = gnss.sagnac_rotation(pos, np.linalg.norm(pos - x[:3], axis=1) / gnss.C)
        az, el = gnss.azimuth_elevation(x[:3], rot)
        use = el >= np.radians(mask_deg)
        if use.sum() < 4:
            continue
        pos, pr, az, el = pos[use], pr[use], az[use], el[use]
        for _ in range(15):      # corrections and weights at the current fix, one step at a time
            lat, lon, h = gnss.ecef_to_geodetic(x[:3])
            iono = gnss.klobuchar(nav.alpha, nav.beta, lat, lon, az, el, t_rx)
            tropo = gnss.saastamoinen(lat, h, el)
            w = 1.0 / (1.0 / gnss.elevation_weights(el) + (0.5 * iono) ** 2)
            x_new, *_ = _gn_single(pos, pr - iono - tropo, w, x, sagnac=True, fixed=False, max_iter=1,
                                        tol=0.0)
            step = np.linalg.norm(x_new - x)
            x = x_new
            rot = gnss.sagnac_rotation(pos, np.linalg.norm(pos - x[:3], axis=1) / gnss.C)
            az, el = gnss.azimuth_elevation(x[:3], rot)
            if step < 1e-4:
                break
        out[m] = x[:3]
    return out


def lm_fix(sats, rho, x0):
    def f(x):
        r, _ = _geometric_range(sats, x[:3], sagnac=True, iters=2)
        return rho - r - x[3]

    def jac(x):
        d = sats - x[:3]
        u = d / np.linalg.norm(d, axis=1, keepdims=True)
        return np.c_[u, -np.ones(len(u))]

    return least_squares(f, x0, jac=jac, method="lm").x


def main():
    warnings.simplefilter("ignore")
    ds = datasets.load_geonet_2005()
    t0 = time.perf_counter()
    obs = gnss.read_rinex_obs(ds.obs["0759"])
    t_obs = time.perf_counter() - t0
    t0 = time.perf_counter()
    nav = gnss.read_rinex_nav(ds.nav["0759"])
    t_nav = time.perf_counter() - t0
    M = len(obs.tow)

    rows = []
    batch = best_rate(lambda: gnss.single_point_positions(obs, nav), M)
    loop = best_rate(lambda: per_epoch_loop(obs, nav), M, repeat=3)
    a = gnss.single_point_positions(obs, nav).positions
    b = per_epoch_loop(obs, nav)
    agree = np.nanmax(np.linalg.norm(a - b, axis=1)[np.isfinite(b[:, 0])])
    rows.append(("single_point_positions, 0759, 120 epochs", "epochs/s", batch, loop, "per-epoch loop"))

    rng = np.random.default_rng(0)
    rx = gnss.geodetic_to_ecef([0.61, 2.44, 70.0])
    sats = gnss.random_constellation(rx, 8, rng=rng)
    rho = gnss.pseudorange(sats, rx, clock_bias=1234.0) + rng.normal(0, 3.0, 8)
    sp = best_rate(lambda: gnss.solve_position(sats, rho), 1)
    lm = best_rate(lambda: lm_fix(sats, rho, np.zeros(4)), 1)
    rows.append(("solve_position, 8 satellites", "calls/s", sp, lm, "scipy least_squares (LM)"))

    from mcsensors.widgets.gps import PseudorangeWidget

    w = PseudorangeWidget(np.random.default_rng(0), render=False)
    ms = [w.compute(n_sats=n, noise_m=2.0)["compute_ms"] for n in range(4, 13) for _ in range(5)]

    print(f"mcsensors.gnss benchmark (numpy {np.__version__}, Python {sys.version.split()[0]})")
    print(f"reading the files once: observations {t_obs * 1e3:.0f} ms (own reader), "
          f"navigation {t_nav * 1e3:.0f} ms (georinex); not included below\n")
    print(f"| {'what':42s} | {'unit':8s} | {'mcsensors':>10s} | {'baseline':>10s} | {'ratio':>6s} | baseline |")
    print(f"|{'-' * 44}|{'-' * 10}|{'-' * 12}|{'-' * 12}|{'-' * 8}|----------|")
    for what, unit, ours, base, name in rows:
        print(f"| {what:42s} | {unit:8s} | {ours:10,.0f} | {base:10,.0f} | {ours / base:5.1f}× | {name} |")
    print(f"\nbatch and per-epoch loop agree to {agree * 1e3:.2f} mm (largest difference of a fix)")
    print(f"widget update computation: median {np.median(ms):.1f} ms, max {np.max(ms):.1f} ms (target < 50 ms)")
    print("target: at least 5,000 epochs per second once the files are read:",
          "met" if batch >= 5000 else "NOT met")

    # Whole runs, reading included: ours in process, RTKLIB as a process.
    whole = best_rate(lambda: gnss.single_point_positions(ds.obs["0759"], ds.nav["0759"]), M, repeat=3)
    print(f"\nreading included: single_point_positions {whole:,.0f} epochs/s", end="")
    rnx2rtkp = shutil.which("rnx2rtkp")
    if rnx2rtkp is None:
        print("; rnx2rtkp not installed (apt-get install rtklib) for RTKLIB's rate")
        return
    folder = ds.source / "rtklib"
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [rnx2rtkp, "-k", str(folder / "spp_klobuchar_saastamoinen.conf"), "-o", str(Path(tmp) / "out.pos"),
               str(ds.obs["0759"]), str(ds.nav["0759"])]
        rtk = best_rate(lambda: subprocess.run(cmd, capture_output=True, check=True), M, repeat=5)
    print(f", RTKLIB rnx2rtkp {rtk:,.0f} epochs/s (whole process): {whole / rtk:.1f}×")


def _run_times(cmd, repeat, env=None):
    """Wall and CPU seconds (user + system of the process) of ``repeat`` runs of ``cmd``, alternately timed."""
    import resource

    wall, cpu = [], []
    for _ in range(repeat):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True, env=env)
        wall.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append((r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
    return np.array(wall), np.array(cpu)


def _xyz_file(p):
    """Times (text) and ECEF fixes of an ``xyz`` position file (RTKLIB's or ``python -m mcsensors.gnss spp``'s)."""
    rows = [ln.split() for ln in Path(p).read_text().splitlines() if ln.strip() and not ln.startswith("%")]
    return [" ".join(r[:2]) for r in rows], np.array([[float(v) for v in r[2:5]] for r in rows])


def multi_gnss(repeat=7):
    """RINEX 3 multi-GNSS SPP (TLSE, GEC) against rnx2rtkp as a whole process, CPU and wall time."""
    tl = datasets.load_tlse_2022()
    t0 = time.perf_counter()
    obs = gnss.read_rinex_obs(tl.obs)
    t_obs = time.perf_counter() - t0
    t0 = time.perf_counter()
    nav = gnss.read_rinex_nav(tl.nav)
    t_nav = time.perf_counter() - t0
    M = len(obs.tow)
    t0 = time.perf_counter()
    span = obs.datetimes[[0, -1]] + np.array([-2, 2]).astype("timedelta64[h]") + np.array([-1, 1]).astype(
        "timedelta64[m]")
    gnss.read_rinex_nav(tl.nav, systems="GEC", span=tuple(span))
    t_nav_w = time.perf_counter() - t0
    solved = best_rate(lambda: gnss.single_point_positions(obs, nav, systems="GEC", weights="ura"), M)
    whole = best_rate(lambda: gnss.single_point_positions(tl.obs, tl.nav, systems="GEC", weights="ura"), M,
                      repeat=3)
    lib = str(Path(__file__).resolve().parents[1] / "lib")
    # An installed package runs from compiled bytecode; this machine sets PYTHONDONTWRITEBYTECODE, so
    # compile the library once (into the git-ignored __pycache__) as an installation would.
    import compileall
    import os

    compileall.compile_dir(str(Path(lib) / "mcsensors"), quiet=1)
    env = dict(os.environ, PYTHONPATH=lib)
    print(f"\nRINEX 3 multi-GNSS (TLSE, GPS + Galileo + BeiDou, {M} epochs): reading observations "
          f"{t_obs * 1e3:.0f} ms, navigation (8.5 MB, zip) {t_nav * 1e3:.0f} ms in full, {t_nav_w * 1e3:.0f} ms "
          f"for the records a fix can use (GEC, toe within the hour ± 2 h)")
    print(f"single_point_positions(systems='GEC'): {solved:,.0f} epochs/s once read; "
          f"{whole:,.0f} epochs/s reading included (in this process)")
    rnx2rtkp = shutil.which("rnx2rtkp")
    if rnx2rtkp is None:
        print("rnx2rtkp not installed (apt-get install rtklib) for RTKLIB's rate")
        return
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        plain_obs, plain_nav = tmp / tl.obs.name.removesuffix(".gz"), tmp / "BRDC00IGS_R_20220010000_01D_MN.rnx"
        plain_obs.write_bytes(_rinex._read_bytes(tl.obs))
        plain_nav.write_bytes(_rinex._read_bytes(tl.nav))
        for label, o, n in (("the shipped files (observations gzip, navigation zip)", tl.obs, tl.nav),
                            ("the same files uncompressed (RTKLIB then starts no gzip/unzip)", plain_obs, plain_nav)):
            _whole_process_table(label, o, n, tl.source / "rtklib" / "spp_GEC.conf", rnx2rtkp, env, tmp, M, repeat)
    # where our whole process's CPU time goes: start-up and imports, measured the same way (best of 7)
    one = dict(env, OPENBLAS_NUM_THREADS="1")
    parts = [("Python start-up", [sys.executable, "-c", "pass"], one),
             ("+ import numpy (one BLAS thread, as the program)", [sys.executable, "-c", "import numpy"], one),
             ("+ import numpy (OpenBLAS default: a thread per core)", [sys.executable, "-c", "import numpy"], env),
             ("+ import mcsensors.gnss (one BLAS thread)", [sys.executable, "-c", "import mcsensors.gnss"], one)]
    print("\nstart-up, CPU time (best of 7):", "; ".join(f"{what} {_run_times(cmd, 7, e)[1].min() * 1e3:.0f} ms"
                                                    for what, cmd, e in parts))
    print(f"load average after the runs: {', '.join(f'{x:.1f}' for x in os.getloadavg())} (2 cores)")


def _whole_process_table(label, obs, nav, conf, rnx2rtkp, env, tmp, M, repeat):
    """Both programs as whole processes on the same files, alternating, and whether their fixes agree."""
    ours_out, rtk_out = tmp / "ours.pos", tmp / "rtklib.pos"
    # the same options: single point, L1 / E1 / B1I, GEC, 15° mask, broadcast orbits and ionosphere,
    # Saastamoinen; RTKLIB's weighting (URA); both read the files given and write their fixes to a file
    ours_cmd = [sys.executable, "-m", "mcsensors.gnss", "spp", str(obs), str(nav), "--systems", "GEC",
                "--weights", "ura", "--mask", "15", "-o", str(ours_out)]
    rtk_cmd = [rnx2rtkp, "-k", str(conf), "-o", str(rtk_out), str(obs), str(nav)]
    for _ in range(2):                        # warm the file cache and both programs
        subprocess.run(ours_cmd, capture_output=True, check=True, env=env)
        subprocess.run(rtk_cmd, capture_output=True, check=True)
    walls, cpus = {"ours": [], "rtk": []}, {"ours": [], "rtk": []}
    for _ in range(repeat):                   # alternate, so that both see the same machine load
        for name, cmd, e in (("ours", ours_cmd, env), ("rtk", rtk_cmd, None)):
            w, c = _run_times(cmd, 1, e)
            walls[name].append(w[0])
            cpus[name].append(c[0])
    t_ours, x_ours = _xyz_file(ours_out)
    t_rtk, x_rtk = _xyz_file(rtk_out)
    common = sorted(set(t_ours) & set(t_rtk))
    d = np.linalg.norm(x_ours[[t_ours.index(t) for t in common]] - x_rtk[[t_rtk.index(t) for t in common]], axis=1)
    w_o, w_r, c_o, c_r = (np.array(v) for v in (walls["ours"], walls["rtk"], cpus["ours"], cpus["rtk"]))
    print(f"\nwhole processes on {label}, {repeat} runs each, alternating:")
    print("  ours: python -m mcsensors.gnss spp OBS NAV --systems GEC --weights ura --mask 15 -o FILE")
    print("  RTKLIB: rnx2rtkp -k spp_GEC.conf -o FILE OBS NAV")
    print(f"| {'':22s} | {'ours (s)':>9s} | {'rnx2rtkp (s)':>12s} | {'rnx2rtkp / ours':>15s} |")
    print(f"|{'-' * 24}|{'-' * 11}|{'-' * 14}|{'-' * 17}|")
    for what, a, b in (("wall time, best", w_o.min(), w_r.min()), ("wall time, median", np.median(w_o), np.median(w_r)),
                       ("CPU time, best", c_o.min(), c_r.min()), ("CPU time, median", np.median(c_o), np.median(c_r))):
        print(f"| {what:22s} | {a:9.3f} | {b:12.3f} | {b / a:14.2f}× |")
    print(f"epochs per second (best wall): ours {M / w_o.min():,.0f}, rnx2rtkp {M / w_r.min():,.0f}; per CPU second "
          f"(best): ours {M / c_o.min():,.0f}, rnx2rtkp {M / c_r.min():,.0f} (ratio > 1: ours ahead)")
    print(f"their fixes: {len(t_ours)} and {len(t_rtk)} epochs, {len(common)} in common, 3-D difference median "
          f"{np.median(d):.2f} m, max {d.max():.2f} m")


if __name__ == "__main__":
    if "--multi-gnss" not in sys.argv[1:]:       # (--multi-gnss: only the RINEX 3 comparison)
        main()
    multi_gnss()
