"""Plausible wrong answers for 03_magnetometer."""

WRONG = {
    # Offset with the flight stacks' sign (the centre itself) instead of the lecture's b' = -centre.
    "offset_sign": {
        "03-t1-answer": '''
def minmax_start(raw):
    raw = np.asarray(raw, dtype=float)
    hi, lo = raw.max(axis=0), raw.min(axis=0)
    return np.r_[2.0 / (hi - lo), (hi + lo) / 2.0]
''',
    },
    # Squared norm compared with 1: a different cost, so a (slightly) different optimum.
    "squared_norm": {
        "03-t2-answer": '''
def residuals(theta, raw):
    theta = np.asarray(theta, dtype=float)
    return np.sum(((np.asarray(raw, dtype=float) + theta[3:6]) * theta[:3]) ** 2, axis=1) - 1.0
''',
    },
    # Bands of equal latitude *angle*: not equal-area, the polar cells are too small.
    "equal_angle_bands": {
        "03-t5-answer": '''
def coverage_grid(directions, n_z=6, n_lon=12):
    u = np.asarray(directions, dtype=float)
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    lat = np.arcsin(np.clip(u[:, 2], -1, 1))
    band = np.clip(np.floor((lat + np.pi / 2) / np.pi * n_z).astype(int), 0, n_z - 1)
    lon = np.mod(np.arctan2(u[:, 1], u[:, 0]), 2 * np.pi)
    sl = np.clip(np.floor(lon / (2 * np.pi) * n_lon).astype(int), 0, n_lon - 1)
    return len(np.unique(band * n_lon + sl)) / (n_z * n_lon)


theta_full = calibrate_diagonal(raw_full)
theta_hemi = calibrate_diagonal(raw_hemi)
theta_plane = calibrate_diagonal(raw_plane)
_cal = lambda th, x: (x + np.asarray(th)[3:]) * np.asarray(th)[:3]  # noqa: E731
cov_full = coverage_grid(_cal(theta_full, raw_full))
cov_hemi = coverage_grid(_cal(theta_hemi, raw_hemi))
cov_plane = coverage_grid(_cal(theta_plane, raw_plane))
''',
    },
    # Heading straight from the body-frame x and y components: no tilt compensation.
    "no_tilt_compensation": {
        "03-t7-answer": '''
def compass_heading(m, f, declination_deg):
    m = np.asarray(m, dtype=float)
    return np.mod(np.rad2deg(np.arctan2(-m[:, 1], m[:, 0])) + declination_deg, 360.0)


_cal7 = magnetometer.from_ardupilot(params7)
heading_flight = compass_heading(_cal7.apply(flight_mag), flight_acc, D_BEIJING_DEG)
''',
    },
    # Declination subtracted (magnetic = true + D read the wrong way round).
    "declination_sign": {
        "03-t7-answer": '''
def compass_heading(m, f, declination_deg):
    m = np.asarray(m, dtype=float)
    f = np.asarray(f, dtype=float)
    theta = np.arctan2(f[:, 0], np.hypot(f[:, 1], f[:, 2]))
    phi = np.arctan2(-f[:, 1], -f[:, 2])
    mx, my, mz = m[:, 0], m[:, 1], m[:, 2]
    mhx = mx * np.cos(theta) + (my * np.sin(phi) + mz * np.cos(phi)) * np.sin(theta)
    mhy = my * np.cos(phi) - mz * np.sin(phi)
    return np.mod(np.rad2deg(np.arctan2(-mhy, mhx)) - declination_deg, 360.0)


_cal7 = magnetometer.from_ardupilot(params7)
heading_flight = compass_heading(_cal7.apply(flight_mag), flight_acc, D_BEIJING_DEG)
''',
    },
    # Heading right, but the magnetometer of the flight is used uncalibrated (raw counts).
    "uncalibrated_flight": {
        "03-t7-answer": '''
def compass_heading(m, f, declination_deg):
    m = np.asarray(m, dtype=float)
    f = np.asarray(f, dtype=float)
    theta = np.arctan2(f[:, 0], np.hypot(f[:, 1], f[:, 2]))
    phi = np.arctan2(-f[:, 1], -f[:, 2])
    mx, my, mz = m[:, 0], m[:, 1], m[:, 2]
    mhx = mx * np.cos(theta) + (my * np.sin(phi) + mz * np.cos(phi)) * np.sin(theta)
    mhy = my * np.cos(phi) - mz * np.sin(phi)
    return np.mod(np.rad2deg(np.arctan2(-mhy, mhx)) + declination_deg, 360.0)


heading_flight = compass_heading(flight_mag, flight_acc, D_BEIJING_DEG)
''',
    },
}
