"""Plausible wrong answers for 06_laser."""

WRONG = {
    # The vertical component of each ray forgotten: the mean range instead of the mean of rho_i cos(phi_i).
    "forgot_cos_phi_i": {
        "06-t1-answer": '''
def height_from_scan(rho, angles, theta, phi):
    rho = np.asarray(rho, dtype=float)
    angles = np.asarray(angles, dtype=float)
    if rho.shape != angles.shape or rho.ndim != 1:
        raise ValueError("rho and angles must be 1-D arrays of the same length")
    if len(rho) == 0:
        raise ValueError("the scan is empty")
    return float(np.cos(theta) * np.cos(phi) * np.mean(rho))
''',
    },
    # Standard deviation propagated as if the variances added linearly (no square root of the sum).
    "std_without_square_root": {
        "06-t2-answer": '''
def model_bias(h, theta, phi_max, n):
    a = np.linspace(-phi_max, phi_max, n)
    rho = h / (np.cos(theta) * np.cos(a) - np.sin(theta) * np.sin(a))
    return height_from_scan(rho, a, theta, 0.0) - h


def height_std(n, noise_std, phi_max, theta, phi):
    a = np.linspace(-phi_max, phi_max, n)
    return float(np.cos(theta) * np.cos(phi) * noise_std * np.sum(np.cos(a)) / n)


bias_10deg = float(model_bias(2.0, np.deg2rad(10.0), np.deg2rad(45.0), 91))
std_ratio = height_std(10, 0.03, np.deg2rad(30.0), 0.0, 0.0) / height_std(160, 0.03, np.deg2rad(30.0), 0.0, 0.0)
''',
    },
    # "Robust" = the lecture's average over the returns that came back: the boxes pull it up.
    "plain_mean": {
        "06-t3-answer": '''
def robust_height(rho, angles, theta, phi):
    rho = np.asarray(rho, dtype=float)
    keep = np.isfinite(rho)
    return height_from_scan(rho[keep], np.asarray(angles)[keep], theta, phi)
''',
    },
    # A median, but of the lecture's per-ray values, which ignore the pitch within the scan plane.
    "median_of_lecture_rays": {
        "06-t3-answer": '''
def robust_height(rho, angles, theta, phi):
    rho = np.asarray(rho, dtype=float)
    angles = np.asarray(angles, dtype=float)
    keep = np.isfinite(rho)
    return float(np.median(np.cos(theta) * np.cos(phi) * rho[keep] * np.cos(angles[keep])))
''',
    },
    # One total-least-squares line through every return of the sector: the box in front of the wall and the
    # corners of the neighbouring walls pull it.
    "wall_fit_not_robust": {
        "06-t4-answer": '''
def fit_wall(angles, ranges, sector):
    angles = np.asarray(angles, dtype=float)
    ranges = np.asarray(ranges, dtype=float)
    center, half_width = sector
    keep = (np.abs((angles - center + np.pi) % (2 * np.pi) - np.pi) <= half_width) & np.isfinite(ranges)
    if keep.sum() < 3:
        raise ValueError("fewer than 3 returns in the sector")
    p = np.c_[ranges[keep] * np.cos(angles[keep]), ranges[keep] * np.sin(angles[keep])]
    c = p.mean(axis=0)
    n = np.linalg.svd(p - c)[2][-1]
    r = float(c @ n)
    if r < 0:
        n, r = -n, -r
    return r, float(np.arctan2(n[1], n[0]))


front_wall = fit_wall(scan.angles, scan.ranges, (0.0, np.deg2rad(35.0)))
''',
    },
}
