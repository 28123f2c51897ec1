"""Plausible wrong answers for 07_gps."""

WRONG = {
    # The clock bias subtracted from the range (rho = r - b): the position comes out right, b with the wrong
    # sign. Only task 1 checks b; the later tasks use the positions and keep their points.
    "clock_sign": {
        "07-t1-answer": '''
def solve_fix(sat_pos, rho, x0=None, max_iter=20, tol=1e-4):
    sat_pos = np.asarray(sat_pos, dtype=float)
    rho = np.asarray(rho, dtype=float)
    x = np.zeros(4) if x0 is None else np.r_[np.asarray(x0, dtype=float), np.zeros(4)][:4]
    for _ in range(max_iter):
        d = sat_pos - x[:3]
        r = np.linalg.norm(d, axis=1)
        H = np.c_[-d / r[:, None], -np.ones(len(r))]
        dx, *_ = np.linalg.lstsq(H, rho - (r - x[3]), rcond=None)
        x = x + dx
        if np.linalg.norm(dx) < tol:
            break
    return x[:3], x[3]
''',
    },
    # One linearised least-squares step and no iteration: from the Earth's centre this is kilometres off.
    "no_iteration": {
        "07-t1-answer": '''
def solve_fix(sat_pos, rho, x0=None, max_iter=20, tol=1e-4):
    sat_pos = np.asarray(sat_pos, dtype=float)
    rho = np.asarray(rho, dtype=float)
    x = np.zeros(4) if x0 is None else np.r_[np.asarray(x0, dtype=float), np.zeros(4)][:4]
    d = sat_pos - x[:3]
    r = np.linalg.norm(d, axis=1)
    H = np.c_[-d / r[:, None], np.ones(len(r))]
    dx, *_ = np.linalg.lstsq(H, rho - (r + x[3]), rcond=None)
    x = x + dx
    return x[:3], x[3]
''',
    },
    # DOP from the ECEF components instead of the local frame: GDOP and PDOP (rotation invariant) are right,
    # HDOP and VDOP are not.
    "dop_in_ecef": {
        "07-t2-answer": '''
def dop_values(sat_pos, receiver_pos):
    d = np.asarray(sat_pos, dtype=float) - receiver_pos
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    H = np.c_[-u, np.ones(len(u))]
    q = np.diag(np.linalg.inv(H.T @ H))
    return np.sqrt([q.sum(), q[:3].sum(), q[:2].sum(), q[2], q[3]])
''',
    },
    # Earth rotation with the flight time from the pseudorange, which contains the receiver clock bias
    # (up to 5 ms here): metres of error late in the hour.
    "sagnac_from_pseudorange": {
        "07-t5-answer": '''
def spp(e, iono=True, tropo=True, mask_deg=15.0):
    out = np.full((len(e.tow), 3), np.nan)
    for m in range(len(e.tow)):
        ok = np.isfinite(e.pseudorange[m]) & np.isfinite(e.sat_clock[m])
        if ok.sum() < 4:
            continue
        sat = e.sat_pos[m, ok]
        pr = e.pseudorange[m, ok] + C * e.sat_clock[m, ok]
        rot = gnss.sagnac_rotation(sat, e.pseudorange[m, ok] / C)
        p, b = solve_fix(rot, pr)
        for _ in range(3):
            az, el = gnss.azimuth_elevation(p, rot)
            lat, lon, h = gnss.ecef_to_geodetic(p)
            use = el >= np.radians(mask_deg)
            if use.sum() < 4:
                break
            corr = np.zeros(use.sum())
            if iono:
                corr += gnss.klobuchar(e.alpha, e.beta, lat, lon, az[use], el[use], e.tow[m])
            if tropo:
                corr += gnss.saastamoinen(lat, h, el[use])
            p, b = solve_fix(rot[use], pr[use] - corr, x0=np.r_[p, b])
        else:
            out[m] = p
    return out
''',
    },
    # Task 7 with the ECEF Z difference taken for "up": at Toulouse (43.6° N) Z mixes north into the height,
    # so the medians and spreads are wrong; the satellite counts, PDOP and ISB are right but the cell fails.
    "up_from_ecef_z": {
        "07-t7-answer": '''
n_sats7, pdop7, up_median7, up_spread7 = {}, {}, {}, {}
for _s in SYSTEMS7:
    _sol = tl.fixes[_s]
    _up = _sol.positions[:, 2] - tl.header_position[2]
    _up = _up[np.isfinite(_up)]
    n_sats7[_s] = float(np.median(_sol.n_sats))
    pdop7[_s] = float(np.nanmedian(_sol.dop.pdop))
    up_median7[_s] = float(np.median(_up))
    up_spread7[_s] = float(np.percentile(np.abs(_up - np.median(_up)), 95))
    if _s == "GC":
        isb7 = float(np.nanmedian(_sol.isb[:, 0]))
''',
    },
}
